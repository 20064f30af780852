"""The per-run plot of ``softprop run --out``: x_c(t) with its local minima.

Uses matplotlib's object API (a ``Figure`` with an Agg canvas), so it neither needs a display nor changes the
backend of the caller's session (a notebook keeps its own).
"""
from __future__ import annotations

import numpy as np

from softprop.io.atomic import savefig


def plot_centre(arr: dict, summary: dict, path) -> None:
    """x_c(t)/d0 with the local minima marked (like paper Fig. 1c/1d), written atomically to ``path``."""
    from matplotlib.figure import Figure

    d0 = summary["d0"]
    T = summary["period"]
    t = np.asarray(arr["sample_t"])
    xc = np.asarray(arr["sample_c"])[:, 0]
    fig = Figure(figsize=(6.4, 5.6))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t / T, xc / d0, lw=1.0, color="k")
    mt, mx = np.asarray(arr["minima_t"]), np.asarray(arr["minima_x"])
    ax1.plot(mt / T, mx / d0, "o", ms=4, color="tab:blue", label="local minima")
    ax1.set_ylabel(r"$x_c / d_0$")
    ax1.legend(loc="upper left", fontsize=8)
    ax1.set_title(f"{summary['model']}: C1 = {summary['C1']:.3g}, A = {summary['params']['A']:g}, "
                  rf"$\Delta x/d_0$ = {summary['dx_over_d0']:.4g}", fontsize=9)
    allm = np.concatenate([[arr["strobe_x"][0]], mx]) / d0
    ax2.plot(np.concatenate([[0.0], mt]) / T, allm, "o-", color="tab:blue")
    ax2.set_xlabel(r"$t / T$")
    ax2.set_ylabel(r"minima of $x_c / d_0$")
    fig.tight_layout()
    savefig(fig, path, dpi=120)
