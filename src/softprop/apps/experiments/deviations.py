"""Deviations from the paper found while reproducing it, per figure, with the document that has the evidence.

These are the findings of earlier investigations (each backed by tests and docs); the report prints them beside
the checks computed from the current run's data.
"""

DEVIATIONS = {
    "fig1": [
        "The run is on the slit Stokes engine (steady Stokes in the walled slit on the lattice's grid, no fluid "
        "lattice; docs/slit.md), not the paper's lattice Boltzmann: quick at the paper's groups (C1, chi, T1 = 87 "
        "t_R) on half the paper's grid (r0 = 4.5, 642 nodes), full at r0 = 9. On the stiff side it agrees with the "
        "lattice to 10-15% at equal grid; engine = \"lbm\" runs the lattice (quick: 162 nodes, T1 = 10 t_R; the "
        "paper preset, 3e6 steps of 770k nodes, is GPU-sized) (decision 41).",
    ],
    "fig2": [
        "Both presets run the paper's 642-node capsule (the 162-node quick mesh gave Delta y'' < d0, a mesh "
        "artefact). Delta y settles to 0.01 d0 after ~21-23 t_R, not within ~t_R as the paper says; the runs last "
        "60 t_R. At C = 1.25 there is no stationary shape (Delta y peaks at 1.15 d0 near 30 t_R, then the capsule "
        "folds) (docs/membranes.md).",
    ],
    "fig3": [
        "The supplement's closed form (eq. 7, v1 and v2) for the minimal model does not follow from its own force "
        "balance (sqrt(1 + 2/...) -> sqrt(3) where cos(phi) -> 0): it is 19x too large at the paper's C1 and scales "
        "as C1^(2/3) instead of C1^(5/3). The exact quasi-static solution is plotted instead "
        "(docs/theory_minimal_model.md).",
        "The capsule at the parameter list's u1 = 1.5 (C1 = 1.65 by eq. 5) is not periodic (it folds and breaks the "
        "mirror symmetry); the figures sweep the capsule at C1 <= 1, where it is (docs/membranes.md).",
        "Capillary numbers of the capsule: the Neo-Hookean law is printed with kS/2 (shear modulus kS), the Skalak "
        "law in the kS/12 form (shear modulus kS/3); both are used as printed (docs/membranes.md).",
    ],
    "fig4": [
        "The capsule runs at C1 = 0.98 (Fig. 2's C'), not at the list's u1 = 1.5, for the reason given under Fig. 3.",
    ],
    "fig5": [
        "The supplement's Meyer bending force points up the energy gradient with its own Laplace-Beltrami sign; "
        "the standard sign is used (docs/membranes.md).",
        "The verdicts use the step of the last period (the first period carries the start-up from the biconcave "
        "rest shape); the paper's mean over three periods and q = Delta x/(u1 T1) are reported beside it.",
        "The points run on the slit Stokes engine at the paper's T1 = 87 t_R (quick: r0 = 4.5; decision 41), three "
        "periods as the paper. Three periods are not a measurement (on the lattice, the walled study): at C1 = 0.12 the step wanders in sign over 16 periods with a slow shape mode, as does the "
        "A = 1 control; at C1 <= 0.06 it settles within ~5 periods (half resolution: +0.023, +0.014, +0.003 d0 at "
        "C1 = 0.06, 0.03, 0.015, and +0.0013 at 0.01: no negative branch), and stops settling between C1 = 0.06 "
        "and 0.09; at C1 = 0.03 it is +0.007 (r0 = 3.4), +0.014 (r0 = 4.5) and +0.005 (r0 = 6.75, settled over 12 "
        "periods): positive at every resolution, its size uncertain by a factor ~3 (docs/lbm-log.md \"The stiff "
        "branch\", \"Fig. 5's C1 range\"); box (7.1 against 10 d0: 2%), tau (0.75 against 1: 0.2%) and Re (1%) "
        "are converged there. At chi = 0.5 the settled steps equal those at chi = 0.375 within 2-15% (C1 = 0.01, "
        "0.03, 0.06) and are 1.7-2x larger in q: |Delta x| is not larger at chi = 0.38 (docs/lbm-log.md \"Box size, "
        "tau, and Fig. 5 at chi = 0.5\"). At C1 = 0.2 the step is negative in periods 3-8 without settling. The "
        "entry `walled` of this report tests the claims on those runs.",
    ],
    "fig5u": [
        "Not a figure of the paper: the RBC of Fig. 5 (the lattice run's moduli and curvature) in the unbounded "
        "Stokesian flow at the paper's T1 = 87 t_R, to separate the effect of the walls from that of the walled "
        "run's numerics.",
    ],
    "figS1": [
        "Quick preset: the lattice at half the paper's lengths (Sx = 64, 2w = 24, r0 = 4.5, 162 nodes, T1 = 10 t_R) "
        "with the initial positions scaled; Fig. S1 stays on the lattice (four cells in one fluid; the slit engine "
        "runs one cell).",
        "The claim is judged on the progress per period, not on panel b's maxima (which include the forward "
        "stroke); the stiff cells share the soft cells' T1, i.e. they run at twice their T1/t_R (as in the paper).",
        "At the paper's T1/t_R the soft cell (C1 = 0.12) has no periodic step; on the stiff branch (half resolution, "
        "each cell at its own T1/t_R = 87, same u1) the softer cell steps more per period (+0.023 d0 at C1 = 0.06 "
        "against +0.014 at 0.03) but the stiffer one is 1.2x faster per unit time (q = 0.30% against 0.25%) "
        "(docs/lbm-log.md \"The stiff branch\"). At the paper's one T1 (the stiffer cell C1 = 0.03 at 174 of its t_R "
        "beside C1 = 0.06 at 87 t_R) the stiffer cell steps further in every period from the second on (entry "
        "`walled`).",
    ],
    "walled": [
        "Not a figure of the paper: the paper's walled claims tested on the long runs of the walled study "
        "(benchmarks/walled_controls.py, packaged as softprop/data/walled_study.json; reproduce does not rerun "
        "them). Half the paper's resolution (r0 = 4.5, 642 nodes): the step at the reference point C1 = 0.03 "
        "changes by a factor ~3 between r0 = 3.4, 4.5 and 6.75 (the error bars), box, tau and Re by a few per cent "
        "(docs/lbm.md). The chi = 0.5 channel is 2w = 18 at r0 = 4.5.",
    ],
    "sickle": [
        "The paper does not state the period of its SI example; the planner uses the period-independent drift "
        "v = q u1 / (1 + A), q = Delta x / (u1 T1), valid for T1 >> t_R (docs/sorting.md). The paper's numbers "
        "imply q = 1.5% (healthy) and 0.54% (sickle) of the forward stroke. The primary estimate simulates each cell "
        "at its own regime (T1 = 87 and 124 t_R) as an RBC membrane in the unbounded Stokesian flow (no walls); the "
        "secondary one interpolates Fig. 5's walled chi = 0.38 points (slit engine, T1 = 87 t_R, three periods: "
        "not settled steps on the soft side, where both cells are) (docs/sorting.md). At the "
        "example's own groups (C1, T1/t_R) the walled half-resolution runs drift backwards over periods 3-8 "
        "without settling, healthy about twice as fast as sickle (entry `walled`).",
    ],
}
