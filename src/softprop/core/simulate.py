"""Run one configured Stokesian simulation and summarise it (the JSON contract).

:func:`simulate` is what ``softprop run`` calls for the Stokesian models: the Stokesian engine's ``build``
(:func:`softprop.engines.stokes.build`: particle type, flow and mobility from a :class:`~softprop.config.RunConfig`,
every input checked) handed to the run core (:func:`softprop.core.execute.execute_built`), which checkpoints after
every period when given an output folder (a killed run resumes where it stopped), writes the standard files and
returns the summary of :mod:`softprop.core.summary` (the same keys for every model).
"""
from __future__ import annotations

import os

from softprop.config import RunConfig
from softprop.core.execute import run_config
from softprop.engines.stokes import (TIME_FLOOR, build_system, check_time_scales, derived, driver_options,
                                     prepare, regime, scale_of)
from softprop.io import checkpoint as ckpt_io


def params_hash(cfg: RunConfig) -> str:
    """Hash of the complete resolved parameter set (identifies a run's checkpoint).

    Every parameter counts, ``periods`` included: a rerun with any other value into the same folder is refused
    instead of silently continuing (or overwriting) another run; a longer one continues it when asked to
    (``extend``, keyed by :func:`softprop.io.checkpoint.base_hash`).
    """
    return ckpt_io.config_hash(cfg.flat())


def simulate(cfg: RunConfig, out_dir: str | os.PathLike | None = None, progress=None, resume: bool = True,
             restart: bool = False, extend: bool = False) -> dict:
    """Run ``cfg`` and return its summary dict (see :func:`execute_config`)."""
    return execute_config(cfg, out_dir, progress, resume, restart, extend)[1]


def execute_config(cfg: RunConfig, out_dir: str | os.PathLike | None = None, progress=None, resume: bool = True,
                   restart: bool = False, extend: bool = False):
    """Run ``cfg``; its final :class:`~softprop.core.state.RunState` and summary dict.

    Parameters
    ----------
    cfg : RunConfig
    out_dir : path, optional
        Output folder; with it the run checkpoints after every period and resumes from the folder's checkpoint.
    progress : callable(float), optional
    resume : bool
        Resume from a checkpoint of the same configuration in ``out_dir`` (default).
    restart : bool
        Discard any checkpoint in ``out_dir`` (also one of another configuration) and start afresh.
    extend : bool
        Continue the checkpoint of this configuration with another number of periods (exactly the uninterrupted
        run of ``cfg``'s periods).

    Raises
    ------
    ParameterError
        ``out_dir`` holds the checkpoint of another configuration (and ``restart`` is false), or of this one
        with other periods (and ``extend`` is false), or one past ``cfg``'s periods.
    SimulationError
        The run blew up (the last good state is written; see the message).
    """
    return run_config(cfg, out=out_dir, restart=restart or not resume, extend=extend, progress=progress)


__all__ = ["TIME_FLOOR", "build_system", "check_time_scales", "derived", "driver_options", "execute_config",
           "params_hash", "prepare", "regime", "scale_of", "simulate"]
