"""Interface of an energy/force term.

A term is a pure function of the bead positions x (3, N): it knows its own
topology arrays and moduli, nothing of time stepping or flows (jax-md style).
Forces are exact negative gradients of :meth:`energy` unless a term says
otherwise (``exact_gradient = False``).
"""
from __future__ import annotations

import numpy as np


class Term:
    """Base class of energy terms.

    Subclasses implement ``energy(x) -> float`` and ``add_forces(x, out)``
    (adds -dE/dx into out, both (3, N) float64 C-contiguous), and
    ``stiffness() -> float``: an upper estimate of the largest force constant a
    single bead feels (force / length), used for explicit time-step warnings.
    """

    name = "term"
    exact_gradient = True

    def energy(self, x: np.ndarray) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def add_forces(self, x: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def forces(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros_like(x)
        self.add_forces(x, out)
        return out

    def stiffness(self) -> float:  # pragma: no cover - abstract
        raise NotImplementedError


TERMS: dict[str, type[Term]] = {}


def register(cls):
    """Class decorator: add a term class to the registry under ``cls.name``."""
    TERMS[cls.name] = cls
    return cls
