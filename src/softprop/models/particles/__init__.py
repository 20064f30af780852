"""Particle geometry and topology: types, built once, and their instances."""
from softprop.models.particles.base import ParticleType
from softprop.models.particles.capsule import capsule
from softprop.models.particles.minimal import minimal_model
from softprop.models.particles.rbc import red_blood_cell
from softprop.models.particles.ring import ring_polymer

__all__ = ["ParticleType", "capsule", "minimal_model", "red_blood_cell", "ring_polymer"]
