"""Demo (the current main job): MM and ring at the paper's parameters, beside the MM theory.

``run(params) -> dict`` and ``plot(result, out_dir)``, like every experiment.
"""
from __future__ import annotations


from pathlib import Path

from softprop.config import RunConfig
from softprop.io.atomic import write_text
from softprop.io.summary import to_json
from softprop.core.simulate import simulate
from softprop.theory.minimal import MMParams, all_forms


def _folder(model: str, quick: bool) -> str:
    """Each mode in its own folder: a quick demo and a full one are different runs (and checkpoints)."""
    return f"{model}-quick" if quick else model


def run(params: dict | None = None, out_dir=None) -> dict:
    """Run both models.

    Parameters
    ----------
    params : dict
        ``quick`` (bool): dopri5 with fast-forward and 3 periods instead of the
        paper's explicit Euler over 10 (MM) and 5 (ring) periods.
    """
    params = dict(params or {})
    quick = bool(params.get("quick", False))
    out = Path(out_dir) if out_dir is not None else None
    res = {"quick": quick, "models": {}}
    for model in ("minimal", "ring"):
        over = dict(integrator="dopri5", rtol=1e-8, fast_forward=1e-5, periods=3) if quick else {}
        cfg = RunConfig.from_flat(model, over)
        prog = None
        if params.get("progress"):
            from softprop.progress import LazyProgress

            prog = LazyProgress(model, True)
        try:
            s = simulate(cfg, out_dir=(out / _folder(model, quick)) if out is not None else None, progress=prog)
        finally:
            if prog is not None:
                prog.close()
        res["models"][model] = s
    th = all_forms(MMParams())
    free = simulate(RunConfig.from_flat("minimal", dict(mobility="none", integrator="dopri5", rtol=1e-9, periods=3)))
    res["theory_minimal"] = th
    res["minimal_free_draining"] = {k: free[k] for k in ("dx", "dx_over_d0", "v_over_u", "dy")}
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_text(out / "demo.json", to_json(res))
    return res


def report(res: dict) -> str:
    mm, ring = res["models"]["minimal"], res["models"]["ring"]
    th = res["theory_minimal"]
    lines = [
        f"minimal model (Oseen): dx/d0 = {mm['dx_over_d0']:.5g}  (C1 = {mm['C1']:.4g}, A = 2)",
        f"  free draining sim:   dx/d0 = {res['minimal_free_draining']['dx_over_d0']:.5g}",
        f"  theory quasi-static: dx/d0 = {th['dx_over_d0_quasistatic']:.5g} (steady-state part, v_p T/d0)",
        f"  theory expansion:    dx/d0 = {th['dx_over_d0_expansion']:.5g}",
        f"  paper eq. (7):       dx/d0 = {th['dx_over_d0_printed']:.5g}  (printed closed form; see docs)",
        f"ring polymer (Oseen):  dx/d0 = {ring['dx_over_d0']:.5g}  (C1 = {ring['C1']:.4g}, A = 2)",
    ]
    return "\n".join(lines)


def demo_figure(res: dict, trajectories: dict):
    """The demo's figure: per model x_c(t)/d0 against t/T with its local minima (the dots), a matplotlib ``Figure``.

    ``trajectories`` maps ``minimal`` and ``ring`` to their trajectory arrays
    (:func:`softprop.io.hdf5.read_trajectory`).
    """
    from softprop.apps.experiments.common import subplots
    from softprop.io.plots import plain_ticks

    fig, axes = subplots(1, 2, figsize=(10, 3.8))
    for ax, model in zip(axes, ("minimal", "ring")):
        s = res["models"][model]
        tr = trajectories[model]
        T = s["period"]
        ax.plot(tr["time"] / T, tr["centre"][:, 0] / s["d0"], "k-", lw=0.8, label=r"centre $x_c(t)$")
        if len(tr["minima_t"]):
            ax.plot(tr["minima_t"] / T, tr["minima_x"] / s["d0"], "o", color="tab:blue", ms=4,
                    label=r"local minima of $x_c$ (their spacing: the net step $\Delta x$)")
        ax.set_xlabel(r"$t / T$ (periods)")
        ax.set_ylabel(r"$x_c / d_0$")
        ax.set_title(f"{MODEL_NAMES.get(model, model)}: " + r"$\Delta x / d_0$" + f" = {s['dx_over_d0']:.4g}, "
                     + r"$C_1$" + f" = {s['C1']:.3g}", fontsize=9)
        plain_ticks(ax, "both")
    # one legend for both panels, below them (inside, it covered the first maximum)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


#: the demo's models in words
MODEL_NAMES = {"minimal": "minimal model (three beads)", "ring": "ring polymer"}


def plot(res: dict, out_dir) -> None:
    from softprop.io.atomic import savefig
    from softprop.io.hdf5 import read_trajectory

    out = Path(out_dir)
    trs = {m: read_trajectory(out / _folder(m, res["quick"]) / "trajectory.h5") for m in ("minimal", "ring")}
    savefig(demo_figure(res, trs), out / "demo.png", dpi=120)
