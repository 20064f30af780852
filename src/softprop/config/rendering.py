"""Rendering the schema: the parameter table of ``softprop run MODEL --help`` and the commented TOML template of
``softprop config MODEL``, both read from the fields' metadata (so they cannot drift from what the code accepts).
"""
from __future__ import annotations

import typing
from typing import Any

from softprop.config.fields import base_type, field_meta, range_text
from softprop.config.schema import (CAPSULE_WALLED_DEFAULTS, WALLED_MODELS, RunConfig, WalledSection,
                                    engine_section, resolve_rbc_lbm, walled_keys)
from softprop.engines import DEFAULT_UNBOUNDED, walled_engines
from softprop.config.lattice import GROUP_SETS


def _type_name(typ) -> str:
    t, optional = base_type(typ)
    name = "list of floats" if typing.get_origin(t) is tuple else getattr(t, "__name__", str(t))
    return name + (" or none" if optional else "")


def describe(model: str, walled: bool = False) -> list[dict[str, Any]]:
    """Every parameter of ``model``'s run config: table, key, type, resolved default, unit, range, doc.

    The defaults are the model's (``MODEL_DEFAULTS`` applied; for ``rbc`` the paper preset), read from the
    schema (the fields' metadata), so this list, ``softprop run MODEL --help`` and ``softprop config MODEL``
    cannot drift from what the code accepts. ``walled`` adds the table ``walled`` of a model of
    :data:`WALLED_MODELS`: the keys of its walled engines (``engine = lbm | slit``; not in the template, whose
    run is the Stokesian one).
    """
    if model == "rbc":
        cfg = resolve_rbc_lbm({})
        parts = {"rbc": cfg}
    else:
        cfg = RunConfig.from_flat(model)
        parts = {"fluid": cfg.fluid, "flow": cfg.flow, "particle": cfg.particle, "numerics": cfg.numerics,
                 "output": cfg.output}
    rows = []
    if model == "rbc":
        # the named starting point of every other key (issue 37: it was in no listing); in the template it is
        # commented out, since the template's explicit keys are the paper preset's
        from softprop.config.schema import RBC_LBM_GROUP_PRESETS, RBC_LBM_PRESETS

        rows.append({"table": "rbc", "key": "preset", "type": "str", "default": "paper", "unit": "-",
                     "range": "one of " + ", ".join((*RBC_LBM_PRESETS, *RBC_LBM_GROUP_PRESETS)),
                     "doc": "named lattice values every other key starts from (paper: the paper's parameter list; "
                            "quick: half the lengths, T1 = 10 t_R; chi05: ny = 36; half: the paper's groups at r0 = "
                            "4.5, TRT, tau = 2); a key given overrides its value"})
    if model == "rbc":
        # each walled engine's section in a table of its name (decision 57), at the values its run of the paper
        # preset has; a key two engines share (slit's and bim's scheme) is listed under the first
        seen: set[str] = set()
        for name in walled_engines():
            section = cfg.engine_config if name == cfg.engine else resolve_rbc_lbm({"engine": name}).engine_config
            fresh = {k: v for k, v in type(section).model_fields.items() if k not in seen}
            seen.update(fresh)
            if fresh:
                parts[name] = (section, fresh)
    for table, part in parts.items():
        part, fields = part if isinstance(part, tuple) else (part, type(part).model_fields)
        for name, info in fields.items():
            if name == "engine_config":
                continue  # written as the engines' tables below it
            m = field_meta(info)
            rows.append({"table": table, "key": name, "type": _type_name(info.annotation),
                         "default": getattr(part, name), "unit": m.get("unit", "-"),
                         "range": range_text(m) if m else "true or false", "doc": info.description or ""})
    if walled and model in WALLED_MODELS:
        rows.append({"table": "walled", "key": "engine", "type": "str", "default": DEFAULT_UNBOUNDED, "unit": "-",
                     "range": "one of " + ", ".join((DEFAULT_UNBOUNDED, *walled_engines())),
                     "doc": "hydrodynamic engine: stokes (unbounded Stokesian beads) or a walled one, the model at "
                            "its groups on a lattice (the keys below; docs/lbm.md 'the walled capsule')"})
        defaults = {**WalledSection().model_dump(), **CAPSULE_WALLED_DEFAULTS}
        for name, info in walled_keys().items():
            m = field_meta(info)
            rows.append({"table": "walled", "key": name, "type": _type_name(info.annotation),
                         "default": defaults.get(name, info.default), "unit": m.get("unit", "-"),
                         "range": range_text(m) if m else "true or false", "doc": info.description or ""})
    return rows


def unit_text(unit: str) -> str:
    """A field's unit as shown to a user: a dimension as its unit at the default (lab) scale (``length/time`` ->
    ``mm/s``, :data:`softprop.units.LAB_SCALE`), anything else (``1``, ``dx``, ``u1``, ...) as it is."""
    from softprop.units import FIELD_DIMENSIONS, si_unit_text

    dim = FIELD_DIMENSIONS.get(unit)
    return unit if dim is None else si_unit_text(dim)


#: the lines that say what the numbers of a Stokesian model's parameters mean
SCALE_NOTE = ("numbers are in the run's units: um, ms, mPa s (and mm/s, uN/m, ...) at the default scale, which "
              "--set units.length=..., units.time=..., units.viscosity=... (a [units] table) change; a value with "
              "a unit is converted (--set u1=4.8mm/s --set eta=1.2mPa*s); docs/units.md")


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def template_toml(model: str) -> str:
    """A complete, commented run config of ``model`` with its defaults (``softprop config MODEL``).

    Every key is present (a key without a default, such as ``u2``, is commented out); the comment above each
    gives its unit, valid range and meaning. The file loads with ``softprop run MODEL --config`` unchanged.
    """
    lines = [f"# softprop run {model} --config THIS_FILE", f'model = "{model}"']
    table = None
    rows = describe(model)
    for r in rows:
        if r["table"] != table:
            table = r["table"]
            lines += ["", f"[{table}]"]
            if model == "rbc" and table in walled_engines():
                # a key this engine shares with one listed before (bim's time scheme, under [slit]) is listed once
                shared = [k for k in engine_section(table).model_fields
                          if any(x["key"] == k and x["table"] != table for x in rows)]
                if shared:
                    lines.append(f"# engine={table} also reads {', '.join(shared)} (listed above; give them in "
                                 f"this table or that one, once)")
        lines.append(f"# {r['doc']} [{unit_text(r['unit'])}; {r['type']}; {r['range']}]")
        if r["default"] is None:
            lines.append(f"# {r['key']} =")
        elif model == "rbc" and r["key"] == "preset":
            lines.append(f"# {r['key']} = {toml_value(r['default'])}")
        else:
            lines.append(f"{r['key']} = {toml_value(r['default'])}")
    if model != "rbc":
        from softprop.units import LAB_SCALE

        lines += ["", f"# {SCALE_NOTE}", "# [units]"] + [f"# {k} = {toml_value(v)}" for k, v in LAB_SCALE.items()]
    return "\n".join(lines) + "\n"


def help_table(model: str) -> str:
    """The parameters of ``model`` as plain text lines (``softprop run MODEL --help``)."""
    rows = describe(model, walled=True)
    width = max(len(r["key"]) for r in rows)
    out = [f"Parameters of model {model!r} (--set KEY=VALUE, or a TOML from `softprop config {model}`):"]
    if model != "rbc":
        out.append(f"  ({SCALE_NOTE})")
    table = None
    for r in rows:
        if r["table"] != table:
            table = r["table"]
            out.append(f"  [{table}]")
        default = "none" if r["default"] is None else toml_value(r["default"])
        out.append(f"    {r['key']:<{width}}  {default}  [{unit_text(r['unit'])}]  {r['range']}  - {r['doc']}")
    if model == "rbc":
        out.append("  dimensionless groups (instead of the lattice value each sets; the others are kept, and tau "
                   "then rescales the run at fixed physics, see `softprop lattice`):")
        out.append("    " + ", ".join(f"{g} -> {k}" for g, k in GROUP_SETS.items()))
    return "\n".join(out)
