"""Fig. 5: net step Delta x / d0 of an RBC in the walled channel against C1 at A = 4 for two confinements
chi = d0 / 2w (0.38 and 0.5). The paper finds Delta x < 0 at small C1 turning positive at larger C1, with
|Delta x| larger at chi = 0.38.

The runs are on the walled figures' engine (:func:`softprop.apps.experiments.common.walled_values`): the slit Stokes
engine by default, quick at the paper's groups on the half-resolution grid (r0 = 4.5, T1 = 87 t_R; C1 set as a
group, i.e. through kS at fixed T1/t_R), full on the paper's lattice (r0 = 9, C1 through u1 as the paper); with
``engine = "lbm"`` the lattice (quick: r0 = 4.5, T1 = 10 t_R; C1 through u1, Mach number below 0.02). Three
periods, as the paper: the settled steps of long runs are the walled study's (softprop.apps.experiments.walled).

Both step definitions are reported: the last period's (after the start-up from the rest shape) and the mean over
all periods (the paper's), each as Delta x / d0 and as the fraction of the forward stroke q = Delta x / (u1 T1):
at fixed C1, u1 scales with w^2, so the two chi differ in stroke and Delta x / d0 alone mixes the stroke with the
efficiency."""
from __future__ import annotations

import sys
from pathlib import Path

from softprop.analysis.observables import confinement, stroke_fraction, velocity_for_capillary
from softprop.apps.experiments.common import check, legend_outside, run_figure, save, walled_label, walled_values
from softprop.core.points import RBC_LBM_KEEP as KEEP, rbc_lbm_point

CAPTION = ("Propulsion step Delta x of a red blood cell in units of d0 against the forward capillary number C1 "
           "(walled channel: the slit Stokes engine unless engine = lbm; A = 4) for chi = 0.38 and chi = 0.5.")


#: C1 grid as multiples of the preset's own C1 (0.12 at chi = 0.38 for half and paper, 0.115 for the lattice's
#: quick); the factor-1 point at chi = 0.38 is Fig. 1's run and is computed once. half (the slit quick preset)
#: reaches down to C1 = 0.03, where the paper puts its negative branch
FACTORS = {"quick": [0.5, 1.0, 2.6], "half": [0.25, 0.5, 1.0, 2.5], "paper": [0.25, 0.5, 1.0, 2.0, 4.0]}


def _spec(params: dict):
    from softprop.config import RBC_LBM_GROUP_PRESETS
    from softprop.config import resolve_rbc_lbm as resolve

    base = {"A": 4.0, **walled_values(params, drop=("C1", "factors", "chi"))}
    preset = base["preset"]
    ref = resolve(base)
    w_ref = 0.5 * ref.ny
    C_ref = 2 * ref.r0 * ref.t_R * ref.u1 / w_ref**2
    # a group preset (half) is set by its groups: C1 and chi, not u1 and ny (the lattice values follow); its C1
    # targets are the factors times the paper's 0.12 to 3 digits (0.03, 0.06, ...: the walled study's cases)
    by_groups = preset in RBC_LBM_GROUP_PRESETS
    if params.get("C1"):
        targets = [(float(c), None) for c in params["C1"]]
    else:
        # another preset (e.g. chi05) takes the grid of its quick or full run
        grid = FACTORS.get(preset) or FACTORS["quick" if params.get("quick", True) else "paper"]
        targets = [(float(f"{f * C_ref:.3g}") if by_groups else f * C_ref, f) for f in params.get("factors") or grid]
    rows = []
    # chi = d0 / 2w: the preset's width (0.38 for quick, half and paper) and 0.5 (a narrower channel); a preset
    # already at 0.5 (chi05) has the one series
    widths = {f"{confinement(ref.r0, 0.5 * ref.ny):.2g}": ref.ny}
    widths.setdefault("0.5", int(round(2 * ref.r0 / 0.5)))
    for label, ny in widths.items():
        if params.get("chi") and label not in [str(c) for c in params["chi"]]:
            continue
        w = 0.5 * ny
        for C1, f in targets:
            if by_groups:
                # the factor-1 point at the preset's width is the preset itself (Fig. 1's run, one cache key)
                vals = (base if f == 1.0 else {**base, "C1": C1}) if ny == ref.ny else {
                    **base, "chi": confinement(ref.r0, w), "C1": C1}
            else:
                u1 = ref.u1 * f if (f is not None and ny == ref.ny) else velocity_for_capillary(C1, ref.r0, ref.t_R, w)
                vals = {**base, "u1": u1} if ny == ref.ny else {**base, "ny": ny, "u1": u1}
            rows.append((label, vals, C1))
    return rows


def points(params: dict) -> list:
    return [rbc_lbm_point(vals, "fig5", f"RBC chi={label} C1={C1:.3g} ({vals['engine']})")
            for label, vals, C1 in _spec(params)]


def assemble(params: dict, results: list) -> dict:
    series: dict[str, list] = {}
    for (label, _, _), r in zip(_spec(params), results):
        series.setdefault(label, [])
        if r is not None:
            T1 = r["params"]["T1"]
            series[label].append({k: r[k] for k in KEEP} | {
                "u1": r["u1"], "q": stroke_fraction(r["dx"][-1], r["u1"], T1),
                "q_mean": stroke_fraction(sum(r["dx"]) / len(r["dx"]), r["u1"], T1)})
    done = next((r for r in results if r is not None), None)
    return {"figure": "fig5", "caption": CAPTION, "series": series,
            "engine": walled_label(done) if done is not None else None}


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
    from softprop.apps.experiments.common import subplots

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
    if res.get("engine"):
        fig.suptitle(res["engine"], fontsize=9)
    legend_outside(axes[1])
    return save(fig, out_dir, "fig5")
