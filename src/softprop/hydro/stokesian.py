r"""Stokesian bead dynamics in a time-periodic channel flow (paper eq. 4).

.. math:: \dot{\mathbf r}_i = \mathbf u(\mathbf r_i, t) + \sum_j \mathsf H_{ij}\mathbf F_j,
          \qquad \mathbf F_j = -\nabla_j E .

:class:`StokesianSystem` is the right-hand side (a pure function of t and x). The run core drives it
(:class:`softprop.engines.stokes.StokesianEngine` in :func:`softprop.core.loop.run`): section by section, so
that no step crosses a switch of the waveform, with the samples, minima, fast-forward and blow-up checks of
every engine.
"""
from __future__ import annotations

import numba
import numpy as np

from softprop.flows.profiles import PlanePoiseuille
from softprop.flows.waveforms import Waveform
from softprop.hydro.mobility import Mobility
from softprop.models.particles.base import ParticleType


@numba.njit(cache=True)
def step_stats(x, k1, x_new):
    """Centre x of x, mean velocity of k1, and the largest bead distance from the centre of x_new
    (inf if x_new is not finite): one pass instead of several numpy reductions per step."""
    n = x.shape[1]
    xc = 0.0
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    c0 = 0.0
    c1 = 0.0
    c2 = 0.0
    for i in range(n):
        xc += x[0, i]
        v0 += k1[0, i]
        v1 += k1[1, i]
        v2 += k1[2, i]
        c0 += x_new[0, i]
        c1 += x_new[1, i]
        c2 += x_new[2, i]
    c0 /= n
    c1 /= n
    c2 /= n
    spread = 0.0
    for i in range(n):
        d = max(abs(x_new[0, i] - c0), abs(x_new[1, i] - c1), abs(x_new[2, i] - c2))
        if not (d <= spread):
            spread = d if d == d else np.inf
    return xc / n, v0 / n, v1 / n, v2 / n, spread


class StokesianSystem:
    """Right-hand side dx/dt = u(x, t) + H(x) F(x) for one particle.

    Parameters
    ----------
    particle : ParticleType
    profile : PlanePoiseuille
    waveform : Waveform
    mobility : Mobility
    """

    def __init__(self, particle: ParticleType, profile: PlanePoiseuille, waveform: Waveform, mobility: Mobility):
        self.particle = particle
        self.profile = profile
        self.waveform = waveform
        self.mobility = mobility
        self._F = np.zeros((3, particle.n_beads))
        self.n_eval = 0

    @property
    def eta(self) -> float:
        """The liquid's dynamic viscosity."""
        return self.mobility.eta

    def velocity(self, x: np.ndarray, amp: float) -> np.ndarray:
        """Bead velocities (3, N) at flow amplitude ``amp``."""
        self.n_eval += 1
        F = self.particle.forces(x, self._F)
        v = np.empty_like(x)
        self.mobility.apply(x, F, v)
        self.profile.add_velocity(x, amp, v)
        return v

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.velocity(x, self.waveform(t))
