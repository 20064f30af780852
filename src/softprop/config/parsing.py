"""Reading run parameters: TOML files (per table, one-line refusals) and ``--set KEY=VALUE`` items.

The values read here are flat ``{key: value}`` mappings; :meth:`softprop.config.schema.RunConfig.from_flat` and
:func:`softprop.config.schema.resolve_rbc_lbm` coerce and validate them (``table = "trace.csv"`` is expanded
there, :func:`softprop.config.schema.expand_table`).
"""
from __future__ import annotations

import tomllib
from typing import Any

from softprop.config.physical import SCALE_KEYS
from softprop.config.schema import (CONCERNS, PARTICLE_CONFIGS, WALLED_MODELS, engine_section, walled_fields,
                                    walled_keys)
from softprop.engines import walled_engines
from softprop.errors import ParameterError


def read_toml(path) -> dict[str, Any]:
    """Read a TOML file as nested dicts (one-line errors for a missing, unreadable, oversized, non-UTF-8,
    malformed or too deeply nested file: :func:`softprop.errors.read_input_text`)."""
    from softprop.errors import read_input_text

    text = read_input_text(path, "--config", "TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ParameterError("--config", f"not valid TOML ({e})") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise ParameterError("--config", f"{path}: arrays or inline tables nested too deeply (a run config is "
                                         "flat: tables of keys)") from None
    except ValueError as e:  # e.g. an integer of more than 4300 digits
        raise ParameterError("--config", f"not valid TOML ({' '.join(str(e).split())[:160]})") from None


def table_keys(model: str) -> dict[str, set[str]]:
    """The tables a run config file of ``model`` may hold, and the keys each may hold."""
    if model == "rbc":
        # the run's own keys in [rbc] (every flat key, as before the sections), and each walled engine's section
        # in a table of its name ([lbm] collision = "trt", [slit] integrator = "heun": decision 57)
        tables = {"rbc": set(walled_fields()) | {"preset"}}
        tables.update({name: set(engine_section(name).model_fields) for name in walled_engines()})
        return tables
    tables = {name: set(c.model_fields) for name, c in CONCERNS.items()}
    tables["flow"].add("table")  # a CSV trace, read into table_t / table_u (expand_table)
    tables["particle"] = set(PARTICLE_CONFIGS[model].model_fields)
    # the SI meaning of the simulation units (softprop.config.physical): [units] length = "1 um", ...
    tables["units"] = {k.removeprefix("units.") for k in SCALE_KEYS}
    if model in WALLED_MODELS:  # the lattice of engine = lbm | slit (the top-level key engine picks it)
        tables["walled"] = set(walled_keys())
    return tables


def load_toml(path, model: str | None = None) -> dict[str, Any]:
    """Read a run config file into a flat {key: value} dict.

    Top-level keys and the tables ``[fluid] [flow] [particle] [numerics] [output] [units]`` (``[rbc]`` for the
    lattice model; ``[units] length = "2 um"`` is read as ``units.length``) are read; with ``model`` given, a table of another name, a key in the wrong table, a key given twice
    or a ``model = ...`` naming another model is refused (one line naming the key).
    """
    data = read_toml(path)
    file_model = data.get("model")
    if model is not None and file_model is not None and file_model != model:
        raise ParameterError("model", f"the config file is for model {file_model!r}, the command runs {model!r}")
    tables = table_keys(model) if model is not None and model in (*PARTICLE_CONFIGS, "rbc") else None
    flat: dict[str, Any] = {}

    def put(k, v, where):
        if k in flat:
            raise ParameterError(k, f"is given twice in {path} (last in {where})")
        flat[k] = v

    for k, v in data.items():
        if k == "model":
            if model is None:
                flat["model"] = v
            continue
        if isinstance(v, dict):
            if tables is not None and k not in tables:
                raise ParameterError(k, f"is not a table of a {model} config; valid tables: " + ", ".join(tables))
            for kk, vv in v.items():
                if isinstance(vv, dict):
                    raise ParameterError(f"{k}.{kk}", "nested tables are not part of a run config")
                if tables is not None and kk not in tables[k]:
                    # an engine's key is hinted to its engine's table ([lbm] collision), not to [rbc], which
                    # takes every key flat
                    owner = sorted((t for t, keys in tables.items() if kk in keys), key=lambda t: t == "rbc")
                    hint = f" (it belongs in [{owner[0]}])" if owner else ""
                    raise ParameterError(kk, f"is not a key of [{k}]{hint}")
                put(f"units.{kk}" if k == "units" else kk, vv, f"[{k}]")
        else:
            put(k, v, "the top level")
    if isinstance(flat.get("table"), str):  # a trace file named in a config is found beside the config
        from pathlib import Path

        t = Path(flat["table"]).expanduser()
        flat["table"] = str(t if t.is_absolute() else Path(path).parent / t)
    return flat


def as_params(value, name: str = "params", what: str = "a mapping of KEY: VALUE (the keys of --set KEY=VALUE)"):
    """``value`` as a new ``{str: value}`` dict (None: empty), or a one-line ParameterError naming ``name``: the
    Python entry points' check of a parameter mapping (``api.run(model, params)``, ``SortJob.from_inputs``,
    ``DesignJob.from_inputs``, ``orbit.find_orbit``), so that a list, a number, a bool or a string given where
    the mapping belongs is the CLI's one line, not an AttributeError or TypeError from inside. A falsy value
    other than None (``[]``, ``0``, ``False``, ``""``) is refused too, never read as "no parameters"; a key
    that is not text is refused naming it."""
    from collections.abc import Mapping

    from softprop.config.fields import short_value

    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ParameterError(name, f"must be {what}, got {type(value).__name__} {short_value(value)}")
    for k in value:
        if not isinstance(k, str):
            raise ParameterError(short_value(k), f"is not a parameter name (keys of {name} are text)")
    return dict(value)


def parse_set(items: list[str], option: str = "--set", report=None) -> dict[str, str]:
    """Parse ``KEY=VALUE`` strings into ``{KEY: VALUE}``.

    A key given more than once takes its last value (``softprop run minimal --set periods=2 --set periods=5``
    runs 5 periods: a command line extended with an override is the override), and is never dropped silently:
    ``report`` (a callable taking one line, the CLI's stderr note) receives ``--set periods given 2 times (2,
    5); using the last (5)`` for each repeated key. ``option`` names the option in the messages (``--sim``).
    """
    out: dict[str, str] = {}
    given: dict[str, list[str]] = {}
    for it in items or []:
        if "=" not in it:
            raise ParameterError(option, f"expects KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        k, v = k.strip(), v.strip()
        out[k] = v
        given.setdefault(k, []).append(v)
    if report is not None:
        for k, vals in given.items():
            if len(vals) > 1:
                report(repeated_note(option, k, vals))
    return out


def repeated_note(option: str, key: str, values: list[str]) -> str:
    """The one line that reports a key given several times: ``--set periods given 2 times (2, 5); using the last
    (5)``."""
    from softprop.config.fields import short_value

    shown = ", ".join(v if len(v) <= 40 else short_value(v) for v in values)
    return f"{option} {key} given {len(values)} times ({shown}); using the last ({values[-1]})"
