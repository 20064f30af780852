r"""The band between two Ewald splits of the Stokeslet, summed by Gaussian gridding on a box around the sources
(docs/bim.md "The local part split once more").

With G_local(alpha) the Stokeslet of (delta - g_alpha) (:mod:`softprop.hydro.bim_slit`), two split parameters
alpha < alpha2 give

    G_local(alpha) = G_local(alpha2) + K,    K = G_local(alpha) - G_local(alpha2) = G * (g_alpha2 - g_alpha),

K smooth (the 1/r of the two cancels) and as long-ranged as G_local(alpha) (cutoff / alpha). Its Fourier
transform is that of the Stokeslet times the difference of the two smoothings' (the kernel without 1/(8 pi mu),
as the local sums):

    K^(k) = (8 pi / k^2) (I - k k / k^2) [ghat(k / alpha2) - ghat(k / alpha)],    ghat(q) = (1 + q^2/4) e^{-q^2/4},

O(k^2) at k = 0 and decaying like e^{-k^2 / 4 alpha2^2}. The sum over sources q_m at y_m,
u(t) = sum_m K(t - y_m) . q_m, is the spectral Ewald method's (Lindbo & Tornberg 2010, JCP 229:8994) on a
periodic box of side >= the sources' and targets' extent plus cutoff / alpha in every direction (no image of a
source comes within the kernel's range of a target), or the given period along an axis where that is shorter:

    H = sum_m q_m w(x - y_m)   (spread, w the Gaussian of variance s^2, Fourier e^{-k^2 s^2 / 2}),
    U = IFFT[ FFT(H) K^ e^{k^2 s^2} ],    u(t) = h^3 sum_j w(t - x_j) U_j   (gather).

Parameters from one exponent E = cutoff^2 (e^{-E}: 1.1e-7 at cutoff 4, the local part's own truncation). The
window takes the share tau of the kernel's decay, s^2 = tau / (4 alpha2^2), and the grid keeps the modes up to
pi / h = 2 alpha2 kappa. An alias of the window at k - 2 pi / h, deconvolved and gathered at mode k = x pi / h,
errs by ~ exp(-kappa^2 [2 tau (1 - x) + x^2]) times the kernel's scale; its largest, at x = tau, is
exp(-kappa^2 tau (2 - tau)). This is a leading-order estimate, not a bound: several aliases and the kernel's
prefactor add an O(1) factor (measured: 1.5 to 3 times exp(-E) at cutoff 3-5; tau = 0.4 with
kappa^2 (1 - tau/2) = E, which ignored the middle of the band, erred by 7e-6 at cutoff 4 where the estimate gives
3e-6). So kappa^2 = E / (tau (2 - tau)), and the window is cut at e^{-E}: 2 ceil(s sqrt(2E) / h) points per axis,
h the finest spacing of the call's box (a periodic axis may take a finer one). Of tau = 0.4, 0.5, 0.6 (at cutoff
4: h = 0.314, 0.340, 0.360 / alpha2 with 12, 12, 14 points) 0.5 is the cheapest; 12 points hold up to tau ~ 0.56
(h = 0.351 / alpha2, 9% fewer grid nodes: not measured).
"""
from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft

from softprop.errors import ParameterError

_JIT = dict(cache=True, error_model="numpy", fastmath=True)

#: the window's share tau of the kernel's spectral decay (module docstring: the grid's spacing and the window's
#: points per axis for one accuracy exponent; of 0.4, 0.5 and 0.6 the cheapest at cutoff 4)
WINDOW_SHARE = 0.5


@numba.njit(**_JIT)
def _window(g, n, h, s, P, w):
    """The window's P weights w along one axis at grid coordinate g, taken modulo n (spacing h, standard
    deviation s), and the index of its first node (floor(g) - P/2 + 1)."""
    a = 0.5 / (s * s)
    g -= math.floor(g / n) * n
    i0 = int(math.floor(g)) - P // 2 + 1
    for p in range(P):
        d = (i0 + p - g) * h
        w[p] = math.exp(-a * d * d)
    return i0


@numba.njit(**_JIT)
def _windows(Y, m, lo, h, n, s, P, wx, wy, wz):
    """The three axes' window weights (wx, wy, wz) of point Y[:, m] and the first node of each on the grid
    extended by P/2 (:func:`_spread`)."""
    half = P // 2
    i0 = _window((Y[0, m] - lo[0]) / h[0], n[0], h[0], s, P, wx) + half
    j0 = _window((Y[1, m] - lo[1]) / h[1], n[1], h[1], s, P, wy) + half
    k0 = _window((Y[2, m] - lo[2]) / h[2], n[2], h[2], s, P, wz) + half
    return i0, j0, k0


@numba.njit(**_JIT)
def _spread(Y, Q, lo, h, n, s, P, H):
    """H[c, e0, e1, e2] += sum_m Q[c, m] w(x - Y[:, m]) on the grid x = lo + (e - P/2) h extended by P nodes per
    axis (no index wraps: the caller folds the extension back, :func:`_fold`); w the Gaussian of standard
    deviation s on the P nearest nodes per axis. The innermost loop runs along contiguous nodes (vectorised)."""
    c = (2.0 * math.pi * s * s) ** -1.5
    wx = np.empty(P)
    wy = np.empty(P)
    wz = np.empty(P)
    H0, H1, H2 = H[0], H[1], H[2]
    for m in range(Y.shape[1]):
        i0, j0, k0 = _windows(Y, m, lo, h, n, s, P, wx, wy, wz)
        q0, q1, q2 = c * Q[0, m], c * Q[1, m], c * Q[2, m]
        for p in range(P):
            for r in range(P):
                b = wx[p] * wy[r]
                b0, b1, b2 = b * q0, b * q1, b * q2
                for t in range(P):
                    H0[i0 + p, j0 + r, k0 + t] += b0 * wz[t]
                    H1[i0 + p, j0 + r, k0 + t] += b1 * wz[t]
                    H2[i0 + p, j0 + r, k0 + t] += b2 * wz[t]


def _fold(H: np.ndarray, n, P: int) -> np.ndarray:
    """The extended grid (3, n + P) folded onto the periodic grid (3, n): node e lands on (e - P/2) mod n
    (n >= P per axis: :meth:`EwaldBand.box` makes it so)."""
    half = P // 2
    for axis, m in zip((1, 2, 3), n):
        m = int(m)
        take = [slice(None)] * 4
        take[axis] = slice(half, half + m)
        a = H[tuple(take)].copy()
        lo = [slice(None)] * 4
        lo[axis] = slice(m - half, m)
        take[axis] = slice(0, half)
        a[tuple(lo)] += H[tuple(take)]
        lo[axis] = slice(0, P - half)
        take[axis] = slice(half + m, m + P)
        a[tuple(lo)] += H[tuple(take)]
        H = a
    return np.ascontiguousarray(H)


@numba.njit(**_JIT)
def _gather(U, T, lo, h, n, s, P, out):
    """out[:, t] = h^3 sum w(T[:, t] - x) U[:, x] over the extended grid of :func:`_spread` (U periodically
    padded, :func:`_extend`)."""
    c = (2.0 * math.pi * s * s) ** -1.5 * h[0] * h[1] * h[2]
    wx = np.empty(P)
    wy = np.empty(P)
    wz = np.empty(P)
    U0, U1, U2 = U[0], U[1], U[2]
    for m in range(T.shape[1]):
        i0, j0, k0 = _windows(T, m, lo, h, n, s, P, wx, wy, wz)
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for p in range(P):
            for r in range(P):
                b = wx[p] * wy[r]
                for t in range(P):
                    e = b * wz[t]
                    a0 += e * U0[i0 + p, j0 + r, k0 + t]
                    a1 += e * U1[i0 + p, j0 + r, k0 + t]
                    a2 += e * U2[i0 + p, j0 + r, k0 + t]
        out[0, m] = c * a0
        out[1, m] = c * a1
        out[2, m] = c * a2


def _extend(U: np.ndarray, P: int) -> np.ndarray:
    """The periodic grid (3, n) padded to the extended grid (3, n + P) of :func:`_spread` (node e holds
    (e - P/2) mod n)."""
    half = P // 2
    return np.ascontiguousarray(np.pad(U, ((0, 0), (half, P - half), (half, P - half), (half, P - half)),
                                       mode="wrap"))


@numba.njit(**_JIT)
def _apply(F, k0, k1, k2, mult):
    """F (3, n0, n1, m2) complex <- mult(k) (I - k k / k^2) F in place (mult zero at k = 0)."""
    for i in range(F.shape[1]):
        for j in range(F.shape[2]):
            for l in range(F.shape[3]):
                a, b, c = k0[i], k1[j], k2[l]
                kk = a * a + b * b + c * c
                mu = mult[i, j, l]
                if kk == 0.0:
                    F[0, i, j, l] = 0.0
                    F[1, i, j, l] = 0.0
                    F[2, i, j, l] = 0.0
                    continue
                d = (a * F[0, i, j, l] + b * F[1, i, j, l] + c * F[2, i, j, l]) / kk
                F[0, i, j, l] = mu * (F[0, i, j, l] - a * d)
                F[1, i, j, l] = mu * (F[1, i, j, l] - b * d)
                F[2, i, j, l] = mu * (F[2, i, j, l] - c * d)


def band_multiplier(k2: np.ndarray, alpha: float, alpha2: float) -> np.ndarray:
    """(8 pi / k^2) [ghat(k / alpha2) - ghat(k / alpha)] at k^2 (any shape; 0 at k = 0, where it is O(k^2)),
    ghat(q) = (1 + q^2/4) e^{-q^2/4}: the scalar factor of K^ (module docstring)."""
    k2 = np.asarray(k2, dtype=np.float64)
    a, b = k2 / (4 * alpha2 * alpha2), k2 / (4 * alpha * alpha)
    with np.errstate(divide="ignore", invalid="ignore"):
        # (1 + a) e^-a - (1 + b) e^-b with expm1 for the leading terms: the O(k^2) parts cancel exactly, the
        # rest loses ~eps / b relative (7e-8 at k^2 = 1e-8, nothing at a grid's wavenumbers)
        d = -np.expm1(-b) * (1 + b) + np.expm1(-a) * (1 + a) + (a - b)
        out = 8 * math.pi * d / k2
    return np.where(k2 > 0, out, 0.0)


class EwaldBand:
    """u(t) = sum_m K(t - y_m) . q_m for the band kernel K = G_local(alpha) - G_local(alpha2) (module docstring;
    without the factor 1/(8 pi mu)).

    Parameters
    ----------
    alpha, alpha2 : float
        The two split parameters (1/length), 0 < alpha < alpha2.
    cutoff : float
        alpha times the range of K (the local part's cutoff) and sqrt of the accuracy exponent E.
    periods : (float or None, float or None, float or None)
        A period per axis (length) where the sources are periodic (the slit's x and z box), None where free.
        An axis whose period is shorter than the extent plus the range is computed with that period.
    """

    def __init__(self, alpha: float, alpha2: float, cutoff: float = 4.0, periods=(None, None, None)):
        if not (math.isfinite(alpha) and alpha > 0):
            raise ParameterError("alpha", f"must be a finite number in (0, inf), got {alpha!r}")
        if not (math.isfinite(alpha2) and alpha2 > alpha):
            raise ParameterError("alpha2", f"must be a finite number in (alpha = {alpha:g}, inf), got {alpha2!r}")
        if not 3.0 <= cutoff <= 8.0:
            raise ParameterError("cutoff", f"must be in [3, 8], got {cutoff!r}")
        self.alpha, self.alpha2, self.cutoff = float(alpha), float(alpha2), float(cutoff)
        self.periods = tuple(None if p is None else float(p) for p in periods)
        E = self.cutoff**2
        kappa = math.sqrt(E / (WINDOW_SHARE * (2 - WINDOW_SHARE)))
        self.h = math.pi / (2 * self.alpha2 * kappa)
        self.s = math.sqrt(WINDOW_SHARE) / (2 * self.alpha2)
        self.P = self.points(self.h)
        self.range = self.cutoff / self.alpha
        self._plans: dict = {}
        self.last_grid: tuple = ()

    def points(self, h: float) -> int:
        """The window's points per axis at the finest spacing ``h``: its tails beyond them below e^{-E}."""
        return 2 * int(math.ceil(self.s * math.sqrt(2 * self.cutoff**2) / h - 1e-12))

    def _plan(self, n, h):
        key = (n, h)
        plan = self._plans.get(key)
        if plan is None:
            k0 = 2 * np.pi * np.fft.fftfreq(n[0], h[0])
            k1 = 2 * np.pi * np.fft.fftfreq(n[1], h[1])
            k2 = 2 * np.pi * np.fft.rfftfreq(n[2], h[2])
            kk = k0[:, None, None] ** 2 + k1[None, :, None] ** 2 + k2[None, None, :] ** 2
            mult = band_multiplier(kk, self.alpha, self.alpha2) * np.exp(kk * self.s * self.s)
            plan = (k0, k1, k2, np.ascontiguousarray(mult))
            if len(self._plans) > 8:
                self._plans.clear()
            self._plans[key] = plan
        return plan

    def box(self, Y: np.ndarray, T: np.ndarray):
        """(lo (3,), h (3,), n (3,)): the grid's origin, spacings and counts for sources Y and targets T (3, M)."""
        lo, h, n = np.empty(3), np.empty(3), np.empty(3, np.int64)
        for c in range(3):
            a = min(float(Y[c].min()), float(T[c].min()))
            b = max(float(Y[c].max()), float(T[c].max()))
            need = (b - a) + self.range
            period = self.periods[c]
            # at least two windows per axis (the fold of the extended grid needs n >= P)
            if period is not None and period <= need:
                m = scipy.fft.next_fast_len(max(int(math.ceil(period / self.h)), 2 * self.P))
                lo[c], h[c], n[c] = 0.0, period / m, m
            else:
                m = scipy.fft.next_fast_len(max(int(math.ceil(need / self.h)), 2 * self.P))
                lo[c], h[c], n[c] = a - 0.5 * (m * self.h - (b - a)), self.h, m
        return lo, h, n

    def __call__(self, Y: np.ndarray, Q: np.ndarray, T: np.ndarray) -> np.ndarray:
        """u (3, M) at targets T (3, M) of the sources Q (3, S) (force) at Y (3, S)."""
        Y = np.ascontiguousarray(Y, dtype=np.float64)
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        T = np.ascontiguousarray(T, dtype=np.float64)
        lo, h, n = self.box(Y, T)
        k0, k1, k2, mult = self._plan(tuple(int(v) for v in n), tuple(float(v) for v in h))
        shape = tuple(int(v) for v in n)
        # a periodic axis's spacing may be finer than the free one's: the window keeps its reach in length
        P = self.points(float(h.min()))
        H = np.zeros((3, *(m + P for m in shape)))
        _spread(Y, Q, lo, h, n, self.s, P, H)
        F = scipy.fft.rfftn(_fold(H, shape, P), axes=(1, 2, 3), workers=1)
        _apply(F, k0, k1, k2, mult)
        U = scipy.fft.irfftn(F, s=shape, axes=(1, 2, 3), workers=1)
        out = np.empty_like(T)
        _gather(_extend(U, P), T, lo, h, n, self.s, P, out)
        self.last_grid = tuple(int(v) for v in n)
        return out


__all__ = ["WINDOW_SHARE", "EwaldBand", "band_multiplier"]
