"""Particle *types* (reference geometry, topology, moduli) and *instances*.

Following ESPResSo's object-in-fluid split, a :class:`ParticleType` holds what is
computed once (reference positions, bonds, energy terms, characteristic size
and relaxation time); a particle instance is just its bead positions, a (3, N)
float64 C-contiguous array.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from softprop.models.mechanics.base import Term


@dataclass
class ParticleType:
    """A soft particle model.

    Attributes
    ----------
    name : str
        Model name ('minimal', 'ring', ...).
    reference : (3, N) ndarray
        Undeformed bead positions, centred at the origin (length).
    terms : list of Term
        Energy terms; the total force is their sum.
    radius : float
        Bead radius a (length).
    r0 : float
        Characteristic radius entering the capillary number (length); d0 = 2 r0.
    stiffness : float
        Modulus setting the relaxation time t_R = zeta / stiffness (force/length).
    params : dict
        The model parameters it was built from.
    relaxation : {'friction', 'membrane'}
        t_R = zeta / stiffness (bead-spring models) or eta r0 / stiffness (membranes, stiffness = kappa_S).
    faces : (F, 3) int array or None
        Triangles of a membrane model (for checks and output).
    """

    name: str
    reference: np.ndarray
    terms: list[Term]
    radius: float
    r0: float
    stiffness: float
    params: dict = field(default_factory=dict)
    relaxation: str = "friction"
    faces: np.ndarray | None = None

    @property
    def n_beads(self) -> int:
        return self.reference.shape[1]

    @property
    def d0(self) -> float:
        """Undeformed diameter 2 r0."""
        return 2.0 * self.r0

    def relaxation_time(self, eta: float) -> float:
        """t_R = zeta / k (zeta = 6 pi eta a) for bead-spring models, eta r0 / kappa_S for membranes."""
        if self.relaxation == "membrane":
            from softprop.analysis.observables import membrane_relaxation_time

            return membrane_relaxation_time(eta, self.r0, self.stiffness)
        return 6.0 * math.pi * eta * self.radius / self.stiffness

    def check(self, x: np.ndarray) -> str | None:
        """A reason why the state x is invalid (inverted face, volume drift > 5%), or None."""
        for t in self.terms:
            if t.name == "strain":
                bad = t.inverted_faces(x)
                if bad.size:
                    return f"face {int(bad[0])} inverted or collapsed ({bad.size} faces)"
            if t.name == "volume":
                drift = t.volume(x) / t.V0 - 1.0
                if abs(drift) > 0.05:
                    return f"volume drift {100 * drift:+.1f}% exceeds 5%"
        return None

    def volume_change(self, x: np.ndarray) -> float | None:
        """V(x)/V0 - 1 for a particle with a volume term, else None."""
        for t in self.terms:
            if t.name == "volume":
                return float(t.volume(x) / t.V0 - 1.0)
        return None

    def instance(self, origin=(0.0, 0.0, 0.0), rotation=None) -> np.ndarray:
        """Bead positions (3, N) of an undeformed particle centred at ``origin``.

        ``rotation`` (3, 3), optional, turns the reference about its centre first (a proper rotation: the
        energies are invariant, so the rotated particle is stress-free too).
        """
        ref = self.reference
        if rotation is not None:
            R = np.asarray(rotation, float)
            c = ref.mean(axis=1, keepdims=True)
            ref = R @ (ref - c) + c
        return np.ascontiguousarray(ref + np.asarray(origin, float)[:, None])

    def energy(self, x: np.ndarray) -> float:
        return float(sum(t.energy(x) for t in self.terms))

    def forces(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Total force -dE/dx, (3, N)."""
        if out is None:
            out = np.zeros_like(x)
        else:
            out[...] = 0.0
        for t in self.terms:
            t.add_forces(x, out)
        return out

    def max_stiffness(self) -> float:
        return float(sum(t.stiffness() for t in self.terms))
