"""The three-bead minimal model (MM) of the paper.

Beads 0 (centre), 1 (top, +y) and 2 (bottom, -y) on a line perpendicular to the
flow; Hookean springs of constant k with rest lengths b (0-1, 0-2) and 2b (1-2).
"""
from __future__ import annotations

import numpy as np

from softprop.models.mechanics.springs import HarmonicBonds
from softprop.models.particles.base import ParticleType


def minimal_model(a: float, b: float, k: float) -> ParticleType:
    """Build the MM particle type.

    Parameters
    ----------
    a : float
        Bead radius (length).
    b : float
        Rest length of the two short springs (length); d0 = 2b.
    k : float
        Spring constant (force/length); t_R = 6 pi eta a / k.
    """
    ref = np.zeros((3, 3))
    ref[1, 1] = b
    ref[1, 2] = -b
    bonds = HarmonicBonds([(0, 1), (0, 2), (1, 2)], k, [b, b, 2 * b])
    return ParticleType("minimal", np.ascontiguousarray(ref), [bonds], radius=a, r0=b, stiffness=k,
                        params=dict(a=a, b=b, k=k))
