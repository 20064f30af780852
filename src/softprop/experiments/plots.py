"""Plots shared by experiments and the CLI."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_centre(arr: dict, summary: dict, path) -> None:
    """x_c(t)/d0 with the local minima marked (like paper Fig. 1c/1d)."""
    d0 = summary["d0"]
    T = summary["params"]["T1"] + summary["params"]["T2"]
    t = np.asarray(arr["sample_t"])
    xc = np.asarray(arr["sample_c"])[:, 0]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    ax1.plot(t / T, xc / d0, lw=1.0, color="k")
    mt, mx = np.asarray(arr["minima_t"]), np.asarray(arr["minima_x"])
    ax1.plot(mt / T, mx / d0, "o", ms=4, color="tab:blue", label="local minima")
    ax1.set_ylabel(r"$x_c / d_0$")
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(f"{summary['model']}: C1 = {summary['C1']:.3g}, A = {summary['params']['A']:g}, "
                  rf"$\Delta x/d_0$ = {summary['dx_over_d0']:.4g}", fontsize=9)
    allm = np.concatenate([[arr["strobe_x"][0]], mx]) / d0
    ax2.plot(np.concatenate([[0.0], mt]) / T, allm, "o-", color="tab:blue")
    ax2.set_xlabel(r"$t / T$")
    ax2.set_ylabel(r"minima of $x_c / d_0$")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
