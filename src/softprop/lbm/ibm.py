r"""Immersed-boundary coupling (Peskin): interpolate the lattice velocity to membrane nodes and spread nodal
forces to the lattice with a regularised delta function phi(x) phi(y) phi(z).

Kernels in :data:`KERNELS`: ``peskin4`` (default, 4-point, support 4), ``roma3`` (3-point), ``hat2`` (2-point,
linear). Positions are in lattice units with x and z periodic over the box and y measured from the channel
centre (fluid node j at y_j = j - (ny - 1)/2, walls at +-ny/2); kernel weights that fall outside the fluid
(beyond the walls) are dropped, so spreading near a wall loses that part of the force.
Arrays: node positions and forces (3, N); lattice fields (Sx, ny, Sz, 3).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from softprop.errors import ParameterError

_JIT = dict(cache=True, error_model="numpy", fastmath=True)

KERNELS = {"hat2": (2, 0), "roma3": (3, 1), "peskin4": (4, 2)}


@numba.njit(**_JIT)
def _phi(kind, r):
    a = abs(r)
    if kind == 0:
        return 1.0 - a if a < 1.0 else 0.0
    if kind == 1:
        if a <= 0.5:
            return (1.0 + math.sqrt(1.0 - 3.0 * a * a)) / 3.0
        if a <= 1.5:
            return (5.0 - 3.0 * a - math.sqrt(max(0.0, 1.0 - 3.0 * (1.0 - a) ** 2))) / 6.0
        return 0.0
    if a <= 1.0:
        return (3.0 - 2.0 * a + math.sqrt(1.0 + 4.0 * a - 4.0 * a * a)) / 8.0
    if a <= 2.0:
        return (5.0 - 2.0 * a - math.sqrt(max(0.0, -7.0 + 12.0 * a - 4.0 * a * a))) / 8.0
    return 0.0


@numba.njit(**_JIT)
def _stencil(kind, width, pos, w):
    """First lattice index of the support around pos (lattice coordinate); its weights into w (width,)."""
    if width % 2 == 0:
        i0 = int(math.floor(pos)) - width // 2 + 1
    else:
        i0 = int(math.floor(pos + 0.5)) - width // 2
    for m in range(width):
        w[m] = _phi(kind, pos - (i0 + m))
    return i0


@numba.njit(**_JIT)
def _support(kind, width, X, n, y0, Sx, Sz, wx, wy, wz, ii, kk):
    """Node n's kernel weights along x, y, z (into wx, wy, wz) and its x/z indices wrapped over the periodic box
    (into ii, kk); returns the first y index (not wrapped: the walls cut the support)."""
    ix = _stencil(kind, width, X[0, n], wx)
    iy = _stencil(kind, width, X[1, n] + y0, wy)
    iz = _stencil(kind, width, X[2, n], wz)
    for m in range(width):
        ii[m] = (ix + m) % Sx
        kk[m] = (iz + m) % Sz
    return iy


@numba.njit(**_JIT)
def _interpolate(u, X, y0, kind, width, out):
    Sx, ny, Sz = u.shape[0], u.shape[1], u.shape[2]
    # the weights and the wrapped indices of one node's support, reused (an allocation per node cost more than
    # the arithmetic)
    wx, wy, wz = np.empty(width), np.empty(width), np.empty(width)
    ii, kk = np.empty(width, np.int64), np.empty(width, np.int64)
    for n in range(X.shape[1]):
        iy = _support(kind, width, X, n, y0, Sx, Sz, wx, wy, wz, ii, kk)
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for b in range(width):
            j = iy + b
            if j < 0 or j >= ny:
                continue
            for a in range(width):
                i = ii[a]
                wab = wx[a] * wy[b]
                for c in range(width):
                    k = kk[c]
                    wgt = wab * wz[c]
                    s0 += wgt * u[i, j, k, 0]
                    s1 += wgt * u[i, j, k, 1]
                    s2 += wgt * u[i, j, k, 2]
        out[0, n] = s0
        out[1, n] = s1
        out[2, n] = s2


@numba.njit(**_JIT)
def _spread(F, X, y0, kind, width, field, clear):
    """Add the weighted nodal forces into field, or (``clear``) zero the field on the nodes' supports."""
    Sx, ny, Sz = field.shape[0], field.shape[1], field.shape[2]
    wx, wy, wz = np.empty(width), np.empty(width), np.empty(width)
    ii, kk = np.empty(width, np.int64), np.empty(width, np.int64)
    for n in range(X.shape[1]):
        iy = _support(kind, width, X, n, y0, Sx, Sz, wx, wy, wz, ii, kk)
        f0, f1, f2 = F[0, n], F[1, n], F[2, n]
        for b in range(width):
            j = iy + b
            if j < 0 or j >= ny:
                continue
            for a in range(width):
                i = ii[a]
                wab = wx[a] * wy[b]
                for c in range(width):
                    k = kk[c]
                    if clear:
                        field[i, j, k, 0] = 0.0
                        field[i, j, k, 1] = 0.0
                        field[i, j, k, 2] = 0.0
                    else:
                        wgt = wab * wz[c]
                        field[i, j, k, 0] += wgt * f0
                        field[i, j, k, 1] += wgt * f1
                        field[i, j, k, 2] += wgt * f2


class ImmersedBoundary:
    """Interpolation/spreading between nodes and an (Sx, ny, Sz) lattice.

    Parameters
    ----------
    ny : int
        Fluid nodes across the channel (positions are relative to the centre).
    kernel : 'peskin4' | 'roma3' | 'hat2'
    """

    def __init__(self, ny: int, kernel: str = "peskin4"):
        if kernel not in KERNELS:
            raise ParameterError("kernel", f"must be one of {', '.join(KERNELS)}, got {kernel!r}")
        self.width, self.kind = KERNELS[kernel]
        self.kernel = kernel
        self.y0 = 0.5 * (ny - 1)

    def interpolate(self, u: np.ndarray, X: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty_like(X) if out is None else out
        _interpolate(u, X, self.y0, self.kind, self.width, out)
        return out

    def spread(self, F: np.ndarray, X: np.ndarray, field: np.ndarray) -> None:
        """Add the nodal forces F (3, N) at X into the lattice force-density field (in place)."""
        _spread(F, X, self.y0, self.kind, self.width, field, False)

    def clear(self, X: np.ndarray, field: np.ndarray) -> None:
        """Zero the lattice field on the supports of the nodes X (3, N): undoes a :meth:`spread` at X exactly
        (the field is zero elsewhere), at the cost of a spread instead of a pass over the whole field."""
        _spread(X, X, self.y0, self.kind, self.width, field, True)


def phi(kernel: str, r) -> np.ndarray:
    """The 1-D kernel function (for tests and plots)."""
    kind = KERNELS[kernel][1]
    return np.array([_phi(kind, float(v)) for v in np.atleast_1d(r)])
