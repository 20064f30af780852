"""The summary of a run: one schema for every model and engine (``softprop run MODEL --json``).

Every summary has the keys of :data:`KEYS` (``None`` where a quantity does not apply to the engine, e.g.
``mlups`` for a Stokesian run or ``volume_change`` for a particle without a volume term), so a script reading
summaries of different models reads them the same way. :data:`SCHEMA_VERSION` is bumped when a key is added,
removed or changes meaning.

Two keys describe the others: ``units`` (:func:`units_block`: the unit system and, per key, its unit in the
system's symbols, in the grammar of H5MD unit strings; the run adds ``scale``, what the symbols are in SI, and
``si``, the SI values, from which the trajectory writes SI unit strings) and ``provenance`` (:func:`provenance`: the softprop
version, when the summary was made, and the command line of a ``softprop`` process). A reader of schema 2
reads a schema-3 or -4 summary unchanged (keys were only added); :func:`units_block` also gives the units of a
schema-2 summary, which has no such block.

``engine_info`` is the engine's own block (as HOOMD's loggable quantities): what the engine's ``build`` reports
(:attr:`softprop.engines.protocol.Built.info`) with the units it declares, e.g. the lattice's layout,
a quasi-steady engine's scheme, stages and step, the boundary integral's split. Core names none of its keys. The
older engine-specific top-level keys (``mlups``, ``lattice``, ``rhs_evaluations``) stay for the readers of
schema 3 and the committed studies (decision 56); a new engine reports what is its own in ``engine_info`` only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from softprop.analysis.observables import capillary_number, confinement, net_steps_minima, net_steps_stroboscopic
from softprop.core.state import RunState

#: version of the summary schema (4: ``engine_info`` added; 3: ``units`` and ``provenance`` added; 2: one key set
#: for all models; 1 was the per-engine summaries before it)
SCHEMA_VERSION = 4

#: the top-level keys of every summary
KEYS = ("schema_version", "model", "engine", "method", "params", "d0", "r0", "t_R", "C1", "C2", "chi",
        "T1_over_tR", "period", "dx", "dx_minima", "dx_over_d0", "dx_over_d0_mean", "dx_minima_over_d0",
        "minima_t", "v_over_u", "v_mean_over_u", "dy", "dy_over_d0", "volume_change", "steps", "rejected_steps",
        "rhs_evaluations", "fast_forward", "mlups", "lattice", "engine_info", "wall_s", "units", "provenance")

#: the unit systems of a summary: the symbols of its unit strings (H5MD units-module grammar: space-separated
#: symbols with signed integer powers, ``L T-1``; ``1`` dimensionless); the summary's ``units.scale`` says what
#: they are in SI (a trajectory written without one keeps them, :mod:`softprop.io.hdf5`)
UNIT_SYSTEMS = {
    "softprop-simulation": {"L": "the run's length unit (its lengths are given in it: r0, w, ...)",
                            "T": "the run's time unit (T1, dt, ... are given in it)",
                            "ETA": "the run's viscosity unit (forces are ETA L+2 T-1)"},
    "softprop-lattice": {"dx": "the lattice spacing", "dt": "the lattice time step",
                         "rho": "the fluid's reference density (forces are rho dx+4 dt-2)"},
}
_SYMBOLS = {"softprop-simulation": ("L", "T"), "softprop-lattice": ("dx", "dt")}

#: per summary key: ``length``, ``time``, ``1`` (dimensionless or a count), a literal unit, None (not a quantity),
#: or a dict for a key whose value is a dict
_KEY_DIMENSIONS = {
    "schema_version": None, "model": None, "engine": None, "method": None, "params": None,
    "d0": "length", "r0": "length", "t_R": "time", "C1": "1", "C2": "1", "chi": "1", "T1_over_tR": "1",
    "period": "time", "dx": "length", "dx_minima": "length", "dx_over_d0": "1", "dx_over_d0_mean": "1",
    "dx_minima_over_d0": "1", "minima_t": "time", "v_over_u": "1", "v_mean_over_u": "1", "dy": "length",
    "dy_over_d0": "1", "volume_change": "1", "steps": "1", "rejected_steps": "1", "rhs_evaluations": "1",
    "fast_forward": {"tol": "1", "skipped_time_fraction": "1", "skipped_steps": "1", "skipped_step_fraction": "1"},
    # million lattice-node updates per second of wall-clock time; the wall-clock time in seconds (SI)
    "mlups": "10+6 s-1", "wall_s": "s",
    "lattice": {"groups": "1", "mach": "1", "t_R_steps": "time", "nodes": "1", "node_updates": "1", "dt": "time",
                "dt_over_tR": "1", "integrator": None, "stages": "1",
                "shape": {"t": "time", "volume_change": "1", "area_change": "1", "volume_drift_per_period": "1",
                          "area_drift_per_period": "1"}},
    "engine_info": {}, "units": None, "provenance": None,
}


def unit_system(summary: dict) -> str:
    """The unit system of a summary: ``softprop-lattice`` for a walled run (one with a ``lattice`` block), else
    ``softprop-simulation``."""
    return "softprop-lattice" if summary.get("lattice") is not None else "softprop-simulation"


def units_block(summary: dict) -> dict:
    """The ``units`` of a summary: ``{"system", "symbols", "keys"}``, ``keys`` giving each key's unit (a dict
    for a key whose value is a dict; None for what is not a quantity: names, ``params``, ...). The parameters'
    units are the config's (``softprop run MODEL --help``). Works on a summary of an older schema too."""
    system = unit_system(summary)
    length, time_ = _SYMBOLS[system]

    keys = {k: unit_string(d, length, time_) for k, d in _KEY_DIMENSIONS.items()}
    # the engine's own block carries the units its engine declared (a summary before schema 4 has none)
    keys["engine_info"] = dict(((summary.get("units") or {}).get("keys") or {}).get("engine_info") or {})
    return {"system": system, "symbols": dict(UNIT_SYSTEMS[system]), "keys": keys}


def unit_string(dim, length: str, time_: str):
    """The unit string of dimension ``dim`` (``length``, ``time``, ``length-1``, a literal unit, or None) in a
    system's symbols ``length`` and ``time``; a dict: per key. The run summary's and the orbit's JSON use it."""
    if isinstance(dim, dict):
        return {k: unit_string(v, length, time_) for k, v in dim.items()}
    return {"length": length, "time": time_, "length-1": f"{length}-1"}.get(dim, dim)


#: the SI unit of a key of the SI commands' JSON (sort, design) by the suffix of its name, longest first
SI_SUFFIXES = (("_m_per_s", "m s-1"), ("_N_per_m", "N m-1"), ("_Pa_s", "Pa s"), ("_per_s", "s-1"), ("_Hz", "Hz"),
               ("_Pa", "Pa"), ("_J", "J"), ("_m", "m"), ("_s", "s"))
#: units of the keys of the simulation-unit commands' JSON (theory, lattice, quasistatic) by name; a name with
#: ``_over_`` is a ratio ("1"), ``*_tR`` is in units of t_R; ``params``/``lattice`` carry the config's units
#: (``softprop run MODEL --help``) and get None
_SIM_KEYS = {"d0": "length", "t_R": "time", "C": "1", "C1": "1", "C2": "1", "g": "1", "q_predicted": "1", "A": "1",
             "groups": "1", "mach": "1", "nodes": "1", "steps": "1", "node_updates": "1", "field_bytes": "byte",
             "mlups": "Mnode s-1", "t_R_steps": "time", "periodicity": "1", "steady_settle": "time"}


def _si_units(obj):
    if isinstance(obj, dict):
        return {k: (_si_units(v) if isinstance(v, (dict, list)) else
                    next((u for suf, u in SI_SUFFIXES if k.endswith(suf)), None)) for k, v in obj.items()}
    if isinstance(obj, list) and obj and isinstance(obj[0], dict):
        return [_si_units(obj[0])]  # every element has the first one's keys
    return None


def _sim_unit(key: str, length: str, time_: str):
    if key.startswith("wall_s"):
        return "s"
    if "_over_" in key:
        return "1"
    if key.endswith("_tR"):
        return "t_R"
    if key.startswith("v"):  # vp_* (the net velocity), v1_*, v2_* (the sections' velocities)
        return f"{length} {time_}-1"
    if key.startswith("dy"):
        return length
    u = _SIM_KEYS.get(key)
    return {"length": length, "time": time_}.get(u, u)


def _sim_units(obj, length: str, time_: str):
    out = {}
    for k, v in obj.items():
        if k in ("params", "lattice", "model", "waveform"):
            out[k] = None
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            out[k] = [_sim_units(v[0], length, time_)]
        else:
            out[k] = _sim_unit(k, length, time_)
    return out


def json_units(command: str, obj: dict) -> dict:
    """The ``units`` block of a command's ``--json`` object (``theory``, ``lattice``, ``quasistatic``: simulation or
    lattice units, as a summary's :func:`units_block`; ``sort``, ``design``: SI, each key's unit read from its
    name's suffix, :data:`SI_SUFFIXES`). ``keys`` maps each key to its unit string, None where the key is not a
    quantity or carries a config's parameters (whose units ``softprop run MODEL --help`` lists)."""
    if command in ("sort", "design"):
        return {"system": "SI", "symbols": {}, "keys": _si_units(obj)}
    system = "softprop-lattice" if command == "lattice" else "softprop-simulation"
    length, time_ = _SYMBOLS[system]
    return {"system": system, "symbols": dict(UNIT_SYSTEMS[system]), "keys": _sim_units(obj, length, time_)}


def command_line() -> list[str] | None:
    """The command line of this process when it is the ``softprop`` command (``softprop ...`` or ``python -m
    softprop ...``), else None (a Python script, a notebook, a sweep's worker)."""
    import sys

    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    argv0 = sys.argv[0] if sys.argv else ""
    if (spec is not None and spec.name in ("softprop", "softprop.__main__")) or \
            argv0.replace("\\", "/").rsplit("/", 1)[-1] in ("softprop", "softprop.exe"):
        return ["softprop", *sys.argv[1:]]
    return None


def provenance(command: list[str] | None = None) -> dict:
    """``{"softprop_version", "created", "command"}``: the version, the time the summary was made (UTC, ISO 8601)
    and the command line (``command``, else :func:`command_line`)."""
    from datetime import datetime, timezone

    from softprop import __version__

    return {"softprop_version": __version__,
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "command": list(command) if command is not None else command_line()}


def section_shapes(state: RunState, faces: np.ndarray, reference: np.ndarray) -> dict:
    """The membrane's volume and area at the start and at every section end that is a snapshot of the run (with the
    walled presets' 400 samples per period and a snapshot every 40, every section end of A = 1, 4, 9, ...), and the
    final state: ``{"t", "volume_change", "area_change"}`` (V/V0 - 1 and S/S0 - 1, V0 and S0 the reference's), and
    their drift per period, ``volume_drift_per_period`` and ``area_drift_per_period``: the change from the end of
    the first period to the end of the last, per period (None for one period: the first period holds the cell's
    deformation from rest, not a drift). A function of the state only: a resumed run reports the same."""
    from softprop.models.particles.mesh import area, volume

    V0, S0 = volume(reference, faces), area(reference, faces)
    arr = state.to_arrays()
    secs, snap_t, snap_x = arr["sections"], arr["snap_t"], arr["snap_x"]
    ends = {float(te) for te in secs[:, 3]} if len(secs) else set()
    tol = 1e-9 * max(1.0, float(state.t))
    t, vol, ar, period_end = [], [], [], []

    def add(ts, x, is_period_end):
        t.append(float(ts))
        vol.append(float(volume(x, faces) / V0 - 1.0))
        ar.append(float(area(x, faces) / S0 - 1.0))
        period_end.append(is_period_end)

    period_ends = [float(s[3]) for i, s in enumerate(secs) if i + 1 == len(secs) or secs[i + 1][0] != s[0]]
    for ts, x in zip(snap_t, snap_x):
        if ts <= tol or any(abs(ts - te) <= tol for te in ends):
            add(ts, x, any(abs(ts - te) <= tol for te in period_ends))
    if not t or abs(t[-1] - state.t) > tol:
        add(state.t, state.x, True)
    pv = [v for v, e in zip(vol, period_end) if e]
    pa = [a for a, e in zip(ar, period_end) if e]
    n = len(pv) - 1
    return {"t": t, "volume_change": vol, "area_change": ar,
            "volume_drift_per_period": (pv[-1] - pv[0]) / n if n > 0 else None,
            "area_drift_per_period": (pa[-1] - pa[0]) / n if n > 0 else None}


@dataclass(frozen=True)
class Regime:
    """The dimensionless regime of a run, from the quantities that define it (simulation units).

    Parameters
    ----------
    d0, r0 : float
        Particle diameter and the radius in the capillary number (length).
    t_R : float
        Relaxation time eta r0 / kS (time).
    w : float
        Channel half-width (length).
    u1, u2 : float
        Centre-line velocity magnitudes of the forward and backward sections (length/time).
    T1, period : float
        Forward-section length and flow period (time).
    """

    d0: float
    r0: float
    t_R: float
    w: float
    u1: float
    u2: float
    T1: float
    period: float


def summarise(*, model: str, engine, params: dict, regime: Regime, state: RunState, periods: int,
              volume_change: float | None = None, mlups: float | None = None, lattice: dict | None = None,
              engine_info: dict | None = None, engine_info_dims: dict | None = None,
              command: list[str] | None = None) -> dict:
    """The summary dict of a finished run (keys :data:`KEYS`).

    Parameters
    ----------
    model : str
        The model name (``softprop run MODEL``).
    engine : engine
        Its ``name`` is the ``engine`` key, its ``method`` the ``method`` key (``stokes``, ``lbm``, ``slit``);
        ``counts_rhs``: whether ``rhs_evaluations`` applies (right-hand-side engines, not the lattice).
    params : dict
        The complete resolved parameters.
    regime : Regime
    state : RunState
    periods : int
        Periods of the run (the fast-forward fractions are of this total).
    volume_change : float, optional
        V/V0 - 1 at the end, for particles with a volume term.
    mlups : float, optional
        Lattice updates per second of wall time (lattice runs).
    lattice : dict, optional
        Lattice runs: the dimensionless groups, Mach number and node updates (:func:`softprop.config.lattice.plan`).
    engine_info : dict, optional
        The engine's own block (:attr:`softprop.engines.protocol.Built.info` at the final state).
    engine_info_dims : dict, optional
        The dimension of each ``engine_info`` key (as :attr:`~softprop.engines.protocol.Built.info_dims`); a key
        without one gets None (not a quantity).
    command : list of str, optional
        The command line for ``provenance`` (default: this process's, if it is the ``softprop`` command).
    """
    r = regime
    d0 = r.d0
    arr = state.to_arrays()
    dx = net_steps_stroboscopic(arr["strobe_x"])
    dxm = net_steps_minima(arr["minima_x"], x_start=float(arr["strobe_x"][0]))
    secs = arr["sections"]
    last = secs[secs[:, 0] == secs[-1, 0]] if len(secs) else secs  # the last period's sections
    T_total = periods * r.period
    out = {
        "schema_version": SCHEMA_VERSION,
        "model": model,
        "engine": engine.name,
        "method": engine.method,
        "params": params,
        "d0": d0,
        "r0": r.r0,
        "t_R": r.t_R,
        "C1": capillary_number(r.u1, r.r0, r.t_R, r.w),
        "C2": capillary_number(r.u2, r.r0, r.t_R, r.w),
        "chi": confinement(0.5 * d0, r.w),
        "T1_over_tR": r.T1 / r.t_R,
        "period": r.period,
        "dx": dx.tolist(),
        "dx_minima": dxm.tolist(),
        "dx_over_d0": float(dx[-1] / d0) if dx.size else math.nan,
        "dx_over_d0_mean": float(dx.mean() / d0) if dx.size else math.nan,
        "dx_minima_over_d0": float(dxm[-1] / d0) if dxm.size else math.nan,
        "minima_t": arr["minima_t"].tolist(),
        "v_over_u": [float(s[5] / s[4]) if np.isfinite(s[4]) else None for s in last],
        "v_mean_over_u": [float(s[6] / s[4]) if np.isfinite(s[4]) else None for s in last],
        "dy": [float(s[7]) for s in last],
        "dy_over_d0": [float(s[7] / d0) for s in last],
        "volume_change": volume_change,
        "steps": int(state.steps),
        "rejected_steps": int(state.rejected),
        "rhs_evaluations": int(state.n_eval) if engine.counts_rhs else None,
        "fast_forward": {
            "tol": float(params.get("fast_forward", 0.0)),
            "skipped_time_fraction": state.skipped_time / T_total,
            # steps the run did not take (a Stokesian jump counts the skipped time in steps of its trial size)
            "skipped_steps": int(round(state.skipped_steps)),
            "skipped_step_fraction": state.skipped_steps / max(1.0, state.skipped_steps + state.steps),
        },
        "mlups": mlups,
        "lattice": lattice,
        "engine_info": dict(engine_info or {}),
        "wall_s": state.wall_s,
    }
    out["units"] = units_block(out)
    length, time_ = _SYMBOLS[out["units"]["system"]]
    dims = engine_info_dims or {}
    out["units"]["keys"]["engine_info"] = {k: unit_string(dims.get(k), length, time_) for k in out["engine_info"]}
    out["provenance"] = provenance(command)
    return out
