"""Waveforms (time dependence) and velocity profiles of the channel flow."""
from softprop.flows.profiles import PlanePoiseuille
from softprop.flows.waveforms import WAVEFORMS, RectangularPulse, Section, SmoothedPulse, TwoHarmonic, Waveform

__all__ = ["PlanePoiseuille", "RectangularPulse", "Section", "SmoothedPulse", "TwoHarmonic", "WAVEFORMS", "Waveform"]
