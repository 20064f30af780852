"""Particle geometry and topology: types, built once, and their instances."""
from softprop.particles.base import ParticleType
from softprop.particles.minimal import minimal_model
from softprop.particles.ring import ring_polymer

__all__ = ["ParticleType", "minimal_model", "ring_polymer"]
