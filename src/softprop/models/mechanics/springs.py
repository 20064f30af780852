r"""Hookean springs :math:`E = \sum_b \tfrac{k_b}{2} (|\mathbf r_{j_b} - \mathbf r_{i_b}| - \ell_b)^2`."""
from __future__ import annotations

import math

import numba
import numpy as np

from softprop.models.mechanics.base import Term, register


@numba.njit(cache=True)
def _bond_energy(x, bi, bj, k, l0):
    e = 0.0
    for b in range(bi.size):
        i = bi[b]
        j = bj[b]
        dx = x[0, j] - x[0, i]
        dy = x[1, j] - x[1, i]
        dz = x[2, j] - x[2, i]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        e += 0.5 * k[b] * (r - l0[b]) ** 2
    return e


@numba.njit(cache=True)
def _bond_forces(x, bi, bj, k, l0, out):
    for b in range(bi.size):
        i = bi[b]
        j = bj[b]
        dx = x[0, j] - x[0, i]
        dy = x[1, j] - x[1, i]
        dz = x[2, j] - x[2, i]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        # f > 0 for a stretched spring: pulls i towards j and j towards i
        f = k[b] * (r - l0[b]) / r
        out[0, i] += f * dx
        out[1, i] += f * dy
        out[2, i] += f * dz
        out[0, j] -= f * dx
        out[1, j] -= f * dy
        out[2, j] -= f * dz


@register
class HarmonicBonds(Term):
    """Hookean springs between bead pairs.

    Parameters
    ----------
    pairs : (M, 2) int array
        Bead indices of each spring.
    k : float or (M,) array
        Spring constants (force / length).
    rest_length : float or (M,) array
        Equilibrium lengths (length).
    """

    name = "harmonic_bonds"

    def __init__(self, pairs, k, rest_length):
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        self.bi = np.ascontiguousarray(pairs[:, 0])
        self.bj = np.ascontiguousarray(pairs[:, 1])
        m = pairs.shape[0]
        self.k = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=float), (m,)))
        self.l0 = np.ascontiguousarray(np.broadcast_to(np.asarray(rest_length, dtype=float), (m,)))

    def energy(self, x):
        return float(_bond_energy(x, self.bi, self.bj, self.k, self.l0))

    def add_forces(self, x, out):
        _bond_forces(x, self.bi, self.bj, self.k, self.l0, out)

    def stiffness(self):
        n = int(max(self.bi.max(), self.bj.max())) + 1
        ksum = np.zeros(n)
        np.add.at(ksum, self.bi, self.k)
        np.add.at(ksum, self.bj, self.k)
        # Gershgorin bound of the stiffness matrix of a spring network
        return float(2.0 * ksum.max())
