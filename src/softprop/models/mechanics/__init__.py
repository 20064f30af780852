"""Pure energy/force terms and their registry (``TERMS``)."""
from softprop.models.mechanics.base import TERMS, Term
from softprop.models.mechanics.bending import LogCosBending
from softprop.models.mechanics.membrane import (
    STRAIN_LAWS,
    DihedralBending,
    InPlaneStrain,
    JuelicherBending,
    MeyerBending,
    VolumeConservation,
)
from softprop.models.mechanics.springs import HarmonicBonds

__all__ = ["TERMS", "Term", "HarmonicBonds", "LogCosBending", "STRAIN_LAWS", "DihedralBending", "InPlaneStrain",
           "JuelicherBending", "MeyerBending", "VolumeConservation"]
