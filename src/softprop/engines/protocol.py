"""The engine protocol's return types and what an engine's ``build(cfg)`` hands the run core.

An engine (one module per engine in this package: :mod:`~softprop.engines.stokes`, :mod:`~softprop.engines.lbm`,
:mod:`~softprop.engines.slit`, :mod:`~softprop.engines.bim`) advances its particle by one step; the loop
(:mod:`softprop.core.loop`, whose docstring states the protocol) owns everything else. These types are below both,
so that the engines need nothing of the run core's loop and the loop nothing of any engine.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

import numpy as np


class Step(NamedTuple):
    """What an engine's ``step`` returns (the protocol in :mod:`softprop.core.loop`'s docstring)."""

    h: float
    x: np.ndarray
    xc: float
    vcx: float
    rejected: int = 0
    evaluations: int = 0


class SectionEnd(NamedTuple):
    """What an engine's ``end_section`` returns: the centre x-velocity at the section end and the rhs
    evaluations since the engine's previous report (no step is taken: ``rejected`` is 0)."""

    v_end: float
    evaluations: int = 0
    rejected: int = 0


class StepFailure(Exception):
    """Raised by an engine's ``step``: the run cannot go on.

    Parameters
    ----------
    why : str
        What went wrong (one line).
    last_good : bool
        Write the last checked state (True) or the state at the start of the failed step (False).
    rejected, evaluations : int
        The failed step's counts, as in :class:`Step` (a failed run reports its trials too).
    """

    def __init__(self, why: str, last_good: bool = False, rejected: int = 0, evaluations: int = 0):
        super().__init__(why)
        self.why = why
        self.last_good = last_good
        self.rejected = rejected
        self.evaluations = evaluations


def relative_speed(v: np.ndarray) -> float:
    """The largest component of the bead velocities v (3, N) relative to their mean (length/time): the
    steadiness measure of the engines' ``deformation`` for a particle without faces."""
    return float(np.abs(v - v.mean(axis=1, keepdims=True)).max())


@dataclass(frozen=True)
class Built:
    """A run assembled by an engine's ``build(cfg)`` (:meth:`softprop.engines.EngineSpec.build`): what the run
    core's :func:`softprop.core.execute.execute` needs besides the output folder and the resume flags.

    Parameters
    ----------
    engine : engine
        The stepper (the protocol of :mod:`softprop.core.loop`); its ``name`` is the summary's ``engine``.
    waveform : Waveform
        u~(t) of the run.
    options : LoopOptions
        The loop's settings (:class:`softprop.core.state.LoopOptions` or ``DriverOptions``).
    regime : Regime
        The dimensionless regime (:class:`softprop.core.summary.Regime`).
    extras : callable(RunState) -> dict
        The summary's engine-specific quantities at a state (``volume_change``, ``mlups``, ``lattice``): each
        engine reports its own, as HOOMD's operations report their loggable quantities.
    units : dict, optional
        The summary's unit names (``{"length": "dx", "time": "dt"}`` on a lattice grid); None: the model's.
    scale : callable(summary) -> dict, optional
        The summary's SI block.
    info : callable(RunState) -> dict
        The summary's ``engine_info`` block: the engine's own quantities (its scheme, step, grid, split, speed),
        named by the engine and reported by it alone; core knows none of them.
    info_dims : dict
        The dimension of each ``info`` key for the summary's ``units`` block (``length``, ``time``,
        ``length-1``, ``1``, a literal unit, or None for what is not a quantity: names, lists of counts).
    """

    engine: Any
    waveform: Any
    options: Any
    regime: Any
    extras: Callable[[Any], dict] = field(default=lambda state: {})
    units: dict | None = None
    scale: Callable[[dict], dict] | None = None
    info: Callable[[Any], dict] = field(default=lambda state: {})
    info_dims: dict = field(default_factory=dict)


__all__ = ["Built", "SectionEnd", "Step", "StepFailure", "relative_speed"]
