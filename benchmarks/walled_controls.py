"""Controls of the walled RBC step at the paper's T1/t_R: is the step deformation-driven?

Runs the quick lattice point at T1 = 87 t_R (642 nodes, r0 = 4.5, TRT tau = 2) and its controls, one row per case,
and writes them to a JSON file (a case already in the file is not rerun, so an interrupted batch continues):

* ``soft``: the quick preset's groups (C1 = 0.115, chi = 0.375, A = 4, Re = 0.23);
* ``stiff2``: every modulus x2 (C1 / 2 = 0.0575) at the same u1, Re and T1 in steps (T1 = 174 t_R of the stiff
  cell): towards the rigid control (in Stokes flow a rigid particle does not progress);
* ``stiff5`` (x5, tau = 2): stops at step 47, the explicit membrane update is unstable for these moduli (in lattice
  units they grow as nu^2 at fixed groups; kS / eta = 0.059 here, 0.012 for the soft cell);
* ``stiff5_tau1``: x5 at tau = 1 (kS / eta = 0.020; 3x the steps), T1 = 435 t_R of the stiff cell;
* ``A1``: A = 1 (symmetric waveform, same T1/t_R): no net motion by symmetry in a periodic state; ``A1_long`` the
  same over 8 periods (does the residual step decay?);
* ``Re_half``: half the Reynolds number at the same C1 and T1/t_R (u1 halved, twice the steps);
* ``soft_periodic``: the soft cell with the fluid started in its periodic flow (no start-up shift);
* ``soft_double``, ``A1_double``: the soft cell and the A = 1 control in double precision (the others run in
  single: is the broken mirror symmetry seeded by float32 round-off?);
* ``half``: the paper's groups at half its resolution (preset ``half``: kB/(kS r0^2) = 0.0039, box 7.1 d0,
  Re = 0.45, C1 = 0.12; the quick preset halves the lengths but not kB or Re).

* ``half_long``, ``half_A1_long``, ``half_C06_long``: the paper's groups over 16-24 periods (A = 4, A = 1, and twice
  as stiff); ``half_tilt``, ``half_A1_tilt``: started with the cell turned by 5 degrees (the symmetry lock).
* ``half_C06_tau1_A1``, ``half_C03_tau1``, ``half_C015_tau075``, ``half_C06_tau1_tilt``: the stiff branch (C1 <= 0.06,
  smaller tau where the explicit coupling needs it), its A = 1 control and a tilted start; ``r3_C03_tau1``,
  ``r675_C03_tau1``, ``half_C03_tau075``: the C1 = 0.03 point at r0 = 3.375 and 6.75 and at tau = 0.75;
  ``half_chi05_C03_tau07``: the same point at chi = 0.5 (Fig. 5's second confinement); ``half_C03_tau1_Re_half``:
  at half the Reynolds number.
* ``half_C03_tau1_box5``, ``half_C03_tau1_box10``: the C1 = 0.03 point in boxes of 5 and 10 d0 (x and z; the
  preset's is 7.1 d0); ``half_chi05_C01``, ``half_chi05_C06``: Fig. 5 at chi = 0.5, C1 = 0.01 and 0.06.
* ``half_C03_tau1_T174``, ``half_C06_tau1_T174``: Fig. S1's stiff cell at the soft cell's T1 (174 of its own t_R);
  ``half_sickle``: the sickle example's sickle cell at its C1 and T1/t_R (``half_C2`` is its healthy cell).

Per row: Delta x / d0 per period, the mean over the periods, the centre velocity relative to u1 averaged over the
second half of each section (``v_half``), the lateral extension, the drift of the centre off the axis and the
centre samples themselves.

    python -m benchmarks.walled_controls --out benchmarks/results/walled_controls.json [--case soft ...] [--keep]
    python -m benchmarks.walled_controls --report --out ...   # per-period steps, shapes across the gap, velocities
"""
from __future__ import annotations

import argparse
import contextlib
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from softprop.analysis.observables import stroke_fraction
from softprop.api import run
from softprop.io.hdf5 import read_trajectory
from softprop.errors import SimulationError

BASE = {"preset": "quick", "subdivisions": 3, "T1_over_tR": 87.0, "tau": 2.0, "collision": "trt",
        "precision": "single", "periods": 3}
C1_QUICK = 0.11505202652639526
RE_QUICK = 0.2304
CASES = {
    "soft": {},
    "stiff2": {"C1": C1_QUICK / 2, "T1_over_tR": 87.0 * 2},
    "stiff5": {"C1": C1_QUICK / 5, "T1_over_tR": 87.0 * 5},
    "stiff5_tau1": {"C1": C1_QUICK / 5, "T1_over_tR": 87.0 * 5, "tau": 1.0},
    "A1": {"A": 1.0},
    "A1_long": {"A": 1.0, "periods": 8},
    "A1_double": {"A": 1.0, "precision": "double"},
    "soft_periodic": {"start": "periodic"},
    "Re_half": {"Re": RE_QUICK / 2},
    "soft_double": {"precision": "double"},
    "half": {"preset": "half"},
    # long runs at the paper's groups (half resolution): is there a periodic state, and what is the step averaged
    # over the slow cycle that the 8-period A = 1 control shows?
    "half_long": {"preset": "half", "periods": 16},
    "half_A1_long": {"preset": "half", "A": 1.0, "periods": 24},
    # twice as stiff (same u1, Re and T1/t_R): at tau = 2 the explicit coupling is unstable (kS / eta = 0.044,
    # stops at step 142), at tau = 1 it runs (3x the steps)
    "half_C06_long": {"preset": "half", "C1": 0.06, "periods": 16},
    "half_C06_tau1_long": {"preset": "half", "C1": 0.06, "tau": 1.0, "periods": 12},
    # the symmetry lock (mesh and lattice mirror-symmetric in y and z: an untilted cell on the mid-plane cannot
    # tilt or migrate by itself): the same runs started with the cell's axis turned by 5 degrees towards y
    "half_tilt": {"preset": "half", "tilt": 5.0, "periods": 8},
    "half_A1_tilt": {"preset": "half", "A": 1.0, "tilt": 5.0, "periods": 12},
    # the stiff branch of Fig. 5 at half resolution, where the step settles: the A = 1 control of the settled
    # C1 = 0.06 point, and C1 = 0.03 (tau 1, kS / eta 0.029) and 0.015 (tau 0.75, kS / eta 0.029: the explicit
    # coupling needs kS / eta < ~0.04, and kS / eta grows as nu / C1 at fixed groups)
    "half_C06_tau1_A1": {"preset": "half", "C1": 0.06, "tau": 1.0, "A": 1.0, "periods": 12},
    "half_C03_tau1": {"preset": "half", "C1": 0.03, "tau": 1.0, "periods": 12},
    "half_C015_tau075": {"preset": "half", "C1": 0.015, "tau": 0.75, "periods": 12},
    "half_C06_tau1_tilt": {"preset": "half", "C1": 0.06, "tau": 1.0, "tilt": 5.0, "periods": 8},
    # convergence of the settled C1 = 0.03 point: resolution (r0 = 3.375, 4.5, 6.75 at the same groups; 2w = 18,
    # 24, 35: chi = 0.375, 0.375, 0.386) and tau (1, 0.75)
    "r3_C03_tau1": {"preset": "half", "r0": 3.375, "C1": 0.03, "tau": 1.0, "periods": 12},
    "r675_C03_tau1": {"preset": "half", "r0": 6.75, "C1": 0.03, "tau": 1.0, "periods": 12},
    "half_C03_tau075": {"preset": "half", "C1": 0.03, "tau": 0.75, "periods": 10},
    # inertia at the settled point: half the Reynolds number at the same C1 and T1/t_R (u1 / 2, 2x the steps)
    "half_C03_tau1_Re_half": {"preset": "half", "C1": 0.03, "tau": 1.0, "Re": 0.2256, "periods": 10},
    # the paper's second confinement at the settled C1 = 0.03 (2w = 18; kS / eta 0.028 needs tau 0.7)
    "half_chi05_C03_tau07": {"preset": "half", "chi": 0.5, "C1": 0.03, "tau": 0.7, "periods": 12},
    # Fig. 5's C1 range at chi = 0.38, r0 = 4.5 (tau: the largest with kS/eta <= 0.03, decision 27; at C1 = 0.09
    # tau = 2 gives the same T1 in steps as C1 = 0.03 at tau = 1)
    "half_C01_tau067": {"preset": "half", "C1": 0.01, "tau": 0.6667, "periods": 12},
    "half_C02_tau08": {"preset": "half", "C1": 0.02, "tau": 0.8, "periods": 12},
    "half_C09": {"preset": "half", "C1": 0.09, "periods": 12},
    "half_C2": {"preset": "half", "C1": 0.2, "periods": 8},
    "half_C3": {"preset": "half", "C1": 0.3, "periods": 6},
    # the IB kernel at fixed r0: the dimple (0.1 d0 = 0.9 dx at r0 = 4.5) lies inside peskin4's 4 dx support; does
    # a narrower support move the step as the resolution does?
    "half_C03_tau1_roma3": {"preset": "half", "C1": 0.03, "tau": 1.0, "kernel": "roma3", "periods": 12},
    # (it stops in period 1, Mach 0.12: the narrower kernel needs a smaller kS/eta) - at tau = 0.75, beside
    # half_C03_tau075 with the Peskin kernel
    "half_C03_tau075_roma3": {"preset": "half", "C1": 0.03, "tau": 0.75, "kernel": "roma3", "periods": 10},
    # box size at the settled C1 = 0.03 point (the half preset's box is 64 dx = 7.1 d0 in x and z; the cell's
    # periodic images sit one box apart)
    "half_C03_tau1_box5": {"preset": "half", "C1": 0.03, "tau": 1.0, "box_x": 5.0, "box_z": 5.0, "periods": 12},
    "half_C03_tau1_box10": {"preset": "half", "C1": 0.03, "tau": 1.0, "box_x": 10.0, "box_z": 10.0, "periods": 12},
    # Fig. 5 at chi = 0.5 (2w = 18), tau by the same kS/eta <= 0.03 rule (the C1/nu ratio, so T1 in steps, is
    # that of half_chi05_C03_tau07)
    "half_chi05_C01": {"preset": "half", "chi": 0.5, "C1": 0.01, "tau": 0.5667, "periods": 12},
    "half_chi05_C06": {"preset": "half", "chi": 0.5, "C1": 0.06, "tau": 0.9, "periods": 12},
    # Fig. S1 at the paper's one T1 on the settled branch: the 2x stiffer cell (C1 = 0.03) at the T1 of the
    # C1 = 0.06 cell (half_C06_tau1_long), i.e. 174 of its own t_R; also the step's T1/t_R dependence at C1 = 0.03
    "half_C03_tau1_T174": {"preset": "half", "C1": 0.03, "tau": 1.0, "T1_over_tR": 174.0, "periods": 10},
    # the paper's Fig. S1 pair at one T1: the stiff cell (C1 = 0.06) at the T1 of the C1 = 0.12 cell (half_long)
    "half_C06_tau1_T174": {"preset": "half", "C1": 0.06, "tau": 1.0, "T1_over_tR": 174.0, "periods": 8},
    # the sickle example's cells at their own groups (docs/sorting.md: C1 = 0.199 at T1 = 87 t_R healthy, 0.139
    # at 124 t_R sickle; chi 0.381 -> the preset's 0.375, Re 0.45 instead of the example's ~0.05, which does not
    # enter the step at C1 = 0.03); half_C2 is within 0.5% of the healthy cell's C1
    "half_sickle": {"preset": "half", "C1": 0.139, "T1_over_tR": 124.0, "periods": 8},
    # the soft side on both engines on equal footing (issue 38 item 6): the lattice as long as the slit rows
    # (slit_r45_C12_long: 46 periods; slit_sickle_40: 40) from the slit's start state: the rest shape at the box
    # centre in the periodic flow of the waveform (start = periodic; half_long's fluid at rest steps 17% further
    # in period 1 than the slit and leaves it from period 4), and at half the Reynolds number (the slit engine has
    # none: is inertia the difference?). A lattice run folder is committed only while its case is unfinished
    # (11 MB of float32 PDFs)
    "half_C12_periodic_46": {"preset": "half", "start": "periodic", "periods": 46},
    "half_sickle_periodic_40": {"preset": "half", "C1": 0.139, "T1_over_tR": 124.0, "start": "periodic",
                                "periods": 40},
    "half_C12_Re_half_periodic_40": {"preset": "half", "Re": 0.2256, "start": "periodic", "periods": 40},
    # the separating case of the soft-side difference (the start and inertia are excluded, docs/slit.md): the
    # lattice at tau = 1 (3x the steps per period, a third of the lattice viscosity and Mach number at the same
    # groups: the fluid solver's and the coupling's time errors shrink) from the same periodic start
    "half_C12_tau1_periodic": {"preset": "half", "tau": 1.0, "start": "periodic", "periods": 6},
    # ... and the same pair at r0 = 6.75 (slit_r675_C12 beside it): the time steps of both engines excluded, does
    # their per-period difference shrink with the grid (the fluid solvers' spatial discretisation)?
    "r675_C12_periodic": {"preset": "half", "r0": 6.75, "chi": 0.375, "C1": 0.12, "start": "periodic",
                          "periods": 6},
}
#: the slit engine's cases (their ``engine`` key added below: :data:`CASES` holds them as every other case)
SLIT_CASES = {
    # the slit engine (steady slit Stokes, no fluid lattice; docs/slit.md): the walled study converged in
    # resolution (the converged-walled-study issue, item 1): the stiff branch at r0 = 3.375 ... 9 (642 nodes), the
    # mesh at fixed r0 (2562 nodes), the kernels; heun at r0 <= 6.75, rkc2 (0.25 t_R) from r0 = 9
    **{f"slit_r{tag}_C{c_tag}": {"preset": "half", "r0": r0, "C1": c1, "periods": 12,
                                 "integrator": "rkc2" if r0 >= 9 else "heun"}
       for tag, r0 in (("3", 3.375), ("45", 4.5), ("675", 6.75), ("9", 9.0))
       for c_tag, c1 in (("015", 0.015), ("03", 0.03), ("06", 0.06))},
    "slit_r45_C03_m2562": {"preset": "half", "C1": 0.03, "integrator": "heun", "subdivisions": 4, "periods": 12},
    # the mesh at the paper's r0 = 9 (642 nodes: edge ~1.35 dx; 2562: ~0.67 dx, the edge/dx of 642 nodes at
    # r0 = 4.5) and the grid past it (r0 = 13.5, 642 nodes)
    "slit_r9_C03_m2562": {"preset": "half", "r0": 9.0, "C1": 0.03, "integrator": "rkc2", "subdivisions": 4,
                          "periods": 24},
    # the fixed-edge series at r0 = 9 (issue 38 item 4: 2562 nodes, edge 0.58 dx as 642 nodes at r0 = 4.5) at the
    # other two stiff-end points, 24 periods each
    "slit_r9_C015_m2562": {"preset": "half", "r0": 9.0, "C1": 0.015, "integrator": "rkc2", "subdivisions": 4,
                           "periods": 24},
    "slit_r9_C06_m2562": {"preset": "half", "r0": 9.0, "C1": 0.06, "integrator": "rkc2", "subdivisions": 4,
                          "periods": 24},
    "slit_r135_C03": {"preset": "half", "r0": 13.5, "C1": 0.03, "integrator": "rkc2", "periods": 12},
    "slit_r45_C03_roma3": {"preset": "half", "C1": 0.03, "integrator": "heun", "kernel": "roma3", "periods": 12},
    # the dimple at r0 = 9 (1.8 dx thick): hat2's 1-dx half-support separates the two sheets there, as no kernel
    # does at r0 = 4.5 (docs/slit.md "The stiff end at four grids")
    "slit_r9_C03_hat2": {"preset": "half", "r0": 9.0, "C1": 0.03, "integrator": "rkc2", "kernel": "hat2",
                         "periods": 12},
    "slit_r45_C03_hat2": {"preset": "half", "C1": 0.03, "integrator": "heun", "kernel": "hat2", "periods": 12},
    "slit_r45_C03_A1": {"preset": "half", "C1": 0.03, "integrator": "heun", "A": 1.0, "periods": 12},
    # the integrator at one grid: r0 <= 6.75 runs heun, r0 >= 9 rkc2 (0.25 t_R): the 6.75 point on rkc2 says
    # whether the change of scheme enters the resolution series
    "slit_r675_C06_rkc2": {"preset": "half", "r0": 6.75, "C1": 0.06, "integrator": "rkc2", "periods": 12},
    "slit_r45_C03_rkc2": {"preset": "half", "C1": 0.03, "integrator": "rkc2", "periods": 12},
    # slit_r675_C015 steps backwards over its first 7 periods (-0.0017 .. -0.0008 d0, rising): continued to 24
    # periods (its run folder copied) to see where it settles
    "slit_r675_C015_24": {"preset": "half", "r0": 6.75, "C1": 0.015, "integrator": "heun", "periods": 24},
    # does the stiff branch settle? slit_r45_C03's step peaks in period 5-6 and falls to half by period 12 (the
    # lattice run from rest stays at +0.0137): the same run continued to 24 periods (its run folder copied); there
    # (2026-12-21) the step oscillates (minimum +0.0072 at period 14, +0.0198 and rising at 24): continued again
    # to 48 periods (slit_r45_C03_long's folder copied)
    "slit_r45_C03_long": {"preset": "half", "r0": 4.5, "C1": 0.03, "integrator": "heun", "periods": 24},
    "slit_r45_C03_48": {"preset": "half", "r0": 4.5, "C1": 0.03, "integrator": "heun", "periods": 48},
    # r0 = 9 past its start transient (slit_r45_C03_48 settles only from period ~26): slit_r9_C03 / slit_r9_C06
    # continued to 40 periods (their run folders copied)
    "slit_r9_C03_40": {"preset": "half", "r0": 9.0, "C1": 0.03, "integrator": "rkc2", "periods": 40},
    "slit_r9_C06_40": {"preset": "half", "r0": 9.0, "C1": 0.06, "integrator": "rkc2", "periods": 40},
    # slit_r9_C03_40 at its period 20 (2026-12-22: +0.0047 d0 per period, flat from period 13): 24 periods as a
    # table row while the 40 run on (its run folder copied)
    "slit_r9_C03_24": {"preset": "half", "r0": 9.0, "C1": 0.03, "integrator": "rkc2", "periods": 24},
    # the slow shape mode (item 2): >= 2e4 t_R (46 periods of 435 t_R) on the soft side, A = 4 and A = 1
    "slit_r45_C12_long": {"preset": "half", "C1": 0.12, "integrator": "heun", "periods": 46},
    # ... at a quarter of its step (0.03 t_R, its own 0.1177): the slit's time error on the soft side, the other
    # half of the separating pair with half_C12_tau1_periodic
    "slit_r45_C12_dt4": {"preset": "half", "C1": 0.12, "integrator": "heun", "dt_over_tR": 0.03, "periods": 6},
    # the soft-side pair at r0 = 6.75 (r675_C12_periodic on the lattice): the slit's side
    "slit_r675_C12": {"preset": "half", "r0": 6.75, "chi": 0.375, "C1": 0.12, "integrator": "heun", "periods": 6},
    "slit_r45_C12_A1_long": {"preset": "half", "C1": 0.12, "integrator": "heun", "A": 1.0, "periods": 46},
    "slit_r45_C12_tilt_long": {"preset": "half", "C1": 0.12, "integrator": "heun", "tilt": 5.0, "periods": 46},
    # ... at a second resolution (r0 = 3.375: does the wandering change with the grid?) and at C1 = 0.2
    "slit_r3_C12_long": {"preset": "half", "r0": 3.375, "C1": 0.12, "integrator": "heun", "periods": 46},
    # slit_r3_C12_long stopped in period 46 at the 5% volume guard (-6.9%): its 45 good periods (folder copied)
    "slit_r3_C12_45": {"preset": "half", "r0": 3.375, "C1": 0.12, "integrator": "heun", "periods": 45},
    # twins (issue 38 item 6): the same runs with the cell started 1e-6 dx off along x, a perturbation far below
    # every floor; how fast the twin leaves its base row, per period, says whether the soft side's long runs can
    # agree period by period on any two engines (sensitive dependence) or only in their long-run means
    "slit_r3_C12_twin": {"preset": "half", "r0": 3.375, "C1": 0.12, "integrator": "heun", "x0": 1e-6,
                         "periods": 16},
    "slit_r3_C03_twin": {"preset": "half", "r0": 3.375, "C1": 0.03, "integrator": "heun", "x0": 1e-6,
                         "periods": 12},
    "slit_r45_C12_twin": {"preset": "half", "C1": 0.12, "integrator": "heun", "x0": 1e-6, "periods": 16},
    # ... continued to the base's 46 periods (its tilt sets in at period 25; folder of slit_r45_C12_twin copied)
    "slit_r45_C12_twin_46": {"preset": "half", "C1": 0.12, "integrator": "heun", "x0": 1e-6, "periods": 46},
    "slit_r45_C03_twin": {"preset": "half", "C1": 0.03, "integrator": "heun", "x0": 1e-6, "periods": 12},
    "slit_r45_C2_long": {"preset": "half", "C1": 0.2, "integrator": "heun", "periods": 46},
    "slit_r3_C2_long": {"preset": "half", "r0": 3.375, "C1": 0.2, "integrator": "heun", "periods": 46},
    # Fig. 5 on the slit engine (item 3) at r0 = 4.5, 16 periods: chi = 0.375 between the long runs above
    # (C1 0.03, 0.06, 0.12, 0.2), and chi = 0.5; Fig. S1 at one T1 (the 2x stiffer cell at twice T1/t_R) and the
    # sickle example at their groups
    **{f"slit_f5_C{tag}": {"preset": "half", "C1": c1, "integrator": "heun", "periods": 16}
       for tag, c1 in (("01", 0.01), ("015", 0.015), ("02", 0.02), ("045", 0.045), ("09", 0.09), ("3", 0.3))},
    **{f"slit_f5_chi05_C{tag}": {"preset": "half", "chi": 0.5, "C1": c1, "integrator": "heun", "periods": 16}
       for tag, c1 in (("01", 0.01), ("02", 0.02), ("03", 0.03), ("06", 0.06), ("09", 0.09), ("12", 0.12),
                       ("2", 0.2), ("3", 0.3))},
    "slit_S1_C06_T174": {"preset": "half", "C1": 0.06, "T1_over_tR": 174.0, "integrator": "heun", "periods": 16},
    "slit_sickle": {"preset": "half", "C1": 0.139, "T1_over_tR": 124.0, "integrator": "heun", "periods": 16},
    # both wander over their 16 periods (2026-12-21): continued to 40 (their run folders copied), long enough for
    # the long-run mean over the wandering (decision 39)
    "slit_S1_C06_T174_40": {"preset": "half", "C1": 0.06, "T1_over_tR": 174.0, "integrator": "heun", "periods": 40},
    "slit_sickle_40": {"preset": "half", "C1": 0.139, "T1_over_tR": 124.0, "integrator": "heun", "periods": 40},
    # the fixed-edge point at r0 = 9 at the confinement of r0 = 4.5: preset half rounds 2w to whole nodes, so its
    # r0 = 9 rows have ny = 47 (chi 0.383) where r0 = 4.5 has 24 (0.375); one period at ny = 48 (chi 0.375) gives
    # the forward v/u~ of the same point at both grids (the immersed boundary's first order against bim)
    "slit_r9_C03_m2562_chi375": {"preset": "half", "r0": 9.0, "chi": 0.375, "C1": 0.03, "integrator": "rkc2",
                                 "subdivisions": 4, "periods": 1},
    # the bim_r45_C*_m162 rows' protocol on the immersed boundary: the same mesh (162 nodes), time scheme and step
    # (rkc2 at 0.25 t_R), groups and start, so that the two rows differ in the hydrodynamics alone (docs/bim.md
    # "The same mesh on both engines")
    **{f"slit_r45_C{tag}_m162": {"preset": "half", "C1": c1, "integrator": "rkc2", "subdivisions": 2, "periods": 12}
       for tag, c1 in (("03", 0.03), ("12", 0.12))},
}
CASES.update({name: {"engine": "slit", **case} for name, case in SLIT_CASES.items()})
CASES.update({
    # the boundary-integral engine (issue 41: the walled membrane without a kernel length scale) on the slit
    # engine's grid and groups at preset half, two meshes (642 nodes, and 162 nodes where a period costs minutes),
    # its volume kept by projection (decision 54), rkc2 at 0.25 t_R as the slit rows
    **{f"bim_r45_C{tag}{m}": {"engine": "bim", "preset": "half", "C1": c1, "integrator": "rkc2",
                              **({"subdivisions": 2} if m else {}), "periods": 12}
       for tag, c1 in (("015", 0.015), ("03", 0.03), ("06", 0.06), ("12", 0.12)) for m in ("", "_m162")},
    # the soft side on the boundary integral (issue 40 item 5: C1 = 0.09 and the sickle example's point, beside
    # bim_r45_C12_m162), the 162-node rows' protocol: is there a periodic state without the immersed boundary
    "bim_r45_C09_m162": {"engine": "bim", "preset": "half", "C1": 0.09, "integrator": "rkc2", "subdivisions": 2,
                         "periods": 12},
    "bim_r45_sickle_m162": {"engine": "bim", "preset": "half", "C1": 0.139, "T1_over_tR": 124.0,
                            "integrator": "rkc2", "subdivisions": 2, "periods": 12},
    # the grid floor (issue 41: the grid separately): bim_r45_C*_m162 with the smooth part's grid refined twice
    # (dx 1/2, alpha dx 0.33 instead of 0.65; the same split, mesh, step and start), two periods each (the rows'
    # step is constant to 1e-6 d0 from period 2)
    **{f"bim_r45_C{tag}_m162_grid2": {"engine": "bim", "preset": "half", "C1": c1, "integrator": "rkc2",
                                      "subdivisions": 2, "bim_grid": 2, "periods": 2}
       for tag, c1 in (("03", 0.03), ("12", 0.12))},
    # the step of the time scheme (issue 41: its accuracy, the slit rows' rkc2 0.25 t_R): bim_r45_C03_m162 at half
    # and twice its step, two periods each (its step is constant to 1e-6 d0 from period 2)
    **{f"bim_r45_C03_m162_dt{tag}": {"engine": "bim", "preset": "half", "C1": 0.03, "integrator": "rkc2",
                                     "subdivisions": 2, "dt_over_tR": dt, "periods": 2}
       for tag, dt in (("0125", 0.125), ("05", 0.5))},
})
#: the committed long studies (finished rows and resumable run states; studies/README.md)
STUDIES = Path(__file__).resolve().parent.parent / "studies"
#: the base of the slit cases (:data:`SLIT_CASES`): the engine only (the table's ``bases``)
SLIT_BASE = {"engine": "slit"}
#: the base of the boundary-integral cases (``bim_*``): the engine only
BIM_BASE = {"engine": "bim"}


def params_of(name: str) -> dict:
    """The ``softprop run rbc`` parameters of case ``name``: its own over its base. A case that names its
    ``engine`` gets that engine's base (:data:`BASE` on a fluid-lattice engine, else the engine alone: the
    lattice base's tau and collision are lattice keys); a case without one is the lattice's (:data:`BASE`, the
    first cases of the study)."""
    from softprop.engines import get

    case = CASES[name]
    engine = case.get("engine")
    base = BASE if engine is None or get(engine).fluid_lattice else {"engine": engine}
    return {**base, **case}


def sections(p: dict) -> list[tuple[int, str, float, float, float]]:
    """(period, name, start, end, amplitude) of every section of a run's rectangular waveform, from its resolved
    lattice parameters ``p`` (T1, A, u1, periods)."""
    T1, A, u1 = float(p["T1"]), float(p["A"]), float(p["u1"])
    T = T1 * (1 + A)
    return [s for k in range(int(p["periods"])) for s in ((k + 1, "forward", k * T, k * T + T1, u1),
                                                           (k + 1, "backward", k * T + T1, (k + 1) * T, -u1 / A))]


def section_velocities(t: np.ndarray, xc: np.ndarray, secs: list) -> list[float]:
    """Centre x-velocity / section amplitude averaged over the second half of each section of ``secs``
    (:func:`sections`), from the centre samples t (T,), xc (T,)."""
    out = []
    for _, _, t0, t1, amp in secs:
        i, j = np.searchsorted(t, 0.5 * (t0 + t1)), np.searchsorted(t, t1, side="right") - 1
        out.append(float((xc[j] - xc[i]) / (t[j] - t[i]) / amp) if j > i else float("nan"))
    return out


def shape_series(tr: dict) -> dict:
    """The cell's shape at every stored snapshot of a trajectory (:func:`softprop.io.hdf5.read_trajectory`): time,
    centre y (off the mid-plane), extents along y and z, and the tilt of its axis (the gyration tensor's smallest
    axis; 0 = along the flow) towards y, in degrees."""
    t, X = tr["snapshot_time"], np.transpose(tr["position"], (0, 2, 1))  # (S,), (S, 3, N)
    c = X.mean(axis=2, keepdims=True)
    d = X - c
    tilt = []
    for G in np.einsum("sin,sjn->sij", d, d):
        w, v = np.linalg.eigh(G)
        a = v[:, 0] * np.sign(v[0, 0] or 1.0)
        tilt.append(float(np.degrees(np.arctan2(a[1], a[0]))))
    return {"t": t.tolist(), "yc": c[:, 1, 0].tolist(), "ext_y": np.ptp(X[:, 1], axis=1).tolist(),
            "ext_z": np.ptp(X[:, 2], axis=1).tolist(), "tilt_deg": tilt}


def period_table(row: dict, last: int = 8) -> str:
    """Delta x / d0 per period, and the mean and spread of the last ``last`` periods (the slow cycle averaged), also
    as q = Delta x / (u1 T1), the fraction of the forward stroke (comparable between cells of different T1)."""
    dx = np.asarray(row["dx_over_d0"])
    tail = dx[-min(last, dx.size):]
    lat = row["lattice"]
    d0 = 2 * lat["r0"]
    q = stroke_fraction(tail.mean() * d0, lat["u1"], lat["T1"])
    return ("dx/d0 per period " + ", ".join(f"{v:+.4f}" for v in dx)
            + f"; last {tail.size}: mean {tail.mean():+.4f}, std {tail.std(ddof=1) if tail.size > 1 else 0:.4f},"
              f" std of the mean {tail.std(ddof=1) / np.sqrt(tail.size) if tail.size > 1 else 0:.4f};"
              f" q = dx/(u1 T1) mean {q:+.5f} (u1 T1 = {abs(lat['u1']) * lat['T1'] / d0:.3f} d0)")


def shape_table(row: dict, shape: dict) -> dict:
    """Per period: the step, the lag difference v1/u1 - |v2/u2| (v averaged over the second half of each section)
    and the lateral extension across the wall normal averaged over the same halves (forward, backward), with the
    correlations of the step with the lag difference and with dy_b - dy_f: does the shape across the gap set the
    step?"""
    d0 = 2 * float(row["lattice"]["r0"])
    t, ey = np.asarray(shape["t"]), np.asarray(shape["ext_y"]) / d0
    dx, v = np.asarray(row["dx_over_d0"]), row["v_half_over_u"]
    # the second half of each section, as for v_half_over_u
    half = [ey[(t > 0.5 * (t0 + t1)) & (t <= t1)].mean() for _, _, t0, t1, _ in sections(row["lattice"])]
    lag = [v[2 * k] - v[2 * k + 1] for k in range(dx.size)]
    dyf, dyb = half[0::2], half[1::2]
    lag, dyf, dyb = map(np.asarray, (lag, dyf, dyb))
    return {"lag": lag.tolist(), "dy_forward": dyf.tolist(), "dy_backward": dyb.tolist(),
            "corr_step_lag": float(np.corrcoef(dx, lag)[0, 1]),
            "corr_step_dy": float(np.corrcoef(dx, dyb - dyf)[0, 1])}


def quarter_velocities(row: dict) -> list[dict]:
    """Centre velocity / section amplitude in each quarter of every section of a row (from its centre samples),
    the drift from the second to the last quarter and the section's stroke / d0: how steady the cell is within
    a section, which decides whether the fast-forward can skip part of it."""
    t = np.asarray(row["centre_t"])
    x = np.asarray(row["centre"])[:, 0]
    d0 = 2 * float(row["lattice"]["r0"])
    out = []
    for k, name, a, b, amp in sections(row["lattice"]):
        q = []
        for m in range(4):
            i = np.searchsorted(t, a + (b - a) * m / 4)
            j = np.searchsorted(t, a + (b - a) * (m + 1) / 4, side="right") - 1
            q.append(float((x[j] - x[i]) / (t[j] - t[i]) / amp))
        i, j = np.searchsorted(t, a), np.searchsorted(t, b, side="right") - 1
        out.append({"period": k, "section": name, "v_over_u_quarters": q, "drift": (q[3] - q[1]) / q[1],
                    "stroke_over_d0": float((x[j] - x[i]) / d0)})
    return out


def run_case(name: str, folder: Path | None = None) -> dict:
    """One case's row; with ``folder`` the run keeps its files there (checkpoints after every period: a killed
    batch resumes the case where it stopped)."""
    params = params_of(name)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() if folder is None else contextlib.nullcontext(str(folder)) as scratch:
        # a kept folder of a case whose periods were raised continues where it ended
        r = run("rbc", params, out_dir=scratch, extend=folder is not None)
        lat = r["lattice"]
        tr = read_trajectory(Path(scratch) / "trajectory.h5")
    tc, c = tr["time"], tr["centre"]
    v_half = section_velocities(tc, c[:, 0], sections(r["params"]))
    shape = shape_series(tr)
    return {"case": name, "params": params, "groups": lat["groups"], "lattice": r["params"], "steps": r["steps"],
            "dx_over_d0": [d / r.d0 for d in r["dx"]], "dx_over_d0_mean": r["dx_over_d0_mean"],
            "v_over_u_last": r["v_over_u"], "v_half_over_u": v_half, "dy_over_d0": r["dy_over_d0"],
            "centre_drift_yz": [float(c[-1, 1] - c[0, 1]), float(c[-1, 2] - c[0, 2])],
            "volume_change": r["volume_change"], "mlups": r["mlups"], "wall_s": time.perf_counter() - t0,
            # volume and area at the section ends and their drift per period (the summary's lattice.shape)
            "shape_drift": (lat.get("shape") or None),
            # the centre samples (for the velocity within each section: how steady it is)
            "centre_t": tc.tolist(), "centre": c.tolist(), "shape": shape}


def refresh_shape(row: dict, folder: Path) -> dict:
    """``row`` with the volume and area per section (``shape_drift``, ``shape``) recomputed from the kept run state
    in ``folder`` (the run continued with no period to go: it writes the summary of its final state, a function of
    the state only). The step per period must come out identical: a folder that is not the row's run is refused.
    The row's steps, wall time and rate stay those of the run that produced it."""
    if "error" in row:
        raise SystemExit(f"{row['case']}: an error row has no finished state")
    if not (folder / "checkpoint.npz").exists():
        raise SystemExit(f"{row['case']}: no kept run state in {folder}")
    new = run_case(row["case"], folder)
    if new["dx_over_d0"] != row["dx_over_d0"]:
        raise SystemExit(f"{row['case']}: the kept state in {folder} is not this row's run (its steps differ)")
    return {**row, "shape_drift": new["shape_drift"], "shape": row.get("shape") or new["shape"]}


def write_table(results: list[Path], path: Path) -> None:
    """The study's table from every ``walled_*.json`` in the folders ``results`` and the rows already in the table at
    ``path`` (the lattice runs' result files are not kept in the repository; the table is): per case the longest
    run (a case continued with more periods appears in two files), in the kept form of
    :func:`softprop.apps.experiments.walled.table_row`."""
    from softprop.apps.experiments.walled import table_row
    from softprop.io.atomic import write_text

    best: dict[str, tuple[str, dict]] = {}
    if path.exists():
        for name, row in json.loads(path.read_text())["rows"].items():
            if name in CASES:
                best[name] = (row.get("file", path.name), row)
    for folder in results:
        for f in sorted(folder.glob("walled_*.json")):
            for name, row in json.loads(f.read_text()).items():
                n = len(row.get("dx_over_d0", []))
                if name not in best or n > len(best[name][1].get("dx_over_d0", [])):
                    best[name] = (f.name, table_row(row))
    rows = {name: {**row, "file": fname} for name, (fname, row) in sorted(best.items())}
    orbits = dict(json.loads(path.read_text()).get("orbits", {})) if path.exists() else {}
    for f in sorted((STUDIES / ORBITS).glob("*/orbit.json")):
        orbits[f.parent.name] = orbit_row(json.loads(f.read_text()), f"{ORBITS}/{f.parent.name}")
    doc = {"source": "benchmarks/walled_controls.py (python -m benchmarks.walled_controls --keep --case NAME); "
                     "the cases' parameters are its CASES over its BASE (SLIT_BASE for SLIT_CASES); runs of "
                     "2026-12-16/24 on a 2-core CPU (docs/lbm.md, docs/slit.md, studies/); the orbits are "
                     "`softprop orbit` searches kept in studies/orbits/NAME (docs/orbit.md)", "base": BASE,
           "bases": {"lbm": BASE, "slit": SLIT_BASE, "bim": BIM_BASE}, "rows": rows,
           "orbits": dict(sorted(orbits.items()))}
    write_text(path, json.dumps(doc, indent=1) + "\n")
    print(f"{path}: {len(rows)} runs, {len(orbits)} orbit searches")


#: the folder of the committed orbit searches under :data:`STUDIES` (``softprop orbit ... --out``)
ORBITS = "orbits"
#: what the table keeps of an orbit search's ``orbit.json``
ORBIT_ROW_KEYS = ("model", "engine", "solver", "d0", "C1", "chi", "T1_over_tR", "converged", "dx_over_d0",
                  "dz_over_d0", "residual_over_d0", "residual_history", "newton_steps", "period_maps",
                  "start_from", "start_run_periods", "start_periods", "multipliers", "multiplier_bounds",
                  "max_abs_multiplier", "neutral", "modes",
                  "stable", "marginal", "v_over_u", "dy_over_d0", "tilt_deg", "volume_change", "plain_dx_over_d0",
                  "tolerances")


def orbit_row(res: dict, folder: str) -> dict:
    """The kept form of one orbit search (``softprop orbit --json``): its regime, step, residual, cost and
    multipliers, with the run parameters that name the point (grid, mesh, engine)."""
    p = res["params"]
    return {**{k: res.get(k) for k in ORBIT_ROW_KEYS},
            "lattice": {k: p.get(k) for k in ("Sx", "ny", "Sz", "r0", "subdivisions", "kernel", "integrator",
                                              "dt_over_tR", "A", "T1", "u1")},
            "folder": folder}


def resolution_tables(path=None) -> str:
    """Markdown: per engine and C1 of the study table at ``path`` (the packaged one by default), the mean step of
    the last periods at each r0 (642 nodes, peskin4, chi 0.375, A = 4, T1 = 87 t_R) with its uncertainty, the
    periods run and whether it settled, the run's confinement chi (the grid rounds the channel width) and its step
    over the shortest run's periods (the series at one protocol), and the continuum estimate of the settled ones
    (:func:`softprop.apps.experiments.walled.extrapolate`); then the kernel, mesh and integrator variants at one grid
    beside their series run over the same periods."""
    from softprop.apps.experiments.walled import assemble, engine_labels, mesh_nodes, settled_steps

    res = assemble({}, [], path=path)
    out = []
    for eng, blk in res["engines"].items():
        for c1, ser in blk["resolution_by_C1"].items():
            # every run over the shortest run's periods too: the series at one protocol (a long run's end is
            # past a start transient that the short runs are still in)
            n_min = min(s["periods"] for s in ser["runs"])
            out.append(f"**{engine_labels()[eng]}, C1 = {c1}**\n")
            out.append("| r0 | grid | chi | case | periods | step / d0 (mean of the last) | +- (sem, trend) | range | "
                       f"settled | its first {n_min} periods | +- |")
            out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
            for s in ser["runs"]:
                cut = settled_steps(s["dx_over_d0"][:n_min], s)
                out.append(f"| {s['r0']:g} | {' x '.join(str(n) for n in s['grid'])} | {s['chi']:.3f} | `{s['case']}` "
                           f"| {s['periods']} | {s['mean']:+.4f} | {s['error']:.4f} | {s['min']:+.4f} .. "
                           f"{s['max']:+.4f} | {'yes' if s['settled'] else 'no'} | {cut['mean']:+.4f} | "
                           f"{cut['error']:.4f} |")
            cont = ser["continuum"]
            out.append("\ncontinuum (settled runs): " + (
                f"{cont['value']:+.4f} +- {cont['error']:.4f} d0 ({cont['method']}, r0 = "
                + ", ".join(f"{r:g}" for r in cont["r0"])
                + ("" if cont["monotone"] else "; not monotonic in r0") + ")" if cont else
                "fewer than two settled runs") + "\n")
        if blk.get("variants"):
            out.append(f"**{engine_labels()[eng]}, kernel, mesh and integrator at one grid** (the series run cut to the "
                       "variant's periods)\n")
            out.append("| C1 | r0 | case | kernel | nodes | integrator | periods | step / d0 | +- | series run, same "
                       "periods | +- | change |")
            out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
            for v in blk["variants"]:
                a, b = v["variant"], v["base"]
                out.append(f"| {a['C1']:g} | {a['r0']:g} | `{a['case']}` | {a.get('kernel') or 'peskin4'} | "
                           f"{mesh_nodes(a)} | {a.get('integrator') or 'none (lattice)'} | {v['periods']} | "
                           f"{a['mean']:+.4f} | {a['error']:.4f} | "
                           f"`{b['case']}` {b['mean']:+.4f} | {b['error']:.4f} | "
                           + (f"{100 * (a['mean'] - b['mean']) / abs(b['mean']):+.0f}% |" if b["mean"] else "- |"))
            out.append("")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", action="append", choices=sorted(CASES), help="cases to run (default: all)")
    ap.add_argument("--out", default="benchmarks/results/walled_controls.json")
    ap.add_argument("--keep", action="store_true", help="keep each case's run files (and checkpoints: a killed "
                    "case resumes) in <out's folder>/walled_runs/<case>")
    ap.add_argument("--table", metavar="PATH", help="write the study's table (softprop/data/walled_study.json, "
                    "read by `softprop reproduce`'s walled entry) from the rows already in it and every "
                    "walled_*.json beside --out and in studies/ (no runs)")
    ap.add_argument("--report", action="store_true", help="print the velocity within each section of the rows "
                    "in --out (no runs)")
    ap.add_argument("--resolution", metavar="TABLE", nargs="?", const="",
                    help="print the resolution tables (step per period against r0, per engine and C1, with the "
                    "continuum estimate) of the study table TABLE (default: the packaged one) as markdown (no runs)")
    ap.add_argument("--refresh-shape", action="store_true",
                    help="for the finished rows of --out whose kept run folder holds their final checkpoint: "
                    "write the volume and area per section (shape_drift) from that state, keeping the row's "
                    "steps and cost (rows from before the summary had them; no new periods)")
    args = ap.parse_args()
    out = Path(args.out)
    if args.resolution is not None:
        print(resolution_tables(args.resolution or None))
        return
    if args.table:
        write_table([out.parent, STUDIES], Path(args.table))
        return
    rows = json.loads(out.read_text()) if out.exists() else {}
    if args.refresh_shape:
        for name in args.case or list(rows):
            rows[name] = refresh_shape(rows[name], out.parent / "walled_runs" / name)
            out.write_text(json.dumps(rows, indent=1))
            d = rows[name]["shape_drift"] or {}
            print(f"{name}: volume drift per period {d.get('volume_drift_per_period')}, area "
                  f"{d.get('area_drift_per_period')}", flush=True)
        return
    if args.report:
        for name, row in rows.items():
            if "error" in row:
                print(f"{name}: {row['error']}")
                continue
            print(f"{name}: {period_table(row)}")
            folder = out.parent / "walled_runs" / name
            shape = row.get("shape") or (shape_series(read_trajectory(folder / "trajectory.h5"))
                                         if (folder / "trajectory.h5").exists() else None)
            if shape is not None and len(row["dx_over_d0"]) > 2:
                st = shape_table(row, shape)
                for k, (d, lg, f, b) in enumerate(zip(row["dx_over_d0"], st["lag"], st["dy_forward"],
                                                      st["dy_backward"])):
                    print(f"  period {k + 1:2d} dx/d0 {d:+.4f}  v1/u1 - |v2/u2| {lg:+.4f}  dy/d0 forward {f:.3f} "
                          f"backward {b:.3f}")
                print(f"  correlation of the step with the lag difference {st['corr_step_lag']:.3f}, "
                      f"with dy_b - dy_f {st['corr_step_dy']:.3f}")
            for q in quarter_velocities(row):
                print(f"{name} period {q['period']} {q['section']:8s} v/u per quarter "
                      + " ".join(f"{v:.5f}" for v in q["v_over_u_quarters"])
                      + f"  drift {q['drift']:+.2e}  stroke {q['stroke_over_d0']:+.3f} d0")
        return
    for name in args.case or list(CASES):
        if name in rows:
            continue
        try:
            rows[name] = row = run_case(name, out.parent / "walled_runs" / name if args.keep else None)
        except SimulationError as e:  # an unstable case is a result too; the batch goes on
            rows[name] = {"case": name, "params": params_of(name), "error": str(e)}
            out.write_text(json.dumps(rows, indent=1))
            print(f"{name}: {e}", flush=True)
            continue
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rows, indent=1))
        print(f"{name}: dx/d0 " + ", ".join(f"{d:+.5f}" for d in row["dx_over_d0"])
              + "; v_half/u " + ", ".join(f"{v:.5f}" for v in row["v_half_over_u"][-2:])
              + f"; drift y,z {row['centre_drift_yz'][0]:+.2e}, {row['centre_drift_yz'][1]:+.2e}"
              + f"; {row['steps']} steps, {row['wall_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
