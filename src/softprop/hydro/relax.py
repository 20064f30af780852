"""Static equilibrium F(x) = 0 by FIRE (Bitzek et al., PRL 97, 170201, 2006).

FIRE needs only forces, so it also relaxes non-conservative forces such as Meyer's bending force, for
which no energy can be minimised; it is robust for the stiff, badly scaled membrane systems where
Newton-Krylov fails without a preconditioner.
"""
from __future__ import annotations

import numpy as np

from softprop.errors import SimulationError


def fire(force, x0: np.ndarray, ftol: float, dt: float = 0.01, dtmax: float = 0.1, max_iter: int = 500_000):
    """Relax x (3, N) until the largest nodal force is below ``ftol``.

    Returns (x, iterations, max_force). Raises SimulationError if max_iter is reached or forces blow up.
    """
    x = np.ascontiguousarray(x0, dtype=float).copy()
    v = np.zeros_like(x)
    alpha, n_pos = 0.1, 0
    fmax = np.inf
    for it in range(max_iter):
        F = force(x)
        fmax = float(np.sqrt((F * F).sum(0)).max())
        if not np.isfinite(fmax):
            raise SimulationError(f"FIRE relaxation diverged at iteration {it}")
        if fmax < ftol:
            return x, it, fmax
        P = float((F * v).sum())
        if P > 0:
            n_pos += 1
            vn = np.sqrt((v * v).sum())
            Fn = np.sqrt((F * F).sum())
            v = (1 - alpha) * v + alpha * vn * F / Fn
            if n_pos > 5:
                dt = min(1.1 * dt, dtmax)
                alpha *= 0.99
        else:
            n_pos = 0
            v[:] = 0.0
            dt *= 0.5
            alpha = 0.1
        v += dt * F
        x += dt * v
    raise SimulationError(f"FIRE relaxation did not converge in {max_iter} iterations (max force {fmax:.3g})")
