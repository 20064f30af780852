"""Tutorial: from one run to a sorting plan, in Python (about 30 s on one core).

    python examples/tutorial.py [OUT]        # OUT: the folder for the files (default softprop-tutorial)

1. one run of the minimal model at the paper's parameters, with its files (summary.json, trajectory.h5, xc.png,
   checkpoint.npz): the Result, its units, its trajectory (positions (S, N, 3) with their times), its plot, and
   the same result read back from the folder;
2. a sorting study in SI units (the paper's healthy and sickle cells): each cell's dimensionless regime, one RBC
   run per cell at that regime, and the plan (drift, progress and separation in SI units) from those runs.

The RBC runs here use the coarsest mesh (42 nodes), three periods (the last two tell whether the step settled: the
plan's +-) and a short forward section, T1 = 10 ms (17.5 and 25 t_R), to be quick; ``softprop sort --config
examples/sort_paper_example.toml`` (or :func:`softprop.apps.sorting.plan` without ``results``) runs the planner's own
points at the paper's T1/t_R. At this short period the sickle cell leads (T1 is 25 of its shorter t_R, 17.5 of
the healthy cell's): the reverse of the paper's order (3.6 mm healthy, 1.3 mm sickle). The plan says so in its
``warning:`` lines (``p.warnings``), which this tutorial prints with the plan (docs/sorting.md). tests/unit/
test_examples.py runs this file.
"""
from __future__ import annotations

import sys
from pathlib import Path


def main(out: Path) -> dict:
    from softprop.api import load, run
    from softprop.apps.sorting import Study, format_table, plan, regimes, stokes_values

    # -- 1. one run --------------------------------------------------------------------------------------------
    r = run("minimal", {"periods": 2}, out_dir=out / "minimal")  # the same keys as `softprop run minimal --set`
    print(r)  # one line: model, engine, periods, C1, the last period's net step, steps, folder
    units = r.units["keys"]  # each summary key's unit (simulation units: L, T, ETA; "1" is dimensionless)
    print(f"d0 = {r.d0:.4g} {units['d0']}, period = {r['period']:.4g} {units['period']}, "
          f"net step per period = {r.dx} {units['dx']}")
    si = r.units["si"]  # the same in SI at the run's scale (r.units["scale"]: L = 1 um, T = 1 ms by default)
    print(f"in SI: d0 = {si['d0'][0]:.4g} {si['d0'][1]}, period = {si['period'][0]:.4g} {si['period'][1]}, "
          f"last net step = {si['dx'][0][-1]:.4g} {si['dx'][1]}")
    tr = r.trajectory()
    S, N, _ = tr["position"].shape  # bead snapshots, beads in rows (as trajectory.h5), with position_time (S,)
    print(f"{S} snapshots of {N} beads between t = {tr['position_time'][0]:g} and {tr['position_time'][-1]:g}; "
          f"{tr['time'].size} centre samples; minima at t = {tr['minima_t']}")
    r.plot(out / "minimal" / "xc_tutorial.png")  # x_c(t) with its minima (returns the matplotlib Figure)
    r.plot(out / "minimal" / "xc_tutorial_si.png", si=True)  # the same on SI axes (ms, um)
    again = load(out / "minimal")  # a finished run's folder, read back: the same summary, the trajectory from H5MD
    assert again.dx_over_d0 == r.dx_over_d0

    # -- 2. a sorting study in SI units ------------------------------------------------------------------------
    study = Study.from_inputs(cells=["healthy:d0=8um,kS=7uN/m", "sickle:d0=8um,kS=10uN/m"], height="21 um",
                              u1="4.8 mm/s", A=4, time="250 s", T1="10 ms")
    regs, T1_s = regimes(study)
    for reg in regs:
        print(f"{reg.name}: C1 = {reg.C1:.3g}, chi = {reg.chi:.3g}, T1/t_R = {reg.T1_over_tR:.3g}")
    # one RBC run per cell type at its regime (unbounded Stokesian flow, the cell's own T1/t_R); the planner turns
    # each run's net step into a drift in m/s
    results = []
    for reg in regs:
        cell = run("rbc_stokes", stokes_values(reg, "quick", {"subdivisions": 1, "periods": 3}))
        print(f"  {reg.name}: {cell}")
        results.append(cell.summary)
    p = plan(study, results=results, method="stokes")
    print(format_table(p))  # per cell: engine, mesh, periods, settled, +-, basis; the pairs signed; warning lines
    # the paper's order is healthy ahead; at T1 = 10 ms (17.5 and 25 t_R: not quasi-static) the sickle cell leads
    # in this model; at the paper's T1/t_R (87 and 124, the planner's default) the healthy cell leads
    # (docs/sorting.md, "How far to trust the answer")
    (pair,) = p.pairs
    print(f"{pair['leader']} leads here ({len(p.warnings)} warning(s) above); at the paper's T1/t_R on 162 nodes "
          "the planner (softprop sort --config examples/sort_paper_example.toml) puts healthy ahead by 0.11 mm, "
          "settled, still short of the paper's 2.3 mm (docs/sorting.md)")
    return p.as_dict()


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "softprop-tutorial"))
