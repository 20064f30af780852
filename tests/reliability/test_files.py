"""Files that check themselves: corrupt checkpoints and cache records are named in one line and never used."""
import json
import warnings

import numpy as np
import pytest

from softprop.config import RunConfig
from softprop.io import checkpoint as ckpt_io
from softprop.core.simulate import simulate
from softprop.core.sweep import CACHE_SCHEMA, CacheWarning, Point, PointCache, run_points

CFG = dict(periods=3, dt=1e-4)


def run_to(out, periods_done):
    """A minimal-model run into ``out`` that stops (as if killed) after ``periods_done`` periods: a writer added
    after the checkpoint writer of :func:`softprop.core.writers.standard_writers` (what ``execute`` attaches for an
    output folder) raises once that period is checkpointed."""
    from softprop.core import writers as W

    class Stop(Exception):
        pass

    class StopAt:
        trigger = W.Periodic(1)

        def write(self, state, engine, summary=None):
            if state.period == periods_done:
                raise Stop

    with pytest.MonkeyPatch.context() as mp:
        real = W.standard_writers
        mp.setattr(W, "standard_writers", lambda *a, **kw: [*real(*a, **kw), StopAt()])
        with pytest.raises(Stop):
            simulate(RunConfig.from_flat("minimal", CFG), out_dir=out)
    with np.load(out / W.CHECKPOINT) as d:
        assert int(d["period"]) == periods_done  # stopped where asked, that period's checkpoint written


def truncate(p):
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def flip_byte(p):
    b = bytearray(p.read_bytes())
    b[len(b) // 2] ^= 0xFF
    p.write_bytes(bytes(b))


def zero(p):
    p.write_bytes(b"")


def foreign(p):
    np.savez(open(p, "wb"), x=np.zeros(3))


def hand_edit(p):
    """A well-formed archive whose state was changed by hand (its checksum no longer matches)."""
    with np.load(p) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["x"] = arrays["x"] + 1e-3
    np.savez(open(p, "wb"), **arrays)


def wrong_shape(p):
    """Right checksum and config hash, but a state that does not fit the run (another particle's beads)."""
    with np.load(p) as d:
        meta = json.loads(str(d["__meta__"]))
        arrays = {k: d[k] for k in d.files if k != "__meta__"}
    arrays["x"] = np.zeros((3, 7))
    ckpt_io.save(p, arrays, config_hash=meta["config_hash"], engine=meta["engine"])
    ckpt_io.prev_path(p).unlink()


@pytest.mark.parametrize("damage", [truncate, flip_byte, zero, foreign, hand_edit, wrong_shape],
                         ids=lambda f: f.__name__)
def test_damaged_checkpoint_is_reported_and_the_run_is_still_exact(tmp_path, damage):
    full = simulate(RunConfig.from_flat("minimal", CFG))
    out = tmp_path / "run"
    run_to(out, 2)
    damage(out / "checkpoint.npz")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        resumed = simulate(RunConfig.from_flat("minimal", CFG), out_dir=out)
    msgs = [str(x.message) for x in w if issubclass(x.category, ckpt_io.CheckpointWarning)]
    assert msgs and "checkpoint.npz" in msgs[0] and "\n" not in msgs[0]
    for k in ("dx", "dx_minima", "minima_t", "steps", "rhs_evaluations"):
        assert resumed[k] == full[k], k


def test_fallback_to_previous_checkpoint_saves_work(tmp_path):
    out = tmp_path / "run"
    run_to(out, 2)
    assert ckpt_io.prev_path(out / "checkpoint.npz").exists()
    flip_byte(out / "checkpoint.npz")
    h = json.loads(str(np.load(ckpt_io.prev_path(out / "checkpoint.npz"))["__meta__"]))["config_hash"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        arrays = ckpt_io.load(out / "checkpoint.npz", config_hash=h, engine="stokesian")
    assert int(arrays["period"]) == 1  # the previous good one, not a fresh start


def test_checkpoint_killed_between_renames_keeps_one(tmp_path):
    p = tmp_path / "c.npz"
    ckpt_io.save(p, {"a": np.arange(3)}, config_hash="h", engine="e")
    ckpt_io.save(p, {"a": np.arange(4)}, config_hash="h", engine="e")
    # the moment after the old file was moved aside and before the new one is in place
    ckpt_io.prev_path(p).unlink()
    p.rename(ckpt_io.prev_path(p))
    assert ckpt_io.load(p, config_hash="h", engine="e")["a"].tolist() == [0, 1, 2, 3]


def test_cli_reports_a_corrupt_checkpoint_in_one_line(tmp_path):
    from tests.reliability.killing import cli

    out = tmp_path / "run"
    run_to(out, 2)
    zero(out / "checkpoint.npz")
    p = cli(["run", "minimal", "--set", "periods=3", "--set", "dt=1e-4", "--out", str(out), "--json"])
    assert p.returncode == 0, p.stderr
    # (the closing "softprop: wrote OUT (..., checkpoint.npz)" line names the new checkpoint, not the damage)
    lines = [ln for ln in p.stderr.splitlines() if "checkpoint" in ln and not ln.startswith("softprop: wrote ")]
    assert len(lines) == 1 and lines[0].startswith("softprop: warning: checkpoint ") and "Traceback" not in p.stderr


# -- sweep cache ------------------------------------------------------------------------------------------------

FN = "softprop.core.points:model_row_flat"


def points():
    return [Point(FN, {"model": "minimal", "u1": u, "periods": 1, "integrator": "dopri5"}) for u in (5.0, 10.0)]


@pytest.mark.parametrize("payload", ["[1, 2]", "null", '{"status": "ok"}', "{torn", '"text"',
                                     "OTHER_KEY", "NO_RESULT", "OLD_SCHEMA"])
def test_bad_cache_records_are_recomputed_with_a_warning(tmp_path, payload):
    good = run_points(points(), cache_dir=tmp_path, workers=1)
    a, b = points()
    rec_a = json.loads((tmp_path / f"{a.key}.json").read_text())
    rec_b = json.loads((tmp_path / f"{b.key}.json").read_text())
    text = {"OTHER_KEY": json.dumps(rec_b), "NO_RESULT": json.dumps({k: v for k, v in rec_a.items() if k != "result"}),
            "OLD_SCHEMA": json.dumps({**rec_a, "schema": CACHE_SCHEMA - 1})}.get(payload, payload)
    (tmp_path / f"{a.key}.json").write_text(text)
    with pytest.warns(CacheWarning, match=a.key):
        again = run_points(points(), cache_dir=tmp_path, workers=1)
    assert again.computed == 1 and again.cached == 1 and not again.failed
    assert again.results()[0]["dx"] == good.results()[0]["dx"]
    assert PointCache(tmp_path).get(a)["key"] == a.key  # the recomputed record replaced the bad one


def test_sort_sweep_folder_with_torn_and_foreign_json(tmp_path):
    from typer.testing import CliRunner

    from softprop.cli import app

    (tmp_path / "torn.json").write_text('{"key": ')
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "foreign.json").write_text(json.dumps({"schema": CACHE_SCHEMA, "key": "foreign", "status": "ok",
                                                       "result": {"params": 5, "chi": "x", "dx_over_d0": 1}}))
    r = CliRunner().invoke(app, ["sort", "--cell", "a:d0=8um,kS=7uN/m", "--height", "21um", "--u1", "4.8mm/s",
                                 "--time", "250s", "--sweep", str(tmp_path)])
    assert r.exit_code == 2, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert "sweep" in r.output.strip().splitlines()[-1] and "Traceback" not in r.output
