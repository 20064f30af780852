r"""Velocity profiles of the undisturbed channel flow.

The plane Poiseuille profile of the paper (eq. 1):
:math:`\mathbf u(\mathbf r, t) = \tilde u(t)\,(1 - y^2/w^2)\,\hat e_x`,
walls at y = +-w (not represented in the Stokesian model: unbounded flow).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from softprop.errors import ParameterError


@numba.njit(cache=True)
def _add_poiseuille(x, amp, inv_w2, out):
    n = x.shape[1]
    for i in range(n):
        y = x[1, i]
        out[0, i] += amp * (1.0 - y * y * inv_w2)


@dataclass(frozen=True)
class PlanePoiseuille:
    """Plane Poiseuille flow between y = -w and y = +w.

    Parameters
    ----------
    w : float
        Channel half-width (sim. length units), > 0.
    """

    w: float

    def __post_init__(self):
        if not self.w > 0:
            raise ParameterError("w", f"must be in (0, inf), got {self.w}")

    def add_velocity(self, x: np.ndarray, amp: float, out: np.ndarray) -> None:
        """Add ``amp * (1 - y^2/w^2) e_x`` at positions x (3, N) to out (3, N)."""
        _add_poiseuille(x, amp, 1.0 / (self.w * self.w), out)

    def velocity(self, x: np.ndarray, amp: float) -> np.ndarray:
        out = np.zeros_like(x)
        self.add_velocity(x, amp, out)
        return out

    def curvature(self, amp: float) -> float:
        """|d^2 u_x / dy^2| = 2|amp|/w^2, the quantity in the capillary number."""
        return 2.0 * abs(amp) / self.w**2


@numba.njit(cache=True)
def _add_shear(x, rate, out):
    for i in range(x.shape[1]):
        out[0, i] += rate * x[1, i]


@dataclass(frozen=True)
class SimpleShear:
    """Simple shear u = amp * y e_x: with a unit-amplitude waveform, amp is the shear rate (1/time).

    Used for validation (Taylor deformation of capsules); not a channel flow.
    """

    def add_velocity(self, x: np.ndarray, amp: float, out: np.ndarray) -> None:
        _add_shear(x, amp, out)

    def velocity(self, x: np.ndarray, amp: float) -> np.ndarray:
        out = np.zeros_like(x)
        self.add_velocity(x, amp, out)
        return out
