r"""Observables of a run: centre, net step per period, extension, v/u~, capillary number.

All functions take plain arrays (or the dict of :meth:`RunState.to_arrays`) so
they apply equally to Stokesian and lattice-Boltzmann trajectories.
"""
from __future__ import annotations

import numpy as np


def centre(x: np.ndarray) -> np.ndarray:
    """Mean bead position r_c = sum_i r_i / N of x (3, N) -> (3,)."""
    return x.mean(axis=1)


def lateral_extension(x: np.ndarray) -> float:
    """Delta y = max_i y_i - min_i y_i of x (3, N)."""
    return float(x[1].max() - x[1].min())


def net_steps_stroboscopic(strobe_x) -> np.ndarray:
    """Delta x per period from x_c at t = 0, T, 2T, ...: x_c(nT) - x_c((n-1)T)."""
    s = np.asarray(strobe_x, float)
    return np.diff(s)


def net_steps_minima(minima_x, x_start: float | None = None) -> np.ndarray:
    """Delta x per period from successive local minima of x_c(t) (paper Fig. 1d).

    With ``x_start`` (x_c at t = 0, a boundary minimum when the flow starts
    forward) the first step is counted from it.
    """
    m = np.asarray(minima_x, float)
    if x_start is not None:
        m = np.concatenate([[x_start], m])
    return np.diff(m)


def capillary_number(u: float, r0: float, t_R: float, w: float) -> float:
    r"""C = 2 |u~| r0 t_R / w^2 (paper eq. 5)."""
    return 2.0 * abs(u) * r0 * t_R / w**2


def confinement(r0: float, w: float) -> float:
    r"""The confinement chi = d0 / 2w = 2 r0 / 2w: the cell's diameter over the channel's height.

    Parameters
    ----------
    r0 : float
        The cell's reference radius (any length unit; d0 = 2 r0).
    w : float
        The channel's half-height, in the unit of ``r0`` (the walls at y = +-w).

    Returns
    -------
    float
        chi, dimensionless.
    """
    return (2.0 * r0) / (2.0 * w)


def velocity_for_capillary(C: float, r0: float, t_R: float, w: float) -> float:
    r"""The centre-line speed u~ = C w^2 / (2 r0 t_R) at capillary number C (the inverse of :func:`capillary_number`)."""
    return C * w**2 / (2.0 * r0 * t_R)


def stroke_fraction(dx: float, u1: float, T1: float) -> float:
    r"""q = Delta x / (|u1| T1): a net step as a fraction of the forward stroke (any consistent units; the
    period-independent measure of the ratchet in the quasi-static regime, docs/sorting.md)."""
    return dx / (abs(u1) * float(T1))


def membrane_relaxation_time(eta: float, r0: float, kS: float) -> float:
    r"""t_R = eta r0 / kappa_S of a membrane (paper, below eq. 5): viscosity, radius, strain modulus."""
    return eta * r0 / kS
