"""Pure energy/force terms and their registry (``TERMS``)."""
from softprop.mechanics.base import TERMS, Term
from softprop.mechanics.bending import LogCosBending
from softprop.mechanics.springs import HarmonicBonds

__all__ = ["TERMS", "Term", "HarmonicBonds", "LogCosBending"]
