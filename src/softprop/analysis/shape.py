"""Shape measures of membranes: the Taylor deformation of a cross-section."""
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
