r"""Membrane energies and forces of triangulated closed surfaces (supplement, "Treatment of the soft particles").

Terms (all act on x of shape (3, N)):

* :class:`VolumeConservation` — :math:`E_V = (\kappa_V / V_0)(V - V_0)^2`.
* :class:`InPlaneStrain` — :math:`E_S = \sum_f A_f^{(0)} \varepsilon(I_1, I_2)` with linear (constant-strain)
  triangles; :math:`I_1 = \lambda_1^2 + \lambda_2^2 - 2`, :math:`I_2 = \lambda_1^2\lambda_2^2 - 1` from the
  right Cauchy-Green tensor of each face. Laws in :data:`STRAIN_LAWS`: ``neo_hookean``
  :math:`\tfrac{\kappa_S}{2}(I_1 - 1 + \tfrac{1}{I_2 + 1})` and ``skalak``
  :math:`\tfrac{\kappa_S}{12}(I_1^2 + 2I_1 - 2I_2) + \tfrac{\kappa_\alpha}{12} I_2^2`.
* :class:`DihedralBending` — :math:`\tfrac{\kappa_B}{2}\sum_{\langle ij\rangle}(1 - \cos\beta_{ij})`, β the angle
  between the normals of the two faces sharing an edge.
* :class:`MeyerBending` — the Meyer et al. (2003) discrete Helfrich force of the supplement,
  :math:`\mathbf F_i = 2\kappa_B[\Delta_s H + 2H(H^2 - K)] A_i^{mixed} \hat n_i` with H_0 = 0. It is not
  the exact gradient of a discrete energy (``exact_gradient = False``); :func:`helfrich_energy` is the discrete
  energy :math:`2\kappa_B \sum_i H_i^2 A_i` it approximates the gradient of.
* :class:`JuelicherBending` — Jülicher's (1996) discrete Helfrich energy :math:`2\kappa_B \sum_i M_i^2 / A_i`,
  :math:`M_i = \tfrac14\sum_j l_{ij}\theta_{ij}`, the same continuum energy and kappa_B as Meyer's, with its exact
  gradient (barycentric or mixed vertex areas).

Small-deformation moduli (linearised, checked in the tests): Neo-Hookean shear modulus = kappa_S, area
modulus 3 kappa_S; the paper's Skalak form has shear modulus kappa_S / 3 and area modulus
(kappa_S + 2 kappa_alpha)/3 (docs/membranes.md).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from softprop.models.mechanics.base import Term, register

_JIT = dict(cache=True, error_model="numpy")

NEO_HOOKEAN = 0
SKALAK = 1
STRAIN_LAWS = {"neo_hookean": NEO_HOOKEAN, "skalak": SKALAK}


# ---------------------------------------------------------------------------------------------- volume
@numba.njit(**_JIT)
def _volume(x, faces):
    v = 0.0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        v += (x[0, a] * (x[1, b] * x[2, c] - x[2, b] * x[1, c])
              + x[1, a] * (x[2, b] * x[0, c] - x[0, b] * x[2, c])
              + x[2, a] * (x[0, b] * x[1, c] - x[1, b] * x[0, c]))
    return v / 6.0


@numba.njit(**_JIT)
def _volume_forces(x, faces, coef, out):
    # dV/dx_a = (x_b x x_c)/6 for every face containing a (cyclically)
    for f in range(faces.shape[0]):
        for r in range(3):
            a = faces[f, r]
            b = faces[f, (r + 1) % 3]
            c = faces[f, (r + 2) % 3]
            out[0, a] -= coef * (x[1, b] * x[2, c] - x[2, b] * x[1, c]) / 6.0
            out[1, a] -= coef * (x[2, b] * x[0, c] - x[0, b] * x[2, c]) / 6.0
            out[2, a] -= coef * (x[0, b] * x[1, c] - x[1, b] * x[0, c]) / 6.0


@register
class VolumeConservation(Term):
    """E_V = (kappa_V / V0) (V - V0)^2 (kappa_V: energy / volume... as in the paper)."""

    name = "volume"

    def __init__(self, faces, kappa_V: float, V0: float):
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.kappa_V = float(kappa_V)
        self.V0 = float(V0)

    def volume(self, x):
        return float(_volume(x, self.faces))

    def energy(self, x):
        return self.kappa_V / self.V0 * (self.volume(x) - self.V0) ** 2

    def add_forces(self, x, out):
        dV = self.volume(x) - self.V0
        _volume_forces(x, self.faces, 2.0 * self.kappa_V / self.V0 * dV, out)

    def stiffness(self):
        return 2.0 * self.kappa_V / self.V0 * (self.V0 ** (2.0 / 3.0)) ** 2 / self.faces.shape[0]


# ---------------------------------------------------------------------------------------------- strain
@numba.njit(**_JIT)
def _strain_density(law, I1, I2, kS, ka):
    if law == 0:
        return 0.5 * kS * (I1 - 1.0 + 1.0 / (I2 + 1.0)), 0.5 * kS, -0.5 * kS / ((I2 + 1.0) ** 2)
    w = kS / 12.0 * (I1 * I1 + 2.0 * I1 - 2.0 * I2) + ka / 12.0 * I2 * I2
    return w, kS / 12.0 * (2.0 * I1 + 2.0), -kS / 6.0 + ka / 6.0 * I2


@numba.njit(**_JIT)
def _strain(x, faces, M, detP2, A0, law, kS, ka, out, dens, want_forces, want_dens):
    e = 0.0
    for f in range(faces.shape[0]):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        q1x = x[0, b] - x[0, a]
        q1y = x[1, b] - x[1, a]
        q1z = x[2, b] - x[2, a]
        q2x = x[0, c] - x[0, a]
        q2y = x[1, c] - x[1, a]
        q2z = x[2, c] - x[2, a]
        g11 = q1x * q1x + q1y * q1y + q1z * q1z
        g12 = q1x * q2x + q1y * q2y + q1z * q2z
        g22 = q2x * q2x + q2y * q2y + q2z * q2z
        m11, m12, m22 = M[f, 0], M[f, 1], M[f, 2]
        # tr C = tr(G M), det C = det G / det(P)^2 with P the rest edge matrix
        trC = g11 * m11 + 2.0 * g12 * m12 + g22 * m22
        detC = (g11 * g22 - g12 * g12) / detP2[f]
        w, w1, w2 = _strain_density(law, trC - 2.0, detC - 1.0, kS, ka)
        e += A0[f] * w
        if want_dens:
            dens[f] = w
        if want_forces:
            s2 = w2 / detP2[f]
            # dE/dq1 = A0 [w1 (2 m11 q1 + 2 m12 q2) + w2/detP^2 (2 g22 q1 - 2 g12 q2)]
            c11 = A0[f] * (2.0 * w1 * m11 + 2.0 * s2 * g22)
            c12 = A0[f] * (2.0 * w1 * m12 - 2.0 * s2 * g12)
            c22 = A0[f] * (2.0 * w1 * m22 + 2.0 * s2 * g11)
            fbx = -(c11 * q1x + c12 * q2x)
            fby = -(c11 * q1y + c12 * q2y)
            fbz = -(c11 * q1z + c12 * q2z)
            fcx = -(c12 * q1x + c22 * q2x)
            fcy = -(c12 * q1y + c22 * q2y)
            fcz = -(c12 * q1z + c22 * q2z)
            out[0, b] += fbx
            out[1, b] += fby
            out[2, b] += fbz
            out[0, c] += fcx
            out[1, c] += fcy
            out[2, c] += fcz
            out[0, a] -= fbx + fcx
            out[1, a] -= fby + fcy
            out[2, a] -= fbz + fcz
    return e


#: placeholders for the outputs a kernel call does not want (never written: the want_* flags are False)
_NO_FORCES = np.empty((3, 0))
_NO_DENSITY = np.empty(0)


@register
class InPlaneStrain(Term):
    """Hyperelastic in-plane strain with constant-strain triangles.

    Parameters
    ----------
    faces : (F, 3) int
    reference : (3, N) rest positions (the rest geometry is computed once here)
    law : 'neo_hookean' | 'skalak'
    kappa_S : float
        Strain modulus (energy / area).
    kappa_alpha : float
        Area-dilation modulus of the Skalak law (energy / area); ignored by Neo-Hookean.
    """

    name = "strain"

    def __init__(self, faces, reference, law="neo_hookean", kappa_S=1.0, kappa_alpha=0.0):
        if law not in STRAIN_LAWS:
            from softprop.errors import ParameterError

            raise ParameterError("law", f"must be one of {', '.join(STRAIN_LAWS)}, got {law!r}")
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.law = law
        self.law_id = STRAIN_LAWS[law]
        self.kappa_S = float(kappa_S)
        self.kappa_alpha = float(kappa_alpha)
        X = np.asarray(reference, float)
        p1 = X[:, self.faces[:, 1]] - X[:, self.faces[:, 0]]
        p2 = X[:, self.faces[:, 2]] - X[:, self.faces[:, 0]]
        # rest Gram matrix H = P^T P; M = P^-1 P^-T = H^-1 in any orthonormal in-plane basis
        h11 = (p1 * p1).sum(0)
        h12 = (p1 * p2).sum(0)
        h22 = (p2 * p2).sum(0)
        det = h11 * h22 - h12 * h12
        self.M = np.ascontiguousarray(np.stack([h22 / det, -h12 / det, h11 / det], 1))
        self.detP2 = np.ascontiguousarray(det)
        self.A0 = np.ascontiguousarray(0.5 * np.sqrt(det))

    def _kernel(self, x, out, dens, want_forces, want_dens):
        return _strain(x, self.faces, self.M, self.detP2, self.A0, self.law_id, self.kappa_S, self.kappa_alpha,
                       out, dens, want_forces, want_dens)

    def energy(self, x):
        # pure: nothing of the evaluation is kept on the term (the empty arrays are never written)
        return float(self._kernel(x, _NO_FORCES, _NO_DENSITY, False, False))

    def add_forces(self, x, out):
        self._kernel(x, out, _NO_DENSITY, True, False)

    def energy_density(self, x) -> np.ndarray:
        """Strain energy per undeformed area of each face, (F,)."""
        dens = np.empty(self.faces.shape[0])
        self._kernel(x, _NO_FORCES, dens, False, True)
        return dens

    def small_strain_moduli(self) -> tuple[float, float]:
        """(shear modulus, area-dilation modulus) of the linearised law."""
        if self.law == "neo_hookean":
            return self.kappa_S, 3.0 * self.kappa_S
        return self.kappa_S / 3.0, (self.kappa_S + 2.0 * self.kappa_alpha) / 3.0

    def stiffness(self):
        mu, K = self.small_strain_moduli()
        return 6.0 * (mu + K)

    def inverted_faces(self, x) -> np.ndarray:
        """Indices of faces whose area collapsed below 1e-6 of the rest area (inversion/degeneracy)."""
        a, b, c = (x[:, self.faces[:, i]] for i in range(3))
        A = 0.5 * np.linalg.norm(np.cross(b - a, c - a, axis=0), axis=0)
        return np.nonzero(A < 1e-6 * self.A0)[0]


# ---------------------------------------------------------------------------------------------- dihedral
@numba.njit(**_JIT)
def _dihedral(x, quads, kB, out, want_forces):
    e = 0.0
    for q in range(quads.shape[0]):
        i, j, k, l = quads[q, 0], quads[q, 1], quads[q, 2], quads[q, 3]
        # face 1 (i, j, k): N1 = (j - i) x (k - i); face 2 (j, i, l): N2 = (i - j) x (l - j)
        ax, ay, az = x[0, j] - x[0, i], x[1, j] - x[1, i], x[2, j] - x[2, i]
        bx, by, bz = x[0, k] - x[0, i], x[1, k] - x[1, i], x[2, k] - x[2, i]
        n1x, n1y, n1z = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        cx, cy, cz = x[0, i] - x[0, j], x[1, i] - x[1, j], x[2, i] - x[2, j]
        dx, dy, dz = x[0, l] - x[0, j], x[1, l] - x[1, j], x[2, l] - x[2, j]
        n2x, n2y, n2z = cy * dz - cz * dy, cz * dx - cx * dz, cx * dy - cy * dx
        l1 = math.sqrt(n1x * n1x + n1y * n1y + n1z * n1z)
        l2 = math.sqrt(n2x * n2x + n2y * n2y + n2z * n2z)
        cb = (n1x * n2x + n1y * n2y + n1z * n2z) / (l1 * l2)
        e += 0.5 * kB * (1.0 - cb)
        if not want_forces:
            continue
        # dE/dcos = -kB/2; g = dcos/dN
        s = -0.5 * kB
        g1x = s * (n2x / (l1 * l2) - cb * n1x / (l1 * l1))
        g1y = s * (n2y / (l1 * l2) - cb * n1y / (l1 * l1))
        g1z = s * (n2z / (l1 * l2) - cb * n1z / (l1 * l1))
        g2x = s * (n1x / (l1 * l2) - cb * n2x / (l2 * l2))
        g2y = s * (n1y / (l1 * l2) - cb * n2y / (l2 * l2))
        g2z = s * (n1z / (l1 * l2) - cb * n2z / (l2 * l2))
        # N = (p - o) x (r - o): dE/dp = (r - o) x g, dE/dr = g x (p - o), dE/do = -(dE/dp + dE/dr)
        # face 1: o = i, p = j, r = k
        fjx, fjy, fjz = by * g1z - bz * g1y, bz * g1x - bx * g1z, bx * g1y - by * g1x
        fkx, fky, fkz = g1y * az - g1z * ay, g1z * ax - g1x * az, g1x * ay - g1y * ax
        # face 2: o = j, p = i, r = l
        gix, giy, giz = dy * g2z - dz * g2y, dz * g2x - dx * g2z, dx * g2y - dy * g2x
        glx, gly, glz = g2y * cz - g2z * cy, g2z * cx - g2x * cz, g2x * cy - g2y * cx
        out[0, j] -= fjx - gix - glx
        out[1, j] -= fjy - giy - gly
        out[2, j] -= fjz - giz - glz
        out[0, k] -= fkx
        out[1, k] -= fky
        out[2, k] -= fkz
        out[0, i] -= -(fjx + fkx) + gix
        out[1, i] -= -(fjy + fky) + giy
        out[2, i] -= -(fjz + fkz) + giz
        out[0, l] -= glx
        out[1, l] -= gly
        out[2, l] -= glz
    return e


@register
class DihedralBending(Term):
    """(kappa_B / 2) sum over edges (1 - cos beta) (Gompper & Kroll), flat at rest."""

    name = "dihedral_bending"

    def __init__(self, dihedral_quads, kappa_B: float):
        self.quads = np.ascontiguousarray(dihedral_quads, dtype=np.int64)
        self.kappa_B = float(kappa_B)

    def energy(self, x):
        return float(_dihedral(x, self.quads, self.kappa_B, _NO_FORCES, False))

    def add_forces(self, x, out):
        _dihedral(x, self.quads, self.kappa_B, out, True)

    def stiffness(self):
        return 12.0 * self.kappa_B


# ---------------------------------------------------------------------------------------------- Meyer
@numba.njit(**_JIT)
def _meyer_geometry(x, faces, n_vert):
    """Mixed areas, cot-Laplacian of x (supplement sign: sum w (x_i - x_j)), angle-weighted normals,
    angle sums, and the per-face cotangents (F, 3) (cot of the angle at each corner)."""
    A = np.zeros(n_vert)
    L = np.zeros((3, n_vert))
    nrm = np.zeros((3, n_vert))
    ang = np.zeros(n_vert)
    cots = np.zeros((faces.shape[0], 3))
    for f in range(faces.shape[0]):
        v = (faces[f, 0], faces[f, 1], faces[f, 2])
        # face normal (unnormalised) = e2 x e0 ... use (v1 - v0) x (v2 - v0)
        ux, uy, uz = x[0, v[1]] - x[0, v[0]], x[1, v[1]] - x[1, v[0]], x[2, v[1]] - x[2, v[0]]
        wx, wy, wz = x[0, v[2]] - x[0, v[0]], x[1, v[2]] - x[1, v[0]], x[2, v[2]] - x[2, v[0]]
        nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        dbl = math.sqrt(nx * nx + ny * ny + nz * nz)
        af = 0.5 * dbl
        theta = np.empty(3)
        for r in range(3):
            # angle at corner r between edges to the other two corners
            p, q = v[(r + 1) % 3], v[(r + 2) % 3]
            ax_, ay_, az_ = x[0, p] - x[0, v[r]], x[1, p] - x[1, v[r]], x[2, p] - x[2, v[r]]
            bx_, by_, bz_ = x[0, q] - x[0, v[r]], x[1, q] - x[1, v[r]], x[2, q] - x[2, v[r]]
            dot = ax_ * bx_ + ay_ * by_ + az_ * bz_
            cot = dot / dbl
            cots[f, r] = cot
            theta[r] = math.atan2(dbl, dot)
        obtuse = -1
        for r in range(3):
            if theta[r] > 0.5 * math.pi:
                obtuse = r
        for r in range(3):
            i = v[r]
            j = v[(r + 1) % 3]
            k = v[(r + 2) % 3]
            # edge (j, k) is opposite corner r: weight cot(theta_r)
            c = cots[f, r]
            for d in range(3):
                L[d, j] += c * (x[d, j] - x[d, k])
                L[d, k] += c * (x[d, k] - x[d, j])
            ang[i] += theta[r]
            for d in range(3):
                nrm[d, i] += theta[r] * (nx, ny, nz)[d] / dbl
            if obtuse < 0:
                lij2 = (x[0, i] - x[0, j]) ** 2 + (x[1, i] - x[1, j]) ** 2 + (x[2, i] - x[2, j]) ** 2
                lik2 = (x[0, i] - x[0, k]) ** 2 + (x[1, i] - x[1, k]) ** 2 + (x[2, i] - x[2, k]) ** 2
                # Voronoi area: edges ij (opposite k) and ik (opposite j)
                A[i] += 0.125 * (lij2 * cots[f, (r + 2) % 3] + lik2 * cots[f, (r + 1) % 3])
            elif obtuse == r:
                A[i] += 0.5 * af
            else:
                A[i] += 0.25 * af
    for i in range(n_vert):
        s = math.sqrt(nrm[0, i] ** 2 + nrm[1, i] ** 2 + nrm[2, i] ** 2)
        for d in range(3):
            nrm[d, i] /= s
            L[d, i] /= 2.0 * A[i]
    return A, L, nrm, ang, cots


@numba.njit(**_JIT)
def _meyer_forces(x, faces, kB, lap_sign, out, H_out, K_out):
    n = x.shape[1]
    A, L, nrm, ang, cots = _meyer_geometry(x, faces, n)
    H = np.empty(n)
    for i in range(n):
        H[i] = 0.5 * (L[0, i] * nrm[0, i] + L[1, i] * nrm[1, i] + L[2, i] * nrm[2, i])
        K_out[i] = (2.0 * math.pi - ang[i]) / A[i]
        H_out[i] = H[i]
    LH = np.zeros(n)
    for f in range(faces.shape[0]):
        for r in range(3):
            j = faces[f, (r + 1) % 3]
            k = faces[f, (r + 2) % 3]
            c = cots[f, r]
            LH[j] += c * (H[j] - H[k])
            LH[k] += c * (H[k] - H[j])
    for i in range(n):
        # LH uses the supplement's sign, sum w (H_i - H_j) = -(Laplace-Beltrami of H); the exact gradient
        # of the discrete Helfrich energy needs +Laplace-Beltrami, i.e. lap_sign = -1 (docs/membranes.md)
        lap = lap_sign * LH[i] / (2.0 * A[i])
        mag = 2.0 * kB * (lap + 2.0 * H[i] * (H[i] * H[i] - K_out[i])) * A[i]
        for d in range(3):
            out[d, i] += mag * nrm[d, i]


def helfrich_energy(x, faces, kappa_B) -> float:
    """Discrete Helfrich energy 2 kappa_B sum_i H_i^2 A_i (H0 = 0) with Meyer's H and mixed areas."""
    A, L, nrm, _, _ = _meyer_geometry(np.ascontiguousarray(x), faces, x.shape[1])
    H = 0.5 * (L * nrm).sum(0)
    return float(2.0 * kappa_B * (H * H * A).sum())


def curvatures(x, faces):
    """(H, K, A_mixed, normals) at every vertex (Meyer et al. 2003 operators)."""
    n = x.shape[1]
    A, L, nrm, ang, _ = _meyer_geometry(np.ascontiguousarray(x), faces, n)
    H = 0.5 * (L * nrm).sum(0)
    K = (2 * np.pi - ang) / A
    return H, K, A, nrm


@numba.njit(**_JIT)
def _remove_rigid(x, F):
    n = x.shape[1]
    c = np.zeros(3)
    m = np.zeros(3)
    for i in range(n):
        for d in range(3):
            c[d] += x[d, i]
            m[d] += F[d, i]
    c /= n
    m /= n
    # torque tau = sum r x F and the inertia-like tensor I = sum (|r|^2 1 - r r^T), r about the centre
    tau = np.zeros(3)
    I = np.zeros((3, 3))
    for i in range(n):
        r0, r1, r2 = x[0, i] - c[0], x[1, i] - c[1], x[2, i] - c[2]
        f0, f1, f2 = F[0, i] - m[0], F[1, i] - m[1], F[2, i] - m[2]
        tau[0] += r1 * f2 - r2 * f1
        tau[1] += r2 * f0 - r0 * f2
        tau[2] += r0 * f1 - r1 * f0
        rr = r0 * r0 + r1 * r1 + r2 * r2
        I[0, 0] += rr - r0 * r0
        I[1, 1] += rr - r1 * r1
        I[2, 2] += rr - r2 * r2
        I[0, 1] -= r0 * r1
        I[0, 2] -= r0 * r2
        I[1, 2] -= r1 * r2
    I[1, 0], I[2, 0], I[2, 1] = I[0, 1], I[0, 2], I[1, 2]
    # I w = tau by the adjugate (I is symmetric positive definite for any non-collinear set of nodes)
    a00 = I[1, 1] * I[2, 2] - I[1, 2] * I[2, 1]
    a01 = I[0, 2] * I[2, 1] - I[0, 1] * I[2, 2]
    a02 = I[0, 1] * I[1, 2] - I[0, 2] * I[1, 1]
    a11 = I[0, 0] * I[2, 2] - I[0, 2] * I[2, 0]
    a12 = I[0, 2] * I[1, 0] - I[0, 0] * I[1, 2]
    a22 = I[0, 0] * I[1, 1] - I[0, 1] * I[1, 0]
    det = I[0, 0] * a00 + I[0, 1] * a01 + I[0, 2] * a02
    w0 = (a00 * tau[0] + a01 * tau[1] + a02 * tau[2]) / det
    w1 = (a01 * tau[0] + a11 * tau[1] + a12 * tau[2]) / det
    w2 = (a02 * tau[0] + a12 * tau[1] + a22 * tau[2]) / det
    for i in range(n):
        r0, r1, r2 = x[0, i] - c[0], x[1, i] - c[1], x[2, i] - c[2]
        F[0, i] -= m[0] + (w1 * r2 - w2 * r1)
        F[1, i] -= m[1] + (w2 * r0 - w0 * r2)
        F[2, i] -= m[2] + (w0 * r1 - w1 * r0)


def remove_net_force_and_torque(x, F):
    """Project out the rigid-body part (net force, net torque about the centre) of a force field, in place.

    Parameters
    ----------
    x : ndarray, shape (3, N)
        Node positions.
    F : ndarray, shape (3, N), C-contiguous float64
        Forces; on return F - m - w x r with m the mean force and w solving I w = tau (I = sum |r|^2 1 - r r^T,
        tau the torque about the centre), so that the sum of F and of r x F vanish.

    Returns
    -------
    ndarray
        F (the same array).
    """
    _remove_rigid(np.ascontiguousarray(x, dtype=np.float64), F)
    return F


@register
class MeyerBending(Term):
    """Meyer et al. discrete Helfrich bending force (not an exact gradient).

    ``momentum_correction`` (default True) removes the small net force and torque the discrete operator
    leaves (it vanishes with refinement; measured in the tests), so the internal force is momentum-free.
    ``literal=True`` uses the supplement's eq. as printed, whose Laplacian term has the opposite sign
    (its Delta_s is defined with (chi_i - chi_j)); that force points up the energy gradient. Default False:
    F = 2 kappa_B [Delta_LB H + 2H(H^2 - K)] A n, which matches -grad of the discrete Helfrich energy.
    """

    name = "meyer_bending"
    exact_gradient = False

    def __init__(self, faces, kappa_B: float, momentum_correction: bool = True, literal: bool = False):
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.kappa_B = float(kappa_B)
        self.momentum_correction = momentum_correction
        self.lap_sign = 1.0 if literal else -1.0

    def energy(self, x):
        return helfrich_energy(x, self.faces, self.kappa_B)

    def add_forces(self, x, out):
        n = x.shape[1]
        # the kernel's curvature outputs are per call (the term keeps no state of an evaluation)
        H, K = np.empty(n), np.empty(n)
        if self.momentum_correction:
            F = np.zeros_like(x)
            _meyer_forces(x, self.faces, self.kappa_B, self.lap_sign, F, H, K)
            out += remove_net_force_and_torque(x, F)
        else:
            _meyer_forces(x, self.faces, self.kappa_B, self.lap_sign, out, H, K)

    def stiffness(self):
        return 50.0 * self.kappa_B


# ---------------------------------------------------------------------------------------------- Jülicher
@numba.njit(**_JIT)
def _vertex_areas(x, faces, mixed, A):
    """A (N,) += each vertex's area: a third of its faces' (barycentric), or Meyer's mixed Voronoi area."""
    for f in range(faces.shape[0]):
        v0, v1, v2 = faces[f, 0], faces[f, 1], faces[f, 2]
        ux, uy, uz = x[0, v1] - x[0, v0], x[1, v1] - x[1, v0], x[2, v1] - x[2, v0]
        wx, wy, wz = x[0, v2] - x[0, v0], x[1, v2] - x[1, v0], x[2, v2] - x[2, v0]
        nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        dbl = math.sqrt(nx * nx + ny * ny + nz * nz)
        if not mixed:
            for r in range(3):
                A[faces[f, r]] += dbl / 6.0
            continue
        obtuse = -1
        for r in range(3):
            p, q, o = faces[f, r], faces[f, (r + 1) % 3], faces[f, (r + 2) % 3]
            if ((x[0, q] - x[0, p]) * (x[0, o] - x[0, p]) + (x[1, q] - x[1, p]) * (x[1, o] - x[1, p])
                    + (x[2, q] - x[2, p]) * (x[2, o] - x[2, p])) < 0.0:
                obtuse = r
        for r in range(3):
            if obtuse < 0:
                # the Voronoi share of the two edges at corner r: (1/8) (L_rq cot_o + L_ro cot_q)
                p, q, o = faces[f, r], faces[f, (r + 1) % 3], faces[f, (r + 2) % 3]
                for (a, b, c) in ((p, q, o), (p, o, q)):
                    L = (x[0, a] - x[0, b]) ** 2 + (x[1, a] - x[1, b]) ** 2 + (x[2, a] - x[2, b]) ** 2
                    D = ((x[0, a] - x[0, c]) * (x[0, b] - x[0, c]) + (x[1, a] - x[1, c]) * (x[1, b] - x[1, c])
                         + (x[2, a] - x[2, c]) * (x[2, b] - x[2, c]))
                    A[p] += 0.125 * L * D / dbl
            elif obtuse == r:
                A[faces[f, r]] += 0.25 * dbl
            else:
                A[faces[f, r]] += 0.125 * dbl


@numba.njit(**_JIT)
def _area_forces(x, faces, mixed, w, out):
    """out += grad of sum_i w_i A_i (A_i of :func:`_vertex_areas`), w (N,) per-vertex weights."""
    for f in range(faces.shape[0]):
        v0, v1, v2 = faces[f, 0], faces[f, 1], faces[f, 2]
        ux, uy, uz = x[0, v1] - x[0, v0], x[1, v1] - x[1, v0], x[2, v1] - x[2, v0]
        wx, wy, wz = x[0, v2] - x[0, v0], x[1, v2] - x[1, v0], x[2, v2] - x[2, v0]
        nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        dbl = math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx / dbl, ny / dbl, nz / dbl
        obtuse = -1
        if mixed:
            for r in range(3):
                p, q, o = faces[f, r], faces[f, (r + 1) % 3], faces[f, (r + 2) % 3]
                if ((x[0, q] - x[0, p]) * (x[0, o] - x[0, p]) + (x[1, q] - x[1, p]) * (x[1, o] - x[1, p])
                        + (x[2, q] - x[2, p]) * (x[2, o] - x[2, p])) < 0.0:
                    obtuse = r
        if not mixed or obtuse >= 0:
            # sum_r w_r A_r = c A_f: barycentric c = (w0 + w1 + w2)/3; obtuse w_o/2 + (w_q + w_r)/4
            if not mixed:
                c = (w[v0] + w[v1] + w[v2]) / 3.0
            else:
                c = 0.25 * (w[v0] + w[v1] + w[v2]) + 0.25 * w[faces[f, obtuse]]
            # dA_f/dx_p = (1/2) n x (x_o - x_q) for the corners (p, q, o) in cyclic order
            for r in range(3):
                p, q, o = faces[f, r], faces[f, (r + 1) % 3], faces[f, (r + 2) % 3]
                vx, vy, vz = x[0, o] - x[0, q], x[1, o] - x[1, q], x[2, o] - x[2, q]
                out[0, p] += c * 0.5 * (ny * vz - nz * vy)
                out[1, p] += c * 0.5 * (nz * vx - nx * vz)
                out[2, p] += c * 0.5 * (nx * vy - ny * vx)
            continue
        # Voronoi: sum_r w_r A_r = (1/8) sum over corners c of (w_a + w_b) L_ab cot_c, (a, b) the edge opposite c;
        # cot_c = D_c / |N| with D_c = (x_a - x_c).(x_b - x_c), |N| = 2 A_f
        for r in range(3):
            c_, a, b = faces[f, r], faces[f, (r + 1) % 3], faces[f, (r + 2) % 3]
            beta = 0.125 * (w[a] + w[b])
            eax, eay, eaz = x[0, a] - x[0, c_], x[1, a] - x[1, c_], x[2, a] - x[2, c_]
            ebx, eby, ebz = x[0, b] - x[0, c_], x[1, b] - x[1, c_], x[2, b] - x[2, c_]
            D = eax * ebx + eay * eby + eaz * ebz
            cot = D / dbl
            dx_, dy_, dz_ = x[0, a] - x[0, b], x[1, a] - x[1, b], x[2, a] - x[2, b]
            L = dx_ * dx_ + dy_ * dy_ + dz_ * dz_
            # beta cot dL: dL/dx_a = 2 (x_a - x_b) = -dL/dx_b
            g = beta * cot * 2.0
            out[0, a] += g * dx_
            out[1, a] += g * dy_
            out[2, a] += g * dz_
            out[0, b] -= g * dx_
            out[1, b] -= g * dy_
            out[2, b] -= g * dz_
            # beta L dcot = beta L (dD - cot d|N|) / |N|
            h = beta * L / dbl
            out[0, a] += h * ebx
            out[1, a] += h * eby
            out[2, a] += h * ebz
            out[0, b] += h * eax
            out[1, b] += h * eay
            out[2, b] += h * eaz
            out[0, c_] -= h * (eax + ebx)
            out[1, c_] -= h * (eay + eby)
            out[2, c_] -= h * (eaz + ebz)
            # d|N|/dx_p = n x (x_o - x_q) for the corners (p, q, o) in cyclic order
            hc = h * cot
            for s_ in range(3):
                p, q, o = faces[f, s_], faces[f, (s_ + 1) % 3], faces[f, (s_ + 2) % 3]
                vx, vy, vz = x[0, o] - x[0, q], x[1, o] - x[1, q], x[2, o] - x[2, q]
                out[0, p] -= hc * (ny * vz - nz * vy)
                out[1, p] -= hc * (nz * vx - nx * vz)
                out[2, p] -= hc * (nx * vy - ny * vx)


@numba.njit(**_JIT)
def _juelicher(x, faces, quads, kB, mixed, out, want_forces, M, A):
    """E = 2 kB sum_i M_i^2 / A_i with M_i = (1/4) sum_j l_ij theta_ij and A_i a third of the adjacent faces'
    area (or the mixed Voronoi area); with want_forces, adds -dE/dx into out. M and A (N,) are filled."""
    n = x.shape[1]
    nq = quads.shape[0]
    for i in range(n):
        M[i] = 0.0
        A[i] = 0.0
    _vertex_areas(x, faces, mixed, A)
    theta = np.empty(nq)
    length = np.empty(nq)
    for q in range(nq):
        i, j, k, l = quads[q, 0], quads[q, 1], quads[q, 2], quads[q, 3]
        # face 1 (i, j, k): N1 = (j - i) x (k - i); face 2 (j, i, l): N2 = (i - j) x (l - j); both outward
        ex, ey, ez = x[0, j] - x[0, i], x[1, j] - x[1, i], x[2, j] - x[2, i]
        bx, by, bz = x[0, k] - x[0, i], x[1, k] - x[1, i], x[2, k] - x[2, i]
        dx, dy, dz = x[0, l] - x[0, j], x[1, l] - x[1, j], x[2, l] - x[2, j]
        n1x, n1y, n1z = ey * bz - ez * by, ez * bx - ex * bz, ex * by - ey * bx
        n2x, n2y, n2z = -ey * dz + ez * dy, -ez * dx + ex * dz, -ex * dy + ey * dx
        le = math.sqrt(ex * ex + ey * ey + ez * ez)
        l1 = math.sqrt(n1x * n1x + n1y * n1y + n1z * n1z)
        l2 = math.sqrt(n2x * n2x + n2y * n2y + n2z * n2z)
        cs = (n1x * n2x + n1y * n2y + n1z * n2z) / (l1 * l2)
        # signed: positive where the surface is convex at the edge (n1 x n2 along e)
        sn = ((n1y * n2z - n1z * n2y) * ex + (n1z * n2x - n1x * n2z) * ey + (n1x * n2y - n1y * n2x) * ez) \
            / (l1 * l2 * le)
        th = math.atan2(sn, cs)
        theta[q] = th
        length[q] = le
        M[i] += 0.25 * le * th
        M[j] += 0.25 * le * th
    e = 0.0
    for i in range(n):
        e += M[i] * M[i] / A[i]
    e *= 2.0 * kB
    if not want_forces:
        return e
    # dE = 2 kB sum_i [(2 M_i / A_i) dM_i - (M_i / A_i)^2 dA_i]; F = -dE/dx
    for q in range(nq):
        i, j, k, l = quads[q, 0], quads[q, 1], quads[q, 2], quads[q, 3]
        c = 2.0 * kB * 0.25 * (2.0 * M[i] / A[i] + 2.0 * M[j] / A[j])
        ex, ey, ez = x[0, j] - x[0, i], x[1, j] - x[1, i], x[2, j] - x[2, i]
        bx, by, bz = x[0, k] - x[0, i], x[1, k] - x[1, i], x[2, k] - x[2, i]
        dx, dy, dz = x[0, l] - x[0, j], x[1, l] - x[1, j], x[2, l] - x[2, j]
        n1x, n1y, n1z = ey * bz - ez * by, ez * bx - ex * bz, ex * by - ey * bx
        n2x, n2y, n2z = -ey * dz + ez * dy, -ez * dx + ex * dz, -ex * dy + ey * dx
        le = length[q]
        s1 = n1x * n1x + n1y * n1y + n1z * n1z
        s2 = n2x * n2x + n2y * n2y + n2z * n2z
        # d theta / d x_k = -l N1/|N1|^2, d theta / d x_l = -l N2/|N2|^2; the edge's ends share them by the
        # fractions lam_k, lam_l of the opposite corners' projections on the edge (translation invariance)
        gkx, gky, gkz = -le * n1x / s1, -le * n1y / s1, -le * n1z / s1
        glx, gly, glz = -le * n2x / s2, -le * n2y / s2, -le * n2z / s2
        lk = (bx * ex + by * ey + bz * ez) / (le * le)
        ll = ((x[0, l] - x[0, i]) * ex + (x[1, l] - x[1, i]) * ey + (x[2, l] - x[2, i]) * ez) / (le * le)
        # c (theta dl + l dtheta): dl/dx_j = e/l = -dl/dx_i
        ct = c * theta[q] / le
        cl = c * le
        out[0, k] -= cl * gkx
        out[1, k] -= cl * gky
        out[2, k] -= cl * gkz
        out[0, l] -= cl * glx
        out[1, l] -= cl * gly
        out[2, l] -= cl * glz
        out[0, i] -= -cl * ((1.0 - lk) * gkx + (1.0 - ll) * glx) - ct * ex
        out[1, i] -= -cl * ((1.0 - lk) * gky + (1.0 - ll) * gly) - ct * ey
        out[2, i] -= -cl * ((1.0 - lk) * gkz + (1.0 - ll) * glz) - ct * ez
        out[0, j] -= -cl * (lk * gkx + ll * glx) + ct * ex
        out[1, j] -= -cl * (lk * gky + ll * gly) + ct * ey
        out[2, j] -= -cl * (lk * gkz + ll * glz) + ct * ez
    w = np.empty(n)
    for i in range(n):
        w[i] = 2.0 * kB * (M[i] / A[i]) ** 2
    _area_forces(x, faces, mixed, w, out)
    return e


#: the vertex areas of :class:`JuelicherBending` (``area``)
JUELICHER_AREAS = ("barycentric", "mixed")


def juelicher_curvature(x, faces, dihedral_quads, area="barycentric"):
    """(H, A) at every vertex of Jülicher's discretisation: H_i = M_i / A_i with M_i = (1/4) sum_j l_ij theta_ij
    (theta the signed dihedral angle, positive where convex) and A_i a third of the adjacent faces' area
    (``area="barycentric"``) or Meyer's mixed Voronoi area (``"mixed"``)."""
    n = x.shape[1]
    M, A = np.empty(n), np.empty(n)
    _juelicher(np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(faces, dtype=np.int64),
               np.ascontiguousarray(dihedral_quads, dtype=np.int64), 1.0, area == "mixed", _NO_FORCES, False, M, A)
    return M / A, A


@register
class JuelicherBending(Term):
    r"""Jülicher's (1996) edge-based discrete Helfrich energy with H_0 = 0, and its exact gradient.

    :math:`E = 2\kappa_B \sum_i M_i^2 / A_i` with :math:`M_i = \tfrac14 \sum_{j} l_{ij}\theta_{ij}` (the vertex's
    share of Steiner's integrated mean curvature :math:`\tfrac12\sum_e l_e\theta_e`, θ the signed dihedral angle
    between the outward normals of the edge's two faces) and :math:`A_i = \tfrac13\sum_{f \ni i} A_f`. So
    :math:`H_i = M_i / A_i` is the mean curvature (1/R on a sphere) and E is the discrete
    :math:`2\kappa_B \int H^2 dA = (\kappa_B/2)\int (2H)^2 dA` of :class:`MeyerBending` (8 π κ_B for a sphere).
    The force is -grad E exactly (dihedral-angle, edge-length and face-area gradients); no rigid-body projection
    is needed (E is invariant under translations and rotations, so its gradient has no net force or torque).

    ``area="mixed"`` takes Meyer's mixed Voronoi area for A_i instead (Voronoi on non-obtuse faces, half/quarter
    of the face on obtuse ones): H_i then converges at every vertex, also at the icosphere's five-fold ones,
    where the barycentric H_i stays 14.6% off (docs/membranes.md). E stays continuous (the mixed area is
    continuous where a face turns obtuse) and the force is its exact gradient away from right angles.

    Parameters
    ----------
    faces : (F, 3) int, outward-oriented
    dihedral_quads : (E, 4) int, ``MeshTopology.dihedral`` of the faces
    kappa_B : float
        Bending modulus (energy), the kB of ``E_B = 2 kB int H^2 dA``.
    area : {'barycentric', 'mixed'}
        The vertex area A_i (Jülicher's barycentric third, or Meyer's mixed Voronoi area).
    """

    name = "juelicher_bending"

    def __init__(self, faces, dihedral_quads, kappa_B: float, area: str = "barycentric"):
        if area not in JUELICHER_AREAS:
            from softprop.errors import ParameterError

            raise ParameterError("area", f"must be one of {', '.join(JUELICHER_AREAS)}, got {area!r}")
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.quads = np.ascontiguousarray(dihedral_quads, dtype=np.int64)
        self.kappa_B = float(kappa_B)
        self.area = area

    def _kernel(self, x, out, want_forces):
        n = x.shape[1]
        return _juelicher(x, self.faces, self.quads, self.kappa_B, self.area == "mixed", out, want_forces,
                          np.empty(n), np.empty(n))

    def energy(self, x):
        return float(self._kernel(x, _NO_FORCES, False))

    def add_forces(self, x, out):
        self._kernel(x, out, True)

    def stiffness(self):
        return 50.0 * self.kappa_B
