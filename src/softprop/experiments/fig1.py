"""Fig. 1c/d/e: x_c(t) of a red blood cell over three periods at A = 4 in the walled LBM channel, its local
minima and net step Delta x, and the shapes at the end of the forward and backward sections."""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from softprop.experiments.common import save

CAPTION = ("c) RBC position x_c(t)/d0 from a lattice-Boltzmann simulation for three asymmetric flow cycles with "
           "A = 4; d) local minima of x_c(t) with the propulsion step Delta x; shapes in the forward and backward "
           "sections.")


def run(params: dict | None = None) -> dict:
    from softprop.io.hdf5 import read_trajectory
    from softprop.lbm.run import resolve, simulate_rbc

    params = dict(params or {})
    quick = params.pop("quick", True)
    values = {"preset": "quick" if quick else "paper", **params}
    with tempfile.TemporaryDirectory() as tmp:
        s = simulate_rbc(resolve(values), out_dir=tmp)
        tr = read_trajectory(Path(tmp) / "trajectory.h5")
    T = s["params"]["T1"] * (1 + s["params"]["A"])
    T1 = s["params"]["T1"]
    snaps, st = tr["snapshots"], tr["snapshot_time"]
    last = int(s["params"]["periods"]) - 1
    i_fwd = int(np.argmin(np.abs(st - (last * T + 0.95 * T1))))
    i_bwd = int(np.argmin(np.abs(st - (last * T + 0.95 * T))))
    return {"figure": "fig1", "caption": CAPTION, "summary": s, "t_over_T": (tr["time"] / T).tolist(),
            "xc_over_d0": ((tr["centre"][:, 0] - tr["centre"][0, 0]) / s["d0"]).tolist(),
            "minima_t_over_T": (tr["minima_t"] / T).tolist(),
            "minima_over_d0": ((tr["minima_x"] - tr["centre"][0, 0]) / s["d0"]).tolist(),
            "shape_forward": snaps[i_fwd].tolist(), "shape_backward": snaps[i_bwd].tolist()}


def plot(res: dict, out_dir) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = res["summary"]
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    ax[0].plot(res["t_over_T"], res["xc_over_d0"], "k-", lw=0.8)
    ax[0].plot(res["minima_t_over_T"], res["minima_over_d0"], "o", color="tab:blue", ms=4)
    ax[0].set_xlabel("t / T")
    ax[0].set_ylabel(r"$x_c / d_0$")
    ax[0].set_title(f"C1 = {s['C1']:.3g}, chi = {s['chi']:.2f}, A = {s['params']['A']:g}", fontsize=9)
    ax[1].plot(np.concatenate([[0.0], res["minima_t_over_T"]]), np.concatenate([[0.0], res["minima_over_d0"]]),
               "o-", color="tab:blue")
    ax[1].set_xlabel("t / T")
    ax[1].set_ylabel(r"minima of $x_c / d_0$")
    ax[1].set_title(rf"$\Delta x / d_0$ = {s['dx_over_d0']:.3g} (last period)", fontsize=9)
    for key, c, lab in (("shape_forward", "tab:purple", "forward"), ("shape_backward", "tab:orange", "backward")):
        x = np.asarray(res[key])
        ax[2].plot((x[0] - x[0].mean()) / s["d0"], x[1] / s["d0"], ".", ms=2, color=c, label=lab)
    ax[2].set_aspect("equal")
    ax[2].set_xlabel(r"$(x - x_c)/d_0$")
    ax[2].set_ylabel(r"$y / d_0$")
    ax[2].legend(fontsize=8)
    return save(fig, out_dir, "fig1")
