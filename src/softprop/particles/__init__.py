"""Particle geometry and topology: types, built once, and their instances."""
from softprop.particles.base import ParticleType
from softprop.particles.capsule import capsule
from softprop.particles.minimal import minimal_model
from softprop.particles.rbc import red_blood_cell
from softprop.particles.ring import ring_polymer

__all__ = ["ParticleType", "capsule", "minimal_model", "red_blood_cell", "ring_polymer"]
