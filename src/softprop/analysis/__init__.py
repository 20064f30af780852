"""Observables: centre, net step per period, lateral extension, v/u~, capillary number."""
from softprop.analysis.observables import (
    capillary_number,
    centre,
    lateral_extension,
    net_steps_minima,
    net_steps_stroboscopic,
    velocity_ratios,
)

__all__ = ["capillary_number", "centre", "lateral_extension", "net_steps_minima", "net_steps_stroboscopic",
           "velocity_ratios"]
