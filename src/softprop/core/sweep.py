"""Parameter sweeps: hash-cached points, run in-process or on a Dask cluster.

A sweep is a list of :class:`Point` objects. Each names an importable function and its keyword arguments, and
carries the *complete, resolved* parameter set of the run it stands for (every default filled in by the config
dataclasses). The point's cache key is a hash of that set, the function name and :data:`CACHE_SCHEMA`: a rerun
finds every finished point on disk and recomputes nothing, and changing one parameter recomputes exactly the
points whose resolved set it changes.

Finished points are written one file each, atomically (write to a temporary name, then rename), by the process
that collects the results, the moment each finishes: a sweep killed at any time loses only the points that were
running. A point that raises is recorded as ``status = "failed"`` with its parameters and traceback and does not
stop the others; failures are not cached, so a rerun tries them again.

Execution:

* ``client=None, workers=1``: in this process, one point after another (no Dask needed);
* ``client=None, workers=N>1``: a local Dask cluster of N worker processes with one thread each;
* ``client="tcp://host:port"`` or a ``distributed.Client``: an existing cluster (see docs/cluster.md for SLURM).
"""
from __future__ import annotations

import importlib
import itertools
import json
import os
import socket
import time
import traceback
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Callable, Iterable

from softprop.errors import ParameterError
from softprop.extras import available, require
from softprop.hashing import digest

#: bump when a change in the code changes the results of existing points (invalidates every cache entry)
CACHE_SCHEMA = 2


def _canonical(obj: Any) -> Any:
    """JSON-stable form: tuples as lists, numpy scalars and arrays as Python numbers and lists."""
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return obj


@dataclass(frozen=True)
class Point:
    """One run of a sweep.

    Parameters
    ----------
    fn : str
        ``"package.module:function"``; called as ``fn(**kwargs)``, returns a JSON-serialisable dict.
    kwargs : dict
        Arguments of the call (JSON-serialisable).
    resolved : dict, optional
        The complete parameter set the call resolves to; hashed for the cache key. Defaults to ``kwargs``.
    label : str
        Short human-readable description (progress, report).
    group : str
        The sweep (figure) the point belongs to.
    """

    fn: str
    kwargs: dict
    resolved: dict | None = None
    label: str = ""
    group: str = ""

    @cached_property
    def key(self) -> str:
        params = self.resolved if self.resolved is not None else self.kwargs
        return digest({"fn": point_id(self.fn), "params": params, "schema": CACHE_SCHEMA}, 24)


#: modules that moved in issue 39's layout (old -> new): a point's function named by either module is the same
#: point, keyed by the old name, so every cache made before the move stays valid (docs/decisions.md 53)
MOVED = {"softprop.particles": "softprop.models.particles", "softprop.mechanics": "softprop.models.mechanics",
         "softprop.experiments": "softprop.apps.experiments", "softprop.sorting": "softprop.apps.sorting",
         "softprop.design": "softprop.apps.design", "softprop.reproduce": "softprop.apps.reproduce",
         "softprop.quasistatic": "softprop.apps.quasistatic", "softprop.orbit": "softprop.apps.orbit",
         "softprop.lattice": "softprop.config.lattice", "softprop.walled_models": "softprop.config.walled_models",
         "softprop.simulate": "softprop.core.simulate", "softprop.points": "softprop.core.points",
         "softprop.sweep": "softprop.core.sweep"}


def _renamed(name: str, table: dict) -> str:
    mod, sep, attr = name.partition(":")
    for a, b in table.items():
        if mod == a or mod.startswith(a + "."):
            return b + mod[len(a):] + sep + attr
    return name


def point_id(name: str) -> str:
    """The name a point's function is keyed by: ``module:function`` with a moved module's old name
    (:data:`MOVED`), so ``softprop.core.points:model_row`` and ``softprop.points:model_row`` are one point."""
    return _renamed(name, {b: a for a, b in MOVED.items()})


def resolve_function(name: str) -> Callable:
    mod, _, attr = _renamed(name, MOVED).partition(":")
    if not attr:
        raise ParameterError("fn", f"must be 'module:function', got {name!r}")
    return getattr(importlib.import_module(mod), attr)


def execute(point: Point, work_root: str | None = None) -> dict:
    """Run one point; never raises (a failure becomes a record with the traceback).

    A point function that takes a ``work_dir`` argument gets ``<work_root>/<key>`` there for its checkpoints, so
    a long point resumes after a kill; the directory is removed once the point has finished.
    """
    import inspect
    import shutil

    t0 = time.perf_counter()
    rec = {"key": point.key, "fn": point.fn, "label": point.label, "group": point.group,
           "params": _canonical(point.resolved if point.resolved is not None else point.kwargs),
           "kwargs": _canonical(point.kwargs), "host": socket.gethostname(), "pid": os.getpid()}
    work = None
    try:
        fn = resolve_function(point.fn)
        kwargs = dict(point.kwargs)
        if work_root is not None and "work_dir" in inspect.signature(fn).parameters:
            from softprop.io.atomic import safe_mkdir

            work = safe_mkdir(safe_mkdir(Path(work_root)) / point.key)  # a link planted there is refused, not followed
            kwargs["work_dir"] = str(work)
        result = fn(**kwargs)
        rec.update(status="ok", result=_canonical(result))
        if work is not None:
            shutil.rmtree(work, ignore_errors=True)
    except Exception as e:  # a failed point is data for the report, not the end of the sweep
        rec.update(status="failed", error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc())
    rec["wall_s"] = time.perf_counter() - t0
    rec["finished_at"] = time.time()
    return rec


class CacheWarning(UserWarning):
    """A cache record was unusable (torn, foreign, stale or filed under another key) and is recomputed."""


def check_record(rec: Any, key: str | None = None) -> str | None:
    """Why ``rec`` is not a usable finished record (of the point ``key``), or None if it is.

    A usable record is a JSON object with ``status = "ok"``, a ``result`` object, the cache ``schema`` of this
    code (:data:`CACHE_SCHEMA`) and its own ``key``, equal to the key of the point it is read for (a record
    copied under another point's name is not that point's result).
    """
    if not isinstance(rec, dict):
        return f"not a record (a JSON {type(rec).__name__})"
    if rec.get("schema") != CACHE_SCHEMA:
        return f"cache schema {rec.get('schema')!r}, this code writes {CACHE_SCHEMA}"
    if key is not None and rec.get("key") != key:
        return f"holds the record of point {rec.get('key')!r}, not {key!r}"
    if rec.get("status") != "ok":
        return f"status {rec.get('status')!r}, not a finished point"
    if not isinstance(rec.get("result"), dict):
        return "has no result"
    return None


def read_record(path: Path, key: str | None = None, action: str = "recomputed") -> dict | None:
    """The usable record in ``path`` or None (a one-line :class:`CacheWarning` says why, naming the file and what
    becomes of the point: ``action``)."""
    import warnings

    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        why = f"unreadable ({type(e).__name__})"
    else:
        why = check_record(rec, path.stem if key is None else key)
        if why is None:
            return rec
    warnings.warn(f"cache record {path}: {why}; {action}", CacheWarning, stacklevel=3)
    return None


class PointCache:
    """One JSON file per finished point, ``<dir>/<key>.json``, each carrying its key, schema and result."""

    def __init__(self, directory: str | os.PathLike):
        self.dir = Path(directory)
        if self.dir.exists() and not self.dir.is_dir():
            raise ParameterError("cache", f"must be a directory, got the file {self.dir}")
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ParameterError("cache", f"cannot create the directory {self.dir} ({e.strerror})") from None

    def path(self, point: Point) -> Path:
        return self.dir / f"{point.key}.json"

    def get(self, point: Point) -> dict | None:
        """The finished record of a point, or None (a bad record is reported and recomputed).

        A symbolic link or special file at the point's name is refused (:class:`~softprop.errors.UnsafePathError`)
        before anything is computed: the point's record would be written there.
        """
        from softprop.io.atomic import check_target

        check_target(self.path(point))
        return read_record(self.path(point), point.key)

    def records(self) -> list[dict]:
        """Every usable record in the cache (bad ones reported and skipped), in file-name order."""
        out = []
        import warnings

        for p in sorted(self.dir.glob("*.json")):
            if p.name.startswith("."):
                continue  # a write in progress, or one a killed run left (softprop.io.atomic temp names)
            if p.is_symlink():
                warnings.warn(f"cache record {p}: a symbolic link (not a record this cache wrote); skipped",
                              CacheWarning, stacklevel=2)
                continue
            rec = read_record(p, action="skipped")
            if rec is not None:
                out.append(rec)
        return out

    def put(self, rec: dict) -> None:
        if rec.get("status") != "ok":
            return
        from softprop.io.atomic import write_text

        write_text(self.dir / f"{rec['key']}.json", json.dumps({**rec, "schema": CACHE_SCHEMA}))


@dataclass
class SweepResult:
    """Records in the order of the points, and what was computed now versus found in the cache."""

    records: list[dict]
    computed: int = 0
    cached: int = 0
    wall_s: float = 0.0
    failed: list[dict] = field(default_factory=list)

    def results(self) -> list[dict | None]:
        """The points' return values (None for a failed point), in point order."""
        return [r.get("result") if r.get("status") == "ok" else None for r in self.records]


def _client(client, workers: int):
    """(client, owned): a distributed.Client for an address, an existing client, or a new local cluster."""
    require("sweep")  # one line naming softprop[sweep] if dask.distributed is not installed
    from distributed import Client, LocalCluster
    if client is None:
        import logging

        # worker processes with one thread each: the kernels are single-threaded numba / generated C
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
        return Client(cluster), True
    if isinstance(client, str):
        if not client.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
            raise ParameterError("scheduler", f"must be an address like tcp://HOST:PORT, got {client!r}")
        try:
            return Client(client, timeout="20s"), True
        except OSError as e:
            raise ParameterError("scheduler", f"no Dask scheduler reachable at {client} ({e})") from e
    return client, False


def default_workers() -> int:
    """Worker processes for a local sweep: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


def run_points(points: Iterable[Point], cache_dir: str | os.PathLike | None = None, client=None,
               workers: int | None = None, on_done: Callable[[Point, dict, bool], None] | None = None) -> SweepResult:
    """Run points (deduplicated by key), reusing cached ones.

    Parameters
    ----------
    points : iterable of Point
    cache_dir : path, optional
        Directory of finished points; ``None`` caches nothing.
    client : None, str or distributed.Client
        ``None``: in-process when ``workers == 1``, else a local Dask cluster; a string is a scheduler address.
    workers : int, optional
        Local worker processes (default: the usable cores).
    on_done : callable(point, record, from_cache), optional
        Called in this process for every point as it finishes (progress, logging).
    """
    t0 = time.perf_counter()
    points = list(points)
    cache = PointCache(cache_dir) if cache_dir is not None else None
    work_root = str(Path(cache_dir) / "work") if cache_dir is not None else None
    if work_root is not None and os.path.lexists(work_root):
        from softprop.io.atomic import safe_mkdir

        safe_mkdir(work_root)  # refuses a planted link before any point runs
    by_key: dict[str, dict] = {}
    todo: list[Point] = []
    res = SweepResult(records=[])
    queued: set[str] = set()
    for p in points:
        if p.key in by_key or p.key in queued:
            continue
        rec = cache.get(p) if cache else None
        if rec is not None:
            by_key[p.key] = rec
            res.cached += 1
            if on_done:
                on_done(p, rec, True)
        else:
            todo.append(p)
            queued.add(p.key)

    def finish(p: Point, rec: dict):
        by_key[p.key] = rec
        if cache:
            cache.put(rec)
        if rec["status"] == "ok":
            res.computed += 1
        if on_done:
            on_done(p, rec, False)

    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ParameterError("workers", f"must be >= 1, got {workers}")
    # without the sweep extra (dask) a local sweep runs its points in this process, one by one
    if todo and client is None and (workers == 1 or len(todo) == 1 or not available("sweep")):
        for p in todo:
            finish(p, execute(p, work_root))
    elif todo:
        require("sweep")
        from distributed import as_completed

        cl, owned = _client(client, min(workers, len(todo)))
        try:
            futs = {cl.submit(execute, p, work_root, key=f"point-{p.key}", pure=False): p for p in todo}
            for fut in as_completed(futs):
                p = futs[fut]
                try:
                    rec = fut.result()
                except Exception as e:  # a worker died (killed, out of memory): report, keep going
                    rec = {"key": p.key, "fn": p.fn, "label": p.label, "group": p.group,
                           "params": _canonical(p.resolved if p.resolved is not None else p.kwargs),
                           "status": "failed", "error": f"worker lost: {type(e).__name__}: {e}",
                           "traceback": traceback.format_exc(), "wall_s": None}
                finish(p, rec)
        finally:
            if owned:
                cluster = getattr(cl, "cluster", None)
                cl.close()
                if cluster is not None:
                    cluster.close()
    res.records = [by_key[p.key] for p in points]
    res.failed = [r for r in by_key.values() if r.get("status") != "ok"]
    res.wall_s = time.perf_counter() - t0
    return res


def grid_points(fn: str | Callable, grid: dict | list, fixed: dict | None = None, group: str = "") -> list[Point]:
    """Points for every combination of a grid.

    ``grid`` is a dict of lists (Cartesian product) or a list of dicts (explicit points); ``fixed`` is merged into
    every point.
    """
    if callable(fn):
        name = f"{fn.__module__}:{fn.__qualname__}"
        if "<" in name:
            raise ParameterError("fn", "must be an importable module-level function (workers import it by name)")
    else:
        name = fn
    resolver = getattr(resolve_function(name), "resolve", None)
    if isinstance(grid, dict):
        keys = list(grid)
        combos = [dict(zip(keys, vals)) for vals in itertools.product(*(list(grid[k]) for k in keys))]
    else:
        combos = [dict(g) for g in grid]
    out = []
    for c in combos:
        kw = {**(fixed or {}), **c}
        out.append(Point(name, kw, resolved=resolver(**kw) if resolver else None, label=", ".join(f"{k}={v}" for k, v in c.items()), group=group))
    return out


def sweep(fn: str | Callable, grid: dict | list, client=None, cache_dir=None, workers: int | None = None,
          fixed: dict | None = None, on_done=None) -> SweepResult:
    """Run ``fn(**point)`` over a grid, cached and optionally on Dask.

    Examples
    --------
    >>> from softprop.core.sweep import sweep
    >>> r = sweep("softprop.core.points:model_row_flat", {"u1": [5, 10, 20]},
    ...           fixed={"model": "minimal"}, cache_dir="cache", workers=2)    # doctest: +SKIP
    >>> [x["dx_over_d0"] for x in r.results()]                                 # doctest: +SKIP
    """
    return run_points(grid_points(fn, grid, fixed), cache_dir=cache_dir, client=client, workers=workers,
                      on_done=on_done)
