"""Blow-up stops with a message and the last good state; a killed run resumes and loses nothing."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from softprop.config import RunConfig
from softprop.errors import SimulationError
from softprop.core.simulate import simulate


def test_blowup_stops_with_last_good_state(tmp_path):
    # explicit Euler far beyond its stability limit (dt * 3k/zeta ~ 4)
    cfg = RunConfig.from_flat("minimal", dict(dt=0.04, periods=2))
    with pytest.raises(SimulationError, match="non-finite or exploding") as ei:
        simulate(cfg, out_dir=tmp_path)
    path = ei.value.state_path
    assert path is not None and os.path.exists(path)
    with np.load(path) as d:
        assert np.isfinite(d["x"]).all()
        assert d["t"] > 0


def test_blowup_cli_exit_code_3(tmp_path):
    p = subprocess.run([sys.executable, "-m", "softprop", "run", "minimal", "--set", "dt=0.04",
                        "--out", str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 3
    assert "last good state written" in p.stderr and "Traceback" not in p.stderr


def test_killed_run_resumes_and_matches(tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-m", "softprop", "run", "ring", "--set", "periods=4", "--set", "dt=1e-3",
            "--out", str(out), "--json"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    ckpt = out / "checkpoint.npz"
    t0 = time.time()
    period = 0
    while time.time() - t0 < 120:
        if ckpt.exists():
            try:
                with np.load(ckpt) as d:
                    period = int(d["period"])
            except (OSError, ValueError, KeyError, EOFError):  # caught mid-rename or mid-write
                period = 0
            if period >= 1:
                break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert period >= 1, "no checkpoint was written before the kill"
    resumed = subprocess.run(args, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    r = json.loads(resumed.stdout)
    full = simulate(RunConfig.from_flat("ring", dict(periods=4, dt=1e-3)))
    assert len(r["dx"]) == 4
    assert np.allclose(r["dx"], full["dx"], rtol=1e-12, atol=1e-12)
    assert r["steps"] == full["steps"]
    # the counters cover the whole run (both processes), exactly as uninterrupted
    assert r["rhs_evaluations"] == full["rhs_evaluations"]
