"""One run from start (or checkpoint) to summary and files: the resume path of every model and engine.

:func:`execute` loads the output folder's checkpoint (refusing one of another configuration unless
``restart``; one of the same configuration with fewer periods is continued with ``extend``), restores the engine
from it, runs :func:`softprop.core.loop.run` with the period writers
(checkpoint), builds the summary (:mod:`softprop.core.summary`) and calls the final writers. Without an output
folder nothing is written except, on a blow-up, the last good state (working directory, else temp dir). The
output folder is locked for the whole run (:func:`softprop.io.lock.folder_lock`): a second run in it is refused.
"""
from __future__ import annotations

import contextlib
from pathlib import Path

from softprop.core import writers as W
from softprop.core.loop import run
from softprop.core.state import RunState
from softprop.core.summary import summarise
from softprop.errors import ParameterError
from softprop.io import checkpoint as ckpt_io
from softprop.io.lock import folder_lock


#: the most memory a run's bead snapshots may take (nodes x 3 x 8 B x snapshots): at the end of a run they exist
#: as the snapshot list, its array, the H5MD transpose and the trajectory image, about four copies
SNAPSHOT_BYTES_MAX = 2 * 2**30


def check_snapshot_memory(n_nodes: int, periods: int, samples_per_period: int, snapshot_every: int) -> None:
    """Refuse, before the run, snapshots that would need more than :data:`SNAPSHOT_BYTES_MAX` (issue 30, item 5):
    a bead snapshot every ``snapshot_every``-th of ``periods x samples_per_period`` samples, ``n_nodes x 3``
    float64 each. ``capsule --set subdivisions=5 --set samples_per_period=100000 --set snapshot_every=1`` grew by
    ~41 MB a step to a MemoryError traceback or the OOM killer; now it is one line naming snapshot_every."""
    import math

    count = periods * samples_per_period // max(int(snapshot_every), 1) + 1
    each = n_nodes * 3 * 8
    need = count * each
    if need <= SNAPSHOT_BYTES_MAX:
        return
    fit = SNAPSHOT_BYTES_MAX // each - 1
    every = math.ceil(periods * samples_per_period / fit) if fit >= 1 else None
    hint = (f"use snapshot_every >= {every} (or fewer samples_per_period or periods)" if every is not None else
            "this particle's snapshot alone is too large")
    raise ParameterError("snapshot_every", f"{count} snapshots (periods x samples_per_period / snapshot_every = "
                                           f"{periods} x {samples_per_period} / {snapshot_every}) of {n_nodes} nodes "
                                           f"x 3 x 8 B need {need / 2**30:.3g} GiB, more than the limit of "
                                           f"{SNAPSHOT_BYTES_MAX / 2**30:g} GiB; {hint}")


def execute(engine, waveform, periods: int, opts, *, model: str, params: dict, regime, out=None,
            restart: bool = False, extend: bool = False, progress=None, writers=None, extras=None, units=None,
            scale=None, info=None, info_dims=None):
    """Run ``periods`` periods and return ``(state, summary)``.

    Parameters
    ----------
    engine : an engine (:mod:`softprop.engines`; the protocol of :mod:`softprop.core.loop`)
    waveform : Waveform
    periods : int
    opts : DriverOptions
    model : str
    params : dict
        The complete resolved configuration; its hash keys the checkpoint and it is stored with the outputs.
    regime : softprop.core.summary.Regime
    out : path, optional
        Output folder: checkpoint after every period, resume from it, the standard files at the end.
    restart : bool
        Discard the folder's checkpoint (also one of another configuration).
    extend : bool
        Continue a checkpoint of this configuration with another number of periods (a finished shorter run, or a
        longer one killed before ``periods``): the result is exactly that of an uninterrupted run of ``periods``.
    progress : callable(float), optional
    writers : list, optional
        Writers instead of :func:`softprop.core.writers.standard_writers` (needs ``out`` for the defaults).
    extras : callable(state) -> dict, optional
        Engine-specific summary values (``volume_change``, ``mlups``) computed from the final state.
    units : dict, optional
        Unit labels of length and time for the trajectory file (default: simulation units).
    scale : callable(summary) -> dict, optional
        The SI meaning of the run's units, added to the summary's ``units`` block (``scale`` and ``si``:
        :func:`softprop.config.physical.si_block`).
    info : callable(state) -> dict, optional
        The summary's ``engine_info`` block at the final state (:attr:`softprop.engines.protocol.Built.info`).
    info_dims : dict, optional
        The dimensions of its keys.

    Raises
    ------
    softprop.io.checkpoint.CheckpointMismatch
        ``out`` holds another configuration's checkpoint (or, without ``extend``, this one's with other periods).
    ParameterError
        ``extend`` and ``restart`` together, the checkpoint is already past ``periods``, another process is
        running in ``out``, or the snapshots would exceed :data:`SNAPSHOT_BYTES_MAX` (``snapshot_every``).
    SimulationError
        The run failed; the message names where the last good state was written.
    softprop.errors.OutputError
        A writer failed (OSError: disk full, I/O error); the message names the file and the checkpoint.
    """
    if extend and restart:
        raise ParameterError("--extend", "conflicts with --restart (one continues the checkpoint, the other "
                                         "discards it)")
    if extend and out is None:
        raise ParameterError("--extend", "needs --out (the folder whose checkpoint it continues)")
    check_snapshot_memory(engine.particle.n_beads, periods, opts.samples_per_period, opts.snapshot_every)
    h = ckpt_io.config_hash(params)
    out = Path(out) if out is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    with folder_lock(out) if out is not None else contextlib.nullcontext():
        if out is not None:
            W.check_outputs(out)  # a planted link at an output name: refused before computing (one line, exit 2)
            if restart:
                W.clear_outputs(out)
        if writers is None:
            writers = W.standard_writers(out, params, h, units) if out is not None else []
        # a failed write (full disk, I/O error) stops the run with one OutputError naming the file and the
        # checkpoint (exit 4); the atomic writers leave nothing half-written
        writers = [W.Guarded(w, out / W.CHECKPOINT if out is not None else None) for w in writers]
        state = None
        if out is not None:
            n_beads = engine.particle.n_beads

            def parse(a) -> RunState:
                st = RunState.from_arrays(a)
                if st.x.shape != (3, n_beads) or st.period < 0:
                    raise ValueError(f"state of shape {st.x.shape} at period {st.period}")
                if hasattr(engine, "restore"):
                    engine.restore(a, st.t)
                return st

            state = ckpt_io.load(out / W.CHECKPOINT, config_hash=h, engine=engine.name, restart=restart, parse=parse,
                                 base_hash=ckpt_io.base_hash(params), extend=extend)
            if state is not None and state.period > periods:
                # a shorter rerun cannot be cut from the longer one's state, and must not overwrite its checkpoint
                raise ParameterError("periods", f"must be >= {state.period} to extend the checkpoint in {out} (it has "
                                                f"{state.period} periods done), got {periods}; or use --restart")
        def on_blowup(s: RunState):
            name = W.LAST_GOOD if out is not None else "softprop-last-good-state.npz"
            return ckpt_io.save_last_good(out, name, W.checkpoint_arrays(s, engine), config_hash=h, engine=engine.name)

        state = run(engine, waveform, periods, opts, state=state, writers=writers, on_blowup=on_blowup,
                    progress=progress)
        summary = summarise(model=model, engine=engine, params=params, regime=regime, state=state, periods=periods,
                            engine_info=info(state) if info is not None else None, engine_info_dims=info_dims,
                            **(extras(state) if extras is not None else {}))
        if scale is not None:
            summary["units"].update(scale(summary))
        for w in writers:
            if w.trigger(state.period, True):
                w.write(state, engine, summary)
        return state, summary


def run_config(cfg, out=None, restart: bool = False, extend: bool = False, progress=None, writers=None):
    """Run a resolved config on its engine: ``cfg.engine``'s registry entry builds it (:meth:`EngineSpec.build
    <softprop.engines.EngineSpec.build>`), ``cfg.run_identity()`` gives the summary's model, the parameters that
    key the checkpoint and the periods; ``(state, summary)`` as :func:`execute`. Every model and engine runs
    through here (``softprop run``, :func:`softprop.api.run`)."""
    from softprop.engines import get

    built = get(cfg.engine).build(cfg)
    model, params, periods = cfg.run_identity()
    return execute_built(built, periods, model=model, params=params, out=out, restart=restart, extend=extend,
                         progress=progress, writers=writers)


def execute_built(built, periods: int, *, model: str, params: dict, out=None, restart: bool = False,
                  extend: bool = False, progress=None, writers=None):
    """:func:`execute` of a run assembled by an engine's ``build`` (:class:`softprop.engines.protocol.Built`):
    its engine, waveform, loop settings, regime, summary extras, units and SI scale."""
    return execute(built.engine, built.waveform, periods, built.options, model=model, params=params,
                   regime=built.regime, out=out, restart=restart, extend=extend, progress=progress, writers=writers,
                   extras=built.extras, units=built.units, scale=built.scale, info=built.info,
                   info_dims=built.info_dims)
