"""Sorting planner: cell types in SI units -> dimensionless regime -> net drift -> separation.

A cell type (diameter d0, shear modulus kS, optionally bending modulus kB) in a channel of height 2w driven with
the rectangular zero-mean waveform (forward amplitude u1, asymmetry A) sits at

* C1 = 2 u1 r0 t_R / w^2 with t_R = eta r0 / kS (paper eq. 5; r0 = d0 / 2),
* chi = d0 / 2w, A, and T1 / t_R.

The net step per period of a cell in the quasi-static regime (T1 >> t_R) is a fixed fraction of the forward
stroke, Delta x = q(C1, chi, A) u1 T1, because the cell adopts its steady shape and speed within a few t_R of
each switch and then moves at v1 (forward) and v2 (backward) with u1 T1 = |u2| T2. The drift velocity

    v_drift = Delta x / T = q u1 / (1 + A)

therefore does not depend on the period, which the paper's example does not state. The planner obtains q from one
RBC simulation per cell type at its (C1, chi, A), run through the cached sweep machinery: by default
(``method="stokes"``) the RBC membrane in unbounded Stokesian flow at the cell's own T1/t_R, with
``method="lbm"`` the walled lattice-Boltzmann channel (the lattice preset's T1); or it interpolates q in C1 from
cached RBC points at the nearest chi (the interpolation error is estimated as the difference between linear and
quadratic interpolation).

All SI <-> simulation conversions go through :mod:`softprop.units`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from softprop.analysis.observables import (capillary_number, confinement, membrane_relaxation_time,
                                         stroke_fraction, velocity_for_capillary)
from softprop.engines import DEFAULT_UNBOUNDED, DEFAULT_WALLED, ENGINES, walled_engines
from softprop.engines import canonical as engine_canonical
from softprop.engines import get as engine_spec
from softprop.errors import ParameterError, did_you_mean
from softprop.units import UnitSystem, quantity, si_value

#: the paper's lattice run: T1 = 2e5 steps at t_R = eta r0 / kS = (1/6) 9 / 6.51879e-4 = 2301.3 steps
PAPER_T1_OVER_TR = 2e5 / ((1.0 / 6.0) * 9.0 / 6.51879e-4)

#: simulation units of a study: micrometres, milliseconds and the fluid's viscosity
_LENGTH, _TIME = "1 um", "1 ms"


@dataclass(frozen=True)
class CellType:
    """A cell type in SI units (floats in m, N/m, J)."""

    name: str
    d0_m: float
    kS_Npm: float
    kB_J: float | None = None

    @classmethod
    def parse(cls, spec: str) -> "CellType":
        """``NAME:d0=8um,kS=7uN/m[,kB=2e-19J]``."""
        if not isinstance(spec, str) or ":" not in spec:
            raise ParameterError("cell", f"must look like NAME:d0=8um,kS=7uN/m[,kB=2e-19J], got {spec!r}")
        name, _, rest = spec.partition(":")
        if not name.strip():
            raise ParameterError("cell", f"needs a name before ':', got {spec!r}")
        kv = {}
        for item in (s.strip() for s in rest.split(",")):
            if not item:
                # an empty entry ('d0=8um,,kS=...') is a typo the user should see, not a field dropped
                raise ParameterError("cell", f"{name}: an empty entry in {rest!r} (fields are d0, kS, kB, "
                                             "separated by single commas)")
            k, eq, v = item.partition("=")
            if not eq:
                raise ParameterError("cell", f"{name}: expected KEY=VALUE, got {item!r}")
            if k.strip() in kv:
                raise ParameterError("cell", f"{name}: {k.strip()} is given twice; give each field once")
            kv[k.strip()] = v.strip()
        unknown = set(kv) - {"d0", "kS", "kB"}
        if unknown:
            raise ParameterError("cell", f"{name}: unknown key(s) {', '.join(sorted(unknown))}; valid: d0, kS, kB")
        for k in ("d0", "kS"):
            if k not in kv:
                raise ParameterError("cell", f"{name}: {k} is required (e.g. d0=8um, kS=7uN/m)")
        return cls.from_quantities(name.strip(), kv["d0"], kv["kS"], kv.get("kB"))

    @classmethod
    def from_quantities(cls, name: str, d0, kS, kB=None) -> "CellType":
        d0_m = _si(d0, "length", f"cell {name}: d0")
        kS_Npm = _si(kS, "surface_modulus", f"cell {name}: kS")
        kB_J = _si(kB, "energy", f"cell {name}: kB") if kB is not None else None
        for label, v in ((f"cell {name}: d0", d0_m), (f"cell {name}: kS", kS_Npm), (f"cell {name}: kB", kB_J)):
            if v is not None and not (v > 0 and math.isfinite(v)):
                raise ParameterError(label, f"must be in (0, inf), got {v}")
        return cls(name, d0_m, kS_Npm, kB_J)


def _si(value, dimension: str, name: str) -> float:
    """A quantity in SI base units (checks the dimension through the units module); a result beyond a float's
    range or subnormal (``--time 1e-310s``) is refused naming ``name`` (:func:`softprop.errors.checked`)."""
    from softprop.errors import checked

    return checked(name, si_value(value, dimension, name), f"the {dimension} in SI", zero=True)


#: the widest channel a study takes, in cell diameters (chi = d0/2w >= 1e-6): wider, the cell sees no wall and the
#: capillary numbers ~ 1/w^2 underflow
MAX_HEIGHT_OVER_D0 = 1e6


def check_height(height_m: float, cells) -> None:
    """A one-line ParameterError unless every cell fits the channel (chi = d0/2w < 1) and the channel is at most
    :data:`MAX_HEIGHT_OVER_D0` cell diameters high."""
    for c in cells:
        if c.d0_m >= height_m:
            raise ParameterError("height", f"must exceed every cell's d0 (chi = d0/2w < 1); {c.name} has "
                                           f"d0 = {c.d0_m * 1e6:.3g} um, height {height_m * 1e6:.3g} um")
        if not height_m <= MAX_HEIGHT_OVER_D0 * c.d0_m:
            raise ParameterError("height", f"must be at most {MAX_HEIGHT_OVER_D0:.0e} cell diameters (chi >= "
                                           f"{1 / MAX_HEIGHT_OVER_D0:.0e}); {c.name} has d0 = {c.d0_m * 1e6:.3g} "
                                           f"um, height {height_m:.3g} m")


@dataclass(frozen=True)
class Study:
    """The channel and the drive, in SI units (floats in m, s, Pa s).

    ``time_s`` or ``cycles`` fixes the duration; ``T1_s`` defaults to ``PAPER_T1_OVER_TR`` times the first cell
    type's t_R (the paper's regime). ``distance_m`` is the separation a pair must reach.
    """

    cells: tuple[CellType, ...]
    height_m: float
    u1_mps: float
    A: float = 4.0
    viscosity_pas: float = 1e-3
    time_s: float | None = None
    cycles: float | None = None
    T1_s: float | None = None
    distance_m: float = 100e-6
    #: a piecewise-constant waveform instead of the rectangular pulse: levels in units of u1, durations in units
    #: of T1 (A is then not used); or a trace (``table_t`` in units of T1, ``table_u`` in units of u1)
    levels: tuple[float, ...] | None = None
    durations: tuple[float, ...] | None = None
    table_t: tuple[float, ...] | None = None
    table_u: tuple[float, ...] | None = None

    def __post_init__(self):
        if len(self.cells) < 1:
            raise ParameterError("cell", "give at least one --cell NAME:d0=...,kS=...")
        names = [c.name for c in self.cells]
        if len(set(names)) != len(names):
            raise ParameterError("cell", f"names must be distinct, got {', '.join(names)}")
        for n, v in (("height", self.height_m), ("u1", self.u1_mps), ("viscosity", self.viscosity_pas),
                     ("distance", self.distance_m)):
            if not (v > 0 and math.isfinite(v)):
                raise ParameterError(n, f"must be in (0, inf), got {v}")
        if not (self.A >= 1 and math.isfinite(self.A)):
            raise ParameterError("A", f"must be in [1, inf) (T2 = A T1, u2 = -u1/A), got {self.A}")
        if (self.time_s is None) == (self.cycles is None):
            raise ParameterError("time", "give exactly one of --time (e.g. 250s) and --cycles (e.g. 1000)")
        for n, v in (("time", self.time_s), ("cycles", self.cycles), ("T1", self.T1_s)):
            if v is not None and not (v > 0 and math.isfinite(v)):
                raise ParameterError(n, f"must be in (0, inf), got {v}")
        if self.shape:
            from softprop.flows.waveforms import make_waveform

            make_waveform(self.waveform, 1.0, 1.0, **self.shape)  # zero mean, one duration per level, ...
        check_height(self.height_m, self.cells)

    @classmethod
    def from_inputs(cls, cells: list[str] | list[CellType], height, u1=None, A=None, viscosity="1 mPa*s",
                    time=None, cycles=None, T1=None, distance="100 um", levels=None, durations=None,
                    table=None) -> "Study":
        """From strings or pint quantities (``height="21 um"``, ``u1="4.8 mm/s"``, ``time="250 s"``).

        ``levels``/``durations`` (units of u1 and T1) give a piecewise-constant waveform, ``table`` a CSV trace:
        relative (``t/T1, u/u1``; u1 and T1 as usual) or in physical units (``t [ms], u [mm/s]``; then u1 is its
        peak forward velocity and T1 its period, and neither may be given). A is the rectangular pulse's only.
        """
        if isinstance(cells, (str, CellType)) or not isinstance(cells, (list, tuple)) or \
                not all(isinstance(c, (str, CellType)) for c in cells):
            raise ParameterError("cells", "must be a list of NAME:d0=8um,kS=7uN/m[,kB=2e-19J] strings, "
                                          f"got {cells!r}")
        cts = tuple(c if isinstance(c, CellType) else CellType.parse(c) for c in cells)
        shape: dict = {}
        if table is not None or levels is not None or durations is not None:
            if A is not None:
                raise ParameterError("A", "is the rectangular pulse's asymmetry; a piecewise or tabulated waveform "
                                          "sets its own shape (remove A)")
        if table is not None:
            if levels is not None or durations is not None:
                raise ParameterError("table", "give either a trace (table) or levels and durations, not both")
            u1, T1, shape = _trace_shape(table, u1, T1)
        elif levels is not None or durations is not None:
            shape = {"levels": _floats(levels, "levels"), "durations": _floats(durations, "durations")}
        if u1 is None:
            raise ParameterError("u1", "is required (e.g. --u1 4.8mm/s)")
        return cls(cells=cts, height_m=_si(height, "length", "height"),
                   u1_mps=u1 if isinstance(u1, float) and table is not None else _si(u1, "velocity", "u1"),
                   A=_float(4.0 if A is None else A, "A"), viscosity_pas=_si(viscosity, "viscosity", "viscosity"),
                   time_s=_si(time, "time", "time") if time is not None else None,
                   cycles=_float(cycles, "cycles") if cycles is not None else None,
                   T1_s=(T1 if isinstance(T1, float) and table is not None else _si(T1, "time", "T1"))
                   if T1 is not None else None,
                   distance_m=_si(distance, "length", "distance"), **shape)

    def units(self) -> UnitSystem:
        return UnitSystem.from_strings(_LENGTH, _TIME, f"{self.viscosity_pas} Pa*s")

    @property
    def waveform(self) -> str:
        return "piecewise" if self.levels is not None else "table" if self.table_t is not None else "rectangular"

    @property
    def shape(self) -> dict:
        """The waveform's shape parameters (``softprop run`` keys), {} for the rectangular pulse."""
        if self.levels is not None or self.durations is not None:
            return {"levels": self.levels, "durations": self.durations}
        if self.table_t is not None or self.table_u is not None:
            return {"table_t": self.table_t, "table_u": self.table_u}
        return {}

    @property
    def period_over_T1(self) -> float:
        """T / T1: 1 + A for the rectangular pulse, the sum of the durations, or the trace's last time."""
        if self.levels is not None:
            return float(sum(self.durations))
        if self.table_t is not None:
            return float(self.table_t[-1])
        return 1.0 + self.A

    @property
    def backward_level(self) -> float:
        """|strongest backward level| / u1 (1/A for the rectangular pulse): gives C2."""
        vals = self.levels if self.levels is not None else self.table_u
        if vals is None:
            return 1.0 / self.A
        return abs(min(min(vals), 0.0))


def _floats(v, name: str) -> tuple[float, ...] | None:
    if v is None:
        return None
    if not isinstance(v, (list, tuple)):
        raise ParameterError(name, f"must be a list of numbers, got {v!r}")
    return tuple(_float(x, name) for x in v)


def _trace_shape(path, u1, T1):
    """(u1, T1, shape) of a CSV trace: relative columns keep the given u1, T1; physical ones set them (SI floats):
    u1 = the peak forward velocity, T1 = the period (the trace's time span)."""
    from softprop.flows.waveforms import read_trace

    if not isinstance(path, (str, Path)):
        raise ParameterError("table", f"must be the path of a CSV file, got {path!r}")
    t, u, tu, uu = read_trace(path)
    if (tu, uu) == ("T1", "u1"):
        return u1, T1, {"table_t": tuple(map(float, t - t[0])), "table_u": tuple(map(float, u))}
    for name, given in (("u1", u1), ("T1", T1)):
        if given is not None:
            raise ParameterError(name, f"is set by the trace {path} (its peak forward velocity and its period); "
                                       "remove it, or give the trace relative (t/T1, u/u1)")
    t_s = (t - t[0]) * _si(f"1 {tu}", "time", "table time unit")
    u_mps = u * _si(f"1 {uu}", "velocity", "table velocity unit")
    peak = float(u_mps.max())
    if not peak > 0:
        raise ParameterError("table", f"{path}: the trace has no forward (positive) velocity")
    period = float(t_s[-1])
    return peak, period, {"table_t": tuple(map(float, t_s / period)), "table_u": tuple(map(float, u_mps / peak))}


def _float(v, name: str) -> float:
    try:
        x = float(quantity(v, name).to("dimensionless").magnitude) if isinstance(v, str) else float(v)
    except ParameterError:
        raise
    except Exception:
        raise ParameterError(name, f"must be a dimensionless number, got {v!r}") from None
    if isinstance(v, bool) or not math.isfinite(x):
        raise ParameterError(name, f"must be a finite number, got {v!r}")
    from softprop.errors import checked

    return checked(name, x, name, zero=True)  # a subnormal count or ratio (--cycles 5e-324) is no input


@dataclass(frozen=True)
class Regime:
    """A cell type's dimensionless regime, and the simulation-unit values it was computed from."""

    name: str
    C1: float
    C2: float
    chi: float
    A: float
    T1_over_tR: float
    t_R_s: float
    kB_over_kS_r0sq: float | None = None
    sim: dict = field(default_factory=dict)
    #: the waveform's shape (``levels``/``durations`` or ``table_t``/``table_u``), {} for the rectangular pulse
    shape: dict = field(default_factory=dict)


def regimes(study: Study) -> tuple[list[Regime], float]:
    """Every cell type's (C1, chi, A, T1/t_R), computed in the study's simulation units; and T1 in seconds."""
    u = study.units()

    def sim(si: float, dimension: str) -> float:  # the study's values are already SI floats
        return si / u.scale(dimension)

    eta = sim(study.viscosity_pas, "viscosity")
    w = 0.5 * sim(study.height_m, "length")
    u1 = sim(study.u1_mps, "velocity")
    out = []
    T1 = None
    from softprop.errors import checked, extreme_key
    from softprop.units import lab_units

    lab = lab_units()
    for c in study.cells:
        r0 = 0.5 * sim(c.d0_m, "length")
        kS = sim(c.kS_Npm, "surface_modulus")
        # each derived group through the one checked helper, naming the input farthest from the lab scale (um, ms,
        # mPa s: a cell's inputs are O(1) there; the study's own units take the viscosity as their scale):
        # --viscosity 1e308mPa*s gave C1 = inf and a refusal naming u1
        inputs = {"viscosity": (study.viscosity_pas, "viscosity"), "height": (study.height_m, "length"),
                  "u1": (study.u1_mps, "velocity"), f"cell {c.name}: d0": (c.d0_m, "length"),
                  f"cell {c.name}: kS": (c.kS_Npm, "surface_modulus"),
                  **({"T1": (study.T1_s, "time")} if study.T1_s is not None else {})}
        key = extreme_key({k: v / lab.scale(dim) for k, (v, dim) in inputs.items()}) or "u1"
        t_R = checked(key, lambda: membrane_relaxation_time(eta, r0, kS), "the relaxation time t_R", sign=False)
        if T1 is None:
            T1 = sim(study.T1_s, "time") if study.T1_s is not None else PAPER_T1_OVER_TR * t_R
        C1 = checked(key, lambda: capillary_number(u1, r0, t_R, w), "the capillary number C1", sign=False)
        checked(key, lambda: T1 / t_R, "T1/t_R", sign=False)
        kB = c.kB_J / (c.kS_Npm * (0.5 * c.d0_m) ** 2) if c.kB_J is not None else None
        out.append(Regime(c.name, C1, C1 * study.backward_level, confinement(r0, w), study.A, T1 / t_R,
                          float(u.to_si(t_R, "time").magnitude), kB,
                          sim={"eta": eta, "w": w, "u1": u1, "r0": r0, "kS": kS, "t_R": t_R, "T1": T1},
                          shape=study.shape))
    return out, float(u.to_si(T1, "time").magnitude)


# ---------------------------------------------------------------------------------------------------------------
# where q = Delta x / (u1 T1) comes from

def q_of_record(r: dict) -> float:
    """Net step per period as a fraction of the forward stroke, from an RBC point's result."""
    p = r["params"]
    return float(stroke_fraction(r["dx_over_d0"] * r["d0"], p["u1"], p["T1"]))


#: a simulated step counts as settled when its last two periods' steps differ by at most this fraction of the last
SETTLE_RTOL = 0.01
#: periods of each Stokesian cell that :func:`plan` simulates (unless ``periods`` is overridden): the first starts
#: from the rest shape, so two more are needed for the change between the last two to tell whether the step
#: settled (docs/sorting.md, "How far to trust the answer")
SORT_STOKES_PERIODS = 3


def settling(r: dict) -> dict:
    """Has an RBC point's step per period settled? From its per-period steps ``dx`` (and ``params`` u1, T1).

    Returns ``periods``, ``settled`` (the last two periods' q = Delta x/(u1 T1) differ by at most
    :data:`SETTLE_RTOL` of the last), ``q_change`` (that difference: the uncertainty of the last period's q, which
    the planner uses; None where it cannot be measured) and ``reason`` (why not, else None).
    """
    dx = [float(x) for x in (r.get("dx") or ())]
    n = len(dx)
    if n < 2:
        return {"periods": n, "settled": False, "q_change": None,
                "reason": f"{n} period simulated: two or more are needed to measure how the step still changes"}
    p = r["params"]
    last, prev = (float(stroke_fraction(x, p["u1"], p["T1"])) for x in (dx[-1], dx[-2]))
    change = abs(last - prev)
    if not math.isfinite(change):
        return {"periods": n, "settled": False, "q_change": None, "reason": "the last periods' steps are not finite"}
    return {"periods": n, "settled": bool(change <= SETTLE_RTOL * abs(last)), "q_change": change, "reason": None}


def mesh_nodes(subdivisions) -> int | None:
    """Membrane nodes of an icosphere mesh of ``subdivisions`` (10 4^n + 2), None where unknown."""
    return 10 * 4 ** int(subdivisions) + 2 if isinstance(subdivisions, (int, float)) else None


@dataclass(frozen=True)
class Table:
    """Cached RBC points at one (chi, A): q against C1."""

    chi: float
    A: float
    C1: tuple[float, ...]
    q: tuple[float, ...]
    T1_over_tR: float
    method: str = DEFAULT_WALLED
    #: per point, the change of q over its run's last two periods (:func:`settling`; NaN where not measured)
    dq: tuple[float, ...] = ()

    def used(self, C1: float) -> list[int]:
        """The points the linear interpolation at ``C1`` uses (their indices)."""
        if len(self.C1) == 1:
            return [0]
        i = int(np.clip(np.searchsorted(np.asarray(self.C1), C1) - 1, 0, len(self.C1) - 2))
        return [i, i + 1]

    def interpolate(self, C1: float) -> tuple[float, float, bool]:
        """(q, error estimate, extrapolated). Linear in C1; the error is |linear - quadratic| over the 3 nearest
        points (NaN with fewer than 3)."""
        C = np.asarray(self.C1)
        q = np.asarray(self.q)
        if C.size == 1:
            return float(q[0]), math.nan, bool(C1 != C[0])
        extrap = bool(C1 < C[0] or C1 > C[-1])
        i = int(np.clip(np.searchsorted(C, C1) - 1, 0, C.size - 2))
        lin = float(q[i] + (q[i + 1] - q[i]) * (C1 - C[i]) / (C[i + 1] - C[i]))
        if C.size < 3:
            return lin, math.nan, extrap
        j = np.argsort(np.abs(C - C1))[:3]
        coef = np.polyfit(C[j], q[j], 2)
        return lin, float(abs(np.polyval(coef, C1) - lin)), extrap


#: the waveform the tables of :func:`plan` stand for: the rectangular pulse (u1, T1, A; u2 = -u1/A, no smoothing)
RECTANGULAR = {"waveform": "rectangular"}


def normal_waveform(p: dict) -> dict | None:
    """The comparable form of a waveform description (a flow's keys: ``waveform``, ``tau_s``, ``u2``,
    ``levels``, ``durations``, ``table_t``, ``table_u``), or None if ``p`` names no waveform.

    Only the keys that change the waveform's shape count: its name; a non-zero ``tau_s``; ``u2`` if given (a
    rectangular pulse with a net flow is not the zero-mean one); the levels and durations of ``piecewise``; the
    samples of ``table``. u1, T1 and A are compared by the caller (they are a table's axes).
    """
    if not isinstance(p, dict) or not isinstance(p.get("waveform"), str):
        return None
    name = p["waveform"]
    out = {"waveform": name}
    try:
        if float(p.get("tau_s") or 0.0) != 0.0:
            out["tau_s"] = float(p["tau_s"])
        if p.get("u2") is not None:
            out["u2"] = float(p["u2"])
        keys = {"piecewise": ("levels", "durations"), "table": ("table_t", "table_u")}.get(name, ())
        for k in keys:
            out[k] = tuple(float(x) for x in p.get(k) or ())
    except (TypeError, ValueError):
        return None
    return out


def record_waveform(rec: dict) -> dict | None:
    """The waveform an RBC point ran (:func:`normal_waveform`), or None if the record does not say.

    Read from the result's ``params`` (rows written since issue 30 carry the full waveform description:
    :func:`softprop.core.points.waveform_params`; lattice rows always carried the whole configuration), else from the
    cache record's own resolved parameters (``params``, nested ``flow`` for the Stokesian RBC), which every cache
    record has. A bare result of an older Stokesian row (no waveform key, no record around it) says nothing: it
    is treated as unknown, never as rectangular.
    """
    r = rec.get("result", rec)
    places = [r.get("params") if isinstance(r, dict) else None]
    if "result" in rec and isinstance(rec.get("params"), dict):
        places += [rec["params"].get("flow"), rec["params"]]
    for p in places:
        w = normal_waveform(p) if isinstance(p, dict) else None
        if w is not None:
            return w
    return None


#: the relative difference of T1/t_R within which two points belong to one table of :func:`tables_from_records`
T1_TOLERANCE = 1e-3


def tables_from_records(records: list[dict], method: str | None = None, waveform: dict | None = None) -> list[Table]:
    """Group finished RBC points (the sweep cache's records or results) into tables by (method, chi, A, T1/t_R);
    ``method`` ('lbm' or 'stokes') keeps only that method's points.

    Only points of ``waveform`` (default :data:`RECTANGULAR`, the pulse :func:`plan` interpolates for) are used:
    a point of another waveform (a design's piecewise candidates, a smoothed or tabulated pulse), or one whose
    waveform is unknown (:func:`record_waveform`: an old bare result without the record around it), is skipped
    - its q is not the rectangular pulse's at its (C1, A).
    """
    want = normal_waveform(waveform if waveform is not None else RECTANGULAR)
    groups: dict[tuple, list] = {}
    for rec in records:
        if not isinstance(rec, dict):
            continue
        r = rec.get("result", rec)
        if not isinstance(r, dict) or "dx_over_d0" not in r or "chi" not in r or "params" not in r:
            continue
        if method is not None and r.get("method", DEFAULT_WALLED) != method:
            continue
        if record_waveform(rec) != want:
            continue  # another waveform's run (or one that does not say): never read as this one's
        try:
            key = (r.get("method", DEFAULT_WALLED), round(r["chi"], 4), float(r["params"]["A"]))
            row = (float(r["T1_over_tR"]), float(r["C1"]), float(q_of_record(r)))
            st = settling(r)
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            continue  # not an RBC point of this kind (a foreign or hand-made record)
        dq = math.nan if st["q_change"] is None else float(st["q_change"])
        groups.setdefault(key, []).append((*row, dq, st["periods"]))
    out = []
    for (m, chi, A), rows in sorted(groups.items()):
        # one table per T1/t_R, equal within T1_TOLERANCE: a run set by its groups (the half preset: C1 through
        # kS at fixed T1/t_R) rounds T1 to whole steps, so its T1/t_R differs from point to point by ~1e-4
        rows.sort()
        clusters = [[rows[0]]]
        for row in rows[1:]:
            if row[0] - clusters[-1][0][0] <= T1_TOLERANCE * clusters[-1][0][0]:
                clusters[-1].append(row)
            else:
                clusters.append([row])
        for cl in clusters:
            # one point per C1: the longest run (then the larger q, for a deterministic choice); two runs of one
            # C1 at different periods would otherwise make a zero-width interval
            best: dict = {}
            for _, c, q, d, n in cl:
                if c not in best or (n, q) > (best[c][2], best[c][0]):
                    best[c] = (q, d, n)
            Cs = sorted(best)
            tt = round(float(np.mean([row[0] for row in cl])), 3)
            out.append(Table(chi, A, tuple(Cs), tuple(best[c][0] for c in Cs), tt, m, tuple(best[c][1] for c in Cs)))
    return out


def lattice_values(reg: Regime, preset: str = "quick", overrides: dict | None = None) -> dict:
    """``softprop run rbc`` parameters that put an RBC at the regime's (C1, chi, A).

    The lattice cell keeps the preset's r0 and moduli; the channel width gives chi, u1 gives C1. T1 stays the
    preset's (quick: 10 t_R) -- q does not depend on T1 in the quasi-static regime (module docstring).
    """
    from softprop.config import resolve_rbc_lbm as resolve

    if "table_t" in reg.shape:
        raise ParameterError("method", "the walled lattice channel runs rectangular and piecewise waveforms; use "
                                       "method = stokes for a tabulated one")
    base = {"preset": preset, **(overrides or {})}
    ref = resolve(base)
    ny = int(round(2 * ref.r0 / reg.chi))
    if ny <= 2 * ref.r0:
        raise ParameterError("height", f"chi = {reg.chi:.3g} leaves no room for the cell on the lattice")
    w = 0.5 * ny
    u1 = velocity_for_capillary(reg.C1, ref.r0, ref.t_R, w)
    if reg.shape:
        vals = {**base, "ny": ny, "u1": u1, "waveform": "piecewise",
                **lattice_shape(reg.shape["levels"], reg.shape["durations"], ref.T1)}
    else:
        T2 = reg.A * ref.T1
        if abs(T2 - round(T2)) > 1e-9:
            raise ParameterError("A", f"A * T1 = {T2} must be a whole number of lattice steps (T1 = {ref.T1})")
        vals = {**base, "ny": ny, "u1": u1, "A": reg.A}
    if reg.kB_over_kS_r0sq is not None:  # same bending-to-shear ratio as the cell (else the preset's)
        vals["kB"] = reg.kB_over_kS_r0sq * ref.kS * ref.r0**2
    resolve(vals)  # refuses a lattice velocity beyond the Mach limit and similar
    return vals


def lattice_shape(levels, durations, T1: int) -> dict:
    """A piecewise shape on whole lattice steps: each section end rounded to a step of T1 (the first section
    stays T1 long), the last level rescaled to keep the mean zero (a change of at most 1/T1 relative)."""
    du = np.asarray(durations, float)
    from softprop.flows.waveforms import PiecewiseConstant

    PiecewiseConstant(1.0, 1.0, tuple(levels), tuple(durations))  # a zero-mean shape to begin with
    ends = np.maximum(np.round(np.cumsum(du) * T1), np.arange(1, du.size + 1))
    ends[0] = round(du[0] * T1)
    steps = np.diff(np.concatenate([[0.0], ends]))
    if np.any(steps < 1):
        raise ParameterError("durations", f"a section is shorter than one lattice step at T1 = {T1}")
    lv = np.asarray(levels, float).copy()
    dd = steps / T1
    lv[-1] = -float(np.sum(lv[:-1] * dd[:-1])) / dd[-1]
    return {"levels": [float(x) for x in lv], "durations": [float(x) for x in dd]}


def stokes_values(reg: Regime, preset: str = "quick", overrides: dict | None = None) -> dict:
    """``softprop run rbc_stokes`` parameters at the regime's (C1, chi, A) *and* its T1/t_R (unbounded flow: chi
    enters through the curvature, w = r0 / chi)."""
    from softprop.config import RunConfig
    from softprop.core.points import RBC_STOKES_PRESETS as PRESETS

    base = {**PRESETS["quick" if preset == "quick" else "full"], **(overrides or {})}
    cfg = RunConfig.from_flat("rbc_stokes", base)
    p = cfg.particle
    t_R = membrane_relaxation_time(cfg.fluid.eta, p.r0, p.kS)
    w = p.r0 / reg.chi
    vals = {**base, "w": w, "u1": velocity_for_capillary(reg.C1, p.r0, t_R, w), "T1": reg.T1_over_tR * t_R, "A": reg.A}
    if reg.kB_over_kS_r0sq is not None:
        vals["kB"] = reg.kB_over_kS_r0sq * p.kS * p.r0**2
    if overrides and "T1" in overrides:  # an explicit T1 (simulation units) wins over the study's T1/t_R
        vals["T1"] = overrides["T1"]
    if reg.shape:  # the same relative shape: levels in units of u1, durations in units of T1
        vals.pop("A")
        vals.update({"waveform": "table" if "table_t" in reg.shape else "piecewise",
                     **{k: list(v) for k, v in reg.shape.items()}})
    RunConfig.from_flat("rbc_stokes", vals)
    return vals


def walled_methods() -> dict[str, str]:
    """The walled simulation methods (each a walled engine of ``softprop run rbc``, from the registry
    softprop.engines, read at each call so that an engine registered at run time is one) and their names in
    point labels."""
    return {n: engine_spec(n).method_label for n in walled_engines()}


def methods() -> tuple[str, ...]:
    """Every simulation method of the planner: every registered engine (the unbounded Stokesian one first)."""
    return tuple(ENGINES)


#: the planner's default method: the unbounded Stokesian engine (the cell at its own T1/t_R)
DEFAULT_METHOD = DEFAULT_UNBOUNDED


def simulation_points(regs: list[Regime], method: str = DEFAULT_METHOD, preset: str = "quick",
                      overrides: dict | None = None, group: str = "sort") -> list:
    """One sweep point per cell type at its regime: ``stokes`` (unbounded, at its own T1/t_R) or ``lbm``
    (walled channel, the lattice preset's T1)."""
    spec = engine_spec(method, "method")
    if not spec.walls:
        from softprop.core.points import rbc_stokes_point

        return [rbc_stokes_point(stokes_values(r, preset, overrides), group, f"{r.name} C1={r.C1:.3g} (Stokes)")
                for r in regs]
    from softprop.core.points import rbc_lbm_point

    # the walled methods are the walled run's engines (softprop run rbc --set engine=...)
    over = {**(overrides or {}), "engine": spec.name} if spec.name != DEFAULT_WALLED else overrides
    return [rbc_lbm_point(lattice_values(r, "quick" if preset == "quick" else "paper", over), group,
                          f"{r.name} C1={r.C1:.3g} ({spec.method_label})") for r in regs]


def method_words(method: str) -> str:
    """What a simulation method runs, in words (a simulated cell's basis; the registry's description)."""
    spec = ENGINES.get(engine_canonical(method))
    return spec.description if spec is not None else method


def rows_from_results(regs: list[Regime], results: list[dict | None], method: str = DEFAULT_METHOD,
                      preset: str = "quick", simulated_here: bool = False) -> list[dict]:
    """Per-cell q from simulation results (one per regime, in order), with whether the step settled.

    The q of a run is its last period's; its uncertainty is the change of q over the last two periods
    (:func:`settling`). A result may carry its own ``settled``, ``q_uncertainty`` (with ``uncertainty_reason``
    where it is None) and ``basis`` (e.g. the packaged walled study's rows, averaged over many periods): those win.
    ``simulated_here``: :func:`plan` ran the points (else the results were given to it).
    """
    rows = []
    for reg, r in zip(regs, results):
        if r is None:
            raise ParameterError("cell", f"{reg.name}: the simulation failed (see the sweep's failed points)")
        st = settling(r)
        engine = r.get("method") or method
        nodes = mesh_nodes((r.get("params") or {}).get("subdivisions"))
        if "q_uncertainty" in r:
            st = {**st, "q_change": r["q_uncertainty"], "reason": r.get("uncertainty_reason")}
        dx = r.get("dx") or []
        last = bool(dx) and math.isclose(float(r["dx_over_d0"]) * float(r["d0"]), float(dx[-1]), rel_tol=1e-9,
                                         abs_tol=1e-300)
        basis = r.get("basis") or {"kind": "simulated here" if simulated_here else "simulated (results given)",
                                   "engine": engine, "model": method_words(engine), "preset": preset,
                                   "mesh_nodes": nodes, "periods": st["periods"],
                                   "q_of": "the last period's step" if last else
                                   "the step given with the result (not the last period's: e.g. a mean)",
                                   "uncertainty_of": "the change of q over the last two periods; not the mesh's "
                                                     "or the model's error (docs/sorting.md)"}
        rows.append({"q": q_of_record(r), "q_uncertainty": st["q_change"], "uncertainty_reason": st["reason"],
                     "settled": bool(r.get("settled", st["settled"])), "engine": engine, "mesh_nodes": nodes,
                     "periods": st["periods"], "basis": basis, "extrapolated": False, "table_chi": r["chi"],
                     "sim_T1_over_tR": r["T1_over_tR"], "sim_dx_over_d0_per_period": [d / r["d0"] for d in r["dx"]],
                     "sim_wall_s": r.get("wall_s")})
    return rows


def table_row(reg: Regime, t: Table) -> dict:
    """Per-cell q interpolated in C1 from the cached points ``t``, with its uncertainty and basis: the
    interpolation's error (|linear - quadratic|) combined with the larger change of the two points' runs over their
    last periods; settled where both runs settled."""
    q, err, extrap = t.interpolate(reg.C1)
    used = t.used(reg.C1)
    dqs = [t.dq[i] for i in used] if len(t.dq) == len(t.C1) else []
    measured = bool(dqs) and all(math.isfinite(d) for d in dqs)
    settled = measured and all(d <= SETTLE_RTOL * abs(t.q[i]) for i, d in zip(used, dqs))
    parts = ([err] if math.isfinite(err) else []) + ([max(dqs)] if measured else [])
    reason = None if parts else (f"interpolated between {len(t.C1)} cached point(s) (the quadratic check needs 3) "
                                 "whose runs' settling was not recorded")
    if len(t.C1) == 1 and extrap:
        parts, reason = [], (f"one cached point (C1 = {t.C1[0]:.3g}) read at C1 = {reg.C1:.3g}: the error of "
                             "taking its q there is not estimated")
    unc = math.hypot(*parts) if parts else None
    basis = {"kind": "interpolated from a table", "source": "cached RBC points", "engine": t.method,
             "chi": t.chi, "A": t.A, "T1_over_tR": t.T1_over_tR, "C1_range": [min(t.C1), max(t.C1)],
             "points": len(t.C1), "points_used": [t.C1[i] for i in used],
             "points_settled": settled if measured else None, "extrapolated": extrap}
    return {"q": q, "q_uncertainty": unc, "uncertainty_reason": reason, "settled": settled, "engine": t.method,
            "mesh_nodes": None, "periods": None, "basis": basis, "interpolation_error": err,
            "extrapolated": extrap, "table_chi": t.chi, "table_C1_range": [min(t.C1), max(t.C1)],
            "sim_T1_over_tR": t.T1_over_tR}


@dataclass
class Plan:
    """The planner's answer: per cell type and per pair, in SI units."""

    study: Study
    T1_s: float
    cells: list[dict]
    pairs: list[dict]
    source: str
    notes: list[str]
    #: the notes that question the answer (the order within the uncertainty, an unsettled step, a difference from
    #: the paper's example): each is in ``notes`` too; the text report prints them as ``warning:`` lines
    warnings: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        st = self.study
        return {"inputs": {"height_m": st.height_m, "u1_m_per_s": st.u1_mps, "A": st.A if not st.shape else None,
                           "waveform": st.waveform, **{k: list(v) for k, v in st.shape.items()},
                           "viscosity_Pa_s": st.viscosity_pas, "time_s": self.duration_s, "cycles": self.cycles,
                           "T1_s": self.T1_s, "T_s": self.period_s, "distance_m": st.distance_m,
                           "cells": [{"name": c.name, "d0_m": c.d0_m, "kS_N_per_m": c.kS_Npm, "kB_J": c.kB_J}
                                     for c in st.cells]},
                "source": self.source, "cells": self.cells, "pairs": self.pairs,
                "notes": self.notes, "warnings": self.warnings}

    @property
    def period_s(self) -> float:
        return self.T1_s * self.study.period_over_T1

    @property
    def duration_s(self) -> float:
        return self.study.time_s if self.study.time_s is not None else self.study.cycles * self.period_s

    @property
    def cycles(self) -> float:
        return self.duration_s / self.period_s


def plan(study: Study, tables: list[Table] | None = None, simulate: bool = True, method: str = DEFAULT_METHOD,
         preset: str = "quick", overrides: dict | None = None, cache_dir=None, client=None,
         workers: int | None = None, results: list | None = None, log=None) -> Plan:
    """Drift, progress and pairwise separation of the study's cell types.

    Parameters
    ----------
    tables : list of Table, optional
        Cached RBC points; when given, q is interpolated from the table with the nearest chi at the study's A.
    simulate : bool
        Without tables: run one point per cell type (``method``: ``stokes``, the RBC membrane in the unbounded
        flow at the cell's own T1/t_R, for :data:`SORT_STOKES_PERIODS` periods unless ``overrides`` set
        ``periods``; ``lbm`` or ``slit``, the walled channel at the preset's T1 and periods). Each cell's step is
        its last period's, its uncertainty the change over the last two (:func:`settling`); a cell that has not
        settled is reported so (``warnings``), not run further.
    results : list, optional
        Results of :func:`simulation_points` computed elsewhere (e.g. in ``softprop reproduce``).
    log : callable, optional
        Called with a progress line (str) before the simulations and after each of them, with the elapsed and the
        estimated time left (:class:`softprop.progress.PointLines`; the CLI writes them to stderr).
    """
    if not isinstance(study, Study):
        raise ParameterError("study", f"must be a softprop.apps.sorting.Study (Study.from_inputs), got "
                                      f"{type(study).__name__}")
    regs, T1_s = regimes(study)
    notes = []
    if tables and study.shape:
        raise ParameterError("sweep", "cached RBC points are rectangular-pulse runs; a piecewise or tabulated "
                                      "waveform needs simulations (drop --sweep)")
    if tables:
        if overrides:
            # nothing is simulated: the cached points fix the simulations' parameters. The overrides are checked
            # as the simulation would take them (a typo gets its one-line error), then refused as unused
            simulation_points(regs, method, preset, overrides)
            raise ParameterError("sim", f"{', '.join(sorted(overrides))}: --sim/[sort.sim] set the parameters of "
                                        "simulations, but with --sweep nothing is simulated (q is interpolated "
                                        "from the cached points); drop them, or drop --sweep to simulate")
        source = "interpolated from cached RBC points"
        rows = []
        for reg in regs:
            cand = [t for t in tables if abs(t.A - reg.A) < 1e-9]
            if not cand:
                raise ParameterError("A", f"no cached RBC points at A = {reg.A:g} (have "
                                          f"{', '.join(sorted({f'{t.A:g}' for t in tables}))}); simulate instead")
            # the nearest chi; among tables of one chi, one whose C1 range holds the cell's, then the nearest T1/t_R
            t = min(cand, key=lambda t: (round(abs(t.chi - reg.chi), 4), not min(t.C1) <= reg.C1 <= max(t.C1),
                                         abs(math.log(t.T1_over_tR / reg.T1_over_tR))
                                         if t.T1_over_tR > 0 else math.inf))
            rows.append(table_row(reg, t))
            extrap = rows[-1]["extrapolated"]
            if abs(t.chi - reg.chi) > 0.02:
                notes.append(f"{reg.name}: chi = {reg.chi:.3f} read from points at chi = {t.chi:.3f}")
            if extrap:
                notes.append(f"{reg.name}: C1 = {reg.C1:.3g} outside the cached range "
                             f"[{min(t.C1):.3g}, {max(t.C1):.3g}], extrapolated linearly")
            if t.T1_over_tR < 0.5 * reg.T1_over_tR:
                notes.append(f"{reg.name}: the cached points have T1 = {t.T1_over_tR:.3g} t_R, the study "
                             f"{reg.T1_over_tR:.3g} t_R; q is T1-independent only once both are quasi-static")
    elif simulate or results is not None:
        spec = engine_spec(method, "method")
        source = f"simulated ({spec.description}, {preset})"
        here = False
        if results is None:
            from softprop.core.sweep import run_points

            if not spec.walls and "periods" not in (overrides or {}):
                overrides = {**(overrides or {}), "periods": SORT_STOKES_PERIODS}
            pts = simulation_points(regs, method, preset, overrides)
            lines = None
            if log is not None:
                from softprop.progress import PointLines

                lines = PointLines(len({p.key for p in pts}), log, "sort")
                lines.start()
            sw = run_points(pts, cache_dir=cache_dir, client=client, workers=workers, on_done=lines)
            for f in sw.failed:
                notes.append(f"failed point {f['label']}: {f['error']}")
            results = sw.results()
            here = True
        rows = rows_from_results(regs, results, method, preset, simulated_here=here)
    else:
        raise ParameterError("source", "give cached points (--sweep DIR) or allow simulation")
    return _assemble_plan(study, regs, T1_s, rows, source, notes)


def _assemble_plan(study: Study, regs: list[Regime], T1_s: float, rows: list[dict], source: str,
                   notes: list[str]) -> Plan:
    Tf = study.period_over_T1
    dur = study.time_s if study.time_s is not None else study.cycles * T1_s * Tf
    warnings: list[str] = []
    cells = []
    for reg, ct, row in zip(regs, study.cells, rows):
        per_q = {"q": 1.0, "drift_m_per_s": study.u1_mps / Tf, "step_per_period_m": study.u1_mps * T1_s,
                 "step_per_period_over_d0": study.u1_mps * T1_s / ct.d0_m, "progress_m": study.u1_mps / Tf * dur}
        uq = row.get("q_uncertainty")
        unc = {k: (abs(uq) * f if uq is not None else None) for k, f in per_q.items()}
        v = row["q"] * per_q["drift_m_per_s"]
        step = row["q"] * per_q["step_per_period_m"]
        cells.append({"name": reg.name, "C1": reg.C1, "C2": reg.C2, "chi": reg.chi, "A": reg.A,
                      "t_R_s": reg.t_R_s, "T1_over_tR": reg.T1_over_tR, "q": row["q"],
                      "q_error": unc["q"] if uq is not None else math.nan,
                      "drift_m_per_s": v, "step_per_period_m": step, "step_per_period_over_d0": step / ct.d0_m,
                      "progress_m": v * dur,
                      "progress_error_m": unc["progress_m"] if uq is not None else math.nan,
                      "engine": row.get("engine"), "mesh_nodes": row.get("mesh_nodes"), "periods": row.get("periods"),
                      "settled": bool(row.get("settled", False)), "uncertainty": unc,
                      "uncertainty_reason": row.get("uncertainty_reason"), "basis": row.get("basis"),
                      **{k: row[k] for k in row if k not in ("q", "q_uncertainty", "uncertainty_reason", "settled",
                                                             "engine", "mesh_nodes", "periods", "basis")}})
        if reg.T1_over_tR < 5:
            notes.append(f"{reg.name}: T1 = {reg.T1_over_tR:.2g} t_R is not >> t_R; the T1-independent drift "
                         "(quasi-static regime) is an approximation there")
        c = cells[-1]
        if not c["settled"]:
            # points whose runs did not record their periods' steps: a note (nothing known against them)
            unknown = (c["basis"] or {}).get("kind") == "interpolated from a table" and \
                c["basis"].get("points_settled") is None
            (notes if unknown else warnings).append(_unsettled_warning(c))
    for eng in dict.fromkeys(c.get("engine") for c in cells):
        spec = ENGINES.get(engine_canonical(str(eng))) if eng else None
        if spec is not None and spec.experimental:
            warnings.append(f"engine {spec.name} is experimental: {spec.experimental}")
    pairs = []
    stroke = study.u1_mps * T1_s
    for i in range(len(cells)):
        for j in range(i + 1, len(cells)):
            a, b = cells[i], cells[j]
            dv = a["drift_m_per_s"] - b["drift_m_per_s"]
            t_sep = study.distance_m / abs(dv) if dv != 0 else math.inf
            fastest = max(abs(a["drift_m_per_s"]), abs(b["drift_m_per_s"]))
            ua, ub = a["uncertainty"]["progress_m"], b["uncertainty"]["progress_m"]
            # the two runs' changes are of one kind (the same start-up transient, the same mesh): added, not in
            # quadrature
            unc = ua + ub if ua is not None and ub is not None else None
            sep = dv * dur
            pairs.append({"pair": [a["name"], b["name"]],
                          # signed: > 0 where the first cell of the pair leads (progresses further)
                          "separation_m": sep, "leader": a["name"] if sep > 0 else b["name"] if sep < 0 else None,
                          "separation_uncertainty_m": unc,
                          "order_resolved": (abs(sep) > unc) if unc is not None else None,
                          "time_to_separate_s": t_sep, "cycles_to_separate": t_sep / (T1_s * Tf),
                          # the cells travel the forward stroke back and forth and drift on top of it
                          "channel_length_m": stroke + fastest * t_sep})
            q = pairs[-1]
            if unc is None:
                why = "; ".join(f"{c['name']}: {c['uncertainty_reason']}" for c in (a, b)
                                if c["uncertainty"]["progress_m"] is None)
                warnings.append(f"{a['name']} vs {b['name']}: the order ({_lead_text(q)}) is not checked against "
                                f"an uncertainty, none could be estimated ({why})")
            elif not q["order_resolved"]:
                warnings.append(f"{a['name']} vs {b['name']}: the order is within the combined uncertainty: "
                                f"{_lead_text(q)} +- {unc * 1e3:.2g} mm after {dur:.4g} s (the sum of the two "
                                "cells' +-); this plan does not tell which cell type leads")
    if any(q["order_resolved"] for q in pairs):
        notes.append("order_resolved compares a separation with the cells' +- only: the change of the step over the "
                     "last periods (time convergence). The mesh, the engine and the model are not in it (docs/"
                     "sorting.md, 'How far to trust the answer'); a lead smaller than the mesh's effect on q is not "
                     "resolved by it")
    warnings += paper_example_warnings(study, cells, pairs, dur)
    return Plan(study, T1_s, cells, pairs, source, notes + warnings, warnings)


def _lead_text(pair: dict) -> str:
    """``healthy leads by 0.11 mm`` (or ``no lead``) of a pair's signed separation."""
    sep = pair["separation_m"]
    return f"{pair['leader']} leads by {abs(sep) * 1e3:.3g} mm" if pair["leader"] else "no lead"


def _unsettled_warning(c: dict) -> str:
    """The warning of a cell whose step has not settled (walled, simulated or interpolated)."""
    b = c.get("basis") or {}
    unc = c["uncertainty"]["progress_m"]
    pm = (f"its +- ({unc * 1e3:.2g} mm of progress) is the change of q over the last two periods"
          if unc is not None else f"no +- could be estimated ({c['uncertainty_reason']})")
    if b.get("kind") == "interpolated from a table":
        what = (f"{c['name']}: q is interpolated from cached points whose runs have not settled"
                if b.get("points_settled") is False else
                f"{c['name']}: q is interpolated from cached points whose runs' settling is unknown")
        return what + f" (C1 = {c['C1']:.3g} between {', '.join(f'{x:.3g}' for x in b.get('points_used', []))})"
    steps = c.get("sim_dx_over_d0_per_period") or []
    seen = (f"steps {', '.join(f'{x:.4g}' for x in steps[-3:])} d0 per period" if steps else "")
    walled = walled_methods()
    if c.get("engine") in walled:
        return (f"{c['name']}: the walled value ({walled[c['engine']]} engine) is not settled after "
                f"{c['periods']} period(s) ({seen}); {pm}. On the soft side (C1 >= 0.09) the walled step wanders "
                "in sign over 1e4 t_R and no settled walled q exists for the paper's cells (docs/sorting.md, "
                "'What we know about the remaining differences', 1)")
    return (f"{c['name']}: the step has not settled after {c['periods']} period(s) ({seen}); {pm}; the first "
            f"period starts from the rest shape. More periods: --sim periods={int(c['periods'] or 0) + 1} (softprop "
            "sort; `periods` of the simulation's values in Python), each about as long as the first")


#: the paper's example as the seed paper states it (the main text's last paragraph): "After 250 s of
#: oscillation with a flow amplitude of u1 = 4.8 mm/s and a flow asymmetry of 4 in a microchannel with height
#: 2w = 21 um, healthy RBCs will have moved 3.6 mm, malignant cells only by 1.3 mm on average."
PAPER_EXAMPLE_QUOTE = ("after 250 s, u1 = 4.8 mm/s, A = 4, 2w = 21 um, d0 = 8 um, kS = 7 (healthy) and 10 uN/m "
                       "(sickle): 'healthy RBCs will have moved 3.6 mm, malignant cells only by 1.3 mm on average'")


def paper_example_cells(study: Study) -> dict | None:
    """{study cell name: 'healthy' or 'sickle'} where the study is the paper's example (its channel, drive and
    two cell types, any names, any T1 and duration: the paper gives no period), else None."""
    ref = Study.from_inputs(**PAPER_EXAMPLE)
    if study.shape or not all(math.isclose(getattr(study, k), getattr(ref, k), rel_tol=1e-6)
                              for k in ("height_m", "u1_mps", "A", "viscosity_pas")):
        return None
    out = {}
    for paper_cell in ref.cells:
        for c in study.cells:
            if c.kB_J is None and math.isclose(c.d0_m, paper_cell.d0_m, rel_tol=1e-6) \
                    and math.isclose(c.kS_Npm, paper_cell.kS_Npm, rel_tol=1e-6):
                out[c.name] = paper_cell.name
                break
    return out if len(out) == len(ref.cells) else None


def paper_example_warnings(study: Study, cells: list[dict], pairs: list[dict], duration_s: float) -> list[str]:
    """A warning where the plan of the paper's example (:func:`paper_example_cells`) differs from the paper's
    answer (its progress scaled to the duration: the drift is T1-independent) in sign, or by more than the
    separation's uncertainty plus the paper's rounding (its two values to 0.1 mm)."""
    names = paper_example_cells(study)
    if names is None:
        return []
    mm = {n: PAPER_EXAMPLE_PROGRESS_MM[p] * duration_s / 250.0 for n, p in names.items()}
    out = []
    for q in pairs:
        a, b = q["pair"]
        if a not in names or b not in names:
            continue
        paper_sep = (mm[a] - mm[b]) * 1e-3
        # the paper's two values are given to 0.1 mm: their difference is known to 0.1 mm (scaled to the duration)
        rounding = 2 * PAPER_EXAMPLE_ROUNDING_MM * 1e-3 * duration_s / 250.0
        paper_leader = a if paper_sep > 0 else b
        sep, unc = q["separation_m"], q["separation_uncertainty_m"]
        by = {c["name"]: c for c in cells}
        here = (f"this plan: {a} {by[a]['progress_m'] * 1e3:.3g} mm, {b} {by[b]['progress_m'] * 1e3:.3g} mm, "
                f"{_lead_text(q)}" + (f" +- {unc * 1e3:.2g} mm" if unc is not None else " (no +-)"))
        paper = (f"the paper: {a} {mm[a]:.3g} mm, {b} {mm[b]:.3g} mm, {paper_leader} ahead by "
                 f"{abs(paper_sep) * 1e3:.3g} mm" + (f" (scaled from 250 s to {duration_s:.4g} s)"
                                                     if not math.isclose(duration_s, 250.0) else ""))
        if q["leader"] != paper_leader:
            verdict = "the opposite order"
        elif unc is None:
            verdict = f"a difference of {abs(sep - paper_sep) * 1e3:.3g} mm that no +- here covers"
        elif abs(sep - paper_sep) > unc + rounding:
            verdict = (f"a difference of {abs(sep - paper_sep) * 1e3:.3g} mm, beyond the +- and the paper's "
                       f"rounding ({rounding * 1e3:.2g} mm)")
        else:
            continue
        basis = sorted({f"{c.get('engine')}" + (f", {c['mesh_nodes']} nodes" if c.get("mesh_nodes") else "")
                        + (f", {c['periods']} period(s)" if c.get("periods") is not None else "")
                        for c in (by[a], by[b])})
        tr = ", ".join(f"{by[n]['T1_over_tR']:.3g}" for n in (a, b))
        out.append(f"{a} vs {b} differs from the paper's example ({PAPER_EXAMPLE_QUOTE}; the paper's last "
                   "paragraph; "
                   f"docs/sorting.md 'The paper's example'): {here}; {paper}: {verdict}. This plan rests on "
                   f"{'; '.join(basis)} at T1/t_R = {tr}; docs/sorting.md lists what is known of the difference "
                   "(the walls: no settled walled q exists for these cells' groups; the saturation of q with C1 in "
                   "this RBC model; the paper's unstated conversion)")
    return out


def _pm(c: dict) -> str:
    u = c["uncertainty"]["progress_m"]
    return f"{u * 1e3:8.2g}" if u is not None else f"{'n/a':>8}"


def format_table(p: Plan) -> str:
    """Plain-text report of a plan (the CLI prints it; --json gives the dict)."""
    st = p.study
    shape = (f"A = {st.A:g}" if not st.shape else
             f"{st.waveform} waveform ({len(next(iter(st.shape.values())))} samples, T = {st.period_over_T1:.4g} T1)")
    lines = [f"channel 2w = {st.height_m * 1e6:.4g} um, u1 = {st.u1_mps * 1e3:.4g} mm/s, {shape}, "
             f"eta = {st.viscosity_pas * 1e3:.3g} mPa s, T1 = {p.T1_s * 1e3:.4g} ms (T = {p.period_s * 1e3:.4g} ms), "
             f"{p.duration_s:.4g} s = {p.cycles:.4g} cycles; q from: {p.source}",
             f"{'cell':>10} {'C1':>7} {'chi':>6} {'T1/tR':>7} {'q=dx/u1T1':>11} {'drift um/s':>11} "
             f"{'step/d0':>9} {'progress mm':>12} {'+-':>8} {'settled':>7}"]
    for c in p.cells:
        lines.append(f"{c['name']:>10} {c['C1']:7.3g} {c['chi']:6.3f} {c['T1_over_tR']:7.3g} {c['q']:11.3e} "
                     f"{c['drift_m_per_s'] * 1e6:11.4g} {c['step_per_period_over_d0']:9.3g} "
                     f"{c['progress_m'] * 1e3:12.4g} {_pm(c)} {'yes' if c['settled'] else 'no':>7}")
    for c in p.cells:
        lines.append(f"  {c['name']}: {basis_text(c)}")
    for q in p.pairs:
        unc = q["separation_uncertainty_m"]
        lines.append(f"{q['pair'][0]} vs {q['pair'][1]}: separation {q['separation_m'] * 1e3:+.4g} mm"
                     + (f" +- {unc * 1e3:.2g} mm" if unc is not None else " (+- unknown)")
                     + f" after {p.duration_s:.4g} s ({_lead_text(q)}; > 0: {q['pair'][0]} ahead); "
                     f"{st.distance_m * 1e6:.4g} um apart after {q['time_to_separate_s']:.4g} s "
                     f"= {q['cycles_to_separate']:.4g} cycles, channel length ~{q['channel_length_m'] * 1e3:.3g} mm")
    lines += [f"note: {n}" for n in p.notes if n not in p.warnings]
    lines += [f"warning: {w}" for w in p.warnings]
    return "\n".join(lines)


def basis_text(c: dict) -> str:
    """What a cell's number rests on, in words (engine, mesh, periods, settled, basis)."""
    b = c.get("basis") or {}
    if isinstance(b, str):
        return b
    unc = c["uncertainty"]["q"]
    pm = (f"q +- {unc:.2g} (the change over the last two periods)" if unc is not None
          else f"no +-: {c['uncertainty_reason']}")
    if b.get("kind") == "interpolated from a table":
        if unc is not None:
            src = ((["the interpolation's |linear - quadratic|"] if math.isfinite(c.get("interpolation_error",
                                                                                     math.nan)) else [])
                   + (["the points' change over their last two periods"] if b.get("points_settled") is not None
                      else []))
            pm = f"q +- {unc:.2g} ({' with '.join(src)})"
        return (f"interpolated from a table of cached {b.get('engine')} points (chi = {b.get('chi'):.3g}, "
                f"T1 = {b.get('T1_over_tR'):.3g} t_R, {b.get('points')} point(s), C1 {b['C1_range'][0]:.3g} to "
                f"{b['C1_range'][1]:.3g}{', extrapolated' if b.get('extrapolated') else ''}); points "
                + {True: "settled", False: "not settled", None: "of unknown settling"}[b.get("points_settled")]
                + f"; {pm}")
    if b.get("kind", "").startswith("simulated"):
        steps = c.get("sim_dx_over_d0_per_period") or []
        shown = [f"{x:.4g}" for x in steps]
        shown = shown if len(shown) <= 4 else [shown[0], "...", *shown[-3:]]
        return (f"{b['kind']}: {b.get('model')}, engine {b.get('engine')}, "
                + (f"{b['mesh_nodes']} nodes, " if b.get("mesh_nodes") else "")
                + f"{b.get('periods')} period(s) (steps {', '.join(shown)} d0), "
                + f"q = {b.get('q_of')}, " + ("settled" if c["settled"] else "not settled") + f"; {pm}")
    words = ", ".join(f"{k} {v}" for k, v in b.items())
    return f"{words}; {'settled' if c['settled'] else 'not settled'}; {pm}"


#: the paper's example (main text, last paragraph): healthy 3.6 mm, sickle 1.3 mm after 250 s
PAPER_EXAMPLE = {"cells": ["healthy:d0=8um,kS=7uN/m", "sickle:d0=8um,kS=10uN/m"], "height": "21 um",
                 "u1": "4.8 mm/s", "A": 4.0, "time": "250 s"}
PAPER_EXAMPLE_PROGRESS_MM = {"healthy": 3.6, "sickle": 1.3}
#: half the last digit of the paper's progress values (3.6 and 1.3 mm)
PAPER_EXAMPLE_ROUNDING_MM = 0.05


@dataclass(frozen=True)
class SortJob:
    """What ``softprop sort`` was asked: the study, the method, where to interpolate from, simulation overrides.

    :meth:`from_inputs` merges a config file's ``[sort]`` table (or top level) with the command line (which wins)
    and validates the keys, so that the CLI only parses and prints.
    """

    study: Study
    method: str
    sweep_dir: Path | None
    sim_overrides: dict

    #: the keys of a sorting study
    KEYS = ("cells", "height", "u1", "A", "time", "cycles", "T1", "viscosity", "distance", "levels", "durations",
            "table")

    @classmethod
    def from_inputs(cls, file_data: dict, cli: dict, sim_sets: dict, method: str | None = None,
                    sweep_dir=None, base_dir=None) -> "SortJob":
        """``file_data``: the parsed TOML; ``cli``: the command-line values (None = not given); ``sim_sets``: the
        ``--sim KEY=VALUE`` overrides; ``method``/``sweep_dir``: the command line's, if given; ``base_dir``: the
        config file's folder (a relative ``table`` path in the file is found there)."""
        from softprop.config import as_params

        file_data, cli = as_params(file_data, "file_data", "the parsed config file (a mapping)"), as_params(cli, "cli")
        sim_sets = as_params(sim_sets, "sim")
        v = file_data.get("sort", file_data)
        if not isinstance(v, dict):
            raise ParameterError("sort", "must be a table of the sorting study's keys")
        v = dict(v)
        if base_dir is not None and isinstance(v.get("table"), str) and not Path(v["table"]).is_absolute():
            v["table"] = str(Path(base_dir) / v["table"])
        v.update({k: x for k, x in cli.items() if x is not None})
        file_sim = v.pop("sim", {})
        if not isinstance(file_sim, dict):
            raise ParameterError("sim", f"must be a table of simulation parameters ([sort.sim]), got {file_sim!r}")
        file_method = v.pop("method", DEFAULT_METHOD)
        method = file_method if method is None else method  # the command line wins over the config file
        file_sweep = v.pop("sweep", None)
        if file_sweep is not None and not isinstance(file_sweep, str):
            raise ParameterError("sweep", f"must be a directory name, got {file_sweep!r}")
        if sweep_dir is None and file_sweep is not None:
            if not file_sweep.strip():
                raise ParameterError("sweep", "must name a directory of cached points, got an empty name")
            sweep_dir = Path(file_sweep)
        if method not in methods():
            raise ParameterError("method", f"must be one of {', '.join(methods())}, got {method!r}"
                                 + did_you_mean(method, methods()))
        bad = set(v) - set(cls.KEYS)
        if bad:
            raise ParameterError(sorted(bad)[0], "unknown key in the sorting study; valid: " + ", ".join(sorted(cls.KEYS)))
        for req in ("cells", "height") + (() if v.get("table") is not None else ("u1",)):
            if v.get(req) is None:
                raise ParameterError(req, "is required (e.g. --cell healthy:d0=8um,kS=7uN/m --height 21um "
                                          "--u1 4.8mm/s --time 250s)")
        if v.get("time") is None and v.get("cycles") is None:
            raise ParameterError("time", "give --time (e.g. 250s) or --cycles N")
        study = Study.from_inputs(**{k: x for k, x in v.items() if x is not None})
        return cls(study=study, method=method, sweep_dir=sweep_dir, sim_overrides={**file_sim, **sim_sets})
