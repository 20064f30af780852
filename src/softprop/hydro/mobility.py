r"""Bead mobility tensors :math:`\mathsf H_{ij}` and their matrix-free products.

Three schemes, in the registry :data:`MOBILITIES`:

``none``
    Free draining, :math:`\mathsf H_{ij} = \delta_{ij}\,\mathsf 1/\zeta`,
    :math:`\zeta = 6\pi\eta a`.
``oseen``
    Supplement eq. (S1): Stokes self-mobility plus the Oseen tensor
    :math:`(8\pi\eta r)^{-1}(\mathsf 1 + \hat r\hat r)` between distinct beads.
    Not positive definite for close beads (r < 1.5 a); fine for the MM and ring.
``rpy``
    Rotne-Prager-Yamakawa, supplement eqs. (S2-S4), with the overlap
    correction for r <= 2a (Wajnryb et al. 2013): positive definite for every
    configuration.

The products ``out = H F`` are fused pair loops over (3, N) arrays: the inner
loop over j runs over contiguous memory and has no branch (both RPY branches
are computed and selected), so LLVM vectorises it.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from softprop.errors import ParameterError


@numba.njit(cache=True, fastmath=True)
def _apply_none(x, F, eta, a, out):
    inv_zeta = 1.0 / (6.0 * math.pi * eta * a)
    for d in range(3):
        for i in range(x.shape[1]):
            out[d, i] = inv_zeta * F[d, i]


_JIT = dict(cache=True, fastmath=True, error_model="numpy")


@numba.njit(**_JIT)
def _oseen_1d(x0, x1, x2, F0, F1, F2, eta, a, o0, o1, o2):
    n = x0.size
    inv_zeta = 1.0 / (6.0 * math.pi * eta * a)
    c0 = 1.0 / (8.0 * math.pi * eta)
    for i in range(n):
        xi = x0[i]
        yi = x1[i]
        zi = x2[i]
        s0 = inv_zeta * F0[i]
        s1 = inv_zeta * F1[i]
        s2 = inv_zeta * F2[i]
        for j in range(n):
            dx = xi - x0[j]
            dy = yi - x1[j]
            dz = zi - x2[j]
            r2 = dx * dx + dy * dy + dz * dz
            inv_r = 1.0 / math.sqrt(max(r2, 1e-300))
            # the j == i term (r2 == 0) is masked by a select, not a branch
            inv_r = inv_r if r2 > 0.0 else 0.0
            c1 = c0 * inv_r
            rf = (dx * F0[j] + dy * F1[j] + dz * F2[j]) * c1 * inv_r * inv_r
            s0 += c1 * F0[j] + rf * dx
            s1 += c1 * F1[j] + rf * dy
            s2 += c1 * F2[j] + rf * dz
        o0[i] = s0
        o1[i] = s1
        o2[i] = s2


@numba.njit(**_JIT)
def _rpy_1d(x0, x1, x2, F0, F1, F2, eta, a, o0, o1, o2):
    n = x0.size
    inv_zeta = 1.0 / (6.0 * math.pi * eta * a)
    c0 = 1.0 / (8.0 * math.pi * eta)
    a2 = a * a
    four_a2 = 4.0 * a * a
    inv_32a = 1.0 / (32.0 * a)
    for i in range(n):
        xi = x0[i]
        yi = x1[i]
        zi = x2[i]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for j in range(n):
            dx = xi - x0[j]
            dy = yi - x1[j]
            dz = zi - x2[j]
            r2 = dx * dx + dy * dy + dz * dz
            inv_r = 1.0 / math.sqrt(max(r2, 1e-300))
            r = r2 * inv_r
            inv_r = inv_r if r2 > 0.0 else 0.0
            inv_r2 = inv_r * inv_r
            # far field (S3), r > 2a
            cf1 = c0 * inv_r * (1.0 + 2.0 * a2 / 3.0 * inv_r2)
            cf2 = c0 * inv_r * (1.0 - 2.0 * a2 * inv_r2) * inv_r2
            # overlap correction (S4), r <= 2a; at r = 0 it is the self term 1/zeta
            cn1 = inv_zeta * (1.0 - 9.0 * r * inv_32a)
            cn2 = inv_zeta * 3.0 * inv_32a * inv_r
            far = r2 > four_a2
            c1 = cf1 if far else cn1
            c2 = cf2 if far else cn2
            rf = (dx * F0[j] + dy * F1[j] + dz * F2[j]) * c2
            s0 += c1 * F0[j] + rf * dx
            s1 += c1 * F1[j] + rf * dy
            s2 += c1 * F2[j] + rf * dz
        o0[i] = s0
        o1[i] = s1
        o2[i] = s2


def _apply_oseen(x, F, eta, a, out):
    _oseen_1d(x[0], x[1], x[2], F[0], F[1], F[2], eta, a, out[0], out[1], out[2])


def _apply_rpy(x, F, eta, a, out):
    # rows of a C-contiguous (3, N) array are contiguous 1-D arrays: the j loop vectorises
    _rpy_1d(x[0], x[1], x[2], F[0], F[1], F[2], eta, a, out[0], out[1], out[2])


def _pair_blocks(x, eta, a, kind):
    """Dense mobility blocks, plain numpy: returns H with shape (N, 3, N, 3)."""
    n = x.shape[1]
    r = x.T[:, None, :] - x.T[None, :, :]  # (N, N, 3), r_ij = r_i - r_j
    d = np.sqrt((r**2).sum(-1))
    eye = np.eye(3)
    zeta = 6 * np.pi * eta * a
    with np.errstate(divide="ignore", invalid="ignore"):
        rr = np.where(d[..., None, None] > 0, r[..., :, None] * r[..., None, :] / (d**2)[..., None, None], 0.0)
        inv_d = np.where(d > 0, 1.0 / d, 0.0)
    H = np.zeros((n, n, 3, 3))
    if kind == "none":
        H[np.arange(n), np.arange(n)] = eye / zeta
    elif kind == "oseen":
        H = (inv_d / (8 * np.pi * eta))[..., None, None] * (eye + rr)
        H[np.arange(n), np.arange(n)] = eye / zeta
    elif kind == "rpy":
        far = d > 2 * a
        with np.errstate(divide="ignore", invalid="ignore"):
            cf1 = inv_d / (8 * np.pi * eta) * (1 + 2 * a**2 / 3 * inv_d**2)
            cf2 = inv_d / (8 * np.pi * eta) * (1 - 2 * a**2 * inv_d**2)
        cn1 = (1 - 9 * d / (32 * a)) / zeta
        cn2 = (3 * d / (32 * a)) / zeta
        c1 = np.where(far, cf1, cn1)
        c2 = np.where(far, cf2, cn2)
        H = c1[..., None, None] * eye + c2[..., None, None] * rr
    else:
        raise ParameterError("mobility", f"must be one of {sorted(MOBILITIES)}, got {kind!r}")
    return H.transpose(0, 2, 1, 3)


def mobility_matrix(x: np.ndarray, eta: float, a: float, kind: str) -> np.ndarray:
    """Dense 3N x 3N mobility matrix (bead-major: index 3 i + alpha).

    Parameters
    ----------
    x : (3, N) array
        Bead positions.
    eta, a : float
        Viscosity and bead radius.
    kind : {'none', 'oseen', 'rpy'}
    """
    n = x.shape[1]
    return _pair_blocks(np.asarray(x, float), eta, a, kind).reshape(3 * n, 3 * n)


def apply_numpy(x, F, eta, a, kind):
    """Plain-numpy vectorised H F with the same formulas (benchmark baseline), (3, N)."""
    if kind == "none":
        return F / (6 * np.pi * eta * a)
    r = x[:, :, None] - x[:, None, :]  # (3, N, N)
    d2 = (r * r).sum(0)
    d = np.sqrt(d2)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_d = np.where(d2 > 0, 1.0 / d, 0.0)
    rf = np.einsum("dij,dj->ij", r, F)
    zeta = 6 * np.pi * eta * a
    if kind == "oseen":
        c1 = inv_d / (8 * np.pi * eta)
        c2 = c1 * inv_d**2
        out = F @ c1.T + np.einsum("ij,dij->di", c2 * rf, r)
        return out + F / zeta
    far = d > 2 * a
    c1 = np.where(far, inv_d / (8 * np.pi * eta) * (1 + 2 * a**2 / 3 * inv_d**2), (1 - 9 * d / (32 * a)) / zeta)
    c2 = np.where(far, inv_d**3 / (8 * np.pi * eta) * (1 - 2 * a**2 * inv_d**2), 3 * inv_d / (32 * a * zeta))
    return F @ c1.T + np.einsum("ij,dij->di", c2 * rf, r)


class Mobility:
    """A named mobility scheme bound to viscosity eta and bead radius a.

    ``apply(x, F, out)`` writes H F into out (all (3, N)).
    """

    def __init__(self, kind: str, eta: float, a: float):
        if kind not in MOBILITIES:
            raise ParameterError("mobility", f"must be one of {sorted(MOBILITIES)}, got {kind!r}")
        if not eta > 0:
            raise ParameterError("eta", f"must be in (0, inf), got {eta}")
        if not a > 0:
            raise ParameterError("a", f"must be in (0, inf), got {a}")
        self.kind = kind
        self.eta = float(eta)
        self.a = float(a)
        self._kernel = MOBILITIES[kind]

    @property
    def zeta(self) -> float:
        """Stokes friction 6 pi eta a."""
        return 6.0 * math.pi * self.eta * self.a

    def apply(self, x, F, out):
        self._kernel(x, F, self.eta, self.a, out)

    def matrix(self, x):
        return mobility_matrix(x, self.eta, self.a, self.kind)


MOBILITIES = {"none": _apply_none, "oseen": _apply_oseen, "rpy": _apply_rpy}
