"""Mobility tensors and the Stokesian (overdamped) bead dynamics."""
from softprop.hydro.integrators import INTEGRATORS
from softprop.hydro.mobility import MOBILITIES, Mobility, mobility_matrix

__all__ = ["INTEGRATORS", "MOBILITIES", "Mobility", "mobility_matrix"]
