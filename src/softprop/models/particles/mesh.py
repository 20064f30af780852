"""Closed triangle meshes: icosphere, the biconcave red-blood-cell shape, and topology built once.

Vertices are returned as (3, N) arrays (the engine's layout); faces as (F, 3)
int arrays, counter-clockwise seen from outside (outward normals).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from softprop.errors import ParameterError


def icosahedron():
    t = (1 + 5**0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    return v / np.linalg.norm(v, axis=1)[:, None], f


def icosphere(subdivisions: int = 3):
    """Unit icosphere: 10 * 4^s + 2 vertices, 20 * 4^s faces (s = 3: 642, 1280).

    Returns
    -------
    vertices : (3, N) ndarray on the unit sphere
    faces : (F, 3) int ndarray, outward-oriented

    Built once per level (a pure function of it; a validation or a sweep builds many capsules, 10 ms each) and
    returned as fresh copies, so a caller may change them.
    """
    if not (isinstance(subdivisions, (int, np.integer)) and 0 <= subdivisions <= 7):
        raise ParameterError("subdivisions", f"must be an integer in [0, 7], got {subdivisions!r}")
    v, f = _icosphere(int(subdivisions))
    return v.copy(), f.copy()


@functools.lru_cache(maxsize=8)
def _icosphere(subdivisions: int):
    v, f = icosahedron()
    verts = [tuple(p) for p in v]
    for _ in range(subdivisions):
        cache: dict = {}
        new_faces = []

        def mid(i, j):
            key = (min(i, j), max(i, j))
            if key not in cache:
                p = (np.asarray(verts[i]) + np.asarray(verts[j])) / 2
                p /= np.linalg.norm(p)
                verts.append(tuple(p))
                cache[key] = len(verts) - 1
            return cache[key]

        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new_faces += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        f = np.array(new_faces)
    return np.ascontiguousarray(np.array(verts).T), np.asarray(f, dtype=np.int64)


def mean_edge_length(x, faces) -> float:
    e = MeshTopology(faces, x.shape[1]).edges
    return float(np.linalg.norm(x[:, e[:, 0]] - x[:, e[:, 1]], axis=0).mean())


def biconcave(unit_sphere: np.ndarray, r0: float, C0=0.207, C2=2.003, C4=-1.123) -> np.ndarray:
    """Map unit-sphere nodes onto the Evans-Fung biconcave disc, symmetry axis along x (supplement).

    x = +-(r0/2) sqrt(1 - rho^2) (C0 + C2 rho^2 + C4 rho^4), rho = sqrt(y^2 + z^2) (unit sphere),
    y, z scaled by r0: the large diameter is 2 r0.
    """
    s = np.asarray(unit_sphere, float)
    y, z = s[1], s[2]
    rho2 = np.clip(y * y + z * z, 0.0, 1.0)
    xs = np.sign(s[0]) * 0.5 * r0 * np.sqrt(1 - rho2) * (C0 + C2 * rho2 + C4 * rho2 * rho2)
    return np.ascontiguousarray(np.vstack([xs, r0 * y, r0 * z]))


@dataclass
class MeshTopology:
    """Topology of a closed, oriented, manifold triangle mesh, computed once.

    Attributes
    ----------
    faces : (F, 3) int
    edges : (E, 2) int, each undirected edge once (i < j)
    dihedral : (E, 4) int, (i, j, k, l): edge (i, j), k opposite in the face where i -> j is
        counter-clockwise, l opposite in the other; normals (j-i)x(k-i) and (i-j)x(l-j) point out
    """

    faces: np.ndarray
    n_vertices: int

    def __post_init__(self):
        f = np.asarray(self.faces, dtype=np.int64)
        if f.ndim != 2 or f.shape[1] != 3:
            raise ParameterError("faces", f"must have shape (F, 3), got {f.shape}")
        if f.min() < 0 or f.max() >= self.n_vertices:
            raise ParameterError("faces", f"vertex indices must be in [0, {self.n_vertices})")
        self.faces = np.ascontiguousarray(f)
        directed: dict = {}
        for fi, (a, b, c) in enumerate(f):
            for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):
                if (i, j) in directed:
                    raise ParameterError("mesh", f"non-manifold or inconsistently oriented: directed edge "
                                         f"({i}, {j}) appears twice")
                directed[(i, j)] = (fi, k)
        edges, dih = [], []
        for (i, j), (fi, k) in directed.items():
            if i < j:
                if (j, i) not in directed:
                    raise ParameterError("mesh", f"not closed: edge ({i}, {j}) has one face")
                _, l = directed[(j, i)]
                edges.append((i, j))
                dih.append((i, j, k, l))
        for (i, j) in directed:
            if (j, i) not in directed:
                raise ParameterError("mesh", f"not closed: edge ({min(i, j)}, {max(i, j)}) has one face")
        self.edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.dihedral = np.ascontiguousarray(np.asarray(dih, dtype=np.int64).reshape(-1, 4))
        used = np.unique(f)
        if used.size != self.n_vertices:
            raise ParameterError("mesh", f"{self.n_vertices - used.size} vertices belong to no face")
        chi = self.n_vertices - len(self.edges) + len(f)
        if chi != 2:
            raise ParameterError("mesh", f"Euler characteristic {chi}, a closed genus-0 surface needs 2")


def volume(x: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume (1/6) sum_f x_a . (x_b x x_c) of an outward-oriented closed mesh."""
    a, b, c = x[:, faces[:, 0]], x[:, faces[:, 1]], x[:, faces[:, 2]]
    return float((a * np.cross(b, c, axis=0)).sum() / 6.0)


def area(x: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = x[:, faces[:, 0]], x[:, faces[:, 1]], x[:, faces[:, 2]]
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a, axis=0), axis=0).sum())
