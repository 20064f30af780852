"""Free-space boundary-integral core: the Stokes single layer of a closed triangulated membrane (docs/bim.md).

    u(x_i) = 1/(8 pi mu) \\int_S G(x_i, y) . f(y) dS_y,   G_jk(r) = delta_jk / |r| + r_j r_k / |r|^3,  r = x - y

(the Stokeslet / Oseen tensor; Pozrikidis 1992). ``f`` is the force per area the membrane
exerts on the fluid (the negative of the fluid's traction on it; with Pozrikidis' traction convention
u = -1/(8 pi mu) \\int G . f_traction). A membrane's nodal forces F_a (= -dE/dx_a) give the nodal density
f_a = F_a / A_a, A_a the nodal area (a third of the adjacent faces), so that \\int f dS = sum_a F_a exactly.

Discretisation: flat triangles, ``f`` linear on each (nodal values); the velocity is evaluated at the nodes.
Per (target, face) pair one of three rules on the face:

* *singular* (the target is a vertex of the face): the Duffy map y = x_i + u[(1 - v)(p_1 - x_i) + v(p_2 - x_i)],
  dS = 2A u du dv, removes the 1/r singularity; on a flat face G u is independent of u, so a 2-point Gauss rule
  in u is exact and the smooth v-direction converges exponentially (``duffy`` = (n_u, n_v));
* *near* (face centroid within ``near_factor`` face diameters): the far rule on 4^``near_levels`` sub-triangles;
* *far*: a Dunavant rule (``far_points`` = 1, 3, 6 or 7: degree 1, 2, 4, 5).

The kernels (numba, ``prange`` over targets: a flat far sum over all the far points, then per target the
corrections of its singular and near faces) are O(N F Q) direct sums; :func:`single_layer_numpy` is the same
quadrature in plain numpy (the benchmark's baseline and the kernels' check).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from softprop.errors import ParameterError

_JIT_SERIAL = dict(cache=True, error_model="numpy")
_JIT = dict(_JIT_SERIAL, parallel=True)
_JIT_FAST = dict(_JIT, fastmath=True)  # the flat far sum only: lets its reduction vectorise

# Dunavant (1985) symmetric rules on the triangle: barycentric points (Q, 3), weights summing to 1
_A6, _B6 = 0.445948490915965, 0.091576213509771
_W6A, _W6B = 0.223381589678011, 0.109951743655322
_A7, _B7 = 0.059715871789770, 0.797426985353087
_W7A, _W7B = 0.132394152788506, 0.125939180544827


def _perm3(a: float) -> list:
    """The three points (a, b, b), (b, a, b), (b, b, a), b = (1 - a)/2."""
    b = (1 - a) / 2
    return [(a, b, b), (b, a, b), (b, b, a)]


def triangle_rule(points: int) -> tuple[np.ndarray, np.ndarray]:
    """Dunavant rule: ``points`` = 1 (degree 1), 3 (2), 6 (4), 7 (5). Returns (bary (Q, 3), weights (Q,))."""
    if points == 1:
        return np.array([[1 / 3, 1 / 3, 1 / 3]]), np.array([1.0])
    if points == 3:
        return np.array(_perm3(2 / 3)), np.full(3, 1 / 3)
    if points == 6:
        b = np.array(_perm3(1 - 2 * _A6) + _perm3(1 - 2 * _B6))
        return b, np.array([_W6A] * 3 + [_W6B] * 3)
    if points == 7:
        b = np.array([[1 / 3, 1 / 3, 1 / 3]] + _perm3(_A7) + _perm3(_B7))
        return b, np.array([0.225] + [_W7A] * 3 + [_W7B] * 3)
    raise ParameterError("far_points", f"must be 1, 3, 6 or 7, got {points!r}")


def refined_rule(points: int, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """The rule ``points`` on the 4^levels congruent sub-triangles of the midpoint subdivision."""
    b0, w0 = triangle_rule(points)
    tris = [np.eye(3)]  # each sub-triangle by the barycentric coordinates of its 3 corners (rows)
    for _ in range(levels):
        new = []
        for t in tris:
            m01, m12, m20 = (t[0] + t[1]) / 2, (t[1] + t[2]) / 2, (t[2] + t[0]) / 2
            new += [np.array(c) for c in ([t[0], m01, m20], [m01, t[1], m12], [m20, m12, t[2]], [m01, m12, m20])]
        tris = new
    bary = np.concatenate([b0 @ t for t in tris])
    w = np.concatenate([w0 / len(tris)] * len(tris))
    return np.ascontiguousarray(bary), np.ascontiguousarray(w)


def duffy_rule(n_u: int = 2, n_v: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Duffy rule for a face whose vertex 0 is the singular point: bary (Q, 3), weights (Q,) summing to 1.

    lambda_0 = 1 - u, lambda_1 = u (1 - v), lambda_2 = u v, weight w_u w_v u * 2 (the factor 2A u of dS, with
    the face area A applied by the kernel as for the other rules). The 1/r of G is cancelled by the u.
    """
    gu, wu = np.polynomial.legendre.leggauss(n_u)
    gv, wv = np.polynomial.legendre.leggauss(n_v)
    u, wu = (gu + 1) / 2, wu / 2
    v, wv = (gv + 1) / 2, wv / 2
    U, V = np.meshgrid(u, v, indexing="ij")
    W = np.outer(wu, wv) * U * 2.0
    bary = np.stack([1 - U, U * (1 - V), U * V], axis=-1).reshape(-1, 3)
    return np.ascontiguousarray(bary), np.ascontiguousarray(W.ravel())


def face_areas(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = x[:, faces[:, 0]], x[:, faces[:, 1]], x[:, faces[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a, axis=0), axis=0)


def nodal_areas(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A_a = a third of the areas of the faces around node a (the integral of its hat function)."""
    A = np.zeros(x.shape[1])
    np.add.at(A, faces.ravel(), np.repeat(face_areas(x, faces) / 3.0, 3))
    return A


def nodal_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit area-weighted vertex normals (3, N) (outward for outward-oriented faces)."""
    a, b, c = x[:, faces[:, 0]], x[:, faces[:, 1]], x[:, faces[:, 2]]
    fn = np.cross(b - a, c - a, axis=0)
    n = np.zeros_like(x)
    for k in range(3):
        np.add.at(n, (slice(None), faces[:, k]), fn)
    return n / np.linalg.norm(n, axis=0)


def volume_gradient(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """dV/dx_a (3, N) of the mesh volume (1/6) sum_f x_a . (x_b x x_c): dV/dt = sum_a u_a . dV/dx_a."""
    a, b, c = x[:, faces[:, 0]], x[:, faces[:, 1]], x[:, faces[:, 2]]
    g = np.zeros_like(x)
    for k, (p, q) in enumerate(((b, c), (c, a), (a, b))):
        np.add.at(g, (slice(None), faces[:, k]), np.cross(p, q, axis=0) / 6.0)
    return g


@numba.njit(**_JIT_FAST)
def _far_kernel(x, Y, Gw, out):
    """out[:, i] = sum_m G(x_i - Y_m) . Gw_m over all the far rule's points (the far rule on every face; Gw is
    the density there times the weight and face area). Flat and contiguous: the loop vectorises."""
    n = x.shape[1]
    m_pts = Y.shape[1]
    for i in numba.prange(n):
        xi0, xi1, xi2 = x[0, i], x[1, i], x[2, i]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for m in range(m_pts):
            r0 = xi0 - Y[0, m]
            r1 = xi1 - Y[1, m]
            r2 = xi2 - Y[2, m]
            g0, g1, g2 = Gw[0, m], Gw[1, m], Gw[2, m]
            ir = 1.0 / math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            s = (r0 * g0 + r1 * g1 + r2 * g2) * ir * ir * ir
            a0 += g0 * ir + r0 * s
            a1 += g1 * ir + r1 * s
            a2 += g2 * ir + r2 * s
        out[0, i] = a0
        out[1, i] = a1
        out[2, i] = a2


@numba.njit(**_JIT_SERIAL)
def _rule_on_face(xi0, xi1, xi2, x, f, ia, ib, ic, A, B, W):
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for q in range(W.shape[0]):
        la, lb, lc = B[q, 0], B[q, 1], B[q, 2]
        r0 = xi0 - (la * x[0, ia] + lb * x[0, ib] + lc * x[0, ic])
        r1 = xi1 - (la * x[1, ia] + lb * x[1, ib] + lc * x[1, ic])
        r2 = xi2 - (la * x[2, ia] + lb * x[2, ib] + lc * x[2, ic])
        g0 = la * f[0, ia] + lb * f[0, ib] + lc * f[0, ic]
        g1 = la * f[1, ia] + lb * f[1, ib] + lc * f[1, ic]
        g2 = la * f[2, ia] + lb * f[2, ib] + lc * f[2, ic]
        ir = 1.0 / math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        wq = W[q] * A * ir
        s = (r0 * g0 + r1 * g1 + r2 * g2) * ir * ir
        a0 += wq * (g0 + r0 * s)
        a1 += wq * (g1 + r1 * s)
        a2 += wq * (g2 + r2 * s)
    return a0, a1, a2


def face_cells(cen: np.ndarray, cutoff: float, max_cells: int = 1 << 20):
    """A cell list of the face centroids (3, F) with cells of side >= ``cutoff``: (origin (3,), side, dims (3,),
    start (ncells + 1,), order (F,)) -- the faces of cell c are order[start[c]:start[c + 1]]."""
    lo = cen.min(axis=1) - 1e-9 * (1.0 + np.abs(cen).max())
    span = cen.max(axis=1) - lo
    side = max(float(cutoff), 1e-300)
    while True:
        dims = np.maximum(1, np.floor(span / side).astype(np.int64) + 1)
        if int(np.prod(dims)) <= max_cells:
            break
        side *= 1.5
    c = np.minimum(np.floor((cen - lo[:, None]) / side).astype(np.int64), (dims - 1)[:, None])
    cid = (c[0] * dims[1] + c[1]) * dims[2] + c[2]
    order = np.argsort(cid, kind="stable")
    start = np.searchsorted(cid[order], np.arange(int(np.prod(dims)) + 1))
    return lo, side, dims, start.astype(np.int64), order.astype(np.int64)


@numba.njit(**_JIT)
def _correction_kernel(x, faces, f, area, cen, diam2, near2, lo, side, dims, start, order,
                       fb, fw, nb, nw, sb, sw, out):
    """out[:, i] += (own rule - far rule) over the faces touching node i (Duffy) and the near faces (refined),
    found among the centroids of the 27 cells around the target (the cell side is the largest near radius)."""
    n = x.shape[1]
    for i in numba.prange(n):
        xi0, xi1, xi2 = x[0, i], x[1, i], x[2, i]
        k0 = int(math.floor((xi0 - lo[0]) / side))
        k1 = int(math.floor((xi1 - lo[1]) / side))
        k2 = int(math.floor((xi2 - lo[2]) / side))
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
                            d0 = xi0 - cen[0, e]
                            d1 = xi1 - cen[1, e]
                            d2 = xi2 - cen[2, e]
                            if d0 * d0 + d1 * d1 + d2 * d2 >= near2 * diam2[e]:
                                continue
                        A = area[e]
                        s0, s1, s2 = _rule_on_face(xi0, xi1, xi2, x, f, ia, ib, ic, A, fb, fw)
                        if touch:
                            # rotate so that the target is vertex 0 (the integral does not depend on the
                            # orientation)
                            if ib == i:
                                ia, ib, ic = ib, ic, ia
                            elif ic == i:
                                ia, ib, ic = ic, ia, ib
                            t0, t1, t2 = _rule_on_face(xi0, xi1, xi2, x, f, ia, ib, ic, A, sb, sw)
                        else:
                            t0, t1, t2 = _rule_on_face(xi0, xi1, xi2, x, f, ia, ib, ic, A, nb, nw)
                        c0 += t0 - s0
                        c1 += t1 - s1
                        c2 += t2 - s2
        out[0, i] += c0
        out[1, i] += c1
        out[2, i] += c2


class SingleLayer:
    """The single-layer operator f -> u at the nodes of a closed mesh with faces ``faces`` (F, 3).

    Parameters
    ----------
    faces : (F, 3) int, outward-oriented (as softprop.models.particles.mesh)
    mu : viscosity
    far_points : Dunavant rule on the regular faces (1, 3, 6, 7)
    near_levels, near_factor : faces whose centroid lies within ``near_factor`` times their diameter (longest
        edge) of the target get the far rule on 4^near_levels sub-triangles
    duffy : (n_u, n_v) Gauss-Legendre points of the Duffy rule on the faces touching the target
    """

    def __init__(self, faces, mu: float = 1.0, far_points: int = 7, near_levels: int = 1, near_factor: float = 2.0,
                 duffy: tuple[int, int] = (2, 8)):
        if not mu > 0:
            raise ParameterError("mu", f"must be > 0, got {mu!r}")
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.mu = float(mu)
        self.far = triangle_rule(far_points)
        self.near = refined_rule(far_points, int(near_levels))
        self.sing = duffy_rule(*duffy)
        if not near_factor >= 1.0:
            raise ParameterError("near_factor", f"must be >= 1 (the near radius covers the singular faces), got "
                                 f"{near_factor!r}")
        self.near2 = float(near_factor) ** 2

    def geometry(self, x):
        f = self.faces
        a, b, c = x[:, f[:, 0]], x[:, f[:, 1]], x[:, f[:, 2]]
        area = face_areas(x, f)
        cen = np.ascontiguousarray((a + b + c) / 3.0)
        diam2 = np.max([((b - a) ** 2).sum(0), ((c - b) ** 2).sum(0), ((a - c) ** 2).sum(0)], axis=0)
        return area, cen, diam2

    def far_points(self, x, f, area):
        """The far rule's points Y (3, F Q) on every face and the weighted density Gw = w_q A_f f(Y) there."""
        b, w = self.far
        Y = np.einsum("cfv,qv->cfq", x[:, self.faces], b).reshape(3, -1)
        Gw = (np.einsum("cfv,qv->cfq", f[:, self.faces], b) * (area[:, None] * w[None, :])[None]).reshape(3, -1)
        return np.ascontiguousarray(Y), np.ascontiguousarray(Gw)

    def __call__(self, x: np.ndarray, f: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """u (3, N) at the nodes for the nodal force density f (3, N) (force per area on the fluid)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        f = np.ascontiguousarray(f, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] != 3:
            raise ParameterError("x", f"must have shape (3, N), got {x.shape}")
        if f.shape != x.shape:
            raise ParameterError("f", f"must have the nodes' shape {x.shape}, got {f.shape}")
        out = np.empty_like(x) if out is None else out
        area, cen, diam2 = self.geometry(x)
        Y, Gw = self.far_points(x, f, area)
        _far_kernel(x, Y, Gw, out)
        # a face touching a node has its centroid within 2/3 of its diameter of it: near_factor >= 1 makes the
        # near radius cover the singular faces too
        cells = face_cells(cen, math.sqrt(self.near2 * diam2.max()))
        _correction_kernel(x, self.faces, f, area, cen, diam2, self.near2, *cells, *self.far, *self.near, *self.sing,
                           out)
        out *= 1.0 / (8.0 * math.pi * self.mu)
        return out

    def from_forces(self, x: np.ndarray, F: np.ndarray) -> np.ndarray:
        """u (3, N) for the membrane's nodal forces F (3, N): the density F / A_a (nodal areas)."""
        return self(x, F / nodal_areas(x, self.faces))


def single_layer_numpy(op: SingleLayer, x: np.ndarray, f: np.ndarray, chunk: int | None = None) -> np.ndarray:
    """The same quadrature as :class:`SingleLayer` in plain numpy: the far rule on every face for a chunk of
    targets at once (dense), then, per (target, face) pair that is singular or near, the far rule's share
    replaced by the pair's own rule. The benchmark's baseline and the kernel's check."""
    faces = op.faces
    n, nf = x.shape[1], faces.shape[0]
    area, cen, diam2 = op.geometry(x)
    P = x[:, faces]  # (3, F, 3): component, face, vertex
    Fv = f[:, faces]

    def points(bary, idx=None):
        p = P if idx is None else P[:, idx]
        g = Fv if idx is None else Fv[:, idx]
        return np.einsum("cfv,qv->cfq", p, bary), np.einsum("cfv,qv->cfq", g, bary)

    def stokeslet(xt, y, g, w):  # xt (3, T) targets, y, g (3, T, Q) or (3, M) broadcast, w weights
        r = xt[..., None] - y
        ir = 1.0 / np.sqrt((r * r).sum(0))
        s = (r * g).sum(0) * ir * ir
        return ((g + r * s[None]) * (w * ir)[None]).sum(-1)

    fb, fw = op.far
    Y, G = points(fb)
    Wf = (area[:, None] * fw[None, :]).ravel()
    Y, G = Y.reshape(3, -1), G.reshape(3, -1)
    out = np.zeros_like(x)
    if chunk is None:  # a (3, chunk, F Q) temporary of at most ~50 MB
        chunk = max(1, int(2e6 // Y.shape[1]))
    for s in range(0, n, chunk):
        t = slice(s, min(n, s + chunk))
        out[:, t] = stokeslet(x[:, t], Y[:, None, :], G[:, None, :], Wf[None, :])
    # the pairs with their own rule
    pchunk = max(1, int(2e6 // nf))
    for s in range(0, n, pchunk):
        t = np.arange(s, min(n, s + pchunk))
        dd = ((x[:, t, None] - cen[:, None, :]) ** 2).sum(0)
        touch = (faces[None, :, :] == t[:, None, None]).any(-1)
        near = (dd < op.near2 * diam2[None, :]) & ~touch
        for mask, (bary, w) in ((near, op.near), (touch, (None, None))):
            ti, fi = np.nonzero(mask)
            if ti.size == 0:
                continue
            tg = x[:, t[ti]]
            yf, gf = points(fb, fi)
            corr = -stokeslet(tg, yf, gf, area[fi, None] * fw[None, :])
            if w is None:  # singular: vertices rotated so that the target is vertex 0
                bary, w = op.sing
                k = np.argmax(faces[fi] == t[ti, None], axis=1)
                order = (np.arange(3)[None, :] + k[:, None]) % 3
                idx = faces[fi[:, None], order]
                yp = np.einsum("cfv,qv->cfq", x[:, idx], bary)
                gp = np.einsum("cfv,qv->cfq", f[:, idx], bary)
            else:
                yp, gp = points(bary, fi)
            corr += stokeslet(tg, yp, gp, area[fi, None] * w[None, :])
            np.add.at(out, (slice(None), t[ti]), corr)
    return out / (8.0 * math.pi * op.mu)


def sphere_mesh(subdivisions: int, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Icosphere nodes (3, N) on the sphere of ``radius`` and its faces."""
    from softprop.models.particles.mesh import icosphere

    v, f = icosphere(subdivisions)
    return np.ascontiguousarray(v * radius), f


def solve_density(op: SingleLayer, x: np.ndarray, u: np.ndarray, rtol: float = 1e-8, maxiter: int = 200):
    """The nodal density f (3, N) whose single layer is ``u`` (3, N) at the nodes: the first-kind equation by
    GMRES (scipy) on a matrix-free operator.

    The continuous operator has the null space f = n (\\int G . n dS = 0 on a closed surface), so the discrete
    one is nearly singular along the normals; the operator solved is f -> SL[f] + n \\int f . n dS / |S|
    (the deflation of the normal null space: it leaves the solution unchanged when \\int u . n dS = 0, the rigid motions, and
    removes the null space). Returns (f, info) with info = dict(iterations, residual).
    """
    from scipy.sparse.linalg import LinearOperator, gmres

    n3 = x.size
    nrm = nodal_normals(x, op.faces)
    A = nodal_areas(x, op.faces)
    S = A.sum()
    count = [0]

    def mv(v):
        count[0] += 1
        f = v.reshape(3, -1)
        return (op(x, f) + nrm * ((f * nrm).sum(0) * A).sum() / S).ravel()

    L = LinearOperator((n3, n3), matvec=mv, dtype=np.float64)
    b = np.ascontiguousarray(u, dtype=np.float64).ravel()
    sol, code = gmres(L, b, rtol=rtol, restart=min(n3, 100), maxiter=maxiter)
    res = float(np.linalg.norm(mv(sol) - b) / np.linalg.norm(b))
    return sol.reshape(3, -1), {"iterations": count[0] - 1, "residual": res, "converged": code == 0}


def shear_rhs(op: SingleLayer, forces, rate: float):
    """dx/dt = u_inf(x) + SL[F / A](x), u_inf = rate * y e_x (viscosity ratio 1: the interior and exterior
    share mu, so the membrane moves with the single layer of its own forces; no double layer)."""

    def rhs(x):
        u = op.from_forces(x, forces(x))
        u[0] += rate * x[1]
        return u

    return rhs


def heun(rhs, x0: np.ndarray, dt: float, steps: int, every: int = 0, callback=None) -> np.ndarray:
    """Explicit second-order Runge-Kutta (Heun): ``steps`` steps of ``dt`` from x0; ``callback(k, x)`` every
    ``every`` steps. Returns the final positions."""
    x = np.array(x0, dtype=np.float64, order="C")
    for k in range(1, steps + 1):
        k1 = rhs(x)
        k2 = rhs(x + dt * k1)
        x = x + 0.5 * dt * (k1 + k2)
        if not np.isfinite(x).all():
            raise FloatingPointError(f"non-finite positions at step {k} (dt = {dt:g} too large?)")
        if every and callback is not None and k % every == 0:
            callback(k, x)
    return x
