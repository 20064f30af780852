"""Waveforms (time dependence) and velocity profiles of the channel flow."""
from softprop.flows.profiles import PlanePoiseuille, SimpleShear
from softprop.flows.waveforms import WAVEFORMS, RectangularPulse, Section, SmoothedPulse, Steady, TwoHarmonic, Waveform

__all__ = ["PlanePoiseuille", "SimpleShear", "Steady", "RectangularPulse", "Section", "SmoothedPulse", "TwoHarmonic", "WAVEFORMS", "Waveform"]
