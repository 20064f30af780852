"""The sweep machinery: cache keys of resolved parameters, kill and resume, failed points, Dask."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from softprop.core.points import model_point as stokes_point
from softprop.core.sweep import Point, grid_points, run_points, sweep

# one explicit-Euler period of the minimal model at the paper's dt: ~0.4 s, deterministic to the last bit
FIXED = {"model": "minimal", "preset": "quick", "integrator": "euler", "periods": 1, "fast_forward": 0.0}
U1 = [6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0]

SCRIPT = textwrap.dedent("""
    import json, sys
    from softprop.core.sweep import sweep
    if __name__ == "__main__":
        r = sweep("softprop.core.points:model_row_flat", {"u1": %r}, fixed=%r, cache_dir=sys.argv[1], workers=1)
        print(json.dumps({"computed": r.computed, "cached": r.cached}))
""") % (U1, FIXED)


def _results(cache_dir):
    out = {}
    for p in grid_points("softprop.core.points:model_row_flat", {"u1": U1}, FIXED):
        rec = json.loads((cache_dir / f"{p.key}.json").read_text())
        out[p.kwargs["u1"]] = rec
    return out


def _finished(cache):
    """The finished records (not the temporary file of a write in progress, or one the kill left)."""
    return [p for p in cache.glob("*.json") if not p.name.startswith(".")]


def test_records_skip_the_temporary_files_of_interrupted_writes(tmp_path):
    import warnings

    from softprop.core.sweep import PointCache

    cache = PointCache(tmp_path)
    (tmp_path / ".abc.123.deadbeef.tmp.json").write_text("")  # what a kill during the write leaves
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cache.records() == []


def test_key_is_of_the_resolved_parameters():
    a = stokes_point("minimal", {"u1": 10.0}, "quick", "t")
    b = stokes_point("minimal", {"u1": 10.0, "eta": 1.0}, "quick", "t")  # eta = 1 is the default
    c = stokes_point("minimal", {"u1": 10.0, "eta": 2.0}, "quick", "t")
    assert a.key == b.key != c.key
    assert Point("m:f", {"x": 1}).key != Point("m:g", {"x": 1}).key


def test_kill_resume_recomputes_nothing_finished(tmp_path):
    script = tmp_path / "sweep_script.py"
    script.write_text(SCRIPT)
    cache = tmp_path / "cache"
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, str(script), str(cache)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    t0 = time.time()
    while time.time() - t0 < 120:
        if cache.exists() and len(_finished(cache)) >= 3:
            break
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    killed = proc.poll() is None
    if killed:
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert killed, "the sweep finished before it could be killed; make the points slower"
    before = {p.name: json.loads(p.read_text()) for p in _finished(cache)}
    n_done = len(before)
    assert 3 <= n_done < len(U1)
    res = subprocess.run([sys.executable, str(script), str(cache)], capture_output=True, text=True, env=env,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    counts = json.loads(res.stdout.strip().splitlines()[-1])
    assert counts == {"computed": len(U1) - n_done, "cached": n_done}
    for name, rec in before.items():  # finished points untouched: same process, same finish time
        again = json.loads((cache / name).read_text())
        assert (again["pid"], again["finished_at"]) == (rec["pid"], rec["finished_at"])
    # the final data equal an uninterrupted run
    fresh = tmp_path / "fresh"
    res2 = subprocess.run([sys.executable, str(script), str(fresh)], capture_output=True, text=True, env=env,
                          timeout=300)
    assert res2.returncode == 0, res2.stderr
    a, b = _results(cache), _results(fresh)
    for u1 in U1:
        ra, rb = a[u1]["result"], b[u1]["result"]
        assert ra["dx"] == rb["dx"] and ra["dx_over_d0"] == rb["dx_over_d0"] and ra["steps"] == rb["steps"]


def test_changed_parameter_recomputes_only_what_it_touches(tmp_path):
    fixed = {**FIXED, "integrator": "dopri5", "periods": 1}
    r1 = sweep("softprop.core.points:model_row_flat", {"u1": [8.0, 12.0]}, fixed=fixed, cache_dir=tmp_path,
               workers=1)
    assert (r1.computed, r1.cached) == (2, 0)
    r2 = sweep("softprop.core.points:model_row_flat", {"u1": [8.0, 16.0]}, fixed=fixed, cache_dir=tmp_path,
               workers=1)
    assert (r2.computed, r2.cached) == (1, 1)
    assert r2.results()[0] == r1.results()[0]


def _fails_when_negative(x: float) -> dict:
    if x < 0:
        raise ValueError(f"x must be >= 0, got {x}")
    return {"y": 2 * x}


@pytest.mark.parametrize("workers", [1, 2])
def test_failed_point_is_reported_and_does_not_stop_the_sweep(tmp_path, workers):
    r = sweep("tests.unit.test_sweep:_fails_when_negative", {"x": [1.0, -1.0, 3.0]}, cache_dir=tmp_path,
              workers=workers)
    assert [x and x["y"] for x in r.results()] == [2.0, None, 6.0]
    (f,) = r.failed
    assert f["params"] == {"x": -1.0} and "x must be >= 0" in f["error"] and "ValueError" in f["traceback"]
    # failures are not cached: a rerun tries again, the good points come from the cache
    r2 = sweep("tests.unit.test_sweep:_fails_when_negative", {"x": [1.0, -1.0, 3.0]}, cache_dir=tmp_path, workers=1)
    assert (r2.computed, r2.cached, len(r2.failed)) == (0, 2, 1)


def test_grid_rejects_lambdas_and_bad_workers(tmp_path):
    from softprop.errors import ParameterError

    with pytest.raises(ParameterError, match="fn"):
        grid_points(lambda x: x, {"x": [1]})
    with pytest.raises(ParameterError, match="workers"):
        run_points([Point("tests.unit.test_sweep:_fails_when_negative", {"x": 1.0})], workers=0)
    with pytest.raises(ParameterError, match="scheduler"):
        run_points([Point("tests.unit.test_sweep:_fails_when_negative", {"x": 1.0})] * 1
                   + [Point("tests.unit.test_sweep:_fails_when_negative", {"x": 2.0})], client="nonsense")


#: cache keys computed with the package before the layout of issue 39 moved the point functions' modules
#: (softprop.points -> softprop.core.points, softprop.quasistatic -> softprop.apps.quasistatic, softprop.experiments
#: -> softprop.apps.experiments), at commit 269d5df: the keys of every cache made before must not change
PRE_LAYOUT_KEYS = {"model": "b57109beda738404e3ce4baa", "rbc_lbm": "26a0a015ace4969ca12cee11",
                   "rbc_stokes": "c285917797fa9c14cc7a70cf", "steady": "d5a5928ca69366b985136065",
                   "fig2": "e23401ec38fb49ac37f1bf68"}


def test_cache_keys_survive_the_module_moves():
    from softprop.apps.experiments import fig2
    from softprop.apps.quasistatic import steady_point
    from softprop.core.points import rbc_lbm_point, rbc_stokes_point
    from softprop.core.sweep import point_id, resolve_function

    keys = {"model": stokes_point("minimal", {"periods": 2}, "quick", "g").key,
            "rbc_lbm": rbc_lbm_point({"preset": "quick", "engine": "slit"}, "g", "l").key,
            "rbc_stokes": rbc_stokes_point({"subdivisions": 2}, "g", "l").key,
            "steady": steady_point("minimal", {}, 0.5).key, "fig2": fig2.points({})[0].key}
    assert keys == PRE_LAYOUT_KEYS
    # a point named by the old module or the new one is one point, and both names resolve to the same function
    old, new = "softprop.points:model_row_flat", "softprop.core.points:model_row_flat"
    assert point_id(new) == point_id(old) == old
    assert Point(old, {"a": 1}).key == Point(new, {"a": 1}).key
    assert resolve_function(old) is resolve_function(new)
    assert resolve_function("softprop.experiments.fig2:startup") is fig2.startup
