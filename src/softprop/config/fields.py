"""The field machinery of the config models: documented, range-checked fields and strict value coercion.

:func:`P` makes a field (unit, one-line doc, valid range or choices in the pydantic field), :func:`field_meta`
reads it back, :class:`Validated` is the base of every config model (frozen, strict, one
:class:`~softprop.errors.ParameterError` per failure naming the field and its range), and :func:`coerce` converts a
CLI/TOML value to a field's type. The schema (:mod:`softprop.config.schema`), the parsing
(:mod:`softprop.config.parsing`) and the rendering (:mod:`softprop.config.rendering`) build on this module.
"""
from __future__ import annotations

import math
import typing
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from softprop.errors import ParameterError, did_you_mean


#: the samples of a run are kept in memory: at most this many per period, and MAX_SAMPLES in all
MAX_SAMPLES_PER_PERIOD = 100_000
MAX_SAMPLES = 20_000_000

#: the magnitudes a length field (unit ``length``) may take besides its own range: its square and cube (areas,
#: volumes, the 1/w^2 of the Poiseuille profile and the capillary number) stay normal floats. ``w = 1e-300``
#: divided by zero at the first step and ``w = 1e160`` overflowed in the summary (issue 37, item 7)
LENGTH_MAGNITUDE = (1e-100, 1e100)


class SoftpropWarning(UserWarning):
    """A run is valid but outside the regime where the paper's reasoning holds."""


def P(default, unit: str, doc: str, lo=None, hi=None, lo_open=True, hi_open=True, choices=None):
    """A documented, range-checked config field (a pydantic ``Field``).

    ``unit`` and ``doc`` are shown by ``softprop run MODEL --help`` and ``softprop config MODEL``; ``lo``/``hi``
    become pydantic's gt/ge/lt/le constraints (open or closed); ``choices`` is a tuple of names or the name of
    a registry in :data:`CHOICES` (resolved when a value is checked, so that importing the configs imports no
    kernels).
    """
    kw = {}
    if lo is not None:
        kw["gt" if lo_open else "ge"] = lo
    if hi is not None:
        kw["lt" if hi_open else "le"] = hi
    return Field(default, description=doc, json_schema_extra=dict(unit=unit, lo=lo, hi=hi, lo_open=lo_open,
                                                                  hi_open=hi_open, choices=choices), **kw)


def field_meta(info) -> dict:
    """unit, doc, lo, hi, lo_open, hi_open, choices of a config field (a pydantic FieldInfo); {} for a plain one."""
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else None
    if extra is None:
        return {}
    # a switch (frozen, allow_net_flow) has no numeric range: its values are true and false
    return {**extra, "doc": info.description or "", "switch": base_type(info.annotation)[0] is bool}


def choices_of(m: dict) -> tuple:
    ch = m["choices"]
    return tuple(CHOICES[ch]()) if isinstance(ch, str) else tuple(ch)


def range_text(m) -> str:
    """The valid values of a field as shown in messages and help: ``in (0, inf)``, ``one of a, b``, ``true or
    false``."""
    if m.get("switch"):
        return "true or false"
    if m["choices"] is not None:
        return "one of " + ", ".join(map(str, choices_of(m)))
    lo = "-inf" if m["lo"] is None else m["lo"]
    hi = "inf" if m["hi"] is None else m["hi"]
    lb = "(" if (m["lo"] is None or m["lo_open"]) else "["
    rb = ")" if (m["hi"] is None or m["hi_open"]) else "]"
    return f"in {lb}{lo}, {hi}{rb}"


def _finite(v) -> bool:
    """A finite float, or an int a float can hold."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _check_magnitude(name: str, v: float, m: dict) -> None:
    """A nonzero float field is a normal number (a subnormal one has lost its precision, and dividing by it
    overflows); a length's magnitude is within :data:`LENGTH_MAGNITUDE`."""
    import sys

    rng = f"{range_text(m)}, " if m else ""
    if abs(v) < sys.float_info.min:
        raise ParameterError(name, f"must be {rng}a normal number (0 or at least 2.2e-308 in magnitude), got the "
                                   f"subnormal {v!r}")
    lo, hi = LENGTH_MAGNITUDE
    if m and m.get("unit") == "length" and not lo <= abs(v) <= hi:
        raise ParameterError(name, f"must be {rng}a length of magnitude in [{lo:g}, {hi:g}] (its square and cube, "
                                   f"areas, volumes and 1/{name}^2, stay normal floats), got {v!r}")


def number_text(v, digits: int = 3) -> str:
    """``v`` in ``.{digits}g`` form, also an int beyond a float's range (``{:.3g}`` of one raises
    OverflowError: ``periods = 1e308`` times 400 samples)."""
    from decimal import Decimal

    try:
        return format(v, f".{digits}g")
    except OverflowError:
        return format(Decimal(v), f".{digits}g")


def short_value(v) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def base_type(annotation) -> tuple[type, bool]:
    """(the field's value type, whether None is allowed) of an annotation such as ``float`` or ``float | None``."""
    args = typing.get_args(annotation)
    if args:
        rest = [a for a in args if a is not type(None)]
        return rest[0], len(rest) < len(args)
    return annotation, False


def _message(cls, err: dict, data: dict) -> ParameterError:
    """The one-line ParameterError of pydantic's first validation error."""
    loc = err.get("loc") or ("?",)
    name = str(loc[0])
    if err["type"] == "value_error" and isinstance((err.get("ctx") or {}).get("error"), ParameterError):
        return err["ctx"]["error"]
    info = cls.model_fields.get(name)
    if info is None:
        return ParameterError(name or "''", f"unknown parameter of {cls.__name__}; valid keys: "
                              + ", ".join(cls.model_fields) + did_you_mean(name, cls.model_fields))
    m = field_meta(info)
    rng = f" {range_text(m)}" if m else ""
    got = short_value(data.get(name, err.get("input")))
    typ, _ = base_type(info.annotation)
    if err["type"] in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return ParameterError(name, f"must be{rng}, got {got}")
    if typ is bool:
        return ParameterError(name, f"must be true or false, got {got}")
    if typ is int:
        return ParameterError(name, f"must be a whole number{rng}, got {got}")
    if typ is float:
        return ParameterError(name, f"must be a finite number{rng}, got {got}")
    if typ is str:
        return ParameterError(name, f"must be a name{rng}, got {got}")
    return ParameterError(name, f"is invalid ({err.get('msg', err['type'])}), got {got}")


class Validated(BaseModel):
    """Base of the config models: frozen, strict types (an int is an int, a float finite), no unknown keys.

    Ranges come from the fields' constraints (:func:`P`), choices from their registries, and a model's own
    cross-field rules from its :meth:`check`; every failure is one :class:`ParameterError` naming the field and
    its valid range (never a pydantic traceback).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True, allow_inf_nan=False)

    def __init__(self, **data):
        try:
            super().__init__(**data)
        except ValidationError as e:
            raise _message(type(self), e.errors()[0], data) from None

    @model_validator(mode="before")
    @classmethod
    def _case_of_choices(cls, data):
        """A choice given in another case (``mobility=Oseen``) is the choice (``oseen``), where exactly one matches."""
        if not isinstance(data, dict):
            return data
        out = dict(data)
        for name, v in data.items():
            info = cls.model_fields.get(name)
            m = field_meta(info) if info is not None else {}
            if isinstance(v, str) and m and m["choices"] is not None:
                choices = choices_of(m)
                hits = [c for c in choices if isinstance(c, str) and c.lower() == v.lower()]
                if v not in choices and len(hits) == 1:
                    out[name] = hits[0]
        return out

    @model_validator(mode="after")
    def _choices_and_rules(self):
        for name, info in type(self).model_fields.items():
            m = field_meta(info)
            v = getattr(self, name)
            if m and m["choices"] is not None and v not in choices_of(m):
                raise ParameterError(name, f"must be {range_text(m)}, got {short_value(v)}"
                                     + did_you_mean(v, choices_of(m)))
            # an int beyond a float's range is out of every range (and would overflow the cross-field rules)
            if isinstance(v, int) and not isinstance(v, bool) and not _finite(v):
                rng = f" {range_text(m)}" if m else ""
                raise ParameterError(name, f"must be a finite number{rng}, got {short_value(v)}")
            if isinstance(v, float) and v != 0:
                _check_magnitude(name, v, m)
        self.check()
        return self

    def check(self) -> None:
        """Cross-field rules of a model (raise ParameterError); none by default."""

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (the form hashed into checkpoint and cache keys)."""
        return self.model_dump()


def _mobilities():
    from softprop.hydro.mobility import MOBILITIES
    return sorted(MOBILITIES)


def _periodic_waveforms():
    # the registry's oscillating protocols ('steady' is the start-up flow of the validation runs)
    from softprop.flows.waveforms import WAVEFORMS
    return tuple(k for k in WAVEFORMS if k != "steady")


def _integrators():
    from softprop.hydro.integrators import INTEGRATORS
    return sorted(INTEGRATORS)


def _walled_engines():
    from softprop.engines import walled_engines
    return walled_engines()


#: the registries a field's ``choices`` may name
CHOICES = {"mobilities": _mobilities, "integrators": _integrators, "waveforms": _periodic_waveforms,
           "walled_engines": _walled_engines}


def coerce(name: str, value: Any, typ) -> Any:
    """Convert a CLI/TOML value to the field's type (``int``, ``float``, ``bool``, ``str``, optional ``| None``),
    with a one-line error naming the parameter.

    Strict: a bool is only true/false (also as text: true/false, yes/no, on/off, 1/0), an int only a whole finite
    number (``3``, ``3.0``, ``"3e2"``), a float a finite number - an int given for a float field becomes a float,
    so that ``u1 = 40`` and ``u1 = 40.0`` are the same configuration (and hash alike).
    """
    typ, optional = base_type(typ)
    base = getattr(typ, "__name__", str(typ))
    if value is None and optional:
        return None
    if base == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("1", "true", "yes", "on"):
            return True
        if isinstance(value, str) and value.strip().lower() in ("0", "false", "no", "off"):
            return False
        raise ParameterError(name, f"must be true or false, got {short_value(value)}")
    if base == "str":
        if isinstance(value, str):
            return value.strip()
        raise ParameterError(name, f"must be a name, got {short_value(value)}")
    if base == "tuple":
        items = value
        if isinstance(value, str):
            text = value.strip().removeprefix("[").removesuffix("]").strip()
            items = [x for x in (t.strip() for t in text.split(",")) if x] if text else []
        if not isinstance(items, (list, tuple)):
            raise ParameterError(name, "must be a list of numbers (e.g. [1, -0.25] or 1,-0.25), got "
                                 f"{short_value(value)}")
        return tuple(coerce(f"{name}[{i}]", x, float) for i, x in enumerate(items))
    if base not in ("int", "float"):
        return value
    kind = "a whole number" if base == "int" else "a finite number"
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(name, f"must be {kind}, got {short_value(value)}")
    v = value
    if isinstance(value, str):
        text = value.strip()
        try:
            v = int(text) if base == "int" and text.lstrip("+-").isdigit() and len(text) < 30 else float(text)
        except ValueError:
            raise ParameterError(name, f"must be {kind}, got {short_value(value)}") from None
    if base == "int":
        if isinstance(v, float):
            if not math.isfinite(v) or v != int(v):
                raise ParameterError(name, f"must be a whole number, got {short_value(value)}")
            v = int(v)
        return v
    try:
        v = float(v)
    except OverflowError:
        raise ParameterError(name, f"must be a finite number, got {short_value(value)}") from None
    if not math.isfinite(v):
        raise ParameterError(name, f"must be a finite number, got {short_value(value)}")
    return v
