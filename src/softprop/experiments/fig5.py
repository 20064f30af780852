"""Fig. 5: net step Delta x / d0 of an RBC (walled LBM channel) against C1 at A = 4 for two confinements
chi = d0 / 2w (0.38 and 0.5). The paper finds Delta x < 0 at small C1 turning positive at larger C1, with
|Delta x| larger at chi = 0.38. C1 is varied through u1 (Mach number stays below 0.02).

Both step definitions are reported: the last period's (after the start-up from the rest shape) and the mean over
all periods (the paper's), each as Delta x / d0 and as the fraction of the forward stroke q = Delta x / (u1 T1):
at fixed C1, u1 scales with w^2, so the two chi differ in stroke and Delta x / d0 alone mixes the stroke with the
efficiency."""
from __future__ import annotations

import sys
from pathlib import Path

from softprop.analysis.observables import stroke_fraction, velocity_for_capillary
from softprop.experiments.common import check, legend_outside, run_figure, save
from softprop.points import RBC_LBM_KEEP as KEEP, rbc_lbm_point

CAPTION = ("Propulsion step Delta x of a red blood cell in units of d0 against the forward capillary number C1 "
           "(LBM, bounded flow, A = 4) for chi = 0.38 and chi = 0.5.")


#: C1 grid as multiples of the preset's own C1 (u1 = 1.6e-3 at chi = 0.38: C1 = 0.115 quick, 0.120 paper); the
#: factor-1 point at chi = 0.38 is Fig. 1's run and is computed once
FACTORS = {"quick": [0.5, 1.0, 2.6], "paper": [0.25, 0.5, 1.0, 2.0, 4.0]}


def _spec(params: dict):
    from softprop.lbm.run import resolve

    quick = bool(params.get("quick", True))
    preset = "quick" if quick else "paper"
    base = {"preset": preset, "A": 4.0,
            **{k: v for k, v in params.items() if k not in ("quick", "cache_dir", "C1", "factors", "chi")}}
    ref = resolve(base)
    w_ref = 0.5 * ref.ny
    C_ref = 2 * ref.r0 * ref.t_R * ref.u1 / w_ref**2
    if params.get("C1"):
        targets = [(float(c), None) for c in params["C1"]]
    else:
        targets = [(f * C_ref, f) for f in params.get("factors") or FACTORS[preset]]
    rows = []
    # chi = d0 / 2w: 0.38 (the preset's width) and 0.5 (a narrower channel)
    for label, ny in (("0.38", ref.ny), ("0.5", int(round(2 * ref.r0 / 0.5)))):
        if params.get("chi") and label not in [str(c) for c in params["chi"]]:
            continue
        w = 0.5 * ny
        for C1, f in targets:
            u1 = ref.u1 * f if (f is not None and ny == ref.ny) else velocity_for_capillary(C1, ref.r0, ref.t_R, w)
            vals = {**base, "u1": u1} if ny == ref.ny else {**base, "ny": ny, "u1": u1}
            rows.append((label, vals, C1))
    return rows


def points(params: dict) -> list:
    return [rbc_lbm_point(vals, "fig5", f"RBC chi={label} C1={C1:.3g}") for label, vals, C1 in _spec(params)]


def assemble(params: dict, results: list) -> dict:
    series: dict[str, list] = {}
    for (label, _, _), r in zip(_spec(params), results):
        series.setdefault(label, [])
        if r is not None:
            T1 = r["params"]["T1"]
            series[label].append({k: r[k] for k in KEEP} | {
                "u1": r["u1"], "q": stroke_fraction(r["dx"][-1], r["u1"], T1),
                "q_mean": stroke_fraction(sum(r["dx"]) / len(r["dx"]), r["u1"], T1)})
    return {"figure": "fig5", "caption": CAPTION, "series": series}


#: the step definitions compared: (key, name)
MEASURES = (("dx_over_d0", "Delta x/d0, last period"), ("dx_over_d0_mean", "Delta x/d0, mean over the periods"),
            ("q", "q = Delta x/(u1 T1), last period"), ("q_mean", "q, mean over the periods"))


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    """The paper's two claims, each judged on the last-period step and on the mean over the periods (the sign
    claim), and on Delta x/d0 and on q (the chi claim); the verdict is the last period's Delta x/d0, the other
    measures are in the observed text."""
    out = []
    for label, pts in res["series"].items():
        if len(pts) < 2:
            continue
        obs = "; ".join(f"{name}: " + ", ".join(f"{p['C1']:.3g}: {p[key]:+.3g}" for p in pts)
                        for key, name in MEASURES[:2])
        dx = [p["dx_over_d0"] for p in pts]
        mean = [p["dx_over_d0_mean"] for p in pts]
        obs += f" (the mean {'agrees' if (mean[0] < 0 < mean[-1]) == (dx[0] < 0 < dx[-1]) else 'disagrees'})"
        out.append(check(f"chi = {label}: Delta x < 0 at small C1, > 0 at larger C1", obs, dx[0] < 0 < dx[-1]))
    a, b = res["series"].get("0.38", []), res["series"].get("0.5", [])
    if a and b:
        n = min(len(a), len(b))
        counts = {key: sum(abs(a[i][key]) > abs(b[i][key]) for i in range(n)) for key, _ in MEASURES}
        obs = "; ".join(f"{name}: {counts[key]} of {n} C1 values" for key, name in MEASURES)
        out.append(check("|Delta x| larger at chi = 0.38 than at chi = 0.5 for most C1", obs,
                         counts["dx_over_d0"] > n / 2))
    return out


def plot(res: dict, out_dir) -> list[Path]:
    from softprop.experiments.common import subplots

    fig, axes = subplots(1, 2, figsize=(10, 4))
    for ax, (last, mean, ylabel) in zip(axes, (("dx_over_d0", "dx_over_d0_mean", r"$\Delta x / d_0$"),
                                               ("q", "q_mean", r"$q = \Delta x / (u_1 T_1)$"))):
        for label, color in (("0.38", "C0"), ("0.5", "C1")):
            pts = res["series"].get(label, [])
            name = rf"$\chi$ = {pts[0]['chi']:.2f}" if pts else label
            C = [p["C1"] for p in pts]
            ax.plot(C, [p[last] for p in pts], "-o", color=color, label=f"{name}, last period")
            ax.plot(C, [p[mean] for p in pts], ":s", color=color, mfc="none", label=f"{name}, mean")
        ax.axhline(0, color="gray", lw=0.5)
        ax.set_xlabel(r"$C_1$")
        ax.set_ylabel(ylabel)
    legend_outside(axes[1])
    return save(fig, out_dir, "fig5")
