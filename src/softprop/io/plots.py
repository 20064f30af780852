"""The per-run plot of ``softprop run --out``: x_c(t) with its local minima.

Uses matplotlib's object API (a ``Figure`` with an Agg canvas), so it neither needs a display nor changes the
backend of the caller's session (a notebook keeps its own).
"""
from __future__ import annotations

import numpy as np

from softprop.io.atomic import savefig


#: the two spellings of a run's arrays: the run state's (:meth:`RunState.to_arrays
#: <softprop.core.state.RunState.to_arrays>`) and the trajectory's (:meth:`Result.trajectory
#: <softprop.core.result.Result.trajectory>`, :func:`softprop.io.hdf5.read_trajectory`)
_LAYOUTS = ({"t": "sample_t", "c": "sample_c", "strobe": "strobe_x"},
            {"t": "time", "c": "centre", "strobe": "stroboscopic_x"})


def _centre_arrays(arr: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """(t, x_c, minima t, minima x, x_c at t = 0) from either layout."""
    for lay in _LAYOUTS:
        if lay["t"] in arr:
            t = np.asarray(arr[lay["t"]], float)
            xc = np.asarray(arr[lay["c"]], float).reshape(-1, 3)[:, 0]
            strobe = np.asarray(arr[lay["strobe"]], float)
            x_start = float(strobe[0]) if strobe.size else (float(xc[0]) if xc.size else 0.0)
            return t, xc, np.asarray(arr["minima_t"], float), np.asarray(arr["minima_x"], float), x_start
    raise KeyError("the arrays of a run: sample_t, sample_c, ... (a run state) or time, centre, ... (a trajectory)")


def centre_figure(arr: dict, summary: dict):
    """x_c(t)/d0 with the local minima marked (like paper Fig. 1c/1d) and the minima against time: a matplotlib
    ``Figure``.

    ``arr``: a run's arrays, either the run state's (``sample_t``, ``sample_c``, ``strobe_x``, ``minima_t``,
    ``minima_x``) or a trajectory (``time``, ``centre``, ``stroboscopic_x``, ``minima_t``, ``minima_x``: what
    :meth:`Result.trajectory <softprop.core.result.Result.trajectory>` returns); ``summary``: the run's summary
    (``d0``, ``period``, ``model``, ``C1``, ``dx_over_d0``).
    """
    from matplotlib.figure import Figure

    d0 = summary["d0"]
    T = summary["period"]
    t, xc, mt, mx, x_start = _centre_arrays(arr)
    fig = Figure(figsize=(6.4, 5.6))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    ax1.plot(t / T, xc / d0, lw=1.0, color="k", label=r"$x_c(t)$")
    if mt.size:
        ax1.plot(mt / T, mx / d0, "o", ms=4, color="tab:blue", label="local minima")
    ax1.set_ylabel(r"$x_c / d_0$")
    ax1.legend(loc="upper left", fontsize=8)
    A = (summary.get("params") or {}).get("A")
    flow = f", A = {A:g}" if isinstance(A, (int, float)) else ""
    ax1.set_title(f"{summary['model']}: C1 = {summary['C1']:.3g}{flow}, "
                  rf"$\Delta x/d_0$ = {summary['dx_over_d0']:.4g}", fontsize=9)
    allm = np.concatenate([[x_start], mx]) / d0
    ax2.plot(np.concatenate([[0.0], mt]) / T, allm, "o-", color="tab:blue")
    ax2.set_xlabel(r"$t / T$")
    ax2.set_ylabel(r"minima of $x_c / d_0$")
    fig.tight_layout()
    return fig


def plot_centre(arr: dict, summary: dict, path) -> None:
    """:func:`centre_figure` written atomically to ``path`` (PNG, PDF, ... by its suffix)."""
    savefig(centre_figure(arr, summary), path, dpi=120)
