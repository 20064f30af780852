"""The run core: one summary schema for every model, the typed Result, the H5MD trajectory, writers/triggers,
and the engines in one loop."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from softprop.api import MODELS, run
from softprop.cli import app
from softprop.core.summary import KEYS, SCHEMA_VERSION

#: every model at a size that runs in seconds (the same keys as `softprop run MODEL --set`)
TINY = {
    "minimal": {"periods": 2, "dt": 1e-3},
    "ring": {"periods": 1, "integrator": "dopri5", "rtol": 1e-6},
    "capsule": {"periods": 1, "subdivisions": 1, "integrator": "dopri5", "rtol": 1e-4, "T1": 20.0},
    "rbc_stokes": {"periods": 1, "subdivisions": 1, "T1": 2000.0, "rtol": 1e-4},
    "rbc": {"preset": "quick", "Sx": 16, "ny": 12, "Sz": 16, "r0": 3.0, "subdivisions": 1, "T1": 60, "periods": 1,
            "u1": 4e-3, "samples_per_period": 20, "snapshot_every": 5},
}


def test_tiny_covers_every_model():
    assert set(TINY) == set(MODELS)


@pytest.mark.parametrize("model", MODELS)
def test_every_model_prints_the_same_summary_keys(model):
    args = ["run", model, "--json"] + [a for k, v in TINY[model].items() for a in ("--set", f"{k}={v}")]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    s = json.loads(r.output)
    assert tuple(s) == KEYS and s["schema_version"] == SCHEMA_VERSION
    assert s["model"] == model and s["engine"] == ("lbm" if model == "rbc" else "stokes")
    assert len(s["dx"]) == s["params"]["periods"] and s["steps"] > 0
    membrane = model in ("capsule", "rbc_stokes", "rbc")
    assert (s["volume_change"] is not None) == membrane
    if membrane:
        assert abs(s["volume_change"]) < 0.05
    assert (s["mlups"] is not None) == (model == "rbc")
    assert (s["rhs_evaluations"] is not None) == (model != "rbc")


@pytest.mark.parametrize("model", ["minimal", "rbc"])
def test_result_object_and_the_files_of_every_engine(model, tmp_path):
    r = run(model, TINY[model], out_dir=tmp_path)
    assert r.dx_over_d0 == r.summary["dx_over_d0"] == r["dx_over_d0"]
    assert np.array_equal(r.dx, np.asarray(r.summary["dx"])) and r.C1 > 0 and r.d0 > 0
    assert json.loads(r.to_json()) == json.loads((tmp_path / "summary.json").read_text())
    for name in ("summary.json", "trajectory.h5", "xc.png", "checkpoint.npz"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert (tmp_path / "membrane.pvd").exists() == (model == "rbc")
    # the trajectory of the state in memory is the one in the file
    mem, disk = r.trajectory(), type(r).load(tmp_path).trajectory()
    assert set(mem) == set(disk)
    for k in mem:
        assert np.array_equal(mem[k], disk[k]), k


def test_trajectory_is_h5md(tmp_path):
    r = run("ring", TINY["ring"], out_dir=tmp_path)
    with h5py.File(tmp_path / "trajectory.h5") as f:
        name = f["h5md/creator"].attrs["name"]  # a fixed-length string (H5MD 1.1): numpy bytes
        assert list(f["h5md"].attrs["version"]) == [1, 1] and (name.decode() if isinstance(name, bytes) else name) \
            == "softprop"
        pos = f["particles/particle/position"]
        S = pos["time"].shape[0]
        assert pos["value"].shape == (S, 10, 3) and pos["step"].shape == (S,) and S >= 2
        assert pos["value"].attrs["unit"] and pos["time"].attrs["unit"]
        assert f["particles/particle/box"].attrs["dimension"] == 3
        # value is (S, N, 3): the snapshot's beads in rows, as H5MD readers expect
        snaps = r.state.to_arrays()["snap_x"]
        assert np.array_equal(pos["value"][-1], snaps[-1].T)
        c = f["observables/centre"]
        assert c["value"].shape == (c["time"].shape[0], 3)
        assert f["parameters"].attrs["model"] == "ring"
        assert json.loads(f["parameters"].attrs["summary"])["schema_version"] == SCHEMA_VERSION


def test_writers_fire_on_their_triggers():
    from softprop.config import RunConfig
    from softprop.engines.stokes import StokesianEngine
    from softprop.core.loop import run as loop
    from softprop.core.writers import AtEnd, Periodic
    from softprop.core.simulate import build_system, driver_options

    cfg = RunConfig.from_flat("minimal", {"periods": 5, "dt": 1e-3})
    system = build_system(cfg)
    opts = driver_options(cfg)

    class Log:
        def __init__(self, trigger):
            self.trigger, self.periods = trigger, []

        def write(self, state, engine, summary=None):
            self.periods.append(state.period)

    every2, end = Log(Periodic(2)), Log(AtEnd())
    loop(StokesianEngine.from_options(system, opts), system.waveform, 5, opts, writers=[every2, end])
    assert every2.periods == [2, 4] and end.periods == []  # the final writers are execute's


def test_one_loop_for_both_engines_finds_the_same_minima_rule():
    """A steady section has no minimum; a forward-backward period has one at the switch back, in both engines."""
    r = run("minimal", TINY["minimal"])
    T = r["period"]
    assert r["minima_t"] == pytest.approx([T], rel=1e-9)  # the minimum after the first period (the second is beyond)
    # the lattice cell over two periods: one minimum, at the switch back to forward flow at t = T -- just after it,
    # the fluid having inertia (measured: t = 316.6 of T = 300, T1 = 60) -- and none in the steady sections
    lb = run("rbc", dict(TINY["rbc"], periods=2))
    T, T1 = lb["period"], lb["params"]["T1"]
    assert len(lb["minima_t"]) == 1 and T < lb["minima_t"][0] < T + T1, lb["minima_t"]
    # at the bottom of x_c(t): at or below every centre sample of that forward section, by less than 1e-3 d0
    tr = lb.trajectory()
    around = tr["centre"][(tr["time"] > T) & (tr["time"] < T + T1), 0]
    assert around.min() - 1e-3 * lb["d0"] < tr["minima_x"][0] <= around.min()
