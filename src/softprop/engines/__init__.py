"""The engine registry: one :class:`~softprop.engines.registry.EngineSpec` per hydrodynamic engine (its key, labels,
capabilities, own keys and builder), the one table that the config, the planner, the figures and the walled report read
(docs/architecture.md, "Adding an engine")."""
from softprop.engines.registry import (DEFAULT_UNBOUNDED, DEFAULT_WALLED, ENGINES, FIGURE_ENGINE, EngineSpec, canonical,
                                       engine_keys,
                                       fluid_lattice_engines, get, model_aliases, register, unregister,
                                       walled_engines)

__all__ = ["DEFAULT_UNBOUNDED", "DEFAULT_WALLED", "ENGINES", "FIGURE_ENGINE", "EngineSpec", "canonical", "engine_keys",
           "fluid_lattice_engines", "get", "model_aliases", "register", "unregister", "walled_engines"]
