"""Several particles as one node set (for the lattice-Boltzmann driver): forces, checks and output per cell."""
from __future__ import annotations

import numpy as np

from softprop.models.particles.base import ParticleType


class Suspension:
    """Particles of (possibly different) types at given origins, their nodes concatenated.

    Presents the interface the drivers use: ``instance``, ``forces``, ``check``, ``faces``, ``d0``, ``r0``,
    ``relaxation_time``, ``n_beads``; plus ``slices`` and :meth:`centres`.
    """

    def __init__(self, types: list[ParticleType], origins):
        self.types = list(types)
        self.origins = [np.asarray(o, float) for o in origins]
        counts = [t.n_beads for t in self.types]
        edges = np.concatenate([[0], np.cumsum(counts)])
        self.slices = [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
        self.faces = np.concatenate([t.faces + s.start for t, s in zip(self.types, self.slices)])
        self.d0 = self.types[0].d0
        self.r0 = self.types[0].r0
        self.n_beads = int(edges[-1])
        self.name = "suspension"

    def instance(self, origin=None, rotation=None) -> np.ndarray:
        """Bead positions (3, N) of the cells at their own origins (``origin`` is not used), each turned about its
        centre by ``rotation`` (3, 3) if given."""
        return np.ascontiguousarray(np.hstack([t.instance(o, rotation) for t, o in zip(self.types, self.origins)]))

    def relaxation_time(self, eta: float) -> float:
        return max(t.relaxation_time(eta) for t in self.types)

    def forces(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.zeros_like(x)
        for t, s in zip(self.types, self.slices):
            out[:, s] = t.forces(np.ascontiguousarray(x[:, s]))
        return out

    def check(self, x: np.ndarray):
        for i, (t, s) in enumerate(zip(self.types, self.slices)):
            why = t.check(np.ascontiguousarray(x[:, s]))
            if why is not None:
                return f"cell {i}: {why}"
        return None

    def centres(self, x: np.ndarray) -> np.ndarray:
        """(n_cells, 3) centres of x (3, N) or of a stack (S, 3, N) -> (S, n_cells, 3)."""
        x = np.asarray(x)
        return np.stack([x[..., s].mean(axis=-1) for s in self.slices], axis=-2)
