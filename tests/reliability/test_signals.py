"""SIGTERM (what SLURM sends) and SIGINT stop a run on one line that says where the completed periods are (exit
143 / 130), leave no temporary file, and a rerun resumes to exactly the uninterrupted result; temporary files
that killed writers left behind are removed by the next run in the folder (issue 30, item 7)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.errors import Interrupted
from softprop.io import atomic
from softprop.io.lock import folder_lock
from tests.reliability.killing import _mtime, assert_same_outputs, cli, wait_for

RING = ["run", "ring", "--set", "integrator=dopri5", "--set", "periods=30"]


def temp_files(folder):
    return sorted(n for n in os.listdir(folder) if ".tmp" in n)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    ref = tmp_path_factory.mktemp("signals") / "ref"
    done = cli([*RING, "--out", str(ref), "--json"])
    assert done.returncode == 0, done.stderr
    return ref


@pytest.mark.parametrize("sig,code,name", [(signal.SIGTERM, 143, "SIGTERM"), (signal.SIGINT, 130, "SIGINT")])
def test_a_signal_mid_run_says_where_the_periods_are_and_the_rerun_resumes(tmp_path, reference, sig, code, name):
    out = tmp_path / "run"
    ck = out / "checkpoint.npz"
    p = subprocess.Popen([sys.executable, "-m", "softprop", *RING, "--out", str(out), "--json"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # in the middle of the run: after the process has written two checkpoints of its own
        for _ in range(2):
            m0 = _mtime(ck)
            assert wait_for(lambda: _mtime(ck) != m0 or p.poll() is not None, 120)
        assert p.poll() is None, "the run ended before the signal; make it longer"
        time.sleep(0.03)
        p.send_signal(sig)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == code, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    named = [str(ck), str(out / "checkpoint.prev.npz")]
    assert any(lines[0] == f"softprop: interrupted ({name}); completed periods are in {c}; rerun the same command "
               "to resume" for c in named), lines[0]
    assert stdout == ""
    assert temp_files(out) == []
    assert not (out / "summary.json").exists()
    done = cli([*RING, "--out", str(out), "--json"])
    assert done.returncode == 0, done.stderr
    assert_same_outputs(out, reference)


def test_sigterm_before_any_period_and_without_out(tmp_path):
    # explicit Euler at a hundredth of the default step: 1.5e7 steps, tens of seconds per period (at the default
    # step a fast machine finished period 1 inside the 2.5 s below)
    slow = ["run", "ring", "--set", "periods=50", "--set", "dt=2e-6", "--set", "max_steps=1000000000"]
    for extra, expect in ((["--out", str(tmp_path / "d")], f"no period had completed (no checkpoint in "
                                                             f"{tmp_path / 'd'})"),
                          ([], "nothing was saved (no --out)")):
        p = subprocess.Popen([sys.executable, "-m", "softprop", *slow, *extra], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=tmp_path)
        try:
            time.sleep(2.5)  # past start-up (the handler is installed), inside the first period
            assert p.poll() is None
            p.send_signal(signal.SIGTERM)
            _, stderr = p.communicate(timeout=120)
        finally:
            if p.poll() is None:  # a failed assertion must not leave a run of 1.5e7 steps behind
                p.kill()
                p.communicate()
        assert p.returncode == 143, stderr
        assert stderr.strip() == f"softprop: interrupted (SIGTERM); {expect}"
    # on a loaded machine the signal may land before the folder is made: then there is nothing in it either
    d = tmp_path / "d"
    assert not d.exists() or (temp_files(d) == [] and not os.path.exists(d / "checkpoint.npz"))


@pytest.mark.parametrize("site", ["checkpoint.npz", "trajectory.h5", "xc.png", "summary.json"])
def test_a_signal_inside_a_write_leaves_no_temporary_file(tmp_path, reference, monkeypatch, site):
    """The signal lands while a file is being written (deterministically: the write raises the exception the
    SIGTERM handler raises, after it wrote part of the file)."""
    out = tmp_path / "run"
    orig = atomic._replace_on_success
    hit, seen = [], []

    import contextlib

    @contextlib.contextmanager
    def interrupted_write(path, fsync):
        with orig(path, fsync) as v:
            yield v
            seen.append(Path(path).name)
            if Path(path).name == site and not hit and seen.count(site) == (3 if site == "checkpoint.npz" else 1):
                hit.append(path)
                os.write(v[2], b"partial")
                raise Interrupted(signal.SIGTERM)

    monkeypatch.setattr(atomic, "_replace_on_success", interrupted_write)
    r = CliRunner().invoke(app, [*RING, "--out", str(out), "--json"])
    assert hit, site
    assert r.exit_code == 143, r.output
    # a checkpoint write interrupted after it rotated the previous one to checkpoint.prev.npz names that one
    ck = out / ("checkpoint.prev.npz" if site == "checkpoint.npz" else "checkpoint.npz")
    assert r.output.strip().splitlines() == [f"softprop: interrupted (SIGTERM); completed periods are in {ck}; "
                                             "rerun the same command to resume"]
    assert temp_files(out) == []
    assert not (out / "summary.json").exists()
    monkeypatch.setattr(atomic, "_replace_on_success", orig)
    r = CliRunner().invoke(app, [*RING, "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    assert_same_outputs(out, reference)


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_orphan_temp_files_of_dead_writers_are_removed_by_the_next_run(tmp_path):
    out = tmp_path / "d"
    (out / "membrane").mkdir(parents=True)
    dead = _dead_pid()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        orphans = [out / f".checkpoint.{dead}.deadbeef.tmp.npz", out / f".trajectory.{dead}.0123abcd.tmp.h5",
                   out / "membrane" / f".snap_00001.{dead}.00000000.tmp.vtu", out / f".probe.{dead}.ffffffff.tmp"]
        old_live = out / f".summary.{live.pid}.12345678.tmp.json"  # pid reused: older than the lock by an hour
        fresh_live = out / f".summary.{live.pid}.87654321.tmp.json"  # a live writer's, just now: kept
        keep = [fresh_live, out / "notes.tmp.npz", out / f".x.{dead}.nothex!.tmp.npz"]
        for f in [*orphans, old_live, *keep]:
            f.write_bytes(b"x" * 1000)
        os.utime(old_live, (time.time() - 3600, time.time() - 3600))
        link = out / f".xc.{dead}.aaaaaaaa.tmp.png"
        victim = tmp_path / "victim"
        victim.write_text("DATA")
        link.symlink_to(victim)
        done = cli(["run", "minimal", "--set", "periods=1", "--set", "samples_per_period=50", "--out", str(out),
                    "--json"])
        assert done.returncode == 0, done.stderr
        for f in [*orphans, old_live]:
            assert not f.exists(), f
        for f in keep:
            assert f.exists(), f
        assert os.path.islink(link) and victim.read_text() == "DATA"  # not a regular file: left alone
    finally:
        live.kill()
        live.wait()


def test_orphans_are_removed_only_under_the_lock(tmp_path):
    dead = _dead_pid()
    f = tmp_path / f".checkpoint.{dead}.deadbeef.tmp.npz"
    f.write_bytes(b"x")
    with folder_lock(tmp_path):
        assert not f.exists()
        f.write_bytes(b"x")
        # a second taker is refused before it touches anything
        with pytest.raises(Exception):
            with folder_lock(tmp_path):
                pass
        assert f.exists()
