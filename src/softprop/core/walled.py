"""``softprop run rbc`` (and the capsule's walled runs): one membrane in the walled channel on the engine its
config names (``engine``: every walled engine of the registry, :mod:`softprop.engines`), lattice units.

Paper preset (parameter list): r0 = 9, 2w = 47, Sx = Sz = 128, tau = 1, kS = 6.51879e-4, kalpha = 6.51879e-2,
kB = 2.08293e-4, kV = 6.51879e-2, u1 = 1.6e-3, A = 4 (u2 = -4e-4), T1 = 2e5, 3 periods (chi = 0.38). On the
lattice engine it needs a GPU to finish in reasonable time (3e6 steps of 770k nodes); the ``quick`` preset halves
every length (r0 = 4.5, 2w = 24, Sx = Sz = 48) at the same C1 and chi and T1 = 10 t_R (11600 steps; t_R = 1150.6),
and runs on one core in ~6 min.
"""
from __future__ import annotations

from softprop.config import RbcLbmConfig
from softprop.core.execute import run_config


def execute_rbc(cfg: RbcLbmConfig, out_dir=None, progress=None, restart: bool = False, extend: bool = False):
    """Run one membrane in the walled channel on ``cfg.engine`` (its registry entry's ``build``); its final state
    and summary dict (``softprop run rbc --json``).

    With ``out_dir`` the run checkpoints after every period (the node positions, the detector, and the engine's
    own state: on the lattice the fluid's PDFs and the drive) and a rerun resumes from it bit for bit; ``restart``
    discards the folder's checkpoint, ``extend`` continues one of this configuration with fewer periods. The files
    are those of every model (:func:`softprop.core.writers.standard_writers`).
    """
    return run_config(cfg, out=out_dir, restart=restart, extend=extend, progress=progress)


def simulate_rbc(cfg: RbcLbmConfig, out_dir=None, progress=None, restart: bool = False,
                 extend: bool = False) -> dict:
    """The summary dict of :func:`execute_rbc`."""
    return execute_rbc(cfg, out_dir, progress, restart, extend)[1]


__all__ = ["execute_rbc", "simulate_rbc"]
