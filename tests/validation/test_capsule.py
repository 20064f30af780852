"""Capsule in the oscillating flow (Stokesian, RPY): sign, fast-forward, ParaView output, faults."""
import numpy as np
import pytest

from softprop.config import RunConfig
from softprop.errors import SimulationError
from softprop.core.simulate import simulate

from softprop.models.particles.capsule import edge_for_radius

# the paper's capsule moduli and flow on the 162-node mesh (subdivisions = 2) with edge 1, a capsule of r0 = 3.3
# (half the paper's 6.63, which the default capsule keeps on every mesh: C1 = 0.41), to keep the default suite fast
QUICK = dict(subdivisions=2, r0=1.0 / edge_for_radius(1.0, 2), integrator="dopri5", rtol=1e-6, periods=1)


def test_capsule_moves_backwards():
    s = simulate(RunConfig.from_flat("capsule", dict(QUICK, fast_forward=1e-4)))
    assert s["dx_over_d0"] < 0  # the paper's sign for capsules
    # the capsule widens in the faster forward section (bullet shape): dy1 > dy2, and lags more
    assert s["dy"][0] > s["dy"][1]
    assert s["v_over_u"][0] < s["v_over_u"][1] < 1


def test_capsule_fast_forward_agrees_with_unskipped_period():
    full = simulate(RunConfig.from_flat("capsule", QUICK))
    ff = simulate(RunConfig.from_flat("capsule", dict(QUICK, fast_forward=1e-4)))
    assert ff["dx"][0] == pytest.approx(full["dx"][0], rel=0.01)
    assert ff["fast_forward"]["skipped_time_fraction"] > 0.5


def test_capsule_outputs_for_paraview(tmp_path):
    import meshio

    simulate(RunConfig.from_flat("capsule", dict(QUICK, subdivisions=1, fast_forward=1e-4)), out_dir=tmp_path)
    m = meshio.read(tmp_path / "final.vtu")
    assert m.points.shape == (42, 3)
    assert m.point_data["force"].shape == (42, 3)
    assert m.cell_data["strain_energy_density"][0].shape == (80,)
    import xml.etree.ElementTree as ET

    from softprop.io.hdf5 import read_trajectory

    sets = ET.parse(tmp_path / "membrane.pvd").getroot().findall("./Collection/DataSet")
    traj = read_trajectory(tmp_path / "trajectory.h5")
    assert len(sets) == traj["snapshots"].shape[0] >= 2
    times = [float(d.get("timestep")) for d in sets]
    assert times == sorted(times) and times[-1] == pytest.approx(traj["snapshot_time"][-1])
    # every snapshot carries its own geometry (a moving, deforming membrane), not the first one's
    last = meshio.read(tmp_path / sets[-1].get("file"))
    assert np.allclose(last.points, traj["position"][-1])
    assert not np.allclose(last.points, meshio.read(tmp_path / sets[0].get("file")).points)
    assert last.point_data["displacement"].shape == (42, 3) and "strain_energy_density" in last.cell_data


def test_capsule_blowup_names_step_and_cause(tmp_path):
    # an enormous explicit step inverts faces / explodes; the run stops with the last good state
    cfg = RunConfig.from_flat("capsule", dict(subdivisions=1, dt=200.0, u1=50.0, periods=1, T1=2000.0))
    with pytest.raises(SimulationError) as ei:
        simulate(cfg, out_dir=tmp_path)
    msg = str(ei.value)
    assert "step" in msg and "last good state written" in msg
    with np.load(ei.value.state_path) as d:
        assert np.isfinite(d["x"]).all()
