"""Validated, frozen configuration: one pydantic model per concern.

Every field carries its unit, a one-line description and its valid range in
the pydantic field; construction validates and raises :class:`ParameterError` naming
the parameter and its range. :class:`RunConfig` assembles the concerns for one
model and resolves a flat ``{key: value}`` mapping (the CLI's ``--set`` and TOML
files) into them, refusing unknown keys and conflicting drivers.

All values are in simulation units (see :mod:`softprop.units` for SI).

What lives where (each module imports only those above it; every name is re-exported here):

* :mod:`softprop.config.fields`: the field machinery - :func:`P`, :func:`field_meta`, the choices registries,
  :class:`Validated` (the models' base), :func:`coerce` (CLI/TOML text to a field's type), the sample limits and
  :class:`SoftpropWarning`;
* :mod:`softprop.config.schema`: the models (:class:`RunConfig` and its concerns, the particle configs,
  :class:`RbcLbmConfig`, :class:`WalledSection`), the model defaults and presets, the engines' keys,
  :func:`resolve_rbc_lbm`, :func:`check_dt`, :func:`expand_table`;
* :mod:`softprop.config.parsing`: TOML files (:func:`read_toml`, :func:`table_keys`, :func:`load_toml`) and
  ``--set`` items (:func:`parse_set`);
* :mod:`softprop.config.rendering`: :func:`describe` and what is made from it, ``softprop run MODEL --help``
  (:func:`help_table`) and ``softprop config MODEL`` (:func:`template_toml`, :func:`toml_value`), a field's unit
  as shown (:func:`unit_text`);
* :mod:`softprop.config.physical`: values given as quantities (``--set u1=4.8mm/s``) and the run's scale
  (``units.length`` ...).
"""
from __future__ import annotations

from softprop.config.fields import (CHOICES, MAX_SAMPLES, MAX_SAMPLES_PER_PERIOD, P, SoftpropWarning, Validated,
                                    base_type, choices_of, coerce, field_meta, range_text, short_value)
from softprop.config.parsing import as_params, load_toml, parse_set, read_toml, table_keys
from softprop.config.rendering import describe, help_table, template_toml, toml_value, unit_text
from softprop.config.schema import (CAPSULE_WALLED_DEFAULTS, CONCERNS, CS, DEFAULT_ENGINE, DUCT_DOMAINS, foreign_keys,
                                    walled_passed_keys, EngineSection, engine_section, section_fields,
                                    walled_fields,
                                    HEUN_MIN_DT_OVER_TR, MACH_MAX, MIN_STEPS_PER_SECTION,
                                    MODEL_DEFAULTS, PARTICLE_CONFIGS, RBC_LBM_GROUP_PRESETS, RBC_LBM_PRESETS,
                                    RKC_DT_OVER_TR, SLIT_INTEGRATORS, SLIT_MAX_WALL_STRAIN,
                                    WALLED_MODELS, WALLED_PARTICLES,
                                    CapsuleConfig, FlowConfig, FluidConfig, MinimalConfig, NumericsConfig,
                                    OutputConfig, RbcLbmConfig, RbcStokesConfig, RingConfig, RunConfig,
                                    WalledSection, check_dt, check_step_cap, expand_table, resolve_rbc_lbm,
                                    walled_keys)

__all__ = [
    # fields
    "CHOICES", "MAX_SAMPLES", "MAX_SAMPLES_PER_PERIOD", "P", "SoftpropWarning", "Validated", "base_type",
    "choices_of", "coerce", "field_meta", "range_text", "short_value",
    # schema
    "CAPSULE_WALLED_DEFAULTS", "CONCERNS", "CS", "DEFAULT_ENGINE", "DUCT_DOMAINS", "foreign_keys",
    "walled_passed_keys", "EngineSection", "engine_section", "section_fields", "walled_fields",
    "HEUN_MIN_DT_OVER_TR",
    "MACH_MAX", "MIN_STEPS_PER_SECTION", "MODEL_DEFAULTS", "PARTICLE_CONFIGS",
    "RBC_LBM_GROUP_PRESETS", "RBC_LBM_PRESETS", "RKC_DT_OVER_TR", "SLIT_INTEGRATORS", "SLIT_MAX_WALL_STRAIN",
    "WALLED_MODELS", "WALLED_PARTICLES", "CapsuleConfig",
    "FlowConfig", "FluidConfig", "MinimalConfig", "NumericsConfig", "OutputConfig", "RbcLbmConfig",
    "RbcStokesConfig", "RingConfig", "RunConfig", "WalledSection", "check_dt", "check_step_cap", "expand_table",
    "resolve_rbc_lbm",
    "walled_keys",
    # parsing
    "as_params", "load_toml", "parse_set", "read_toml", "table_keys",
    # rendering
    "describe", "help_table", "template_toml", "toml_value", "unit_text",
]
