"""Is the slit/lattice difference the x-z discretisation? The slit engine with second-order x and z derivatives.

    python -m benchmarks.slit_xz_check --C1 0.06 --periods 5 [--xz fd2] [--out DIR]

Runs ``softprop run rbc --set engine=slit --set preset=half --set C1=...`` with the slit solver's x and z
derivatives replaced by the staggered two-point symbol 2 sin(k/2) (``SlitStokes(xz="fd2")``, second order like the
lattice's), everything else unchanged, and prints the step per period beside the spectral run's when its folder
(``--spectral DIR``, a finished or running ``--out`` of the same point) is given.
"""
from __future__ import annotations

import argparse
import json

import numpy as np


def main(argv=None) -> dict:
    from softprop.config import resolve_rbc_lbm
    from softprop.core.execute import execute
    from softprop.core.state import DriverOptions
    from softprop.hydro.slit import SlitStokes
    from softprop.engines.common import walled_regime
    from softprop.engines.slit import make

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--C1", type=float, default=0.06)
    ap.add_argument("--periods", type=int, default=5)
    ap.add_argument("--xz", default="fd2")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    cfg = resolve_rbc_lbm({"engine": "slit", "preset": "half", "C1": a.C1, "periods": a.periods})
    eng = make(cfg)
    wf = eng.system.waveform
    sysm = eng.system
    s = sysm.solver
    sysm.solver = SlitStokes(s.Sx, s.ny, s.Sz, s.eta, s.precision, s.workers, xz=a.xz)
    sysm._field = sysm.solver.field()
    opts = DriverOptions(integrator=cfg.engine_config.integrator, dt=eng.dt, samples_per_period=cfg.samples_per_period,
                         snapshot_every=cfg.snapshot_every)
    params = {**cfg.as_dict(), "xz": a.xz}
    _, summ = execute(eng, wf, cfg.periods, opts, model="rbc", params=params,
                      regime=walled_regime(cfg, eng.particle, wf), out=a.out, extend=a.out is not None)
    steps = np.asarray(summ["dx"]) / summ["d0"]
    print(f"xz = {a.xz}, C1 = {summ['C1']:.4f}: dx/d0 per period " + ", ".join(f"{v:+.5f}" for v in steps)
          + f"; v/u {summ['v_over_u']}; wall {summ['wall_s']:.0f} s")
    return {"xz": a.xz, "C1": summ["C1"], "dx_over_d0": steps.tolist(), "v_over_u": summ["v_over_u"],
            "dy_over_d0": summ["dy_over_d0"], "wall_s": summ["wall_s"]}


if __name__ == "__main__":
    print(json.dumps(main()))
