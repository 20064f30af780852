"""The 2-D bead-spring ring polymer of the paper.

N beads on a circle of radius r0 in the x-y (shear) plane, Hookean bonds of rest
length 2 r0 sin(pi/N) between neighbours and the bending energy
-kappa/2 ln(1 - cos alpha_i) at every bead.
"""
from __future__ import annotations

import math

import numpy as np

from softprop.models.mechanics.bending import LogCosBending
from softprop.models.mechanics.springs import HarmonicBonds
from softprop.models.particles.base import ParticleType


def ring_polymer(a: float, r0: float, k: float, kappa: float, N: int = 10) -> ParticleType:
    """Build the ring polymer type.

    Parameters
    ----------
    a : float
        Bead radius (length).
    r0 : float
        Radius of the initial circle (length); d0 = 2 r0.
    k : float
        Bond spring constant (force/length); t_R = 6 pi eta a / k.
    kappa : float
        Bending rigidity (energy).
    N : int
        Number of beads, >= 3.
    """
    theta = 2 * math.pi * np.arange(N) / N
    ref = np.zeros((3, N))
    ref[0] = r0 * np.cos(theta)
    ref[1] = r0 * np.sin(theta)
    l0 = 2 * r0 * math.sin(math.pi / N)
    idx = np.arange(N)
    bonds = HarmonicBonds(np.stack([idx, (idx + 1) % N], 1), k, l0)
    bend = LogCosBending(np.stack([(idx - 1) % N, idx, (idx + 1) % N], 1), kappa, rest_length=l0)
    return ParticleType("ring", np.ascontiguousarray(ref), [bonds, bend], radius=a, r0=r0, stiffness=k,
                        params=dict(a=a, r0=r0, k=k, kappa=kappa, N=N))
