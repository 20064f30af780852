"""Fig. 2: shape-dependent entrainment of a capsule in *steady* Poiseuille flow.

(a) lateral extension Delta y(t) after a sudden onset of the flow at C' = 0.98 and C'' = 0.49;
(b) snapshots of the stationary shapes; (c) plateau Delta y / d0 and v/u~ against C.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from softprop.analysis.observables import velocity_for_capillary
from softprop.config import RunConfig
from softprop.apps.experiments.common import check, draw_outline, legend_outside, run_figure, save, subplots
from softprop.flows.waveforms import Steady
from softprop.hydro.mobility import Mobility
from softprop.engines.stokes import StokesianEngine
from softprop.core.loop import run as drive
from softprop.core.state import DriverOptions
from softprop.hydro.stokesian import StokesianSystem
from softprop.core.points import model_presets

#: figure-level parameters of [fig2] (kind per key; see softprop.apps.reproduce.check_figure_params)
PARAMS = {"C": "float_list"}

CAPTION = ("Shape-dependent entrainment of capsules in stationary Poiseuille flow. a) Delta y(t) after the onset "
           "of the flow at t = 0 for C' = 0.98 and C'' = 0.49. b) Stationary shapes. c) Plateau Delta y and "
           "v/u~ against C: increasing Delta y gives decreasing v/u~.")


#: duration of each start-up run: on the paper's 642-node mesh Delta y settles (to 0.01 d0) after ~20 t_R, not ~t_R
#: (docs/membranes.md "Fig. 2 on the paper's mesh"), so 60 t_R leaves a plateau over the last quarter
DURATION_TR = 60.0
#: a run is stationary when Delta y changes by less than this over its last quarter (units of d0); the settling time
#: is the first time after which Delta y stays this close to its final value
PLATEAU_TOL = 0.01


def _startup_options(preset: str) -> dict:
    """Mesh and tolerance of Fig. 2: the paper's 642-node capsule in both presets (a dopri5 start-up run costs a few
    seconds; the quick Stokesian preset's 162-node mesh gives Delta y'' < d0, a mesh artefact); the preset sets rtol."""
    pre = model_presets()[preset]["capsule"]
    return {"rtol": pre.get("rtol", 1e-6)}


def settling_time(t: np.ndarray, y: np.ndarray, tol: float = PLATEAU_TOL) -> float:
    """First time after which ``y`` stays within ``tol`` of its final value (same units as ``t``); ``t[0]`` if it
    always does. ``t``, ``y``: (n,) samples of one run."""
    off = np.flatnonzero(np.abs(np.asarray(y) - y[-1]) > tol)
    return float(t[off[-1] + 1]) if off.size else float(t[0])


def startup(C: float, preset: str = "quick", duration_tR: float = DURATION_TR) -> dict:
    pre = _startup_options(preset)
    cfg = RunConfig.from_flat("capsule", pre)
    p = cfg.particle.make_particle()
    eta = cfg.fluid.eta
    t_R = p.relaxation_time(eta)
    w = cfg.flow.w
    u = velocity_for_capillary(C, p.r0, t_R, w)
    system = StokesianSystem(p, cfg.flow.make_profile(), Steady(u, duration_tR * t_R), Mobility("rpy", eta, p.radius))
    opts = DriverOptions(integrator="dopri5", rtol=pre["rtol"], samples_per_period=240, snapshot_every=240)
    st = drive(StokesianEngine.from_options(system, opts), system.waveform, 1, opts)
    v = system.velocity(st.x, u).mean(axis=1)[0]
    t = np.asarray(st.sample_t) / t_R
    dy = np.asarray(st.sample_dy) / p.d0
    drift = float(abs(dy[-1] - dy[int(0.75 * len(dy))]))
    return {"C": C, "u": u, "t_R": t_R, "d0": p.d0, "nodes": p.n_beads, "t_over_tR": t.tolist(),
            "dy_over_d0": dy.tolist(), "plateau_dy_over_d0": float(dy[-1]), "drift_last_quarter": drift,
            "stationary": drift < PLATEAU_TOL, "settling_tR": settling_time(t, dy),
            "v_over_u": float(v / u), "final_shape": st.x.tolist(), "faces": p.faces.tolist()}


def _resolve_startup(C: float, preset: str = "quick", duration_tR: float = DURATION_TR) -> dict:
    pre = _startup_options(preset)
    cfg = RunConfig.from_flat("capsule", pre)
    return {"C": C, "duration_tR": duration_tR, "flow": "steady", "integrator": "dopri5",
            "particle": cfg.particle.as_dict(), "fluid": cfg.fluid.as_dict(),
            "w": cfg.flow.w, "rtol": pre["rtol"], "samples": 240}


startup.resolve = _resolve_startup


def _Cs(params: dict) -> list:
    return [float(c) for c in (params.get("C") or [0.1, 0.25, 0.49, 0.75, 0.98, 1.25])]


def points(params: dict) -> list:
    from softprop.core.sweep import Point

    preset = "quick" if params.get("quick", True) else "full"
    return [Point("softprop.apps.experiments.fig2:startup", {"C": C, "preset": preset},
                  resolved=_resolve_startup(C, preset), label=f"capsule start-up C={C:g}", group="fig2")
            for C in _Cs(params)]


def assemble(params: dict, results: list) -> dict:
    preset = "quick" if params.get("quick", True) else "full"
    Cs = _Cs(params)
    curves = {f"{C:g}": r for C, r in zip(Cs, results) if r is not None}
    return {"figure": "fig2", "preset": preset, "caption": CAPTION, "C": Cs, "runs": curves,
            "C_prime": 0.98, "C_double_prime": 0.49}


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    runs = res["runs"]
    out = []
    if "0.98" in runs and "0.49" in runs:
        a, b = runs["0.49"], runs["0.98"]
        out.append(check("Delta y' > Delta y'' > d0 (capsule widens with C, bullet shape)",
                         f"Delta y/d0 = {b['plateau_dy_over_d0']:.4g} (C' = 0.98), {a['plateau_dy_over_d0']:.4g} "
                         f"(C'' = 0.49), {b['nodes']} nodes", b["plateau_dy_over_d0"] > a["plateau_dy_over_d0"] > 1.0))
        # 'a time of the order of t_R': settled (to PLATEAU_TOL) within 3 t_R, and a plateau over the run's last quarter
        ts = max(a["settling_tR"], b["settling_tR"])
        out.append(check("Delta y reaches a plateau after a time of order t_R",
                         f"settles to {PLATEAU_TOL:g} d0 after {b['settling_tR']:.1f} t_R (C'), {a['settling_tR']:.1f} "
                         f"t_R (C''); change over the last quarter of {b['t_over_tR'][-1]:.0f} t_R: "
                         f"{b['drift_last_quarter']:.1e} d0 (C'), {a['drift_last_quarter']:.1e} d0 (C'')",
                         ts <= 3.0 and a["stationary"] and b["stationary"]))
    steady = sorted((r for r in runs.values() if r["stationary"]), key=lambda r: r["plateau_dy_over_d0"])
    moving = [f"{c}" for c, r in runs.items() if not r["stationary"]]
    if len(steady) >= 2:
        v = [r["v_over_u"] for r in steady]
        # an increase below 5e-4 is the mesh's tank-treading noise (docs/membranes.md), not a trend
        out.append(check("v/u~ decreases with increasing Delta y",
                         ", ".join(f"Delta y {r['plateau_dy_over_d0']:.4f} (C {r['C']:g}): {r['v_over_u']:.4f}"
                                   for r in steady)
                         + (f"; no plateau within the run at C = {', '.join(moving)}" if moving else ""),
                         bool(np.all(np.diff(v) < 5e-4) and v[-1] < v[0])))
    return out


def plot(res: dict, out_dir) -> list[Path]:
    fig, (ax_a, ax_b, ax_c) = subplots(1, 3, figsize=(11, 3.6))
    for key, lab in (("0.98", "C' = 0.98"), ("0.49", "C'' = 0.49")):
        r = res["runs"].get(key)
        if r is None:
            continue
        ax_a.plot(r["t_over_tR"], r["dy_over_d0"], label=lab, color="tab:blue" if key == "0.98" else "tab:orange")
        draw_outline(ax_b, r["final_shape"], r["faces"], r["d0"], "section",
                     color="tab:blue" if key == "0.98" else "tab:orange", label=lab)
    ax_a.set_xlabel(r"$t / t_R$")
    ax_a.set_ylabel(r"$\Delta y / d_0$")
    legend_outside(ax_a)
    ax_b.set_aspect("equal")
    ax_b.set_xlabel(r"$(x - x_c)/d_0$")
    ax_b.set_ylabel(r"$y / d_0$")
    ax_b.set_title("stationary shapes: mid-plane section z = z_c", fontsize=8)
    runs = sorted(res["runs"].values(), key=lambda r: r["C"])
    Cs = [r["C"] for r in runs]
    ax2 = ax_c.twinx()
    ax_c.plot(Cs, [r["plateau_dy_over_d0"] for r in runs], "-", color="tab:blue")
    ax2.plot(Cs, [r["v_over_u"] for r in runs], "--", color="tab:red")
    # open markers: no plateau within the run (the value at its end)
    for r in runs:
        face = None if r["stationary"] else "none"
        ax_c.plot(r["C"], r["plateau_dy_over_d0"], "o", color="tab:blue", mfc=face)
        ax2.plot(r["C"], r["v_over_u"], "s", color="tab:red", mfc=face)
    ax_c.set_xlabel("C")
    ax_c.set_ylabel(r"plateau $\Delta y / d_0$ (open: no plateau)", color="tab:blue")
    ax2.set_ylabel(r"$v / \tilde u$", color="tab:red")
    return save(fig, out_dir, "fig2")
