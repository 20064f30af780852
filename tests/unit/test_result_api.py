"""The Python API's Result (issue 29, item 5): a short repr, plot(), the trajectory in (S, N, 3) with its times,
load() of a finished folder (also of an older summary), plot_centre on a trajectory; and the summary's units and
provenance blocks (item 2)."""
from __future__ import annotations

import json
from datetime import datetime

import numpy as np
import pytest

from softprop.api import load, run
from softprop.core.result import Result
from softprop.core.summary import KEYS, SCHEMA_VERSION, units_block


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    out = tmp_path_factory.mktemp("ring")
    return run("ring", {"periods": 1, "integrator": "dopri5", "rtol": 1e-6}, out_dir=out), out


def test_repr_is_one_short_line(ring):
    r, out = ring
    text = repr(r)
    assert "\n" not in text and len(text) < 200, text
    assert text.startswith("Result(ring, stokes: 1 period,") and f"{r.dx_over_d0:+.6g}" in text
    assert str(out) in text
    assert len(repr(Result(summary={}))) < 120  # a partial summary does not break it


def test_trajectory_positions_are_beads_in_rows_with_their_times(ring):
    r, out = ring
    tr = r.trajectory()
    S, N = tr["position"].shape[:2]
    assert tr["position"].shape == (S, N, 3) and N == r.state.x.shape[1] == 10
    assert tr["position_time"].shape == (S,) == tr["position_step"].shape and S >= 2
    assert np.array_equal(tr["position"], tr["snapshots"])  # one layout (S, N, 3) for both keys
    # the last snapshot is the final state, beads in rows; its centre is the centre sample at that time
    assert np.array_equal(tr["position"][-1], r.state.x.T)
    i = np.searchsorted(tr["time"], tr["position_time"][-1])
    assert np.allclose(tr["position"][-1].mean(axis=0), tr["centre"][i])
    assert tr["position_step"][-1] == tr["step"][i]
    assert tr["stroboscopic_time"][-1] == pytest.approx(r["period"])
    # the same arrays from the folder (H5MD) as from the run in memory
    disk = load(out).trajectory()
    assert set(disk) == set(tr)
    for k in tr:
        assert np.array_equal(tr[k], disk[k]), k


def test_plot_returns_a_figure_and_writes_the_file(ring, tmp_path):
    from matplotlib.figure import Figure

    r, out = ring
    fig = r.plot()
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    p = tmp_path / "xc.png"
    assert isinstance(load(out).plot(p), Figure) and p.stat().st_size > 1000


def test_plot_centre_takes_a_trajectory(ring, tmp_path):
    """The reported case: ``plot_centre(r.trajectory(), r.summary, path)`` raised KeyError: 'sample_t'."""
    from softprop.io.plots import plot_centre

    r, _ = ring
    plot_centre(r.trajectory(), r.summary, tmp_path / "a.png")
    plot_centre(r.state.to_arrays(), r.summary, tmp_path / "b.png")  # the run state's arrays, as the writer
    assert (tmp_path / "a.png").stat().st_size > 1000 and (tmp_path / "b.png").stat().st_size > 1000
    with pytest.raises(KeyError, match="arrays of a run"):
        plot_centre({"x": []}, r.summary, tmp_path / "c.png")


def test_load_refuses_a_folder_without_a_finished_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="no finished run"):
        Result.load(tmp_path)


def test_load_reads_a_summary_of_the_previous_schema(ring, tmp_path):
    r, out = ring
    old = {k: v for k, v in r.summary.items() if k not in ("units", "provenance", "engine_info")}
    old["schema_version"] = 2
    (tmp_path / "summary.json").write_text(json.dumps(old))
    o = Result.load(tmp_path)
    # the unit system and the keys' units are rebuilt; the SI scale (schema 3's scale/si) was not in schema 2, nor
    # the engine's own block (schema 4)
    base = {k: v for k, v in r.summary["units"].items() if k not in ("scale", "si")}
    base["keys"] = {**base["keys"], "engine_info": {}}
    assert o.dx_over_d0 == r.dx_over_d0 and o.units == base and "Result(ring" in repr(o)


def test_summary_has_units_and_provenance(ring):
    r, out = ring
    s = json.loads((out / "summary.json").read_text())
    assert tuple(s) == KEYS and s["schema_version"] == SCHEMA_VERSION == 4
    u = s["units"]
    assert u["system"] == "softprop-simulation" and set(u["symbols"]) == {"L", "T", "ETA"}
    assert set(u["keys"]) == set(KEYS)
    assert u["keys"]["d0"] == "L" and u["keys"]["period"] == "T" and u["keys"]["C1"] == "1"
    assert u["keys"]["wall_s"] == "s" and u["keys"]["model"] is None
    assert set(u["keys"]["fast_forward"]) == set(s["fast_forward"])
    assert {k: v for k, v in u.items() if k not in ("scale", "si")} == units_block(s) and u == r.units
    assert u["scale"]["source"] == "default" and u["si"]["d0"] == [pytest.approx(s["d0"] * 1e-6), "m"]
    p = s["provenance"]
    from softprop import __version__

    assert p["softprop_version"] == __version__
    assert datetime.fromisoformat(p["created"]).tzinfo is not None
    assert p["command"] is None  # not a softprop process (pytest)


def test_summary_units_of_a_walled_run_are_lattice_units():
    s = {"lattice": {"groups": {}, "mach": 0.01, "t_R_steps": 100.0, "nodes": 10, "node_updates": 100}}
    u = units_block(s)
    assert u["system"] == "softprop-lattice" and u["keys"]["d0"] == "dx" and u["keys"]["t_R"] == "dt"
    assert set(s["lattice"]) <= set(u["keys"]["lattice"])


def test_command_line_of_the_softprop_command(ring, tmp_path):
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "softprop", "run", "minimal", "--set", "periods=1", "--json"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["provenance"]["command"] == ["softprop", "run", "minimal", "--set", "periods=1", "--json"]
