"""Transitional: the engines' step classes moved to one module per engine in :mod:`softprop.engines`."""
from softprop.engines.bim import BimEngine
from softprop.engines.lbm import LatticeEngine
from softprop.engines.slit import SlitEngine
from softprop.engines.protocol import relative_speed
from softprop.engines.stokes import StokesianEngine

__all__ = ["BimEngine", "LatticeEngine", "SlitEngine", "StokesianEngine", "relative_speed"]
