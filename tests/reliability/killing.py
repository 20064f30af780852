"""Kill a CLI run at seeded random moments (SIGKILL), let it finish, and compare every output with an
uninterrupted run of the same command."""
from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

#: keys of a summary that measure the machine, not the run
#: keys of a summary about its making, not its result: the wall time, and the provenance (when, by which command)
TIMING_KEYS = {"wall_s", "mlups", "provenance"}


def cli(args: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "softprop", *args], capture_output=True, text=True, **kw)


def _mtime(p: Path):
    try:
        return p.stat().st_mtime_ns
    except FileNotFoundError:
        return None


def run_with_kills(args: list[str], out: Path, kills: int, seed: int, period_s: float,
                   checkpoint: str = "checkpoint.npz") -> tuple[dict, list[float]]:
    """Start ``softprop ARGS --out OUT --json`` and SIGKILL it ``kills`` times, then let it finish.

    The first kill falls at a random moment of start-up or the first period (0.2 s to 3 periods after the
    start); each later one at a random moment of a period: the process is watched write two checkpoints of its
    own, and killed a random fraction of the time between them after the second (so every such kill lands in
    the middle of real work, writes included, whatever the machine's speed). Returns the final summary and the
    delays of the kills that landed.
    """
    rng = random.Random(seed)
    full = [sys.executable, "-m", "softprop", *args, "--out", str(out), "--json"]
    ck = out / checkpoint
    applied = []
    for i in range(kills):
        p = subprocess.Popen(full, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if i == 0:
            delay = rng.uniform(0.2, 3 * period_s)
        else:
            stamps = []
            for _ in range(2):
                m0 = _mtime(ck)
                wait_for(lambda: _mtime(ck) != m0 or p.poll() is not None, 300)
                stamps.append(time.monotonic())
            delay = rng.uniform(0.0, 0.9) * (stamps[1] - stamps[0])
        try:
            p.wait(timeout=delay)
            break  # finished before the kill: the run is complete
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGKILL)
            p.wait()
            applied.append(delay)
    done = subprocess.run(full, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), applied


def strip_timing(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


def h5_datasets(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, np.asarray(obj)) if isinstance(obj, h5py.Dataset)
                     else None)
        out["@attrs"] = {k: v for k, v in f["parameters"].attrs.items() if k != "summary"}
        out["@summary"] = strip_timing(json.loads(f["parameters"].attrs["summary"]))
    return out


def assert_same_outputs(a: Path, b: Path) -> None:
    """Bit-identical summaries (timing keys aside) and HDF5 datasets in two output folders."""
    sa = strip_timing(json.loads((a / "summary.json").read_text()))
    sb = strip_timing(json.loads((b / "summary.json").read_text()))
    assert sa == sb
    da, db = h5_datasets(a / "trajectory.h5"), h5_datasets(b / "trajectory.h5")
    assert set(da) == set(db)
    for k in da:
        if k == "@attrs":
            assert {n: str(v) for n, v in da[k].items()} == {n: str(v) for n, v in db[k].items()}
            continue
        if k == "@summary":
            assert da[k] == db[k]
            continue
        assert da[k].shape == db[k].shape, k
        assert np.array_equal(da[k], db[k], equal_nan=True), k


def wait_for(pred, timeout: float) -> bool:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.02)
    return False
