r"""Quasi-static waveform theory: the step per period of any zero-mean waveform from steady runs.

When every section of a waveform is long against the relaxation time t_R, a particle spends almost all of
each section at its steady shape and speed :math:`v = \tilde u\, g(|C|)`, where :math:`g(C) = v/\tilde u` is the
velocity ratio of the *steady* particle at capillary number C (mirror symmetry of the flow makes g depend on |C|
only). The step per period is then

.. math:: \Delta x = \int_0^T \tilde u(t)\, g(|C(t)|)\, dt
          = \sum_i u_i T_i\, g(|C_i|) \quad\text{(piecewise-constant waveforms)},

and because the waveform has zero mean, :math:`\sum_i u_i T_i = 0`, only the C-dependence of g matters: a rigid
particle (g constant) does not progress. This module measures g(C) per particle type from steady-flow runs
(:func:`steady_row`, cached sweep points), interpolates it (:class:`GCurve`), predicts the step of any waveform
(:func:`quasistatic_step`) and compares the prediction with direct time-dependent runs (:func:`theory_check`).

The prediction ignores the switch transients (the particle needs a few t_R, an RBC tens of t_R, to change
shape); their relative error falls as t_R/T, which :func:`theory_check` tabulates (docs/design.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from softprop.analysis.observables import capillary_number, velocity_for_capillary
from softprop.errors import ParameterError, did_you_mean

#: models with a steady-flow run (the Stokesian ones: the particle in the unbounded flow u~ (1 - y^2/w^2))
MODELS = ("minimal", "capsule", "rbc_stokes")

#: default length of a steady run in t_R: long enough for the slowest shape mode of each particle (the RBC's
#: bending-dominated modes relax over tens of t_R)
STEADY_DURATION_TR = {"minimal": 30.0, "capsule": 200.0, "rbc_stokes": 150.0}


def _config(model: str, values: dict):
    from softprop.config import RunConfig

    if model not in MODELS:
        raise ParameterError("model", f"must be one of {', '.join(MODELS)} (a steady Stokesian run), got {model!r}"
                             + did_you_mean(model, MODELS))
    return RunConfig.from_flat(model, values)


def scales(model: str, values: dict) -> dict:
    """d0, r0, t_R and w of ``model`` with ``values`` (simulation units): what C and T/t_R are made of."""
    cfg = _config(model, values)
    p = cfg.particle.make_particle()
    return {"d0": p.d0, "r0": p.r0, "t_R": p.relaxation_time(cfg.fluid.eta), "w": cfg.flow.w}


def steady_row(model: str, values: dict, C: float, duration_tR: float | None = None) -> dict:
    """One steady-flow run of ``model`` at capillary number ``C``: g = v/u~ at its end.

    The particle starts at its reference shape on the centre line; the flow amplitude u~ = u(C) is switched on at
    t = 0 and held for ``duration_tR`` t_R. C = 0 is the rigid limit: the velocity ratio of the reference shape
    (no run).

    Returns
    -------
    dict
        ``C``, ``u``, ``g`` (v/u~ of the bead-averaged velocity at the end), ``settle`` (|change of the mean
        velocity ratio between the last two tenths of the run|, an estimate of how far g still is from steady),
        ``dy_over_d0``, ``t_R``, ``d0``, ``wall_s``.
    """
    import time

    from softprop.engines.stokes import StokesianEngine
    from softprop.core.loop import run as drive
    from softprop.core.state import DriverOptions
    from softprop.flows.waveforms import Steady
    from softprop.hydro.mobility import Mobility
    from softprop.hydro.stokesian import StokesianSystem

    if not (C >= 0 and math.isfinite(C)):
        raise ParameterError("C", f"must be in [0, inf), got {C!r}")
    cfg = _config(model, values)
    duration_tR = STEADY_DURATION_TR[model] if duration_tR is None else float(duration_tR)
    if not duration_tR > 0:
        raise ParameterError("duration_tR", f"must be in (0, inf), got {duration_tR!r}")
    p = cfg.particle.make_particle()
    eta = cfg.fluid.eta
    t_R = p.relaxation_time(eta)
    w = cfg.flow.w
    t0 = time.perf_counter()
    # the rigid limit needs a finite amplitude only to form the ratio v/u (the flow is linear in u)
    u = velocity_for_capillary(C, p.r0, t_R, w) if C > 0 else 1.0
    system = StokesianSystem(p, cfg.flow.make_profile(), Steady(u, duration_tR * t_R),
                             Mobility(cfg.numerics.mobility, eta, p.radius))
    x0 = p.instance()
    if C == 0:
        g = float(system.velocity(x0, u).mean(axis=1)[0] / u)
        return {"C": 0.0, "u": 0.0, "g": g, "settle": 0.0, "dy_over_d0": float(np.ptp(x0[1]) / p.d0),
                "t_R": t_R, "d0": p.d0, "wall_s": time.perf_counter() - t0}
    n = cfg.numerics
    opts = DriverOptions(integrator=n.integrator, dt=n.dt, rtol=n.rtol, samples_per_period=200, snapshot_every=200,
                         max_steps=n.max_steps)
    st = drive(StokesianEngine.from_options(system, opts), system.waveform, 1, opts)
    g = float(system.velocity(st.x, u).mean(axis=1)[0] / u)
    t = np.asarray(st.sample_t)
    xc = np.asarray(st.sample_c)[:, 0]
    T = duration_tR * t_R

    def mean_v(a, b):
        ia, ib = np.searchsorted(t, a), np.searchsorted(t, b)
        return (xc[ib] - xc[ia]) / (t[ib] - t[ia])

    settle = abs(mean_v(0.9 * T, t[-1]) - mean_v(0.8 * T, 0.9 * T)) / u
    return {"C": float(C), "u": float(u), "g": g, "settle": float(settle),
            "dy_over_d0": float(np.ptp(st.x[1]) / p.d0), "t_R": t_R, "d0": p.d0,
            "wall_s": time.perf_counter() - t0}


def _resolve_steady(model: str, values: dict, C: float, duration_tR: float | None = None) -> dict:
    cfg = _config(model, values)
    d = STEADY_DURATION_TR[model] if duration_tR is None else float(duration_tR)
    keep = {k: v for k, v in cfg.flat().items() if k not in ("u1", "u2", "A", "T1", "T2", "waveform", "tau_s",
                                                              "levels", "durations", "table_t", "table_u",
                                                              "allow_net_flow", "periods", "fast_forward",
                                                              "samples_per_period", "snapshot_every")}
    return {"kind": "steady", "model": model, "C": float(C), "duration_tR": d, **keep}


steady_row.resolve = _resolve_steady


def steady_point(model: str, values: dict, C: float, duration_tR: float | None = None, group: str = "g"):
    """The sweep Point of :func:`steady_row` (keyed by the particle, fluid, channel and numerics, not the
    waveform: one curve serves every waveform)."""
    from softprop.core.sweep import Point

    kw = {"model": model, "values": dict(values), "C": float(C), "duration_tR": duration_tR}
    return Point("softprop.apps.quasistatic:steady_row", kw, resolved=_resolve_steady(**kw), group=group,
                 label=f"{model} steady C={C:.4g}")


@dataclass(frozen=True)
class GCurve:
    """g(C) = v/u~ of the steady particle against the capillary number, from steady runs.

    ``C`` increases from 0 (the rigid limit); :meth:`__call__` interpolates monotone-cubically (PCHIP) in C
    and refuses C beyond the last sample; :meth:`error` is |PCHIP - linear| plus the runs' settle estimate, a
    bound on how wrong an interpolated g may be.
    """

    model: str
    C: tuple[float, ...]
    g: tuple[float, ...]
    settle: tuple[float, ...]

    def __post_init__(self):
        from scipy.interpolate import PchipInterpolator

        C = np.asarray(self.C)
        if C.size < 2 or C[0] != 0 or np.any(np.diff(C) <= 0):
            raise ParameterError("C", "a g(C) curve needs increasing samples starting at C = 0")
        # built once: the design search evaluates the curve ~1e5 times
        object.__setattr__(self, "_pchip", PchipInterpolator(C, np.asarray(self.g)))

    def _check(self, C) -> np.ndarray:
        C = np.abs(np.asarray(C, float))
        if np.any(C > self.C[-1] * (1 + 1e-9)):
            raise ParameterError("C", f"{float(C.max()):.4g} is beyond the g(C) samples (C <= {self.C[-1]:.4g}); "
                                      "compute the curve to a larger C")
        return C

    def __call__(self, C) -> np.ndarray:
        return self._pchip(self._check(C))

    def error(self, C) -> np.ndarray:
        C = self._check(C)
        lin = np.interp(C, self.C, self.g)
        return np.abs(self(C) - lin) + np.interp(C, self.C, self.settle)

    def as_dict(self) -> dict:
        return {"model": self.model, "C": list(self.C), "g": list(self.g), "settle": list(self.settle)}


def default_samples(C_max: float, n: int = 9) -> list[float]:
    """C values for a curve up to ``C_max``: 0, then denser towards small C (g - g(0) is steepest there; the
    minimal model's grows as C^(2/3))."""
    if not (C_max > 0 and math.isfinite(C_max)):
        raise ParameterError("C", f"the largest capillary number must be in (0, inf), got {C_max!r}")
    s = np.linspace(0.0, 1.0, n)
    return [float(C_max * x**1.5) for x in s]


def g_curve(model: str, values: dict, Cs, duration_tR: float | None = None, cache_dir=None, client=None,
            workers: int | None = None, results: list | None = None) -> GCurve:
    """g(C) of ``model`` (with ``values``) at the capillary numbers ``Cs`` (0 is added), through the sweep cache.

    ``results`` (rows of :func:`steady_row` in the order of the sorted Cs with 0 first) skips the runs.
    """
    Cs = sorted({0.0, *(float(c) for c in Cs)})
    if results is None:
        from softprop.core.sweep import run_points

        sw = run_points([steady_point(model, values, C, duration_tR) for C in Cs], cache_dir=cache_dir,
                        client=client, workers=workers)
        if sw.failed:
            raise ParameterError("C", f"a steady run failed: {sw.failed[0].get('error')}")
        results = sw.results()
    return GCurve(model, tuple(Cs), tuple(float(r["g"]) for r in results),
                  tuple(float(r["settle"]) for r in results))


def quasistatic_step(waveform, capillary, g, n: int = 2001) -> float:
    r"""The quasi-static step per period :math:`\int_0^T \tilde u\, g(C(\tilde u))\,dt` (simulation units).

    Parameters
    ----------
    waveform : softprop.flows.waveforms.Waveform
    capillary : callable(u) -> C
        The capillary number of a centre-line velocity (the particle's r0, t_R and the channel's w).
    g : callable(C) -> v/u~
        The steady velocity ratio (a :class:`GCurve`, or a closed form).
    n : int
        Simpson points on a section on which the amplitude varies.
    """
    def f(u):
        return u * np.asarray(g(np.array([capillary(ui) for ui in u])), float)

    return waveform.integrate(f, n)


def relative_step(levels, durations, C_ref: float, g) -> float:
    r""":math:`q = \Delta x / (u_1 T_1) = \sum_i \ell_i \tau_i\, g(C_\mathrm{ref} |\ell_i|)` of a piecewise-constant
    waveform given relative to the scales u1, T1 (``C_ref`` is the capillary number of u1)."""
    lv = np.asarray(levels, float)
    du = np.asarray(durations, float)
    return float(np.sum(lv * du * np.asarray(g(C_ref * np.abs(lv)), float)))


def lagged_step(velocities, times, ratios, tau: float) -> float:
    r"""Step per period with a first-order shape lag: the quasi-static theory plus its leading transient.

    In Stokes flow a particle of fixed shape moves at :math:`v = \tilde u\,\gamma(\text{shape})`; its shape, hence
    the ratio :math:`r = \gamma`, is continuous across a switch and relaxes towards the new steady value
    :math:`g_i` of section i. With a single relaxation time :math:`\tau`,
    :math:`r(t) = g_i + (r_i - g_i) e^{-(t - t_i)/\tau}` in section i, the periodic start values :math:`r_i` follow
    from :math:`r_{i+1} = g_i + (r_i - g_i) e^{-T_i/\tau}`, and the step is

    .. math:: \Delta x = \sum_i u_i \left[g_i T_i + (r_i - g_i)\,\tau\,(1 - e^{-T_i/\tau})\right],

    which is the quasi-static step for :math:`\tau \to 0`. For the rectangular pulse with T >> tau the relative
    correction is :math:`-\tau (1 + 1/A) / T_1`: the error of the theory falls as 1/T (docs/design.md).

    Parameters
    ----------
    velocities, times : sequence of float, shape (K,)
        Section velocities u_i and lengths T_i (any consistent units).
    ratios : sequence of float, shape (K,)
        Steady ratios g_i = g(|C_i|).
    tau : float
        Shape relaxation time (units of ``times``), >= 0.
    """
    u = np.asarray(velocities, float)
    T = np.asarray(times, float)
    g = np.asarray(ratios, float)
    if tau <= 0:
        return float(np.sum(u * T * g))
    e = np.exp(-T / tau)
    # r_0 of the periodic state: r_0 = G + E r_0 over one period (a contraction, E = prod e < 1)
    K = len(u)
    a, b = 1.0, 0.0  # r_i = a r_0 + b
    for i in range(K):
        a, b = a * e[i], g[i] * (1 - e[i]) + b * e[i]
    r = np.empty(K)
    r[0] = b / (1 - a)
    for i in range(K - 1):
        r[i + 1] = g[i] + (r[i] - g[i]) * e[i]
    return float(np.sum(u * (g * T + (r - g) * tau * (1 - e))))


def fit_lag(velocities, times, ratios, dx_direct: float, tau_max: float) -> float:
    """The relaxation time tau of :func:`lagged_step` that reproduces a direct run's step (NaN if none in
    [0, tau_max] does)."""
    from scipy.optimize import brentq

    def f(tau):
        return lagged_step(velocities, times, ratios, tau) - dx_direct

    lo, hi = f(0.0), f(tau_max)
    if lo == 0:
        return 0.0
    if np.sign(lo) == np.sign(hi):
        return math.nan
    return float(brentq(f, 0.0, tau_max, xtol=1e-12 * tau_max, rtol=1e-12))


# ---------------------------------------------------------------------------------------------------------------
# the theory against direct runs


def quick_preset(model: str) -> dict:
    """The quick sweep preset of ``model`` (mesh and numerics; :mod:`softprop.core.points`)."""
    from softprop.core.points import RBC_STOKES_PRESETS, model_presets

    if model == "rbc_stokes":
        return dict(RBC_STOKES_PRESETS["quick"])
    _config(model, {})
    return dict(model_presets()["quick"][model])


def _direct_point(model: str, values: dict, group: str):
    if model == "rbc_stokes":
        from softprop.core.points import rbc_stokes_point

        return rbc_stokes_point(values, group, f"rbc_stokes T1={values['T1']:.4g}")
    from softprop.core.points import model_point

    return model_point(model, values, "quick", group, f"{model} T1={values['T1']:.4g}")


def theory_check(model: str, values: dict, T1_over_tR=(10.0, 30.0, 100.0), duration_tR: float | None = None,
                 cache_dir=None, client=None, workers: int | None = None) -> dict:
    """The quasi-static prediction of ``model``'s step per period against direct runs at several T1/t_R.

    The waveform, u1 (hence C1) and the particle are those of ``values`` (``softprop run MODEL`` keys on the
    model's defaults); T1 is set to each T1/t_R in turn. g is measured by steady runs at exactly the waveform's
    capillary numbers (no interpolation), so the difference is the transient correction alone.

    Returns
    -------
    dict
        ``g`` (C -> g), ``predicted_dx_over_d0`` and, per T1/t_R, the direct last-period step, the relative error
        of the prediction (``rel_error``) and (direct - predicted) T1/t_R / predicted, which tends to a constant
        when the correction is a fixed lag per switch (``lag_tR``).
    """
    from softprop.core.sweep import run_points

    # the direct runs and the steady ones share the particle and numerics of the model's quick sweep preset; no
    # fast-forward, whose error budget would mix with the transient being measured
    given = dict(values)  # the keys the user set (a refusal names one of them)
    values = {**quick_preset(model), **values, "fast_forward": 0.0}
    cfg = _config(model, values)
    sc = scales(model, values)
    wf = cfg.flow.make_waveform()
    secs = wf.sections()
    if any(s.amplitude is None for s in secs):
        raise ParameterError("waveform", "theory_check compares piecewise-constant waveforms (rectangular, "
                                         "piecewise)")

    def cap(u):
        return capillary_number(abs(u), sc["r0"], sc["t_R"], sc["w"])

    Cs = sorted({round(cap(s.amplitude), 14) for s in secs})
    # every direct run's derived quantities (steps, time scales, groups) are checked before any run: a T1/t_R that
    # no run can take is one line naming it, not a "direct run failed" row after the steady runs
    from softprop.errors import checked, extreme_key
    from softprop.core.simulate import prepare

    for r in T1_over_tR:
        x = checked("T1_over_tR", r, "T1/t_R", sign=False)
        key = extreme_key({**given, "T1_over_tR": x})  # the user's input farthest from its scale
        try:
            prepare(_config(model, {**values, "T1": checked(key, lambda: x * sc["t_R"], "T1 = T1/t_R x t_R")}))
        except ParameterError as e:
            if e.name in given:  # the user's key, named by its own check
                raise
            shown = r if key == "T1_over_tR" else given[key]
            raise ParameterError(key, f"{shown!r} gives a direct run (T1/t_R = {r:g}) that is refused ({e})") \
                from None
    steady = run_points([steady_point(model, values, C, duration_tR, group="theory") for C in [0.0, *Cs]],
                        cache_dir=cache_dir, client=client, workers=workers)
    if steady.failed:
        raise ParameterError("C", f"a steady run failed: {steady.failed[0].get('error')}")
    rows = steady.results()
    gmap = {0.0: rows[0]["g"], **{C: r["g"] for C, r in zip(Cs, rows[1:])}}

    def g(C):
        C = np.atleast_1d(C)
        return np.array([gmap[min(gmap, key=lambda k: abs(k - c))] for c in C])

    # q = dx / (u1 T1) does not depend on T1 in the quasi-static limit
    q = quasistatic_step(wf, cap, g) / (cfg.flow.u1 * cfg.flow.T1)
    direct_values = [{**values, "T1": float(r * sc["t_R"])} for r in T1_over_tR]
    direct = run_points([_direct_point(model, v, "theory") for v in direct_values], cache_dir=cache_dir,
                        client=client, workers=workers)
    u_i = [s_.amplitude for s_ in secs]
    g_i = [gmap[min(gmap, key=lambda k: abs(k - cap(a)))] for a in u_i]

    def times(T1):
        return [(s_.t1 - s_.t0) * T1 / cfg.flow.T1 for s_ in secs]

    recs = direct.results()
    # the lag model's tau, fitted on the longest run, predicts the others
    i_fit = int(np.argmax(T1_over_tR))
    tau_tR = math.nan
    if recs[i_fit] is not None:
        T1f = direct_values[i_fit]["T1"]
        tau = fit_lag(u_i, times(T1f), g_i, float(recs[i_fit]["dx"][-1]), 50.0 * T1f)
        tau_tR = tau / sc["t_R"]
    out_rows = []
    for r, v, rec in zip(T1_over_tR, direct_values, recs):
        pred = q * cfg.flow.u1 * v["T1"] / sc["d0"]
        if rec is None:
            out_rows.append({"T1_over_tR": r, "predicted_dx_over_d0": pred, "direct_dx_over_d0": None})
            continue
        d = float(rec["dx_over_d0"])
        steps = [x / sc["d0"] for x in rec["dx"]]
        out_rows.append({"T1_over_tR": float(r), "T_over_tR": float(r * wf.period / cfg.flow.T1),
                         "predicted_dx_over_d0": pred, "direct_dx_over_d0": d,
                         "direct_dx_over_d0_per_period": steps,
                         "rel_error": (pred - d) / d if d != 0 else math.inf,
                         "lag_tR": (pred - d) / pred * r if pred != 0 else math.nan,
                         "periodicity": abs(steps[-1] - steps[-2]) / abs(steps[-1]) if len(steps) > 1 else None,
                         "lagged_dx_over_d0": (lagged_step(u_i, times(v["T1"]), g_i, tau_tR * sc["t_R"]) / sc["d0"]
                                               if math.isfinite(tau_tR) else None),
                         "wall_s": rec.get("wall_s")})
    return {"model": model, "waveform": cfg.flow.waveform, "C": Cs, "g": {f"{C:.6g}": gmap[C] for C in [0.0, *Cs]},
            "q_predicted": q, "d0": sc["d0"], "t_R": sc["t_R"], "rows": out_rows, "lag_tau_over_tR": tau_tR,
            "lag_fitted_at_T1_over_tR": float(T1_over_tR[i_fit]),
            "steady_settle": [r["settle"] for r in rows]}
