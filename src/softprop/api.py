"""The Python entry point for one run of any model: ``softprop.api.run(model, params) -> Result``.

>>> from softprop.api import load, run
>>> r = run("minimal", {"periods": 2}, out_dir="mm")   # doctest: +SKIP
>>> r                                                   # a one-line repr   # doctest: +SKIP
>>> r.dx_over_d0, r.trajectory()["position"].shape      # (S, N, 3), with "position_time"  # doctest: +SKIP
>>> r.plot("xc.png")                                    # doctest: +SKIP
>>> load("mm").summary["units"]["keys"]["d0"]           # a finished run, read back: 'L'  # doctest: +SKIP

The same parameters as ``softprop run MODEL --set KEY=VALUE`` (flat keys, validated by the model's config);
the same summary keys for every model (:data:`softprop.core.summary.KEYS`). :func:`load` (=
:meth:`Result.load <softprop.core.result.Result.load>`) reads a finished run's folder; examples/tutorial.py
goes from one run to a sorting plan.
"""
from __future__ import annotations

from pathlib import Path

from softprop.config import WALLED_MODELS, RunConfig, walled_keys
from softprop.core.result import Result
from softprop.engines import DEFAULT_UNBOUNDED, model_aliases, walled_engines
from softprop.errors import ParameterError

#: the models of ``softprop run`` (``rbc`` is the walled lattice-Boltzmann channel, ``rbc_stokes`` the RBC in
#: unbounded Stokesian flow)
MODELS = ("minimal", "ring", "capsule", "rbc_stokes", "rbc")


def resolve(model: str, params: dict | None = None):
    """The validated config of ``model`` with ``params`` (flat keys) applied (an ``engine`` whose registry entry
    aliases the model, :func:`softprop.engines.model_aliases`, resolves as the model it names: ``softprop run rbc
    --set engine=stokes`` is the RBC membrane in unbounded Stokesian flow, i.e. ``softprop run rbc_stokes``)."""
    if model not in MODELS:
        raise ParameterError("MODEL", f"must be one of {', '.join(MODELS)}, got {model!r}")
    from softprop.config import as_params

    params = as_params(params)  # a list, a number or a bool: one line naming params, as the CLI would
    if "engine" in params and params["engine"] is not None:
        from softprop.config import coerce

        params["engine"] = coerce("engine", params["engine"], str)  # a list or a number: one line, not a crash
    alias = model_aliases().get(model, {}).get(params.get("engine"))
    if alias is not None:
        params.pop("engine")
        return resolve(alias, params)
    if model in WALLED_MODELS:
        if params.get("engine") is not None:  # the model at its groups on a walled engine
            from softprop.config.walled_models import resolve_walled

            return resolve_walled(model, params)
        for k in walled_keys():
            if k in params and k not in RunConfig.valid_keys(model):  # integrator is also the Stokesian scheme
                raise ParameterError(k, f"belongs to the walled engines (engine={' or engine='.join(walled_engines())}"
                                        f"); this run has engine={DEFAULT_UNBOUNDED} (remove {k}, or set engine)")
    if model == "rbc":
        from softprop.config import resolve_rbc_lbm as resolve_rbc

        if params.pop("model", "rbc") != "rbc":
            raise ParameterError("model", "is 'rbc' for this run")
        return resolve_rbc(params)
    return RunConfig.from_flat(model, params)


def run(model: str, params: dict | None = None, out_dir=None, progress=None, restart: bool = False,
        extend: bool = False) -> Result:
    """Run ``model`` with ``params``; the :class:`~softprop.core.result.Result`.

    Parameters
    ----------
    model : str
        One of :data:`MODELS`.
    params : dict, optional
        Flat parameters (as ``--set``); the model's defaults otherwise.
    out_dir : path, optional
        Checkpoint after every period, resume from the folder's checkpoint, write the standard files.
    progress : callable(float), optional
    restart : bool
        Discard the folder's checkpoint and start afresh.
    extend : bool
        Continue the folder's checkpoint of the same parameters with another ``periods`` (a finished run made
        longer): exactly the result of an uninterrupted run of ``periods``.
    """
    from softprop.core.execute import run_config

    cfg = resolve(model, params)
    state, summary = run_config(cfg, out=out_dir, progress=progress, restart=restart, extend=extend)
    return Result(summary=summary, state=state, out_dir=Path(out_dir) if out_dir is not None else None)


def load(out_dir) -> Result:
    """The :class:`~softprop.core.result.Result` of a finished run from its output folder (``softprop run MODEL
    --out DIR`` or :func:`run` with ``out_dir``): :meth:`Result.load <softprop.core.result.Result.load>`."""
    return Result.load(out_dir)
