r"""The slit single layer: the Stokes single layer of a closed membrane between two no-slip walls (docs/bim.md,
"The slit walls").

    u(x_i) = 1/(8 pi mu) \int_S G_slit(x_i, y) . f(y) dS_y,    G_slit = G_local + G_global

by the Ewald-like split of the general-geometry method (Hernandez-Ortiz, de Pablo & Graham 2007, PRL 98:140602;
the accelerated boundary-integral method of Kumar & Graham 2012, JCP 231:6682). Each surface force is written as
(point force - smoothed force) + smoothed force, the smoothing the modified Gaussian

    g(r) = alpha^3 / pi^(3/2) exp(-alpha^2 r^2) (5/2 - alpha^2 r^2)     (= g0 - lap g0 / (4 alpha^2), g0 the Gaussian;
                                                                        Fourier (1 + k^2/4 alpha^2) exp(-k^2/4 alpha^2))

* ``G_local`` is the free-space Stokeslet of (delta - g), closed form (HO-dP-G 2007):
  G_local = I [erfc(alpha r)/r - (2 alpha/sqrt(pi)) e^{-alpha^2 r^2}] + r r / r^2 [erfc(alpha r)/r
  + (2 alpha/sqrt(pi)) e^{-alpha^2 r^2}]. It keeps the Stokeslet's 1/r and decays like e^{-alpha^2 r^2}: it is
  integrated on the surface with :mod:`softprop.hydro.bim`'s rules (Duffy on the faces at the target, refined
  near faces, Dunavant far faces), faces beyond ``cutoff / alpha`` dropped, the periodic images in x and z
  included. Its two radial factors are tabulated in alpha r (:func:`radial_table`).
* ``G_global`` is the Stokes flow of the smoothed forces g * f in the walled periodic slit, solved on a grid of
  spacing ``dx`` by :class:`softprop.hydro.slit.SlitStokes` and read back at the targets by tricubic Lagrange
  interpolation (the field is smooth on the scale 1/alpha). The solver's two-point averages between the nodes
  and the staggered positions (multiplier cos(k dx/2) on force and velocity) are undone to O(dx^4) in the
  spreading and the reading (``unstagger``), which leaves its second-order differences in y as the grid error.

No-slip. GGEM gives the grid problem u = -u_local on the walls. Here the grid problem has u = 0 on the walls and
the membrane is kept at least ``cutoff / alpha`` from them (checked: :class:`ParameterError` on ``alpha``), so
u_local there is ~ (2 cutoff / sqrt(pi)) exp(-cutoff^2) of the Stokeslet or less (5e-7 at cutoff 4; measured by
:meth:`SlitSingleLayer.evaluate` at wall points: 1e-12 of the free-space field at alpha d = 4.8,
tests/unit/test_bim_slit.py).

Geometry. Physical units: x in [0, Lx), z in [0, Lz) periodic, y from the channel centre, walls at y = +-W. The
grid is the slit solver's (node j at y_j = (j - (ny - 1)/2) dx, ny = 2W/dx, walls half a spacing beyond the
outermost nodes); with dx = 1 it is the slit engine's grid.
"""
from __future__ import annotations

import math
import time

import numba
import numpy as np
from scipy.special import erfc

from softprop.errors import ParameterError
from softprop.hydro.bim import SingleLayer, face_cells, nodal_areas, triangle_rule, volume_gradient
from softprop.hydro.slit import SlitStokes, largest_rate, node_laplacian

_JIT = dict(cache=True, error_model="numpy")
_JITP = dict(_JIT, parallel=True)

#: the plane-mean (k = 0) mode of the grid problem: the slit solver's own (a net force drives a plane-mean flow
#: with no pressure gradient: a periodic array, as the slit engine), or the infinite slit's as seen from a square
#: periodic box (the mean of its two k -> 0 limits, benchmarks/sphere_walls.py, tests/validation/test_slit_walls.py)
MEAN_MODES = ("periodic", "isolated")


def local_stokeslet(r: np.ndarray, g: np.ndarray, alpha: float) -> np.ndarray:
    """G_local(r) . g (3, M) for separations r (3, M) and forces g (3, M), without the factor 1/(8 pi mu): the
    Stokeslet of (delta - g_alpha), the numpy form of the kernels' (docs/bim.md)."""
    rr = (r * r).sum(0)
    rn = np.sqrt(rr)
    E = erfc(alpha * rn) / rn
    e = 2.0 * alpha / math.sqrt(math.pi) * np.exp(-alpha * alpha * rr)
    return (E - e) * g + r * ((r * g).sum(0) * (E + e) / rr)


#: spacing (in alpha r) of the table of the local kernel's radial factors: linear interpolation errs by
#: h^2 max|a''| / 8 <= 1e-7 (relative to the Stokeslet), below the far rule's 2e-7
TABLE_STEP = 1.0 / 2048


def radial_table(umax: float) -> np.ndarray:
    """(n, 2): a(u) = erfc(u) - (2u/sqrt(pi)) e^{-u^2} and b(u) = erfc(u) + (2u/sqrt(pi)) e^{-u^2} at
    u = k TABLE_STEP, k = 0 .. n - 1 >= umax / TABLE_STEP + 1: G_local(r) . g = a(alpha r) g / r
    + b(alpha r) r (r . g) / r^3."""
    u = np.arange(int(math.ceil(umax / TABLE_STEP)) + 2) * TABLE_STEP
    e = 2.0 * u / math.sqrt(math.pi) * np.exp(-u * u)
    return np.ascontiguousarray(np.stack([erfc(u) - e, erfc(u) + e], axis=1))


@numba.njit(**_JIT)
def _glocal(r0, r1, r2, g0, g1, g2, alpha, tab):
    """G_local(r) . g (without 1/(8 pi mu)) from the radial table ``tab`` (:func:`radial_table`): no exp or
    erfc per point. Beyond the table (alpha r > its end, past the cutoff) the kernel is zero."""
    rr = r0 * r0 + r1 * r1 + r2 * r2
    r = math.sqrt(rr)
    ir = 1.0 / r
    t = alpha * r * (1.0 / TABLE_STEP)
    k = int(t)
    if k >= tab.shape[0] - 1:
        return 0.0, 0.0, 0.0
    fr = t - k
    a = (tab[k, 0] + fr * (tab[k + 1, 0] - tab[k, 0])) * ir
    s = (r0 * g0 + r1 * g1 + r2 * g2) * (tab[k, 1] + fr * (tab[k + 1, 1] - tab[k, 1])) * ir * ir * ir
    return a * g0 + r0 * s, a * g1 + r1 * s, a * g2 + r2 * s


@numba.njit(**_JIT)
def _local_rule(p0, p1, p2, x, f, ia, ib, ic, A, B, W, alpha, tab):
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for q in range(W.shape[0]):
        la, lb, lc = B[q, 0], B[q, 1], B[q, 2]
        r0 = p0 - (la * x[0, ia] + lb * x[0, ib] + lc * x[0, ic])
        r1 = p1 - (la * x[1, ia] + lb * x[1, ib] + lc * x[1, ic])
        r2 = p2 - (la * x[2, ia] + lb * x[2, ib] + lc * x[2, ic])
        g0 = la * f[0, ia] + lb * f[0, ib] + lc * f[0, ic]
        g1 = la * f[1, ia] + lb * f[1, ib] + lc * f[1, ic]
        g2 = la * f[2, ia] + lb * f[2, ib] + lc * f[2, ic]
        t0, t1, t2 = _glocal(r0, r1, r2, g0, g1, g2, alpha, tab)
        wq = W[q] * A
        a0 += wq * t0
        a1 += wq * t1
        a2 += wq * t2
    return a0, a1, a2


@numba.njit(**_JITP)
def _local_kernel(T, tid, x, faces, f, area, cen, diam, near2, rc, lo, side, dims, start, order, Lx, Lz,
                  Y, Gw, nq, nb, nw, sb, sw, alpha, tab, out):
    """out[:, t] = sum over the faces within rc (and their x, z images) of the face's rule with G_local at the
    target T[:, t]: Duffy where the target is node tid[t] of the face (tid = -1: an off-surface point), refined
    where the centroid is within sqrt(near2) diameters, else the far rule's points (Y, Gw: nq per face, the
    faces in the cell list's order, so that a cell's points are contiguous)."""
    hi0 = lo[0] + dims[0] * side
    hi1 = lo[1] + dims[1] * side
    hi2 = lo[2] + dims[2] * side
    for t in numba.prange(T.shape[1]):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        i = tid[t]
        for sx in range(-1, 2):
            for sz in range(-1, 2):
                # the faces' image shifted by (sx Lx, 0, sz Lz) seen from p is the faces seen from p - shift
                p0 = T[0, t] - sx * Lx
                p1 = T[1, t]
                p2 = T[2, t] - sz * Lz
                if (p0 < lo[0] - side or p0 > hi0 + side or p1 < lo[1] - side or p1 > hi1 + side
                        or p2 < lo[2] - side or p2 > hi2 + side):
                    continue
                k0 = int(math.floor((p0 - lo[0]) / side))
                k1 = int(math.floor((p1 - lo[1]) / side))
                k2 = int(math.floor((p2 - lo[2]) / side))
                own = sx == 0 and sz == 0
                for j0 in range(max(k0 - 1, 0), min(k0 + 2, dims[0])):
                    for j1 in range(max(k1 - 1, 0), min(k1 + 2, dims[1])):
                        for j2 in range(max(k2 - 1, 0), min(k2 + 2, dims[2])):
                            cell = (j0 * dims[1] + j1) * dims[2] + j2
                            for m in range(start[cell], start[cell + 1]):
                                e = order[m]
                                ia, ib, ic = faces[e, 0], faces[e, 1], faces[e, 2]
                                touch = own and (ia == i or ib == i or ic == i)
                                d0 = p0 - cen[0, e]
                                d1 = p1 - cen[1, e]
                                d2 = p2 - cen[2, e]
                                dd = d0 * d0 + d1 * d1 + d2 * d2
                                if touch:
                                    if ib == i:
                                        ia, ib, ic = ib, ic, ia
                                    elif ic == i:
                                        ia, ib, ic = ic, ia, ib
                                    s0, s1, s2 = _local_rule(p0, p1, p2, x, f, ia, ib, ic, area[e], sb, sw, alpha, tab)
                                elif dd < near2 * diam[e] * diam[e]:
                                    s0, s1, s2 = _local_rule(p0, p1, p2, x, f, ia, ib, ic, area[e], nb, nw, alpha, tab)
                                elif dd < (rc + diam[e]) ** 2:
                                    s0 = 0.0
                                    s1 = 0.0
                                    s2 = 0.0
                                    for q in range(m * nq, (m + 1) * nq):
                                        t0, t1, t2 = _glocal(p0 - Y[0, q], p1 - Y[1, q], p2 - Y[2, q],
                                                             Gw[0, q], Gw[1, q], Gw[2, q], alpha, tab)
                                        s0 += t0
                                        s1 += t1
                                        s2 += t2
                                else:
                                    continue
                                a0 += s0
                                a1 += s1
                                a2 += s2
        out[0, t] = a0
        out[1, t] = a1
        out[2, t] = a2


#: degree of the polynomials of the flat local sum's radial factors (:func:`radial_polynomials`): 1.4e-11 of the
#: Stokeslet at cutoff 4, 2.1e-8 at 5; beyond ~4.8 the cell-list sum (``local_method = "cells"``) is used
RADIAL_DEGREE = 22
#: local_method "ewald": the second split parameter as a multiple of alpha (ewald_alpha = 0)
EWALD_ALPHA_RATIO = 2.5
#: the largest fit error (relative to the Stokeslet) at which the flat local sum is used
RADIAL_FIT_TOL = 1e-8
#: the local sums: "flat" (every far point of the membrane with polynomial radial factors, vectorised, then the
#: singular and near faces' own rules), "cells" (per target the faces in range from a cell list, tabulated factors),
#: "ewald" (the flat sum's far-rule pass split at a second, larger alpha: the short part by cells, the smooth band
#: gridded, :class:`softprop.hydro.ewald_band.EwaldBand`; with alpha2 ~ 1 / edge the short part is O(N) and the
#: band's volume grid O(N^1.5 log N), where the others are O(N^2))
LOCAL_METHODS = ("flat", "cells", "ewald")


def radial_series(s: np.ndarray, terms: int = 40):
    """The smooth parts Q(s), R(s) of the local kernel at s = (alpha r)^2 by their Taylor series (for s < 1):
    G_local(r) . g = g (1/r - alpha Q) + r (r . g) (1/r^3 - alpha^3 R), i.e. Q = erf(u)/u + (2/sqrt(pi)) e^{-s}
    and R = (erf(u) - (2u/sqrt(pi)) e^{-s}) / u^3, u = sqrt(s): the Stokeslet of the smoothed force."""
    from scipy.special import factorial

    k = np.arange(terms, dtype=np.float64)[:, None]
    sk = np.asarray(s, dtype=np.float64)[None, :] ** k
    q = ((-1.0) ** k * sk / factorial(k) * (1 / (2 * k + 1) + 1)).sum(0)
    r = ((-1.0) ** k * sk * (2 * (k + 1) / ((2 * k + 3) * factorial(k + 1)))).sum(0)
    return 2 / math.sqrt(math.pi) * q, 2 / math.sqrt(math.pi) * r


def radial_factors(s: np.ndarray):
    """Q(s), R(s) of :func:`radial_series` at s >= 0: the series below s = 1, the closed forms above."""
    from scipy.special import erf

    s = np.asarray(s, dtype=np.float64)
    qs, rs = radial_series(np.minimum(s, 1.0))
    u = np.sqrt(np.maximum(s, 1.0))
    e = 2 / math.sqrt(math.pi) * np.exp(-s)
    return np.where(s < 1, qs, erf(u) / u + e), np.where(s < 1, rs, (erf(u) - u * e) / u**3)


def radial_polynomials(cutoff: float, degree: int = RADIAL_DEGREE):
    """Q and R (:func:`radial_series`) on s in [0, cutoff^2] as polynomials in t = 2 s / cutoff^2 - 1 (Chebyshev
    fit at 4 (degree + 1) points, converted to powers of t; coefficients highest power first). Returns
    (cq, cr, err): the coefficient tuples and the largest error of the fit on a fine grid, relative to the
    Stokeslet's factors 1/u and 1/u^3 (u = alpha r >= 1; 1 below)."""
    from numpy.polynomial import chebyshev

    smax = float(cutoff) ** 2
    n = 4 * (degree + 1)
    t = np.cos(np.pi * (np.arange(n) + 0.5) / n)
    q, r = radial_factors((t + 1) * smax / 2)
    cq = chebyshev.cheb2poly(chebyshev.chebfit(t, q, degree))[::-1]
    cr = chebyshev.cheb2poly(chebyshev.chebfit(t, r, degree))[::-1]
    s = np.linspace(0.0, smax, 20001)
    tt = 2 * s / smax - 1
    q, r = radial_factors(s)
    um = np.maximum(np.sqrt(s), 1.0)
    err = max(float((np.abs(np.polyval(cq, tt) - q) * um).max()), float((np.abs(np.polyval(cr, tt) - r) * um**3).max()))
    return tuple(float(c) for c in cq), tuple(float(c) for c in cr), err


@numba.njit(inline="always", fastmath=True)
def _horner(t, c):
    """c[0] t^22 + ... + c[22] (RADIAL_DEGREE = 22), written out so that the flat sum vectorises."""
    return ((((((((((((((((((((((c[0] * t + c[1]) * t + c[2]) * t + c[3]) * t + c[4]) * t + c[5]) * t + c[6]) * t +
            c[7]) * t + c[8]) * t + c[9]) * t + c[10]) * t + c[11]) * t + c[12]) * t + c[13]) * t + c[14]) * t + c[15])
            * t + c[16]) * t + c[17]) * t + c[18]) * t + c[19]) * t + c[20]) * t + c[21]) * t + c[22])


@numba.njit(inline="always", fastmath=True)
def _gpoly(r0, r1, r2, g0, g1, g2, alpha, smax, cq, cr):
    """G_local(r) . g (without 1/(8 pi mu)) from the radial polynomials, zero beyond alpha r = sqrt(smax)."""
    rr = r0 * r0 + r1 * r1 + r2 * r2
    s = alpha * alpha * rr
    t = min(2.0 * s / smax - 1.0, 1.0)
    ir = 1.0 / math.sqrt(rr)
    w = 1.0 if s < smax else 0.0
    a = (ir - alpha * _horner(t, cq)) * w
    b = (ir * ir * ir - alpha * alpha * alpha * _horner(t, cr)) * w * (r0 * g0 + r1 * g1 + r2 * g2)
    return a * g0 + b * r0, a * g1 + b * r1, a * g2 + b * r2


@numba.njit(**_JITP, fastmath=True)
def _local_flat(T, Y, Gw, shifts, alpha, smax, cq, cr, out):
    """out[:, t] = sum over all the far rule's points Y (3, M) (weighted forces Gw) and their images
    (shifts (S, 3)) of G_local at T[:, t]: one branch-free loop per target and shift (the cutoff is a mask),
    which vectorises."""
    for t in numba.prange(T.shape[1]):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for k in range(shifts.shape[0]):
            p0 = T[0, t] - shifts[k, 0]
            p1 = T[1, t] - shifts[k, 1]
            p2 = T[2, t] - shifts[k, 2]
            for m in range(Y.shape[1]):
                t0, t1, t2 = _gpoly(p0 - Y[0, m], p1 - Y[1, m], p2 - Y[2, m], Gw[0, m], Gw[1, m], Gw[2, m], alpha,
                                    smax, cq, cr)
                a0 += t0
                a1 += t1
                a2 += t2
        out[0, t] = a0
        out[1, t] = a1
        out[2, t] = a2


#: cells per range of the short local part's cell list (local_method "ewald"): a target reads 2 NEAR_CELLS + 1
#: cells per axis, of side range / NEAR_CELLS (more cells, fewer points outside the range)
NEAR_CELLS = 2


@numba.njit(**_JITP, fastmath=True)
def _local_near(T, Y, Gw, shifts, lo, side, dims, start, nc, alpha, smax, cq, cr, out):
    """out[:, t] = sum of G_local(alpha) . Gw over the points Y (3, M) within sqrt(smax)/alpha of T[:, t] or of
    its images T - shifts[k]: Y and Gw sorted by cell (cells of side >= that range / nc, the points of cell c at
    start[c] .. start[c + 1]), the (2 nc + 1)^3 cells around each target, the radial polynomials as
    :func:`_local_flat`."""
    for t in numba.prange(T.shape[1]):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for k in range(shifts.shape[0]):
            p0 = T[0, t] - shifts[k, 0]
            p1 = T[1, t] - shifts[k, 1]
            p2 = T[2, t] - shifts[k, 2]
            k0 = int(math.floor((p0 - lo[0]) / side))
            k1 = int(math.floor((p1 - lo[1]) / side))
            k2 = int(math.floor((p2 - lo[2]) / side))
            z0 = min(max(k2 - nc, 0), dims[2])
            z1 = max(min(k2 + nc + 1, dims[2]), z0)
            for j0 in range(max(k0 - nc, 0), min(k0 + nc + 1, dims[0])):
                for j1 in range(max(k1 - nc, 0), min(k1 + nc + 1, dims[1])):
                    c = (j0 * dims[1] + j1) * dims[2]
                    # the cells along z are contiguous in the sorted points: one loop over them
                    for m in range(start[c + z0], start[c + z1]):
                        t0, t1, t2 = _gpoly(p0 - Y[0, m], p1 - Y[1, m], p2 - Y[2, m], Gw[0, m], Gw[1, m], Gw[2, m],
                                            alpha, smax, cq, cr)
                        a0 += t0
                        a1 += t1
                        a2 += t2
        out[0, t] = a0
        out[1, t] = a1
        out[2, t] = a2


@numba.njit(**_JITP)
def _local_fix(T, tid, x, faces, f, area, cen, diam2, near2, lo, side, dims, start, order, fb, fw, nb, nw, sb, sw,
               alpha, tab, out):
    """out[:, t] += (own rule - far rule) of G_local (tabulated radial factors, :func:`_glocal`) over the faces
    touching node tid[t] (Duffy; tid = -1: none) and the near faces (refined), found among the centroids of the
    27 cells around the target (the cell side is the largest near radius; the membrane's own image only: the
    caller checks that no image comes that near). The far share removed is the table's, the flat sum's the
    polynomials': they differ by the table's error (<= 1e-7 of the Stokeslet)."""
    for t in numba.prange(T.shape[1]):
        p0, p1, p2 = T[0, t], T[1, t], T[2, t]
        i = tid[t]
        k0 = int(math.floor((p0 - lo[0]) / side))
        k1 = int(math.floor((p1 - lo[1]) / side))
        k2 = int(math.floor((p2 - lo[2]) / side))
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for j0 in range(max(k0 - 1, 0), min(k0 + 2, dims[0])):
            for j1 in range(max(k1 - 1, 0), min(k1 + 2, dims[1])):
                for j2 in range(max(k2 - 1, 0), min(k2 + 2, dims[2])):
                    cell = (j0 * dims[1] + j1) * dims[2] + j2
                    for m in range(start[cell], start[cell + 1]):
                        e = order[m]
                        ia, ib, ic = faces[e, 0], faces[e, 1], faces[e, 2]
                        touch = ia == i or ib == i or ic == i
                        if not touch:
                            d0 = p0 - cen[0, e]
                            d1 = p1 - cen[1, e]
                            d2 = p2 - cen[2, e]
                            if d0 * d0 + d1 * d1 + d2 * d2 >= near2 * diam2[e]:
                                continue
                        A = area[e]
                        s0, s1, s2 = _local_rule(p0, p1, p2, x, f, ia, ib, ic, A, fb, fw, alpha, tab)
                        if touch:
                            if ib == i:
                                ia, ib, ic = ib, ic, ia
                            elif ic == i:
                                ia, ib, ic = ic, ia, ib
                            t0, t1, t2 = _local_rule(p0, p1, p2, x, f, ia, ib, ic, A, sb, sw, alpha, tab)
                        else:
                            t0, t1, t2 = _local_rule(p0, p1, p2, x, f, ia, ib, ic, A, nb, nw, alpha, tab)
                        c0 += t0 - s0
                        c1 += t1 - s1
                        c2 += t2 - s2
        out[0, t] += c0
        out[1, t] += c1
        out[2, t] += c2


@numba.njit(**_JIT)
def _spread_gauss(P, Gw, alpha, dx, R, cutoff, beta, field):
    """field[i, j, k] += sum_m Gw_m g(x_ijk - P_m) (force per volume): the modified Gaussian on the grid nodes
    within cutoff/alpha (R spacings per axis; x, z periodic; y cut at the outermost nodes: the caller keeps the points R
    spacings from them). Separable: g = C e_x e_y e_z (5/2 - a^2 (dx^2 + dy^2 + dz^2)).

    beta = (alpha dx)^2 / 8: component c carries g - (dx^2/8) d_cc g instead (d_cc g = C alpha^2 e (18 q_c - 7
    - 4 Q q_c + 2 Q), q_c = alpha^2 d_c^2, Q their sum), the inverse to O(k^4) of the two-point average that takes
    it to its staggered position (multiplier cos(k_c dx/2)); beta = 0: g itself."""
    Sx, ny, Sz = field.shape[0], field.shape[1], field.shape[2]
    y0 = 0.5 * (ny - 1)
    C = alpha ** 3 / math.pi ** 1.5
    a2 = alpha * alpha
    n = 2 * R + 1
    q2 = cutoff * cutoff
    ex = np.empty(n)
    ey = np.empty(n)
    ez = np.empty(n)
    qx = np.empty(n)
    qy = np.empty(n)
    qz = np.empty(n)
    # the wrapped x and z indices of the point's stencil, once per point: an integer modulo in the innermost loop
    # cost more than the rest of it
    kx = np.empty(n, np.int64)
    kz = np.empty(n, np.int64)
    az = np.empty(n)
    bz = np.empty(n)
    for m in range(P.shape[1]):
        gx = P[0, m] / dx
        gy = P[1, m] / dx + y0
        gz = P[2, m] / dx
        ix = int(math.floor(gx + 0.5)) - R
        iy = int(math.floor(gy + 0.5)) - R
        iz = int(math.floor(gz + 0.5)) - R
        for s in range(n):
            kx[s] = (ix + s) % Sx
            kz[s] = (iz + s) % Sz
            d = (ix + s - gx) * dx
            qx[s] = a2 * d * d
            ex[s] = math.exp(-qx[s])
            d = (iy + s - gy) * dx
            qy[s] = a2 * d * d
            ey[s] = math.exp(-qy[s])
            d = (iz + s - gz) * dx
            qz[s] = a2 * d * d
            ez[s] = math.exp(-qz[s])
            az[s] = 2.5 + beta * (7.0 - 18.0 * qz[s])
            bz[s] = beta * (4.0 * qz[s] - 2.0) - 1.0
        w0, w1, w2 = C * Gw[0, m], C * Gw[1, m], C * Gw[2, m]
        for sa in range(n):
            i = kx[sa]
            for sb in range(n):
                j = iy + sb
                if j < 0 or j >= ny:
                    continue
                rest = q2 - qx[sa] - qy[sb]
                if rest < 0.0:
                    continue
                # the ball of radius cutoff/alpha, not its cube (half the work)
                h = math.sqrt(rest) / (alpha * dx)
                c0 = max(0, int(math.ceil(gz - h)) - iz)
                c1 = min(n - 1, int(math.floor(gz + h)) - iz)
                eab = ex[sa] * ey[sb]
                xa, yb = qx[sa], qy[sb]
                xy = xa + yb
                # component c's factor g - beta (18 q_c - 7 - 4 Q q_c + 2 Q) is a_c + b_c Q, with a_c, b_c
                # constant along z for x and y (the z component's per sc: az, bz)
                a0 = w0 * (2.5 + beta * (7.0 - 18.0 * xa))
                b0 = w0 * (beta * (4.0 * xa - 2.0) - 1.0)
                a1 = w1 * (2.5 + beta * (7.0 - 18.0 * yb))
                b1 = w1 * (beta * (4.0 * yb - 2.0) - 1.0)
                for sc in range(c0, c1 + 1):
                    k = kz[sc]
                    e = eab * ez[sc]
                    Q = xy + qz[sc]
                    field[i, j, k, 0] += e * (a0 + b0 * Q)
                    field[i, j, k, 1] += e * (a1 + b1 * Q)
                    field[i, j, k, 2] += e * w2 * (az[sc] + bz[sc] * Q)


@numba.njit(**_JIT)
def _lagrange4(s, i0, w, d2):
    """Cubic Lagrange weights w (4,) at the grid coordinate s on the nodes i0 .. i0 + 3, and the weights d2 (4,)
    of the interpolant's second derivative (per spacing squared)."""
    for b in range(4):
        num = 1.0
        den = 1.0
        for m in range(4):
            if m != b:
                num *= s - (i0 + m)
                den *= b - m
        w[b] = num / den
        acc = 0.0
        for m in range(4):
            if m == b:
                continue
            for n in range(4):
                if n == b or n == m:
                    continue
                p = 6 - b - m - n  # the fourth node
                acc += s - (i0 + p)
        d2[b] = acc / den


@numba.njit(**_JITP)
def _interp_cubic(u, T, dx, beta, out):
    """out[:, t] = the grid field u (Sx, ny, Sz, 3) at T[:, t] by tricubic Lagrange interpolation (x, z periodic;
    in y the stencil kept inside the nodes, one-sided at the ends). beta = 1/8: component c is read as
    u_c - (dx^2/8) d_cc u_c, the inverse to O(k^4) of the two-point average from its staggered position."""
    Sx, ny, Sz = u.shape[0], u.shape[1], u.shape[2]
    y0 = 0.5 * (ny - 1)
    for t in numba.prange(T.shape[1]):
        wx = np.empty(4)
        wy = np.empty(4)
        wz = np.empty(4)
        dxx = np.empty(4)
        dyy = np.empty(4)
        dzz = np.empty(4)
        gx, gy, gz = T[0, t] / dx, T[1, t] / dx + y0, T[2, t] / dx
        ix = int(math.floor(gx)) - 1
        iy = min(max(int(math.floor(gy)) - 1, 0), ny - 4)
        iz = int(math.floor(gz)) - 1
        _lagrange4(gx, ix, wx, dxx)
        _lagrange4(gy, iy, wy, dyy)
        _lagrange4(gz, iz, wz, dzz)
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for a in range(4):
            i = (ix + a) % Sx
            for b in range(4):
                j = iy + b
                for cc in range(4):
                    k = (iz + cc) % Sz
                    w = wx[a] * wy[b] * wz[cc]
                    s0 += (w - beta * dxx[a] * wy[b] * wz[cc]) * u[i, j, k, 0]
                    s1 += (w - beta * wx[a] * dyy[b] * wz[cc]) * u[i, j, k, 1]
                    s2 += (w - beta * wx[a] * wy[b] * dzz[cc]) * u[i, j, k, 2]
        out[0, t] = s0
        out[1, t] = s1
        out[2, t] = s2


def _grid_count(length: float, dx: float, name: str) -> int:
    n = length / dx
    m = int(round(n))
    if m < 4 or abs(n - m) > 1e-9 * max(1.0, n):
        raise ParameterError(name, f"must be an integer number (>= 4) of grid spacings dx = {dx:g}, got "
                                   f"{length:g} = {n:.6g} dx")
    return m


def choose_split(half_gap: float, margin: float, cutoff: float = 4.0, alpha_dx: float = 0.5):
    """The split parameter and the grid for a membrane kept ``margin`` from the walls: alpha = cutoff / margin
    (the largest alpha, i.e. the shortest local part, whose cutoff still fits between membrane and wall) and the
    spacing dx = 2W / ny, ny = ceil(2W alpha / alpha_dx) (the Gaussian resolved by at least 1/alpha_dx spacings
    per width 1/alpha). Returns (alpha, dx, ny)."""
    if not 0 < margin < half_gap:
        raise ParameterError("margin", f"must be in (0, half_gap = {half_gap:g}), got {margin!r}")
    alpha = cutoff / margin
    ny = int(math.ceil(2 * half_gap * alpha / alpha_dx - 1e-9))
    return alpha, 2 * half_gap / ny, ny


class SlitSingleLayer:
    """The slit single-layer operator f -> u at the nodes of a closed mesh between walls at y = +-W.

    Parameters
    ----------
    faces : (F, 3) int
        Outward-oriented faces (as :mod:`softprop.models.particles.mesh`).
    half_gap : float
        W: the walls at y = +-W (length).
    box : (float, float)
        (Lx, Lz): the periodic lengths along x and z, integer multiples of ``dx``.
    dx : float
        Grid spacing of the global part; 2W / dx must be an integer (ny).
    alpha : float
        Split parameter (1/length): the Gaussian's width is 1/alpha. In (0, 1/dx]: the grid resolves the Gaussian
        (alpha dx <= 0.5 is the default of :func:`choose_split`).
    mu : float
        Viscosity.
    cutoff : float in [3, 8]
        alpha times the range of the local part and of the spreading (the discarded tails are
        ~ (2 cutoff / sqrt(pi)) exp(-cutoff^2) relative: 5e-7 at 4).
    far_points, near_levels, near_factor : as :class:`softprop.hydro.bim.SingleLayer`, for the local part.
    duffy : (n_u, n_v)
        Gauss points of the Duffy rule. G_local u is smooth in u (not constant, as the bare Stokeslet's), hence
        n_u = 4 by default.
    global_points : 1, 3, 6 or 7
        The Dunavant rule on each face whose points carry the smoothed force density to the grid (3: 7e-6 from
        the 7-point rule at 642 nodes, 4e-7 at 2562; 1 point: 1.6e-3, second order).
    mean_mode : 'periodic' | 'isolated'
        The plane-mean mode of the grid problem (see :data:`MEAN_MODES`). Irrelevant for force-free membranes.
    local_method : 'flat' | 'cells' | 'ewald'
        The local part's sum (:data:`LOCAL_METHODS`): equal to ~1e-7 of the Stokeslet; 'flat' and 'ewald' fall
        back to 'cells' at a cutoff beyond the radial polynomials' range (> ~4.8).
    ewald_alpha : float
        'ewald': the second split parameter alpha2 > alpha (1/length; 0: :data:`EWALD_ALPHA_RATIO` alpha). Its
        short part has the range cutoff / alpha2; a speed parameter only (the sum is the same).
    unstagger : bool
        Undo, to O(dx^4), the two-point averages by which the slit solver moves each force component to its
        staggered position and each velocity component back (multiplier cos(k dx/2) each way): the force of
        component c is spread with g - (dx^2/8) d_cc g and the velocity read as u_c - (dx^2/8) d_cc u_c. Their
        error, (dx^2/4) d_cc G, is the largest of the grid's second-order errors (docs/bim.md).

    Notes
    -----
    ``last_timing`` holds the split of the last evaluation: 'local', 'spread', 'solve', 'interpolate', 'global'
    (the last three summed with the mean-mode step) and 'total', in seconds; with the flat local sum also
    'local_far' (the far rule's pass over every face) and 'local_singular_near' (the singular and near faces'
    own rules, minus their far-rule share); with the ewald sum 'local_far' splits into 'local_short' (the cells'
    pass at alpha2) and 'local_band' (the gridded band).
    """

    def __init__(self, faces, half_gap: float, box, dx: float, alpha: float, mu: float = 1.0, cutoff: float = 4.0,
                 far_points: int = 7, near_levels: int = 1, near_factor: float = 2.0,
                 duffy: tuple[int, int] = (4, 8), global_points: int = 3, mean_mode: str = "periodic",
                 unstagger: bool = True, local_method: str = "flat", ewald_alpha: float = 0.0):
        if not (math.isfinite(half_gap) and half_gap > 0):
            raise ParameterError("half_gap", f"must be a finite number in (0, inf), got {half_gap!r}")
        if not (math.isfinite(dx) and dx > 0):
            raise ParameterError("dx", f"must be a finite number in (0, inf), got {dx!r}")
        if not (math.isfinite(alpha) and 0 < alpha * dx <= 1.0):
            raise ParameterError("alpha", f"must be in (0, 1/dx = {1 / dx:g}] (the grid resolves the Gaussian), "
                                          f"got {alpha!r}")
        if not 3.0 <= cutoff <= 8.0:
            raise ParameterError("cutoff", f"must be in [3, 8] (alpha times the local range), got {cutoff!r}")
        if local_method not in LOCAL_METHODS:
            raise ParameterError("local_method", f"must be one of {', '.join(LOCAL_METHODS)}, got {local_method!r}")
        if mean_mode not in MEAN_MODES:
            raise ParameterError("mean_mode", f"must be one of {', '.join(MEAN_MODES)}, got {mean_mode!r}")
        self.ny = _grid_count(2 * half_gap, dx, "half_gap")
        Lx, Lz = (float(b) for b in box)
        self.Sx, self.Sz = _grid_count(Lx, dx, "box"), _grid_count(Lz, dx, "box")
        self.W, self.Lx, self.Lz, self.dx = float(half_gap), Lx, Lz, float(dx)
        self.alpha, self.cutoff = float(alpha), float(cutoff)
        self.rc = self.cutoff / self.alpha
        if self.rc > 0.5 * min(Lx, Lz):
            raise ParameterError("alpha", f"must be >= 2 cutoff / min(Lx, Lz) = {2 * self.cutoff / min(Lx, Lz):g} "
                                          f"(the local range within half the box), got {alpha!r}")
        self.mean_mode = mean_mode
        self.unstagger = bool(unstagger)
        self._beta = 0.125 if self.unstagger else 0.0
        # the quadrature of the local part: bim's rules (their parameter checks included)
        self.op = SingleLayer(faces, mu=mu, far_points=far_points, near_levels=near_levels, near_factor=near_factor,
                              duffy=duffy)
        self.faces, self.mu = self.op.faces, self.op.mu
        self.gb, self.gw = triangle_rule(global_points)
        # the grid problem in grid units: eta' lap' u = -f with lap' = dx^2 lap, so eta' = mu / dx^2 and f per
        # physical volume
        self.solver = SlitStokes(self.Sx, self.ny, self.Sz, eta=self.mu / self.dx**2)
        self.R = int(math.ceil(self.cutoff / (self.alpha * self.dx)))
        self._lap = node_laplacian(self.ny)
        self._P = self.solver.poiseuille(1.0)
        self.last_timing: dict = {}
        self._tab = None
        self.local_method = local_method
        self._poly = None
        #: the gridded band of the "ewald" local sum (:class:`softprop.hydro.ewald_band.EwaldBand`; None for the
        #: others)
        self.band = None
        if local_method in ("flat", "ewald"):
            cq, cr, err = radial_polynomials(self.cutoff)
            if err <= RADIAL_FIT_TOL:
                self._poly = (self.cutoff**2, cq, cr)
            else:  # cutoff > ~5: the degree does not reach the tolerance
                self.local_method = "cells"
        if self.local_method == "ewald":
            from softprop.hydro.ewald_band import EwaldBand

            a2 = float(ewald_alpha) if ewald_alpha else EWALD_ALPHA_RATIO * self.alpha
            if not (math.isfinite(a2) and a2 > self.alpha):
                raise ParameterError("ewald_alpha", f"must be a finite number in (alpha = {self.alpha:g}, inf), "
                                                    f"got {ewald_alpha!r}")
            self.band = EwaldBand(self.alpha, a2, self.cutoff, periods=(Lx, None, Lz))
        #: the second split parameter of the "ewald" local sum (None for the others)
        self.ewald_alpha = None if self.band is None else self.band.alpha2

    # -- the two parts -------------------------------------------------------------------------------------
    def _table(self, umax: float) -> np.ndarray:
        """The radial table up to alpha r = umax (kept, and extended when a coarser mesh reaches farther)."""
        if self._tab is None or (self._tab.shape[0] - 2) * TABLE_STEP < umax:
            self._tab = radial_table(max(umax, self.cutoff + 1.0))
        return self._tab

    def check_margin(self, x: np.ndarray) -> None:
        """:class:`ParameterError` on ``alpha`` if a node lies within cutoff/alpha of a wall (the local part would
        leak through it and the Gaussian be cut), or on ``x`` if the membrane does not fit the box."""
        ymax = float(np.abs(x[1]).max())
        if ymax >= self.W:
            raise ParameterError("x", f"the membrane reaches a wall: max|y| = {ymax:.4g} >= W = {self.W:g}")
        if ymax + self.rc > self.W:
            need = self.cutoff / (self.W - ymax)
            raise ParameterError("alpha", f"must be >= cutoff / (W - max|y|) = {need:.4g} (the membrane within "
                                          f"cutoff/alpha of a wall), got {self.alpha:g}")
        span = x.max(axis=1) - x.min(axis=1)
        if span[0] >= self.Lx or span[2] >= self.Lz:
            raise ParameterError("x", f"the membrane's extent ({span[0]:.4g}, {span[2]:.4g}) must be below the box "
                                      f"({self.Lx:g}, {self.Lz:g})")

    def _image_shifts(self, T, Y, reach):
        """The periodic shifts (S, 3) of the points Y whose images come within ``reach`` of a target of T (the
        bounding boxes' gap in x and z; (0, 3) if none)."""
        shifts = []
        for sx in (-1, 0, 1):
            for sz in (-1, 0, 1):
                gap = 0.0
                for c, L, k in ((0, self.Lx, sx), (2, self.Lz, sz)):
                    lo, hi = Y[c].min() + k * L, Y[c].max() + k * L
                    gap = max(gap, lo - T[c].max(), T[c].min() - hi)
                if gap < reach:
                    shifts.append((sx * self.Lx, 0.0, sz * self.Lz))
        return np.ascontiguousarray(np.reshape(shifts, (-1, 3)), dtype=np.float64)

    def local(self, x, f, targets=None, tid=None):
        """The local part (3, M) at ``targets`` (3, M) (default: the nodes, with their singular faces)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        f = np.ascontiguousarray(f, dtype=np.float64)
        area, cen, diam2 = self.op.geometry(x)
        diam = np.sqrt(diam2)
        Y, Gw = self.op.far_points(x, f, area)
        nq = self.op.far[1].size
        if targets is None:
            T, tid = x, np.arange(x.shape[1], dtype=np.int64)
        else:
            T = np.ascontiguousarray(targets, dtype=np.float64)
            tid = np.full(T.shape[1], -1, np.int64) if tid is None else np.asarray(tid, np.int64)
        if self._poly is not None:
            near = math.sqrt(self.op.near2 * diam2.max())
            shifts = self._image_shifts(T, Y, self.rc)
            # the near and singular corrections see the membrane's own image only: no other image that close
            if not np.abs(self._image_shifts(T, Y, near + diam.max())).sum() > 0:
                smax, cq, cr = self._poly
                out = np.empty_like(T)
                t0 = time.perf_counter()
                if self.band is None:
                    _local_flat(T, Y, Gw, shifts, self.alpha, smax, cq, cr, out)
                else:
                    # the same far-rule sum split once more: G_local(alpha) = G_local(alpha2) (short, by cells)
                    # + the smooth band (gridded); both over the same points, so the sum is the flat one's
                    a2 = self.band.alpha2
                    lo, side, dims, start, order = face_cells(Y, self.cutoff / a2 / NEAR_CELLS)
                    Ys = np.ascontiguousarray(Y[:, order])
                    Gs = np.ascontiguousarray(Gw[:, order])
                    nc = int(math.ceil(self.cutoff / a2 / side - 1e-12))
                    _local_near(T, Ys, Gs, self._image_shifts(T, Y, self.cutoff / a2), lo, side, dims, start, nc,
                                a2, smax, cq, cr, out)
                    tn = time.perf_counter()
                    out += self.band(Y, Gw, T)
                    self.last_timing.update(local_short=tn - t0, local_band=time.perf_counter() - tn)
                t1 = time.perf_counter()
                cells = face_cells(cen, near)
                _local_fix(T, tid, x, self.faces, f, area, cen, diam2, self.op.near2, *cells, *self.op.far,
                           *self.op.near, *self.op.sing, self.alpha, self._table(self.alpha * (near + diam.max())), out)
                # the far rule's pass over every face and the singular and near faces' own rules, timed apart (the
                # issue's cost breakdown: the singular part against the rest)
                self.last_timing.update(local_far=t1 - t0, local_singular_near=time.perf_counter() - t1)
                out *= 1.0 / (8.0 * math.pi * self.mu)
                return out
        reach = max(self.rc + diam.max(), math.sqrt(self.op.near2) * diam.max())
        lo, side, dims, start, order = face_cells(cen, reach)
        Y = np.ascontiguousarray(Y.reshape(3, -1, nq)[:, order].reshape(3, -1))
        Gw = np.ascontiguousarray(Gw.reshape(3, -1, nq)[:, order].reshape(3, -1))
        out = np.empty_like(T)
        _local_kernel(T, tid, x, self.faces, f, area, cen, diam, self.op.near2, self.rc, lo, side, dims, start,
                      order, self.Lx, self.Lz, Y, Gw, nq, *self.op.near, *self.op.sing, self.alpha,
                      self._table(self.alpha * (self.rc + diam.max())), out)
        out *= 1.0 / (8.0 * math.pi * self.mu)
        return out

    def smoothed_points(self, x, f):
        """The global rule's points P (3, F Q) and their weighted forces Gw = w_q A_f f(P) (force)."""
        area = self.op.geometry(x)[0]
        P = np.einsum("cfv,qv->cfq", x[:, self.faces], self.gb).reshape(3, -1)
        Gw = (np.einsum("cfv,qv->cfq", f[:, self.faces], self.gb) * (area[:, None] * self.gw[None, :])[None])
        return np.ascontiguousarray(P), np.ascontiguousarray(Gw.reshape(3, -1))

    def global_field(self, x, f, targets=None, full=False):
        """The global part (3, M) at ``targets`` (default the nodes): the slit flow of the Gaussian-smoothed forces
        read back by tricubic interpolation. ``full``: the transforms on the whole grid (needed for targets away
        from the membrane); otherwise only the planes and x columns the Gaussians and the stencils touch."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        T = x if targets is None else np.ascontiguousarray(targets, dtype=np.float64)
        t0 = time.perf_counter()
        P, Gw = self.smoothed_points(x, f)
        P[0] %= self.Lx
        P[2] %= self.Lz
        field = self.solver.field()
        _spread_gauss(P, Gw, self.alpha, self.dx, self.R, self.cutoff, self._beta * (self.alpha * self.dx) ** 2, field)
        t1 = time.perf_counter()
        if full:
            planes, cols = None, None
        else:
            gy = np.concatenate([P[1], T[1]]) / self.dx + 0.5 * (self.ny - 1)
            planes = (int(np.floor(gy.min())) - self.R - 2, int(np.ceil(gy.max())) + self.R + 3)
            gx = np.floor(np.concatenate([P[0], T[0]]) / self.dx).astype(np.int64)
            cols = np.unique((gx[None, :] + np.arange(-self.R - 2, self.R + 3)[:, None]) % self.Sx)
        u = self.solver.solve_view(field, planes=planes, columns=cols)
        if self.mean_mode == "isolated":
            j0, j1 = (0, self.ny) if planes is None else (max(0, planes[0]), min(self.ny, planes[1]))
            fbar = field[:, j0:j1].sum(axis=(0, 2)) / (self.Sx * self.Sz)  # (planes, 3)
            fb = np.zeros((self.ny, 3))
            fb[j0:j1] = fbar
            for c in (0, 2):
                u0 = np.linalg.solve(self._lap, -fb[:, c] / self.solver.eta)
                # the solver's mode has no pressure gradient; the isolated one is the mean of that and the
                # zero-flux limit: the shift -P <u0>/(2 <P>)
                u[:, j0:j1, :, c] -= (0.5 * self._P[j0:j1] * u0.sum() / self._P.sum())[None, :, None]
        t2 = time.perf_counter()
        Tw = np.array(T)
        Tw[0] %= self.Lx
        Tw[2] %= self.Lz
        out = np.empty_like(Tw)
        _interp_cubic(u, Tw, self.dx, self._beta, out)
        t3 = time.perf_counter()
        self.last_timing.update(spread=t1 - t0, solve=t2 - t1, interpolate=t3 - t2, **{"global": t3 - t0})
        return out

    # -- the operator --------------------------------------------------------------------------------------
    def parts(self, x: np.ndarray, f: np.ndarray):
        """(u_local, u_global), each (3, N), at the nodes for the nodal density f (3, N)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        f = np.ascontiguousarray(f, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] != 3:
            raise ParameterError("x", f"must have shape (3, N), got {x.shape}")
        if f.shape != x.shape:
            raise ParameterError("f", f"must have the nodes' shape {x.shape}, got {f.shape}")
        self.check_margin(x)
        t0 = time.perf_counter()
        ul = self.local(x, f)
        t1 = time.perf_counter()
        ug = self.global_field(x, f)
        self.last_timing.update(local=t1 - t0, total=time.perf_counter() - t0)
        return ul, ug

    def __call__(self, x: np.ndarray, f: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """u (3, N) at the nodes for the nodal force density f (3, N) (force per area on the fluid)."""
        ul, ug = self.parts(x, f)
        if out is None:
            return ul + ug
        np.add(ul, ug, out=out)
        return out

    def from_forces(self, x: np.ndarray, F: np.ndarray) -> np.ndarray:
        """u (3, N) for the membrane's nodal forces F (3, N): the density F / A_a (nodal areas). The engine's
        callable: positions (3, N), forces (3, N) -> velocities (3, N)."""
        return self(x, F / nodal_areas(x, self.faces))

    def evaluate(self, x: np.ndarray, f: np.ndarray, points: np.ndarray) -> np.ndarray:
        """u (3, M) at off-surface ``points`` (3, M) (farther than ~ an edge from the surface: no near-singular
        rule; a point on a wall is read from the grid with the wall's value zero, its total the local part)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        f = np.ascontiguousarray(f, dtype=np.float64)
        pts = np.ascontiguousarray(points, dtype=np.float64)
        self.check_margin(x)
        ul = self.local(x, f, targets=pts)
        on_wall = np.abs(np.abs(pts[1]) - self.W) < 1e-12 * self.W
        ug = np.zeros_like(pts)
        if (~on_wall).any():
            inner = pts[:, ~on_wall]
            if np.abs(inner[1]).max() > self.W - 1.5 * self.dx:
                raise ParameterError("points", f"must lie on a wall or within |y| <= W - 1.5 dx = "
                                               f"{self.W - 1.5 * self.dx:g}")
            ug[:, ~on_wall] = self.global_field(x, f, targets=inner, full=True)
        return ul + ug


#: the default margin of the split (engine=bim): the local part's range cutoff/alpha fits between the wall and a
#: membrane that reaches this many radii r0 from the channel centre (the walled RBC's extent across the gap stays
#: below 1.15 r0 in the study's runs; docs/bim.md "The engine")
BIM_MARGIN_R0 = 1.3


def default_alpha(half_gap: float, r0: float, cutoff: float = 4.0, margin_r0: float = BIM_MARGIN_R0) -> float:
    """alpha = cutoff / (W - margin_r0 r0): the largest split parameter whose local range still fits between the
    wall and a membrane reaching ``margin_r0`` radii from the centre (the shortest local part, the cheapest
    surface integral). :class:`ParameterError` if no margin is left."""
    room = half_gap - margin_r0 * r0
    if not room > 0:
        raise ParameterError("bim_alpha", f"the channel (half-gap {half_gap:g}) leaves no room beyond {margin_r0:g} "
                                          f"r0 = {margin_r0 * r0:g} for the local part: set bim_alpha")
    return cutoff / room


#: the inner products of the volume correction (:func:`volume_projection`): ``area``, the lumped surface L2 norm
#: sum_a A_a |u_a|^2 (the correction is a uniform normal velocity: the mean normal flux removed, exactly for the
#: mesh's volume); ``nodes``, the plain node norm sum_a |u_a|^2 (the correction is proportional to dV/dx_a ~ A_a n_a)
VOLUME_METRICS = ("area", "nodes")


def volume_projection(x: np.ndarray, faces: np.ndarray, u: np.ndarray, metric: str = "area"):
    r"""The node velocities closest to ``u`` whose discrete volume rate is zero (docs/bim.md "Volume correction").

    The mesh volume V(X) = (1/6) sum_f x_a . (x_b x x_c) changes at the rate dV/dt = g . u, g = dV/dX. The
    minimal-norm correction in the inner product <u, w> = sum_a m_a u_a . w_a is

        u <- u - lambda g / m,    lambda = (g . u) / sum_a |g_a|^2 / m_a,

    with m_a = A_a (``metric = "area"``: the lumped surface norm; g_a / A_a is ~ the unit normal, so the
    correction is the uniform normal velocity that removes the net flux) or m_a = 1 (``"nodes"``: u - (g.u/g.g) g).
    It vanishes for the velocities that keep the mesh volume exactly: rigid motions and linear divergence-free
    fields (V(X + t A X) = det(1 + t A) V).

    Parameters
    ----------
    x : (3, N) float
        Node positions (length).
    faces : (F, 3) int
        Outward-oriented faces.
    u : (3, N) float
        Node velocities (length / time).
    metric : 'area' | 'nodes'
        The inner product, see :data:`VOLUME_METRICS`.

    Returns
    -------
    v : (3, N) float
        The corrected velocities (a new array), g . v = 0 to round-off.
    rate : float
        g . u, the volume rate of ``u`` removed (length^3 / time).
    """
    if metric not in VOLUME_METRICS:
        raise ParameterError("metric", f"must be one of {', '.join(VOLUME_METRICS)}, got {metric!r}")
    g = volume_gradient(x, faces)
    m = nodal_areas(x, faces) if metric == "area" else np.ones(x.shape[1])
    rate = float((g * u).sum())
    lam = rate / float(((g * g).sum(0) / m).sum())
    return u - lam * (g / m), rate


def restore_volume(x: np.ndarray, faces: np.ndarray, target: float, metric: str = "area",
                   iterations: int = 2) -> np.ndarray:
    """Positions (3, N) near x with the mesh volume ``target``: Newton steps along the volume gradient in the
    metric of :func:`volume_projection`, x <- x - (V(x) - target) (g / m) / sum_a |g_a|^2 / m_a (the
    projection method for an invariant after a step, Hairer, Lubich & Wanner, Geometric Numerical Integration,
    sec. IV.4: it keeps the scheme's order). With the area metric the displacement is a uniform normal one. Each
    step squares the relative error; two take a step's O(1e-5) to round-off.

    Parameters
    ----------
    x : (3, N) float
        Node positions after a step (length).
    faces : (F, 3) int
        Outward-oriented faces.
    target : float
        The volume to restore (length^3), e.g. the volume before the step.
    metric : 'area' | 'nodes'
        As :func:`volume_projection`.
    iterations : int
        Newton steps.

    Returns
    -------
    (3, N) float, C-contiguous: the projected positions (a new array).
    """
    from softprop.models.particles.mesh import volume

    if metric not in VOLUME_METRICS:
        raise ParameterError("metric", f"must be one of {', '.join(VOLUME_METRICS)}, got {metric!r}")
    y = np.array(x, dtype=np.float64, order="C")
    for _ in range(int(iterations)):
        g = volume_gradient(y, faces)
        m = nodal_areas(y, faces) if metric == "area" else np.ones(y.shape[1])
        y -= (volume(y, faces) - target) / float(((g * g).sum(0) / m).sum()) * (g / m)
    return y


class SlitBimSystem:
    """Right-hand side dX/dt of a membrane between the slit walls by the boundary-integral method (engine=bim):
    the plane Poiseuille flow of the drive, exact at the nodes, plus the slit single layer of the membrane's force
    density (:class:`SlitSingleLayer`; viscosity ratio 1, the paper's cells). No kernel, no grid at the membrane:
    the velocity is the Stokes solution of the surface forces, divergence-free up to the quadrature.

    The same interface as :class:`softprop.hydro.slit.SlitSystem` (``velocity(x, amp)``, ``rhs(t, x)``,
    ``max_rate``, ``particle``, ``waveform``, ``eta``, ``n_eval``, ``frozen``, ``solver.w``), so the slit engine's
    schemes, stability checks and bookkeeping drive it unchanged.

    Parameters
    ----------
    particle : ParticleType
        Node positions in grid units, y from the channel centre, x and z in the periodic box.
    op : SlitSingleLayer
        The slit single layer of the particle's faces in the run's box (dx = 1: the slit engine's grid).
    waveform : Waveform
        u~(t), the centre-line velocity of the background flow.
    frozen : bool
        Node velocities are their rigid-body projection (as the slit engine's).
    volume_correction : 'area' | 'nodes' | None
        Project the node velocities (background flow included) onto a zero discrete volume rate
        (:func:`volume_projection`, the inner product named; default the lumped surface norm: a uniform normal
        velocity). The collocated single layer's normal flux does not integrate to zero on the flat mesh (an
        O(h^2) quadrature and geometry error, largest for the rough nodal forces of constant-strain elements);
        the correction removes it and converges with the mesh at that order (docs/bim.md "Volume
        correction"). None: the raw single layer (for measuring the method's own conservation).

    Attributes
    ----------
    last_volume_rate : float
        g . u of the last evaluation before the correction (length^3 / time; the raw method's volume rate).
    last_correction : float
        max_a |correction_a| / max_a |u_a - u_bg(x_a)| (Euclidean norms per node) of the last evaluation: the
        correction relative to the membrane's own (disturbance) velocity; 0 without the correction.
    """

    def __init__(self, particle, op: SlitSingleLayer, waveform, frozen: bool = False,
                 volume_correction: str | None = "area"):
        if volume_correction is not None and volume_correction not in VOLUME_METRICS:
            raise ParameterError("volume_correction", f"must be one of {', '.join(VOLUME_METRICS)} or None, got "
                                                      f"{volume_correction!r}")
        self.particle = particle
        self.op = op
        self.waveform = waveform
        self.frozen = frozen
        self.volume_correction = volume_correction
        self.n_eval = 0
        self.last_volume_rate = 0.0
        self.last_correction = 0.0
        self._F = np.zeros((3, particle.n_beads))

    @property
    def eta(self) -> float:
        return self.op.mu

    @property
    def solver(self):
        """The grid solver of the smooth part (its ``w`` is the channel's half-gap in grid units)."""
        return self.op.solver

    def disturbance(self, x: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Node velocities (3, N) of the node forces F (3, N) at x (the membrane's own flow)."""
        return self.op.from_forces(np.ascontiguousarray(x), F)

    def velocity(self, x: np.ndarray, amp: float) -> np.ndarray:
        """Node velocities (3, N) at flow amplitude ``amp`` (the centre-line velocity u~)."""
        self.n_eval += 1
        F = self.particle.forces(x, self._F)
        v = self.disturbance(x, F)
        own = float(np.sqrt((v * v).sum(0)).max())
        v[0] += amp * (1.0 - (x[1] / self.op.W) ** 2)
        if self.volume_correction is not None:
            # on the total: the plane Poiseuille flow's nodal values carry an O(h^2) flux of their own
            w, self.last_volume_rate = volume_projection(x, self.op.faces, v, self.volume_correction)
            self.last_correction = float(np.sqrt(((w - v) ** 2).sum(0)).max()) / own if own > 0 else 0.0
            v = w
        else:
            self.last_volume_rate = float((volume_gradient(x, self.op.faces) * v).sum())
        if self.frozen:
            from softprop.hydro.rigid import rigid_projection

            return rigid_projection(x, v)
        return v

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.velocity(x, self.waveform(t))

    def max_rate(self, x: np.ndarray, iterations: int = 30, seed: int = 0) -> float:
        """The largest relaxation rate (1/time) of the membrane at x, as the slit engine's
        (:func:`softprop.hydro.slit.largest_rate` on the slit single layer's disturbance velocity)."""
        return largest_rate(self.disturbance, self.particle, x, iterations, seed)
