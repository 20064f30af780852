"""Shape measures of membranes: cross-sections, outlines for drawing, the Taylor deformation."""
from __future__ import annotations

import numpy as np


def cross_section(x: np.ndarray, faces: np.ndarray, axis: int = 2, level: float | None = None) -> np.ndarray:
    """Points (2, M) where the plane x[axis] = level (default: the centre) cuts the mesh edges,
    ordered by angle around their centroid (fine for star-shaped sections)."""
    level = float(x[axis].mean()) if level is None else level
    keep = [d for d in range(3) if d != axis]
    pts = []
    for tri in faces:
        s = x[axis, tri] - level
        for r in range(3):
            i, j = tri[r], tri[(r + 1) % 3]
            si, sj = s[r], s[(r + 1) % 3]
            if (si < 0) != (sj < 0):  # each cut edge is met twice (two faces): deduplicated below
                w = si / (si - sj)
                pts.append((1 - w) * x[keep, i] + w * x[keep, j])
    p = np.unique(np.round(np.array(pts), 12), axis=0).T
    c = p.mean(1, keepdims=True)
    ang = np.arctan2(p[1] - c[1], p[0] - c[0])
    return p[:, np.argsort(ang)]


def taylor_deformation(x: np.ndarray, faces: np.ndarray, axis: int = 2) -> tuple[float, float, float, float]:
    """(D, L, B, angle) of the section by the plane through the centre normal to ``axis``.

    L, B: full axes of the ellipse with the section polygon's area and second moments (exact for an
    ellipse); angle: orientation of L in the section plane (radians); D = (L - B)/(L + B).
    """
    p = cross_section(x, faces, axis)
    X, Y = p[0], p[1]
    X1, Y1 = np.roll(X, -1), np.roll(Y, -1)
    cr = X * Y1 - X1 * Y
    A = 0.5 * cr.sum()
    cx = ((X + X1) * cr).sum() / (6 * A)
    cy = ((Y + Y1) * cr).sum() / (6 * A)
    Ixx = ((X**2 + X * X1 + X1**2) * cr).sum() / (12 * A) - cx**2
    Iyy = ((Y**2 + Y * Y1 + Y1**2) * cr).sum() / (12 * A) - cy**2
    Ixy = ((X * Y1 + 2 * X * Y + 2 * X1 * Y1 + X1 * Y) * cr).sum() / (24 * A) - cx * cy
    ev, evec = np.linalg.eigh(np.array([[Ixx, Ixy], [Ixy, Iyy]]))
    # filled ellipse: second moments a^2/4, b^2/4 about its axes
    L = 4 * np.sqrt(ev[1])
    B = 4 * np.sqrt(ev[0])
    ang = float(np.arctan2(evec[1, 1], evec[0, 1]))
    ang = (ang + np.pi / 2) % np.pi - np.pi / 2
    return float((L - B) / (L + B)), float(L), float(B), ang


def section_segments(x: np.ndarray, faces: np.ndarray, axis: int = 2, level: float | None = None) -> np.ndarray:
    """The outline of the cut by the plane x[axis] = level (default: through the centre), as segments.

    Works for any section (a dumbbell, a croissant's two lobes, several loops): each face the plane crosses
    contributes the segment between its two cut edges. Returns (S, 2, 2): segment, end point, the two in-plane
    coordinates (the axes other than ``axis``, in order).
    """
    level = float(x[axis].mean()) if level is None else level
    keep = [d for d in range(3) if d != axis]
    s = x[axis][faces] - level  # (F, 3)
    below = s < 0
    segs = []
    for r in range(3):
        # the edge from corner r to corner r+1 of every face
        i, j = faces[:, r], faces[:, (r + 1) % 3]
        si, sj = s[:, r], s[:, (r + 1) % 3]
        cut = below[:, r] != below[:, (r + 1) % 3]
        w = np.where(cut, si / np.where(cut, si - sj, 1.0), 0.0)
        p = (1 - w)[None] * x[keep][:, i] + w[None] * x[keep][:, j]  # (2, F)
        segs.append(np.where(cut[None], p, np.nan))
    pts = np.stack(segs, axis=2)  # (2, F, 3 edges)
    out = []
    for f in np.nonzero(np.isfinite(pts[0]).sum(axis=1) == 2)[0]:
        a, b = pts[:, f][:, np.isfinite(pts[0, f])].T
        out.append((a, b))
    return np.asarray(out, float).reshape(-1, 2, 2)


def silhouette_segments(x: np.ndarray, faces: np.ndarray, view_axis: int = 2) -> np.ndarray:
    """The outline of the shape seen along ``view_axis`` (its projected silhouette and folds), as segments.

    An edge is on the outline when one of its two faces faces the viewer and the other does not (the boundary of
    the front-facing part: the contour generator of a closed mesh, closed even where faces are seen edge-on).
    Returns (E, 2, 2): the edges projected on the other two axes.
    """
    from softprop.models.particles.mesh import MeshTopology

    dih = MeshTopology(faces, x.shape[1]).dihedral
    i, j, k, ll = dih.T
    n1 = np.cross(x[:, j] - x[:, i], x[:, k] - x[:, i], axis=0)[view_axis]
    n2 = np.cross(x[:, i] - x[:, j], x[:, ll] - x[:, j], axis=0)[view_axis]
    on = (n1 > 0) != (n2 > 0)
    keep = [d for d in range(3) if d != view_axis]
    a, b = x[keep][:, i[on]], x[keep][:, j[on]]
    return np.stack([a.T, b.T], axis=1)


def vertex_normals(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit outward normals (3, N) at the nodes of a closed oriented mesh (area-weighted face normals)."""
    a, b, c = (x[:, faces[:, r]] for r in range(3))
    fn = np.cross(b - a, c - a, axis=0)  # twice the area times the unit normal
    n = np.zeros_like(x)
    for r in range(3):
        np.add.at(n, (slice(None), faces[:, r]), fn)
    return n / np.linalg.norm(n, axis=0, keepdims=True)


def shape_change_speed(x: np.ndarray, v: np.ndarray, faces: np.ndarray) -> float:
    """The largest normal speed of the membrane relative to its centre, max_i |(v_i - v_c) . n_i| (length/time).

    A closed surface changes its shape only through the normal component of its velocity: nodes sliding along
    a steady surface (tank-treading) leave it unchanged and give 0 here, where the full relative velocity would
    not. (A rotation of a non-spherical shape is a change here too, as it should be for the fast-forward.)
    """
    rel = v - v.mean(axis=1, keepdims=True)
    return float(np.abs((rel * vertex_normals(x, faces)).sum(axis=0)).max())
