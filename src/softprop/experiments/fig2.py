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
from softprop.experiments.common import check, draw_outline, legend_outside, run_figure, save, subplots
from softprop.flows.waveforms import Steady
from softprop.hydro.mobility import Mobility
from softprop.core.engines import StokesianEngine
from softprop.core.loop import run as drive
from softprop.core.state import DriverOptions
from softprop.hydro.stokesian import StokesianSystem
from softprop.points import model_presets

#: figure-level parameters of [fig2] (kind per key; see softprop.reproduce.check_figure_params)
PARAMS = {"C": "float_list"}

CAPTION = ("Shape-dependent entrainment of capsules in stationary Poiseuille flow. a) Delta y(t) after the onset "
           "of the flow at t = 0 for C' = 0.98 and C'' = 0.49. b) Stationary shapes. c) Plateau Delta y and "
           "v/u~ against C: increasing Delta y gives decreasing v/u~.")


def startup(C: float, preset: str = "quick", duration_tR: float = 12.0) -> dict:
    pre = {k: v for k, v in model_presets()[preset]["capsule"].items() if k in ("subdivisions", "b", "a", "rtol")}
    cfg = RunConfig.from_flat("capsule", pre)
    p = cfg.particle.make_particle()
    eta = cfg.fluid.eta
    t_R = p.relaxation_time(eta)
    w = cfg.flow.w
    u = velocity_for_capillary(C, p.r0, t_R, w)
    system = StokesianSystem(p, cfg.flow.make_profile(), Steady(u, duration_tR * t_R), Mobility("rpy", eta, p.radius))
    opts = DriverOptions(integrator="dopri5", rtol=pre.get("rtol", 1e-6), samples_per_period=240, snapshot_every=240)
    st = drive(StokesianEngine.from_options(system, opts), system.waveform, 1, opts)
    v = system.velocity(st.x, u).mean(axis=1)[0]
    return {"C": C, "u": u, "t_R": t_R, "d0": p.d0, "t_over_tR": (np.asarray(st.sample_t) / t_R).tolist(),
            "dy_over_d0": (np.asarray(st.sample_dy) / p.d0).tolist(), "plateau_dy_over_d0": st.sample_dy[-1] / p.d0,
            "v_over_u": float(v / u), "final_shape": st.x.tolist(), "faces": p.faces.tolist()}


def _resolve_startup(C: float, preset: str = "quick", duration_tR: float = 12.0) -> dict:
    pre = {k: v for k, v in model_presets()[preset]["capsule"].items() if k in ("subdivisions", "b", "a", "rtol")}
    cfg = RunConfig.from_flat("capsule", pre)
    return {"C": C, "duration_tR": duration_tR, "flow": "steady", "integrator": "dopri5",
            "particle": cfg.particle.as_dict(), "fluid": cfg.fluid.as_dict(),
            "w": cfg.flow.w, "rtol": pre.get("rtol", 1e-6), "samples": 240}


startup.resolve = _resolve_startup


def _Cs(params: dict) -> list:
    return [float(c) for c in (params.get("C") or [0.1, 0.25, 0.49, 0.75, 0.98, 1.25])]


def points(params: dict) -> list:
    from softprop.sweep import Point

    preset = "quick" if params.get("quick", True) else "full"
    return [Point("softprop.experiments.fig2:startup", {"C": C, "preset": preset},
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
                         "(C'' = 0.49)", b["plateau_dy_over_d0"] > a["plateau_dy_over_d0"] > 1.0))
        # plateau within ~t_R: the last quarter of the run changes Delta y by less than 1% of d0
        def drift(r):
            y = np.asarray(r["dy_over_d0"])
            return float(abs(y[-1] - y[int(0.75 * len(y))]))
        out.append(check("Delta y reaches a plateau after a time of order t_R",
                         f"change over the last quarter of {res['runs']['0.98']['t_over_tR'][-1]:.0f} t_R: "
                         f"{drift(b):.2e} d0 (C'), {drift(a):.2e} d0 (C'')", max(drift(a), drift(b)) < 0.01))
    Cs = sorted(runs, key=float)
    if len(Cs) >= 2:
        v = [runs[c]["v_over_u"] for c in Cs]
        # an increase below 5e-4 is the mesh's tank-treading noise (docs/membranes.md), not a trend
        out.append(check("v/u~ decreases with increasing Delta y (increasing C)",
                         ", ".join(f"C {c}: {x:.4f}" for c, x in zip(Cs, v)),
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
    Cs = [float(c) for c in res["runs"]]
    ax_c.plot(Cs, [res["runs"][c]["plateau_dy_over_d0"] for c in res["runs"]], "o-", color="tab:blue")
    ax_c.set_xlabel("C")
    ax_c.set_ylabel(r"plateau $\Delta y / d_0$", color="tab:blue")
    ax2 = ax_c.twinx()
    ax2.plot(Cs, [res["runs"][c]["v_over_u"] for c in res["runs"]], "s--", color="tab:red")
    ax2.set_ylabel(r"$v / \tilde u$", color="tab:red")
    return save(fig, out_dir, "fig2")
