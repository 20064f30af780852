r"""Bending of a bead chain, :math:`E_B = -\tfrac{\kappa}{2}\sum_i \ln(1 - \cos\alpha_i)`.

:math:`\alpha_i` is the angle at bead i between the connection lines to its two
neighbours (supplement, ref. PhysRevE.51.2658): a straight triple
(:math:`\alpha = \pi`) has the lowest energy, a folded one (:math:`\alpha \to 0`)
diverges.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from softprop.models.mechanics.base import Term, register


@numba.njit(cache=True)
def _cos_angle(x, p, c, n):
    ux = x[0, p] - x[0, c]
    uy = x[1, p] - x[1, c]
    uz = x[2, p] - x[2, c]
    vx = x[0, n] - x[0, c]
    vy = x[1, n] - x[1, c]
    vz = x[2, n] - x[2, c]
    lu = math.sqrt(ux * ux + uy * uy + uz * uz)
    lv = math.sqrt(vx * vx + vy * vy + vz * vz)
    return (ux * vx + uy * vy + uz * vz) / (lu * lv), ux, uy, uz, vx, vy, vz, lu, lv


@numba.njit(cache=True)
def _logcos_energy(x, tp, tc, tn, kappa):
    e = 0.0
    for t in range(tc.size):
        c = _cos_angle(x, tp[t], tc[t], tn[t])[0]
        e -= 0.5 * kappa[t] * math.log(1.0 - c)
    return e


@numba.njit(cache=True)
def _logcos_forces(x, tp, tc, tn, kappa, out):
    for t in range(tc.size):
        p = tp[t]
        c0 = tc[t]
        n = tn[t]
        c, ux, uy, uz, vx, vy, vz, lu, lv = _cos_angle(x, p, c0, n)
        dedc = 0.5 * kappa[t] / (1.0 - c)
        inv = 1.0 / (lu * lv)
        # dc/du = v/(|u||v|) - c u/|u|^2 ; dc/dv likewise; F = -dE/dc * dc/dr
        gux = vx * inv - c * ux / (lu * lu)
        guy = vy * inv - c * uy / (lu * lu)
        guz = vz * inv - c * uz / (lu * lu)
        gvx = ux * inv - c * vx / (lv * lv)
        gvy = uy * inv - c * vy / (lv * lv)
        gvz = uz * inv - c * vz / (lv * lv)
        out[0, p] -= dedc * gux
        out[1, p] -= dedc * guy
        out[2, p] -= dedc * guz
        out[0, n] -= dedc * gvx
        out[1, n] -= dedc * gvy
        out[2, n] -= dedc * gvz
        out[0, c0] += dedc * (gux + gvx)
        out[1, c0] += dedc * (guy + gvy)
        out[2, c0] += dedc * (guz + gvz)


@register
class LogCosBending(Term):
    """Chain bending energy -kappa/2 ln(1 - cos alpha) per bead triple.

    Parameters
    ----------
    triples : (M, 3) int array
        (previous, centre, next) bead indices.
    kappa : float or (M,) array
        Bending rigidity (energy).
    rest_length : float
        Typical bond length (length), used only for the stiffness estimate.
    """

    name = "log_cos_bending"

    def __init__(self, triples, kappa, rest_length=1.0):
        t = np.asarray(triples, dtype=np.int64).reshape(-1, 3)
        self.tp = np.ascontiguousarray(t[:, 0])
        self.tc = np.ascontiguousarray(t[:, 1])
        self.tn = np.ascontiguousarray(t[:, 2])
        self.kappa = np.ascontiguousarray(np.broadcast_to(np.asarray(kappa, dtype=float), (t.shape[0],)))
        self.rest_length = float(rest_length)

    def energy(self, x):
        return float(_logcos_energy(x, self.tp, self.tc, self.tn, self.kappa))

    def add_forces(self, x, out):
        _logcos_forces(x, self.tp, self.tc, self.tn, self.kappa, out)

    def stiffness(self):
        # d2E/dalpha2 = (kappa/2)/(1 - cos alpha) <= kappa/2 for alpha >= pi/2; a bead
        # takes part in three angles, each lever ~ 1/l: a generous bound
        return float(6.0 * self.kappa.max() / self.rest_length**2)
