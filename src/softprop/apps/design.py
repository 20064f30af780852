r"""Design the zero-mean waveform of a sorting job (``softprop design``).

The reverse of :mod:`softprop.apps.sorting`: given two cell types, the channel and the experimenter's limits (wall
shear stress, largest velocity, shortest section, highest frequency, channel length), find the zero-mean waveform
that separates them fastest, and say by how much it beats the paper's rectangular pulse under the same limits.

1. **Theory search** (cheap). Each cell's drift in the quasi-static regime is
   :math:`v_c = \sum_i U_i T_i\, g_c(C_c(U_i)) / T` (:mod:`softprop.apps.quasistatic`), with g_c(C) from steady runs of
   the RBC membrane in the unbounded Stokesian flow at the cell's confinement chi (cached sweep points; cells that
   differ only in kS share one curve). The separation rate :math:`|v_a - v_b|` is maximised over two-level
   waveforms on a grid (then polished) and over K = 3, 4 levels with differential evolution. Within this theory the
   optimum is a two-level waveform (docs/design.md: the rate is linear in the time fractions, so a vertex of the
   zero-mean simplex, at most two levels, is optimal), which the K > 2 searches confirm numerically.
2. **Verification** (direct simulations, ``method = "stokes"`` by default). Time-dependent RBC runs of both cells
   for the best waveform and for the paper's one (through the sweep cache), inside an optuna study stored in a
   SQLite file of the output folder: the enqueued trials are the theory optimum and the paper's waveform, and
   ``refine`` more trials let optuna's TPE sampler tune (amplitude, asymmetry, time scale) on the simulations. A
   killed design resumes from the study and the cache; several processes (Dask workers) may share the study.

All inputs are SI quantities (pint strings); all conversions go through :mod:`softprop.units` and the regimes of
:mod:`softprop.apps.sorting`.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from softprop.errors import ParameterError, did_you_mean
from softprop.extras import require
from softprop.apps.quasistatic import GCurve, default_samples, fit_lag, g_curve, lagged_step, steady_point
from softprop.apps.sorting import (DEFAULT_METHOD, PAPER_T1_OVER_TR, CellType, Study, check_height, methods, regimes,
                              stokes_values, walled_methods)
from softprop.units import si_value

#: the keys of a ``[design]`` table (and their command-line twins)
KEYS = ("cells", "pair", "height", "viscosity", "max_wall_shear", "max_u", "min_section", "min_section_tR",
        "max_frequency", "max_asymmetry", "channel_length", "objective", "distance", "time", "paper_u1", "paper_A",
        "paper_T1", "method", "sections", "budget", "refine", "periods", "curve_points", "steady_tR", "seed")

OBJECTIVES = ("rate", "time", "length")


@dataclass(frozen=True)
class Constraints:
    """The experimenter's limits (SI floats; None = no limit).

    ``min_section_tR`` is in units of the larger t_R of the pair: sections shorter than a few tens of t_R are not
    quasi-static (docs/design.md gives the transient error against T/t_R).
    """

    max_wall_shear_Pa: float | None = None
    max_u_mps: float | None = None
    min_section_s: float = 0.0
    min_section_tR: float = 40.0
    max_frequency_Hz: float | None = None
    max_asymmetry: float = 20.0
    channel_length_m: float | None = None

    def u_max(self, height_m: float, viscosity_pas: float) -> float:
        """Largest allowed centre-line speed: the velocity cap, and the wall shear stress of plane Poiseuille flow
        tau_w = 2 eta u / w (w = height / 2)."""
        caps = []
        if self.max_u_mps is not None:
            caps.append(self.max_u_mps)
        if self.max_wall_shear_Pa is not None:
            caps.append(self.max_wall_shear_Pa * 0.5 * height_m / (2.0 * viscosity_pas))
        return min(caps)


def _finite(x) -> bool:
    """A finite float, or an int a float can hold (math.isfinite of a larger one raises OverflowError)."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def si_checked(value, dimension: str, name: str) -> float:
    """A design input in SI base units (its dimension checked); a result beyond a float's range or subnormal
    (``time = "1e-310 s"``) is refused naming ``name`` (:func:`softprop.errors.checked`; a 0 is left to the
    key's own range check)."""
    from softprop.errors import checked

    return checked(name, si_value(value, dimension, name), f"the {dimension} in SI", zero=True)


def wall_shear(u_mps: float, height_m: float, viscosity_pas: float) -> float:
    """Wall shear stress (Pa) of plane Poiseuille flow with centre-line speed ``u_mps`` in a channel of height 2w."""
    return 2.0 * viscosity_pas * abs(u_mps) / (0.5 * height_m)


@dataclass(frozen=True)
class Candidate:
    """A piecewise-constant zero-mean waveform: levels in units of u_s (the fastest is +1, first), durations in
    units of T_s (the first is 1); u_s in m/s, T_s in s."""

    u_s: float
    T_s: float
    levels: tuple[float, ...]
    durations: tuple[float, ...]
    source: str = ""

    @property
    def period_s(self) -> float:
        return self.T_s * sum(self.durations)

    @property
    def asymmetry(self) -> float:
        return max(self.durations) / min(self.durations)

    def stroke_m(self) -> float:
        """The largest excursion of the centre-line fluid over a period (the channel length the oscillation
        needs)."""
        x = np.concatenate([[0.0], np.cumsum(np.asarray(self.levels) * np.asarray(self.durations))])
        return float(self.u_s * self.T_s * (x.max() - x.min()))

    def as_dict(self) -> dict:
        return {"u_s_m_per_s": self.u_s, "T_s_s": self.T_s, "levels": list(self.levels),
                "durations": list(self.durations), "period_s": self.period_s, "frequency_Hz": 1.0 / self.period_s,
                "velocities_m_per_s": [self.u_s * v for v in self.levels],
                "section_s": [self.T_s * d for d in self.durations], "stroke_m": self.stroke_m(),
                "source": self.source}


@dataclass(frozen=True)
class DesignJob:
    """What ``softprop design`` was asked (SI floats), validated; :meth:`from_inputs` reads TOML/CLI values."""

    cells: tuple[CellType, ...]
    pair: tuple[str, str]
    height_m: float
    viscosity_pas: float
    constraints: Constraints
    objective: str = "rate"
    distance_m: float = 100e-6
    time_s: float | None = None
    paper_u1_mps: float = 4.8e-3
    paper_A: float = 4.0
    paper_T1_s: float | None = None
    method: str = DEFAULT_METHOD
    sections: int = 4
    budget: float = 2.0
    refine: int = 1
    periods: int = 3
    curve_points: int = 9
    steady_tR: float = 150.0
    seed: int = 0
    quick: bool = False
    sim_overrides: dict = field(default_factory=dict)

    @classmethod
    def from_inputs(cls, file_data: dict, cli: dict | None = None, sim_sets: dict | None = None,
                    quick: bool = False) -> "DesignJob":
        from softprop.config import as_params

        file_data = as_params(file_data, "file_data", "the parsed config file (a mapping)")
        v = file_data.get("design", file_data)
        if not isinstance(v, dict):
            raise ParameterError("design", "must be a table of the design's keys")
        v = dict(v)
        v.update({k: x for k, x in as_params(cli, "cli").items() if x is not None})
        sim_sets = as_params(sim_sets, "sim")
        file_sim = v.pop("sim", {})
        if not isinstance(file_sim, dict):
            raise ParameterError("sim", f"must be a table of simulation parameters ([design.sim]), got {file_sim!r}")
        bad = set(v) - set(KEYS)
        if bad:
            raise ParameterError(sorted(bad)[0], "unknown key of the design; valid: " + ", ".join(KEYS))
        for req in ("cells", "height"):
            if v.get(req) is None:
                raise ParameterError(req, "is required (e.g. cells = ['healthy:d0=8um,kS=7uN/m', "
                                          "'sickle:d0=8um,kS=10uN/m'], height = '21 um')")
        cells = v["cells"]
        if not isinstance(cells, (list, tuple)) or not all(isinstance(c, str) for c in cells):
            raise ParameterError("cells", f"must be a list of NAME:d0=8um,kS=7uN/m strings, got {cells!r}")
        cts = tuple(CellType.parse(c) for c in cells)
        names = [c.name for c in cts]
        pair = v.get("pair", names[:2])
        if not (isinstance(pair, (list, tuple)) and len(pair) == 2 and all(p in names for p in pair)
                and pair[0] != pair[1]):
            raise ParameterError("pair", f"must name two different cell types of {names}, got {pair!r}")
        height = si_checked(v["height"], "length", "height")
        eta = si_checked(v.get("viscosity", "1 mPa*s"), "viscosity", "viscosity")
        for key, val in (("height", height), ("viscosity", eta)):
            if not val > 0:
                raise ParameterError(key, f"must be in (0, inf), got {val}")

        def opt(key, dim, default=None):
            # a given value is used as given (a 0 is refused below with its range, never replaced by the default)
            return si_checked(v[key], dim, key) if v.get(key) is not None else default

        def num(key, default, lo, hi=math.inf, integer=False, lo_open=False):
            x = v.get(key, default)
            ok = isinstance(x, (int, float)) and not isinstance(x, bool) and _finite(x) and \
                (x > lo if lo_open else x >= lo) and x <= hi and (not integer or float(x) == int(x))
            if not ok:
                kind = "a whole number" if integer else "a number"
                lb = "(" if lo_open else "["
                raise ParameterError(key, f"must be {kind} in {lb}{lo}, {hi}], got {x!r}")
            from softprop.errors import checked

            return int(x) if integer else checked(key, x, key, zero=True)  # not a subnormal: 5e-324

        c = Constraints(max_wall_shear_Pa=opt("max_wall_shear", "stress"), max_u_mps=opt("max_u", "velocity"),
                        min_section_s=opt("min_section", "time", 0.0),
                        min_section_tR=num("min_section_tR", 40.0, 0.0),
                        max_frequency_Hz=opt("max_frequency", "rate"),
                        max_asymmetry=num("max_asymmetry", 20.0, 1.0, 1000.0, lo_open=True),
                        channel_length_m=opt("channel_length", "length"))
        if c.max_wall_shear_Pa is None and c.max_u_mps is None:
            raise ParameterError("max_wall_shear", "give a wall-shear-stress cap (e.g. '1 Pa') or max_u: the "
                                                   "separation grows with the amplitude, so the design needs a bound")
        for key, val in (("max_wall_shear", c.max_wall_shear_Pa), ("max_u", c.max_u_mps),
                         ("max_frequency", c.max_frequency_Hz), ("channel_length", c.channel_length_m)):
            if val is not None and not val > 0:
                raise ParameterError(key, f"must be in (0, inf), got {val}")
        if c.min_section_s < 0:
            raise ParameterError("min_section", f"must be in [0, inf), got {c.min_section_s}")
        objective = v.get("objective", "rate")
        if objective not in OBJECTIVES:
            raise ParameterError("objective", f"must be one of {', '.join(OBJECTIVES)}, got {objective!r}"
                                 + did_you_mean(objective, OBJECTIVES))
        method = v.get("method", DEFAULT_METHOD)
        if method not in methods():
            raise ParameterError("method", f"must be one of {', '.join(methods())}, got {method!r}"
                                 + did_you_mean(str(method), methods()))
        check_height(height, cts)
        job = cls(cells=cts, pair=(pair[0], pair[1]), height_m=height, viscosity_pas=eta, constraints=c,
                  objective=objective, distance_m=opt("distance", "length", 100e-6), time_s=opt("time", "time"),
                  paper_u1_mps=opt("paper_u1", "velocity", 4.8e-3), paper_A=num("paper_A", 4.0, 1.0),
                  paper_T1_s=opt("paper_T1", "time"), method=method,
                  sections=num("sections", 4, 2, 6, integer=True),
                  budget=num("budget", 1.0 if quick else 2.0, 0.1, 100.0),
                  refine=num("refine", 0 if quick else 1, 0, 100, integer=True),
                  periods=num("periods", 2 if quick else 3, 2, 20, integer=True),
                  curve_points=num("curve_points", 6 if quick else 9, 3, 40, integer=True),
                  steady_tR=num("steady_tR", 60.0 if quick else 150.0, 1.0, 1e4, lo_open=True),
                  seed=num("seed", 0, 0, 2**31, integer=True), quick=quick,
                  sim_overrides={**file_sim, **sim_sets})
        for key, val in (("distance", job.distance_m), ("time", job.time_s), ("paper_u1", job.paper_u1_mps),
                         ("paper_T1", job.paper_T1_s)):
            if val is not None and not val > 0:
                raise ParameterError(key, f"must be in (0, inf), got {val}")
        # constraints that no waveform can meet are refused at input, before any g(C) curve is computed (the
        # cells' t_R is analytic)
        from types import SimpleNamespace

        err = infeasibility(job, {n: SimpleNamespace(t_R_s=r.t_R_s) for n, r in cell_regimes(job).items()})
        if err is not None:
            raise err
        return job

    @property
    def u_max(self) -> float:
        return self.constraints.u_max(self.height_m, self.viscosity_pas)

    def key(self) -> str:
        """A hash of everything that changes the answer (names the optuna study)."""
        d = asdict(self)
        d.pop("refine")
        return hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


# ---------------------------------------------------------------------------------------------------------------
# cells, curves, theory

@dataclass(frozen=True)
class CellModel:
    """A cell type of the pair: its regime per unit velocity, its g(C) curve and its shape relaxation time."""

    cell: CellType
    t_R_s: float
    C_per_u: float          # capillary number per m/s of centre-line speed
    chi: float
    regime: object          # sorting.Regime at u = u_max (the curve's largest C)
    curve: GCurve
    tau_s: float = 0.0      # first-order shape lag (s) of quasistatic.lagged_step; 0 = the quasi-static theory

    def C(self, u_mps):
        return self.C_per_u * np.abs(u_mps)


def _study(job: DesignJob, cells, u: float) -> Study:
    return Study(cells=tuple(cells), height_m=job.height_m, u1_mps=u, A=4.0, viscosity_pas=job.viscosity_pas,
                 cycles=1.0)


def cell_regimes(job: DesignJob) -> dict:
    """name -> sorting.Regime of each cell of the pair at the largest allowed speed u_max."""
    cells = [c for c in job.cells if c.name in job.pair]
    try:
        regs, _ = regimes(_study(job, cells, job.u_max))
    except ParameterError as e:
        if e.name != "u1":
            raise
        # the design's speed is its cap u_max: name the constraint that sets it
        c = job.constraints
        by_u = c.max_u_mps is not None and (c.max_wall_shear_Pa is None or c.max_u_mps <= job.u_max)
        key = "max_u" if by_u else "max_wall_shear"
        raise ParameterError(key, f"gives the largest speed u_max = {job.u_max:.4g} m/s, which is refused "
                                  f"({e})") from None
    return {r.name: r for r in regs}


def _steady_values(job: DesignJob, reg) -> dict:
    # the steady runs use the mesh and numerics of the verification runs (the quick Stokesian RBC preset)
    return stokes_values(reg, "quick", job.sim_overrides)


def cell_models(job: DesignJob, cache_dir=None, client=None, workers=None) -> dict:
    """The pair's :class:`CellModel` s; cells with the same dimensionless membrane (chi, kB / kS r0^2) share one
    g(C) curve, computed once through the sweep cache."""
    regs = cell_regimes(job)
    groups: dict = {}
    for name, reg in regs.items():
        groups.setdefault((round(reg.chi, 9), reg.kB_over_kS_r0sq), []).append(reg)
    out = {}
    for regs_g in groups.values():
        C_max = max(r.C1 for r in regs_g) * 1.0000001
        vals = _steady_values(job, regs_g[0])
        curve = g_curve("rbc_stokes", vals, default_samples(C_max, job.curve_points), duration_tR=job.steady_tR,
                        cache_dir=cache_dir, client=client, workers=workers)
        for r in regs_g:
            ct = next(c for c in job.cells if c.name == r.name)
            out[r.name] = CellModel(ct, r.t_R_s, r.C1 / job.u_max, r.chi, r, curve)
    return out


def _sections(cand: Candidate):
    lv = np.asarray(cand.levels)
    return cand.u_s * lv, cand.T_s * np.asarray(cand.durations)


def theory_drift(cand: Candidate, m: CellModel) -> tuple[float, float]:
    """(drift in m/s, error bound of the interpolated g) of a cell under ``cand``: the quasi-static theory, with
    the cell's shape lag when it has one (:func:`softprop.apps.quasistatic.lagged_step`)."""
    u, T = _sections(cand)
    C = m.C(u)
    g = m.curve(C)
    err = m.curve.error(C)
    period = T.sum()
    return float(lagged_step(u, T, g, m.tau_s) / period), float(np.sum(np.abs(u) * T * err) / period)


def min_section_s(job: DesignJob, models: dict) -> float:
    """The shortest allowed section: the larger of min_section and min_section_tR t_R (slowest cell of the pair)."""
    return max(job.constraints.min_section_s, job.constraints.min_section_tR * max(m.t_R_s for m in models.values()))


def time_scale(job: DesignJob, models: dict, durations) -> float:
    """The shortest T_s that keeps every section >= the minimum and the frequency <= max_frequency."""
    du = np.asarray(durations, float)
    T = min_section_s(job, models) / du.min()
    if job.constraints.max_frequency_Hz is not None:
        # Python floats: a cap beyond any frequency (1e308 Hz) is no limit (inf -> 0), without numpy's overflow warning
        T = max(T, 1.0 / (job.constraints.max_frequency_Hz * float(du.sum())))
    if not T > 0:
        raise ParameterError("min_section", "the sections need a positive minimum length (min_section or "
                                            "min_section_tR)")
    return float(T)


#: without a channel-length cap the search considers periods up to this many times the shortest allowed one
T_FACTOR_MAX = 20.0


def evaluate(job: DesignJob, models: dict, cand: Candidate) -> dict:
    """Theory numbers of a candidate: drifts, separation rate (m/s) and its error, time and channel length to
    separate by ``distance``, wall shear stress."""
    a, b = (models[n] for n in job.pair)
    va, ea = theory_drift(cand, a)
    vb, eb = theory_drift(cand, b)
    return _figures(job, cand, va, vb, ea + eb, {a.cell.name: va, b.cell.name: vb})


def _figures(job: DesignJob, cand: Candidate, va: float, vb: float, err: float, drifts: dict) -> dict:
    rate = abs(va - vb)
    t_sep = job.distance_m / rate if rate > 0 else math.inf
    length = cand.stroke_m() + max(abs(va), abs(vb)) * t_sep if rate > 0 else math.inf
    tau = wall_shear(cand.u_s * max(map(abs, cand.levels)), job.height_m, job.viscosity_pas)
    out = {"rate_m_per_s": rate, "rate_error_m_per_s": err, "drift_m_per_s": drifts,
           "time_to_separate_s": t_sep, "channel_length_m": length, "wall_shear_Pa": tau,
           "ahead": job.pair[0] if abs(va) >= abs(vb) else job.pair[1]}
    if job.time_s is not None:
        out["separation_m"] = rate * job.time_s
    return out


def score(job: DesignJob, figs: dict) -> float:
    """The objective as a number to maximise."""
    if job.objective == "length":
        return -figs["channel_length_m"]
    return figs["rate_m_per_s"]


def two_level(job: DesignJob, models: dict, u_frac: float, A: float, T_factor: float = 1.0,
              source: str = "") -> Candidate:
    """The rectangular family: forward u_frac u_max for T_s, back -u/A for A T_s; T_s is T_factor times the
    shortest allowed."""
    lv, du = (1.0, -1.0 / A), (1.0, A)
    return Candidate(u_frac * job.u_max, T_factor * time_scale(job, models, du), lv, du, source)


def _feasible(job: DesignJob, cand: Candidate, max_period_s: float | None = None) -> bool:
    c = job.constraints
    if max_period_s is not None and cand.period_s > max_period_s * (1 + 1e-12):
        return False
    if cand.asymmetry > c.max_asymmetry * (1 + 1e-9):
        return False
    if c.channel_length_m is not None and cand.stroke_m() > c.channel_length_m:
        return False
    if job.time_s is not None and cand.period_s > job.time_s / 10:
        return False  # at least ten cycles in the time available
    return True


def infeasibility(job: DesignJob, models: dict, max_period_s: float | None = None) -> ParameterError | None:
    """Why no two-level waveform can meet the constraints, or None: the constraint that excludes even the least
    demanding one (forward at 5% of u_max, A = 1, sections as short as allowed: the shortest period and stroke),
    named with the value it would need. Only the cells' t_R is read from ``models`` (analytic: checked before
    any g(C) curve is computed)."""
    cand = two_level(job, models, 0.05, 1.0, 1.0)
    T, sec, c = cand.period_s, min_section_s(job, models), job.constraints
    why_sec = (f"two sections of at least {sec:.4g} s: min_section = {c.min_section_s:.4g} s or min_section_tR = "
               f"{c.min_section_tR:g} t_R of the slower cell")
    if max_period_s is not None and T > max_period_s * (1 + 1e-12):
        return ParameterError("budget", f"the shortest allowed period, {T:.4g} s ({why_sec}), exceeds the "
                                        f"verification budget of {max_period_s:.4g} s (budget x the paper's "
                                        "period); raise budget, or lower min_section/min_section_tR")
    if job.time_s is not None and T > job.time_s / 10:
        return ParameterError("time", f"the shortest allowed period, {T:.4g} s ({why_sec}), does not fit ten "
                                      f"times into time = {job.time_s:.4g} s; valid: time >= {10 * T:.4g} s (or "
                                      "lower min_section/min_section_tR)")
    if c.channel_length_m is not None and cand.stroke_m() > c.channel_length_m:
        return ParameterError("channel_length", f"the shortest stroke of a two-level waveform, {cand.stroke_m():.4g} "
                                                f"m (5% of u_max over a section of {sec:.4g} s), exceeds "
                                                f"channel_length = {c.channel_length_m:.4g} m; valid: channel_length "
                                                f">= {cand.stroke_m():.4g} m (or lower min_section/min_section_tR)")
    return None


def search(job: DesignJob, models: dict, max_period_s: float | None = None) -> dict:
    """The theory optimum over two-level waveforms (grid + polish) and over K = 3..sections levels (differential
    evolution); returns the best candidate per K and the overall best.

    With the quasi-static theory (every tau_s = 0) the rate does not depend on the time scale, and the shortest
    allowed one is taken (the shortest channel). With a shape lag the time scale is searched too (longer periods
    lose less to the transients, up to the channel length, ten cycles in ``time``, T_FACTOR_MAX, or
    ``max_period_s`` (the verification budget of :func:`design`).
    """
    from scipy.optimize import differential_evolution, minimize

    A_max = job.constraints.max_asymmetry
    lag = any(m.tau_s > 0 for m in models.values())
    lT = math.log(T_FACTOR_MAX) if lag else 0.0

    def f2(x):
        u_frac, logA, logT = x
        if not (0 < u_frac <= 1 and 0 <= logA <= math.log(A_max) and 0 <= logT <= lT):
            return math.inf
        cand = two_level(job, models, u_frac, math.exp(logA), math.exp(logT))
        if not _feasible(job, cand, max_period_s):
            return math.inf
        return -score(job, evaluate(job, models, cand))

    grid = [(u, la, lt) for u in np.linspace(0.05, 1.0, 40) for la in np.linspace(0.0, math.log(A_max), 40)
            for lt in (np.linspace(0.0, lT, 10) if lag else [0.0])]
    vals = [f2(x) for x in grid]
    i = int(np.argmin(vals))
    if not math.isfinite(vals[i]):
        # name the constraint that excludes them (it was always channel_length, also where the period or the
        # time was the cause)
        raise infeasibility(job, models, max_period_s) or ParameterError(
            "max_asymmetry", f"no two-level waveform meets the constraints (max_asymmetry = "
                             f"{job.constraints.max_asymmetry:g}, channel_length, time, budget)")
    scale = abs(vals[i]) or 1.0  # the polish works on the objective relative to the grid's best
    if lag:
        res = minimize(lambda x: f2(x) / scale, grid[i], method="Nelder-Mead",
                       options={"xatol": 1e-9, "fatol": 1e-14, "maxiter": 3000})
        x = res.x if res.fun * scale <= vals[i] else grid[i]
    else:
        res = minimize(lambda x: f2((*x, 0.0)) / scale, grid[i][:2], method="Nelder-Mead",
                       options={"xatol": 1e-9, "fatol": 1e-14, "maxiter": 2000})
        x = (*res.x, 0.0) if res.fun * scale <= vals[i] else grid[i]
    best2 = two_level(job, models, float(x[0]), math.exp(float(x[1])), math.exp(float(x[2])),
                      source="theory, two levels" + (" (shape lag)" if lag else ""))
    per_K = {2: {"candidate": best2.as_dict(), "theory": evaluate(job, models, best2)}}
    best, best_score = best2, score(job, evaluate(job, models, best2))
    for K in range(3, job.sections + 1):
        # x = (u_frac, l_1 .. l_{K-1}, log tau_1 .. log tau_{K-2}[, log T_factor]); l_0 = 1, tau_0 = 1,
        # tau_{K-1} from zero mean
        nl = K - 1

        def build(x):
            u_frac, lv = x[0], np.concatenate([[1.0], x[1:1 + nl]])
            du = np.concatenate([[1.0], np.exp(x[1 + nl:1 + nl + K - 2])])
            if abs(lv[-1]) < 1e-6:
                return None
            last = -(lv[:-1] * du).sum() / lv[-1]
            if not (1.0 / A_max <= last <= A_max):
                return None
            du = np.append(du, last)
            if du.max() / du.min() > A_max:
                return None
            Tf = math.exp(x[-1]) if lag else 1.0
            return Candidate(u_frac * job.u_max, Tf * time_scale(job, models, du), tuple(map(float, lv)),
                             tuple(map(float, du)), f"theory, {K} levels" + (" (shape lag)" if lag else ""))

        def fK(x):
            cand = build(x)
            if cand is None or not _feasible(job, cand, max_period_s):
                return 1.0  # worse than any feasible (rates are scored relative to the grid's best below)
            return -score(job, evaluate(job, models, cand)) / scale

        bounds = ([(0.05, 1.0)] + [(-1.0, 1.0)] * nl + [(-math.log(A_max), math.log(A_max))] * (K - 2)
                  + ([(0.0, lT)] if lag else []))
        r = differential_evolution(fK, bounds, seed=job.seed, maxiter=100 if job.quick else 200, tol=1e-10,
                                   polish=True, popsize=15)
        cand = build(r.x)
        if cand is None or not _feasible(job, cand, max_period_s):
            per_K[K] = {"candidate": None, "theory": None}
            continue
        figs = evaluate(job, models, cand)
        per_K[K] = {"candidate": cand.as_dict(), "theory": figs}
        # a K-level optimum replaces the two-level one only if it is clearly better (not within the search noise)
        if score(job, figs) > best_score + 1e-3 * abs(best_score):
            best, best_score = cand, score(job, figs)
    return {"best": best, "per_K": per_K}


def paper_candidate(job: DesignJob, models: dict) -> tuple[Candidate, list[str]]:
    """The paper's rectangular pulse (A = 4, u1 = 4.8 mm/s, T1 = 86.9 t_R of the first cell) moved inside the
    same constraints, and what had to change."""
    notes = []
    u = job.paper_u1_mps
    if u > job.u_max:
        notes.append(f"paper: u1 = {u * 1e3:.4g} mm/s exceeds the cap {job.u_max * 1e3:.4g} mm/s; capped")
        u = job.u_max
    first = models[job.pair[0]]
    T1 = job.paper_T1_s if job.paper_T1_s is not None else PAPER_T1_OVER_TR * first.t_R_s
    du = (1.0, job.paper_A)
    T_min = time_scale(job, models, du)
    if T1 < T_min:
        notes.append(f"paper: T1 = {T1 * 1e3:.4g} ms is below the shortest allowed section or frequency; raised to "
                     f"{T_min * 1e3:.4g} ms")
        T1 = T_min
    if job.paper_A > job.constraints.max_asymmetry:
        notes.append(f"paper: A = {job.paper_A:g} exceeds max_asymmetry = {job.constraints.max_asymmetry:g}")
    cand = Candidate(u, T1, (1.0, -1.0 / job.paper_A), du, "paper (rectangular pulse)")
    if not _feasible(job, cand):
        notes.append("paper: its stroke or period breaks the channel-length or time constraint")
    return cand, notes


def pareto(job: DesignJob, models: dict, n: int = 9, max_period_s: float | None = None) -> list[dict]:
    """Best two-level theory rate against the wall-shear cap (from a quarter to the cap itself)."""
    out = []
    u_top = job.u_max
    for frac in np.linspace(0.25, 1.0, n):
        sub = replace(job, constraints=replace(job.constraints, max_u_mps=frac * u_top))
        r = search(replace(sub, sections=2), models, max_period_s)
        figs = evaluate(sub, models, r["best"])
        out.append({"u_max_m_per_s": frac * u_top, "wall_shear_Pa": figs["wall_shear_Pa"],
                    "rate_m_per_s": figs["rate_m_per_s"], "A": r["best"].durations[1],
                    "period_s": r["best"].period_s})
    return out


# ---------------------------------------------------------------------------------------------------------------
# verification by simulation

def sim_values(job: DesignJob, models: dict, cand: Candidate, name: str) -> dict:
    """``softprop run rbc_stokes`` (a walled ``method``, lbm or slit: ``softprop run rbc`` on that engine)
    parameters of cell ``name`` under ``cand``: the same C of every section and the same T/t_R (the cell's own),
    levels and durations unchanged (walled: rounded to whole lattice steps, :func:`softprop.apps.sorting.lattice_shape`;
    both walled engines share the lattice's time unit)."""
    m = models[name]
    if job.method in walled_methods():
        from softprop.config import resolve_rbc_lbm as resolve
        from softprop.apps.sorting import lattice_values

        # the walled methods are the walled run's engines (softprop run rbc --set engine=...), on one grid
        over = {**job.sim_overrides, "engine": job.method}
        ref = resolve({"preset": "quick", **over})
        T1 = max(1, int(round(cand.T_s / m.t_R_s * ref.t_R)))
        reg = replace(m.regime, C1=float(m.C(cand.u_s)), T1_over_tR=cand.T_s / m.t_R_s,
                      shape={"levels": cand.levels, "durations": cand.durations})
        vals = lattice_values(reg, "quick", {**over, "T1": T1})
        vals["periods"] = job.periods
        return vals
    reg = replace(m.regime, C1=float(m.C(cand.u_s)), T1_over_tR=cand.T_s / m.t_R_s, shape={})
    vals = stokes_values(reg, "quick", job.sim_overrides)
    vals.pop("A", None)
    vals.update(waveform="piecewise", levels=list(cand.levels), durations=list(cand.durations),
                periods=job.periods)
    return vals


def sim_points(job: DesignJob, models: dict, cand: Candidate, tag: str) -> list:
    from softprop.core.points import rbc_lbm_point, rbc_stokes_point

    point = rbc_lbm_point if job.method in walled_methods() else rbc_stokes_point
    return [point(sim_values(job, models, cand, n), "design", f"{tag}: {n}") for n in job.pair]


def verified(job: DesignJob, models: dict, cand: Candidate, records: list) -> dict:
    """Drifts from the direct runs' last period (m/s), the separation rate and its error (the change of the
    step between the last two periods, a bound on how far the runs are from periodic)."""
    drifts, errs = {}, []
    for n, rec in zip(job.pair, records):
        if rec is None:
            raise ParameterError("method", f"the verification run of {n} failed")
        d0_si = models[n].cell.d0_m
        steps = np.asarray(rec["dx"]) / rec["d0"] * d0_si
        drifts[n] = float(steps[-1] / cand.period_s)
        errs.append(abs(steps[-1] - steps[-2]) / cand.period_s if steps.size > 1 else math.nan)
    va, vb = (drifts[n] for n in job.pair)
    out = _figures(job, cand, va, vb, float(sum(errs)), drifts)
    out["steps_over_d0"] = {n: (np.asarray(r["dx"]) / r["d0"]).tolist() for n, r in zip(job.pair, records)}
    out["sim_wall_s"] = sum(r.get("wall_s") or 0 for r in records)
    return out


def calibrate(job: DesignJob, models: dict, cand: Candidate, ver: dict) -> tuple[dict, dict]:
    """Each cell's shape lag tau (quasistatic.fit_lag) from its direct run under ``cand``; the models with it,
    and tau / t_R per cell (NaN where no tau reproduces the run: the cell keeps the quasi-static theory)."""
    out, lam = {}, {}
    for n, m in models.items():
        u, T = _sections(cand)
        dx = ver["steps_over_d0"][n][-1] * m.cell.d0_m
        tau = fit_lag(u, T, m.curve(m.C(u)), dx, 50.0 * cand.period_s)
        lam[n] = tau / m.t_R_s if math.isfinite(tau) else math.nan
        out[n] = replace(m, tau_s=tau if math.isfinite(tau) else 0.0)
    return out, lam


def _study_storage(out: Path) -> str:
    """The default optuna storage, ``sqlite:///OUT/design.db``; SQLite opens its files by name, following links,
    so a link (or a special file) planted at the database or at one of its journal names is refused first."""
    from softprop.io.atomic import check_target

    db = Path(os.path.abspath(out / "design.db"))  # abspath, not resolve(): a link must not be resolved into place
    for suffix in ("", "-journal", "-wal", "-shm"):
        check_target(db.with_name(db.name + suffix))
    return f"sqlite:///{db}"


@contextlib.contextmanager
def optuna_quiet():
    """optuna with its INFO lines ("Trial 3 finished ...") off for the duration of a block, and its global level
    as it was afterwards (softprop sets no logging level at import, nor leaves one changed)."""
    import optuna

    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield optuna
    finally:
        optuna.logging.set_verbosity(before)


def _url_text(url) -> str:
    try:
        return url.render_as_string(hide_password=True)
    except Exception:  # pragma: no cover - an URL object always renders
        return "the storage URL"


def check_storage(storage: str) -> str:
    """An optuna storage URL (``--storage``) checked, and opened, before any computing: a database URL that
    SQLAlchemy parses, whose driver is installed, that opens (a SQLite file in an existing, writable folder that
    is not a link or special file; a server that answers). One-line ParameterError naming ``storage`` otherwise
    (the password, if any, is not shown). Returns the URL."""
    if not isinstance(storage, str) or "://" not in storage:
        raise ParameterError("storage", f"must be a database URL such as sqlite:///design.db or "
                                        f"postgresql://HOST/DB, got {storage!r}")
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        url = make_url(storage)
    except (ArgumentError, ValueError, TypeError) as e:
        raise ParameterError("storage", f"is not a database URL ({' '.join(str(e).split())[:160]}); e.g. "
                                        "sqlite:///design.db or postgresql://HOST/DB") from None
    shown = _url_text(url)
    try:
        url.get_dialect()
    except Exception as e:  # NoSuchModuleError (unknown dialect), ImportError (driver not installed)
        raise ParameterError("storage", f"{shown}: no database driver for {url.drivername!r} "
                                        f"({' '.join(str(e).split())[:160]})") from None
    if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        from softprop.io.atomic import check_target

        db = Path(os.path.abspath(url.database))
        try:
            if not db.parent.is_dir():
                raise ParameterError("storage", f"{shown}: the folder {db.parent} does not exist")
            for suffix in ("", "-journal", "-wal", "-shm"):
                try:
                    check_target(db.with_name(db.name + suffix))
                except ParameterError as e:  # named by its path: the option is what the user gave
                    raise ParameterError("storage", f"{shown}: {e}") from None
        except OSError as e:  # a name longer than the file system takes
            raise ParameterError("storage", f"{shown}: cannot be a database file ({e.strerror or e})") from None
    try:
        with optuna_quiet() as optuna:
            optuna.storages.RDBStorage(storage)
    except Exception as e:  # sqlalchemy's OperationalError (cannot open, no server, bad credentials), ...
        first = " ".join(str(e).split("\n")[0].split())[:200] or type(e).__name__
        raise ParameterError("storage", f"cannot open {shown} ({first})") from None
    return storage


class Verification:
    """The simulation-in-the-loop stage: an optuna study (SQLite in the output folder).

    Seeded trials carry a fixed candidate (any number of levels) and a role (the paper's waveform, the theory
    optima); ``refine`` trials are sampled by TPE over (u_frac, A, T_factor) of the two-level family. Every trial
    runs both cells through the sweep cache. A refine trial whose simulated time (period over the faster cell's
    t_R) exceeds ``budget`` times the paper waveform's is pruned: a design costs a few paper-sized runs.
    A killed design resumes: finished trials are read back, an unfinished one runs again (its finished
    simulations come from the cache).
    """

    def __init__(self, job: DesignJob, models: dict, out: Path, cache_dir, client=None, workers=None, log=None,
                 storage: str | None = None):
        require("design")  # one line naming softprop[design] if optuna is not installed
        import optuna

        self.optuna = optuna
        self.job, self.models, self.cache_dir, self.client, self.workers = job, models, cache_dir, client, workers
        self.log = log or (lambda m: None)
        self.progress = log is not None  # a line per finished simulation (softprop.progress.PointLines)
        self.storage = _study_storage(out) if storage is None else storage
        with optuna_quiet():
            self.study = optuna.create_study(study_name=f"design-{job.key()}", storage=self.storage,
                                             direction="maximize", sampler=optuna.samplers.TPESampler(seed=job.seed),
                                             load_if_exists=True)
        self.cost_cap = math.inf

    def lines(self, pts: list, label: str):
        """The progress of a sweep of ``pts``: a line per finished point through the log (None without one)."""
        if not self.progress:
            return None
        from softprop.progress import PointLines

        lines = PointLines(len({p.key for p in pts}), self.log, label)
        lines.start()
        return lines

    def cost(self, c: Candidate) -> float:
        """Simulated time of a trial in units of the faster-relaxing cell's t_R (what the runs cost)."""
        return c.period_s / min(m.t_R_s for m in self.models.values())

    def _roles(self, states) -> set:
        return {t.user_attrs.get("role") for t in self.study.get_trials(deepcopy=False, states=states)}

    def _objective(self, trial):
        role = trial.user_attrs.get("role", "refine")
        fixed = trial.user_attrs.get("fixed")
        if fixed is not None:
            cand = _candidate_of(fixed, role)
        else:
            A_max = self.job.constraints.max_asymmetry
            cand = two_level(self.job, self.models, trial.suggest_float("u_frac", 0.05, 1.0),
                             trial.suggest_float("A", 1.0, A_max, log=True),
                             trial.suggest_float("T_factor", 1.0, 4.0, log=True), role)
            if not _feasible(self.job, cand) or self.cost(cand) > self.cost_cap:
                raise self.optuna.TrialPruned()
        from softprop.core.sweep import run_points

        pts = sim_points(self.job, self.models, cand, f"{role} #{trial.number}")
        sw = run_points(pts, cache_dir=self.cache_dir, client=self.client, workers=self.workers,
                        # a fixed trial's runs are the sweep of run(), cached by now: no lines for them
                        on_done=self.lines(pts, f"trial {trial.number} ({role})") if fixed is None else None)
        ver = verified(self.job, self.models, cand, sw.results())
        trial.set_user_attr("role", role)
        trial.set_user_attr("candidate", cand.as_dict())
        trial.set_user_attr("verified", ver)
        self.log(f"trial {trial.number} ({role}): verified separation rate {ver['rate_m_per_s'] * 1e6:.4g} um/s")
        return score(self.job, ver)

    def run(self, seeds: list[tuple[str, Candidate]]) -> None:
        """Run the trials of ``seeds`` (role, candidate) not finished yet; their simulations in one sweep."""
        from softprop.core.sweep import run_points

        S = self.optuna.trial.TrialState
        todo = [(r, c) for r, c in seeds if r not in self._roles((S.COMPLETE,))]
        waiting = self._roles((S.WAITING,))
        for role, c in todo:
            if role not in waiting:
                self.study.enqueue_trial({}, user_attrs={"role": role, "fixed": c.as_dict()})
        if not todo:
            return
        pts = [pt for r, c in todo for pt in sim_points(self.job, self.models, c, r)]
        run_points(pts, cache_dir=self.cache_dir, client=self.client, workers=self.workers,
                   on_done=self.lines(pts, "verifying"))  # the points' labels name the waveform and the cell
        with optuna_quiet():
            while self._roles((S.WAITING,)) & {r for r, _ in todo}:
                self.study.optimize(self._objective, n_trials=1)

    def refine(self, n: int, paper: Candidate) -> None:
        S = self.optuna.trial.TrialState
        self.cost_cap = self.job.budget * self.cost(paper)  # the same budget as the lag-corrected search's
        def n_done():
            return len([t for t in self.study.get_trials(deepcopy=False, states=(S.COMPLETE,))
                        if t.user_attrs.get("role", "refine") == "refine"])

        # a pruned trial (infeasible, or beyond the budget) costs no simulation: sample until n have run
        with optuna_quiet():
            for _ in range(50 * n):
                if n_done() >= n:
                    break
                self.study.optimize(self._objective, n_trials=1)

    def trials(self) -> list[dict]:
        S = self.optuna.trial.TrialState
        return [{"number": t.number, "role": t.user_attrs.get("role", "refine"), "params": t.params,
                 "candidate": t.user_attrs.get("candidate"), "verified": t.user_attrs.get("verified"),
                 "value": t.value} for t in self.study.get_trials(deepcopy=False, states=(S.COMPLETE,))]


# ---------------------------------------------------------------------------------------------------------------
# the whole job

def _candidate_of(d: dict, source: str) -> Candidate:
    return Candidate(d["u_s_m_per_s"], d["T_s_s"], tuple(d["levels"]), tuple(d["durations"]), source)


def check_job(job: DesignJob) -> None:
    """The validation path of a design, without computing: each cell's regime and the parameters of its steady
    runs (resolved and checked like a run's, :func:`softprop.core.simulate.prepare`: step counts, time scales,
    capillary numbers, memory). :func:`design` calls it before its first progress line, so that a refusal stays
    one line naming the key."""
    from softprop.api import resolve
    from softprop.core.simulate import prepare

    for reg in cell_regimes(job).values():
        values = _steady_values(job, reg)
        steady_point("rbc_stokes", values, reg.C1, duration_tR=job.steady_tR)
        prepare(resolve("rbc_stokes", values))


def design(job: DesignJob, out: Path, cache_dir=None, client=None, workers=None, log=None,
           storage: str | None = None) -> dict:
    """Run the design: curves, quasi-static search, verification of the paper's waveform (which calibrates each
    cell's shape lag), the lag-corrected search and its verification, refine trials, files. Returns the JSON
    dict (keys ``best``, ``predicted``, ``verified``, ``paper``, ``ratio_verified``, ...).

    ``storage`` is optuna's storage URL (default: ``sqlite:///OUT/design.db``; a server database lets processes on
    several machines share the study)."""
    import time

    require("design")  # before the curves and the search, not after them
    if storage is not None and (not isinstance(storage, str) or "://" not in storage):
        check_storage(storage)  # a given storage that is no URL ("" too) is refused, never replaced by the default
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache_dir = Path(cache_dir) if cache_dir is not None else out / "cache"
    say = log or (lambda s: None)
    check_job(job)
    say(f"g(C) curves: {job.curve_points} steady runs of {job.steady_tR:g} t_R per distinct membrane "
        "(cached ones read back)")
    models = cell_models(job, cache_dir, client, workers)
    say(f"g(C) curves ready ({time.perf_counter() - t0:.0f} s)")
    qs = search(job, models)
    qs_best = replace(qs["best"], source="quasi-static optimum")
    paper, notes = paper_candidate(job, models)
    ver = Verification(job, models, out, cache_dir, client, workers, say, storage)
    # stage 1: the paper's waveform (and, in full runs, the quasi-static optimum) by simulation
    stage1 = [("paper", paper)] + ([] if job.quick else [("quasi-static optimum", qs_best)])
    ver.run(stage1)
    trials = {t["role"]: t for t in ver.trials()}
    # the paper's runs give each cell's shape lag; the lag-corrected theory is then searched again
    lag_models, lam = calibrate(job, models, paper, trials["paper"]["verified"])
    say("shape lag tau/t_R: " + ", ".join(f"{n} {v:.3g}" for n, v in lam.items()))
    notes += [f"{n}: no shape lag reproduces its paper-waveform run (sections too short for a first-order lag?); "
              "its predictions stay quasi-static" for n, v in lam.items() if not math.isfinite(v)]
    # the verification budget: no candidate period beyond `budget` times the paper's (the runs cost as much);
    # two levels only: the lag model is a one-number fit of two-level runs, and a four-level optimum it proposed
    # (short sections exploiting the fitted lag) verified at a twentieth of its prediction (docs/design.md)
    budget = job.budget * paper.period_s
    lagged = search(replace(job, sections=2), lag_models, max_period_s=budget)
    lag_best = replace(lagged["best"], source="lag-corrected optimum")
    ver.run([("lag-corrected optimum", lag_best)])
    ver.refine(job.refine, paper)
    trials = ver.trials()
    for t in trials:
        c = _candidate_of(t["candidate"], t["role"])
        t["predicted"] = evaluate(job, lag_models, c)
        t["predicted_quasistatic"] = evaluate(job, models, c)
    by_role = {t["role"]: t for t in trials}
    best_t = max(trials, key=lambda t: t["value"])
    paper_t = by_role["paper"]
    best_c = _candidate_of(best_t["candidate"], best_t["role"])
    ratio_v = best_t["verified"]["rate_m_per_s"] / paper_t["verified"]["rate_m_per_s"]
    ratio_p = best_t["predicted"]["rate_m_per_s"] / paper_t["predicted"]["rate_m_per_s"]
    if job.objective != "rate":
        notes.append(f"objective {job.objective}: the ratios are of the separation rates; the objective values are "
                     "time_to_separate_s and channel_length_m")
    if best_t["role"] == "paper":
        notes.append("the paper's waveform is the best verified one under these constraints")

    def err(t, key):
        return t[key]["rate_m_per_s"] / t["verified"]["rate_m_per_s"] - 1 if t["verified"]["rate_m_per_s"] else None

    res = {
        "best": {**best_c.as_dict(), "wall_shear_Pa": best_t["verified"]["wall_shear_Pa"], "role": best_t["role"]},
        "predicted": {**best_t["predicted"], "quasi_static": best_t["predicted_quasistatic"]},
        "verified": best_t["verified"],
        "paper": {"waveform": paper.as_dict(),
                  "predicted": {**paper_t["predicted"], "quasi_static": paper_t["predicted_quasistatic"]},
                  "verified": paper_t["verified"]},
        "ratio_verified": ratio_v,
        "ratio_predicted": ratio_p,
        "quasi_static_optimum": {"waveform": qs_best.as_dict(), "predicted": evaluate(job, models, qs_best)},
        "lag_corrected_optimum": {"waveform": lag_best.as_dict(), "predicted": evaluate(job, lag_models, lag_best)},
        "shape_lag_tau_over_tR": lam,
        "search": {"quasi_static": {str(K): v for K, v in qs["per_K"].items()},
                   "lag_corrected": {str(K): v for K, v in lagged["per_K"].items()}},
        "prediction_error": {f"{t['role']} #{t['number']}": {"quasi_static": err(t, "predicted_quasistatic"),
                                                             "lag_corrected": err(t, "predicted")} for t in trials},
        "trials": trials,
        "optuna": {"study": ver.study.study_name, "storage": ver.storage},
        "pareto": pareto(job, lag_models, 5 if job.quick else 9, budget),
        "verification_budget_period_s": budget,
        "cells": {n: {"t_R_s": m.t_R_s, "chi": m.chi, "C_at_u_max": float(m.C(job.u_max)),
                      "d0_m": m.cell.d0_m, "kS_N_per_m": m.cell.kS_Npm} for n, m in models.items()},
        "curves": {n: m.curve.as_dict() for n, m in models.items()},
        "constraints": {**asdict(job.constraints), "u_max_m_per_s": job.u_max,
                        "min_section_s_effective": min_section_s(job, models)},
        "inputs": {"pair": list(job.pair), "height_m": job.height_m, "viscosity_Pa_s": job.viscosity_pas,
                   "objective": job.objective, "distance_m": job.distance_m, "time_s": job.time_s,
                   "method": job.method, "quick": job.quick, "periods": job.periods},
        "notes": notes,
    }
    res["files"] = write_files(job, models, res, best_c, paper, out)
    res["wall_s"] = time.perf_counter() - t0
    from softprop.io.summary import write_summary

    write_summary(out / "design.json", res)  # strict JSON (inf/NaN as null), written atomically
    return res


def run_toml(job: DesignJob, models: dict, cand: Candidate) -> str:
    """The best waveform as a ``softprop run rbc_stokes --config`` file for the first cell of the pair."""
    from softprop.config import toml_value as tv

    name = job.pair[0]
    vals = sim_values(job, models, cand, name)
    d = cand.as_dict()
    lines = [f"# softprop design: the best waveform for {job.pair[0]} vs {job.pair[1]}, as the RBC run of "
             f"{name} (simulation units of the lattice RBC)",
             f"# SI: velocities {[round(v * 1e3, 6) for v in d['velocities_m_per_s']]} mm/s, sections "
             f"{[round(s * 1e3, 6) for s in d['section_s']]} ms, period {d['period_s'] * 1e3:.6g} ms",
             "# softprop run rbc_stokes --config best_waveform.toml", "model = \"rbc_stokes\""]
    for k, v in vals.items():
        lines.append(f"{k} = {tv(v)}")
    return "\n".join(lines) + "\n"


def sort_toml(job: DesignJob, cand: Candidate) -> str:
    """The best waveform as a ``softprop sort --config`` file (the planner's SI inputs)."""
    from softprop.config import toml_value as tv

    lines = ["# softprop design: the best waveform as a sorting study (softprop sort --config sort.toml)", "[sort]",
             f"cells = {tv([_spec(c) for c in job.cells if c.name in job.pair])}",
             f"height = \"{job.height_m * 1e6:.9g} um\"", f"viscosity = \"{job.viscosity_pas:.9g} Pa*s\"",
             f"u1 = \"{cand.u_s * 1e3:.9g} mm/s\"", f"T1 = \"{cand.T_s * 1e3:.9g} ms\"",
             f"levels = {tv(list(cand.levels))}", f"durations = {tv(list(cand.durations))}",
             f"time = \"{job.time_s if job.time_s is not None else 250.0:.9g} s\"",
             f"distance = \"{job.distance_m * 1e6:.9g} um\""]
    return "\n".join(lines) + "\n"


def _spec(c: CellType) -> str:
    s = f"{c.name}:d0={c.d0_m * 1e6:.9g}um,kS={c.kS_Npm * 1e6:.9g}uN/m"
    return s + (f",kB={c.kB_J:.9g}J" if c.kB_J is not None else "")


def write_files(job: DesignJob, models: dict, res: dict, best: Candidate, paper: Candidate, out: Path) -> dict:
    """best_waveform.toml, sort.toml, waveform.png, pareto.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    from softprop.io.atomic import savefig, write_text

    write_text(out / "best_waveform.toml", run_toml(job, models, best))
    files["run_toml"] = str(out / "best_waveform.toml")
    write_text(out / "sort.toml", sort_toml(job, best))
    files["sort_toml"] = str(out / "sort.toml")
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for cand, label in ((best, "best"), (paper, "paper")):
        t = np.concatenate([[0.0], np.cumsum(np.asarray(cand.durations) * cand.T_s)])
        u = np.asarray(cand.levels) * cand.u_s
        ax.step(t * 1e3, np.append(u, u[-1]) * 1e3, where="post", label=label)
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("centre-line velocity [mm/s]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    savefig(fig, out / "waveform.png", dpi=120)
    plt.close(fig)
    files["waveform_png"] = str(out / "waveform.png")
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    p = res["pareto"]
    ax.plot([r["wall_shear_Pa"] for r in p], [r["rate_m_per_s"] * 1e6 for r in p], "-o", ms=3,
            label="theory optimum (two levels)")
    for t in res["trials"]:
        ax.plot(t["verified"]["wall_shear_Pa"], t["verified"]["rate_m_per_s"] * 1e6,
                "s" if t["role"] == "paper" else "^", label=f"verified: {t['role']} #{t['number']}")
    if job.constraints.max_wall_shear_Pa is not None:
        ax.axvline(job.constraints.max_wall_shear_Pa, color="0.5", ls="--", lw=0.8, label="wall-shear cap")
    ax.set_xlabel("wall shear stress [Pa]")
    ax.set_ylabel(f"separation rate {job.pair[0]}-{job.pair[1]} [um/s]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    fig.tight_layout()
    savefig(fig, out / "pareto.png", dpi=120)
    plt.close(fig)
    files["pareto_png"] = str(out / "pareto.png")
    return files


def format_report(res: dict) -> str:
    """Plain-text summary of a design (the CLI prints it; --json gives the dict)."""
    b, p = res["best"], res["paper"]

    def um(x):
        return f"{x * 1e6:.4g}"

    lines = [f"best waveform ({b['role']}): velocities {[round(v * 1e3, 4) for v in b['velocities_m_per_s']]} mm/s "
             f"for {[round(s * 1e3, 4) for s in b['section_s']]} ms (period {b['period_s'] * 1e3:.4g} ms, wall shear "
             f"{b['wall_shear_Pa']:.3g} Pa, stroke {b['stroke_m'] * 1e3:.3g} mm)",
             f"  separation rate: verified {um(res['verified']['rate_m_per_s'])} +- "
             f"{um(res['verified']['rate_error_m_per_s'])} um/s; predicted {um(res['predicted']['rate_m_per_s'])} "
             f"(shape lag), {um(res['predicted']['quasi_static']['rate_m_per_s'])} (quasi-static)",
             f"paper's waveform (same constraints): u1 = {p['waveform']['u_s_m_per_s'] * 1e3:.4g} mm/s, A = "
             f"{p['waveform']['durations'][1]:g}, T1 = {p['waveform']['T_s_s'] * 1e3:.4g} ms: verified "
             f"{um(p['verified']['rate_m_per_s'])} um/s, predicted {um(p['predicted']['rate_m_per_s'])} (shape lag), "
             f"{um(p['predicted']['quasi_static']['rate_m_per_s'])} (quasi-static)",
             f"ratio best / paper: verified {res['ratio_verified']:.3g}, predicted {res['ratio_predicted']:.3g}",
             "shape lag tau/t_R (fitted on the paper's runs): "
             + ", ".join(f"{n} {v:.3g}" for n, v in res["shape_lag_tau_over_tR"].items()),
             f"files: {', '.join(res['files'].values())}"]
    lines += [f"note: {n}" for n in res["notes"]]
    return "\n".join(lines)
