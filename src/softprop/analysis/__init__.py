"""Observables: centre, net step per period, lateral extension, v/u~, capillary number."""
from softprop.analysis.observables import (
    capillary_number,
    centre,
    lateral_extension,
    membrane_relaxation_time,
    net_steps_minima,
    net_steps_stroboscopic,
    velocity_for_capillary,
)

__all__ = ["capillary_number", "centre", "lateral_extension", "net_steps_minima", "net_steps_stroboscopic",
           "membrane_relaxation_time", "velocity_for_capillary"]
