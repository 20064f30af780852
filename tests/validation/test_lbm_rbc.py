"""A red blood cell in the lattice-Boltzmann channel: smoke physics (volume, direction), JSON contract,
stability stops, bad input."""
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.errors import ParameterError, SimulationError
from softprop.config import resolve_rbc_lbm as resolve
from softprop.core.walled import simulate_rbc

TINY = dict(preset="quick", Sx=24, ny=16, Sz=24, r0=3.0, subdivisions=1, T1=300, periods=1, A=2.0, u1=4e-3)


def test_rbc_follows_the_flow_and_conserves_volume():
    s = simulate_rbc(resolve(TINY))
    assert abs(s["volume_change"]) < 1e-3
    assert s["steps"] == 900
    # the cell is entrained: it moves forward in the forward section and back in the backward one
    assert 0 < s["v_over_u"][0] < 1.2 and 0 < s["v_over_u"][1] < 1.2
    for key in ("dx_over_d0", "C1", "chi", "dx", "steps", "wall_s", "params", "model"):
        assert key in s
    assert s["chi"] == pytest.approx(6.0 / 16.0)


def test_rbc_cli_json_and_checkpoint(tmp_path):
    args = ["run", "rbc", "--json", "--out", str(tmp_path)] + sum((["--set", f"{k}={v}"] for k, v in TINY.items()), [])
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["model"] == "rbc" and len(d["dx"]) == 1
    assert (tmp_path / "checkpoint.npz").exists() and (tmp_path / "trajectory.h5").exists()


def test_runaway_membrane_stops_with_last_good_state(tmp_path):
    # a lattice velocity beyond Mach 0.1 is refused at input (test_bad_rbc_input); a membrane far too stiff for
    # the explicit coupling still runs away at run time, and the run stops with its last good state
    cfg = resolve(dict(TINY, kS=50.0, kalpha=50.0, kV=50.0))
    with pytest.raises(SimulationError, match="membrane node moved|Mach") as ei:
        simulate_rbc(cfg, out_dir=tmp_path)
    assert ei.value.state_path is not None
    with np.load(ei.value.state_path) as d:
        assert np.isfinite(d["x"]).all()


@pytest.mark.parametrize("kv,name", [({"tau": 0.5}, "tau"), ({"r0": 9.0, "ny": 16}, "r0"), ({"preset": "x"}, "preset"),
                                     ({"zz": 1}, "zz"), ({"kernel": "gauss"}, "kernel"), ({"A": 2.5, "T1": 3}, "A"),
                                     ({"u1": 0.3}, "u1"), ({"u1": -0.06}, "u1"), ({"y0": 5.0}, "y0"),
                                     ({"y0": -5.0}, "y0"), ({"tilt": 91.0}, "tilt"), ({"tilt": "x"}, "tilt")])
def test_bad_rbc_input(kv, name):
    with pytest.raises(ParameterError, match=f"^{name}:"):
        resolve({**TINY, **kv})


def test_offset_and_tilted_start_places_a_stress_free_cell():
    from softprop.engines.lbm import make

    cfg = resolve(dict(TINY, y0=1.5, tilt=30.0))
    eng = make(cfg)
    x = eng.initial_positions()
    ref = eng.particle.instance((0.0, 0.0, 0.0))
    # the centre is offset along the wall normal, the shape turned by 30 degrees about z
    assert np.allclose(x.mean(axis=1), (0.5 * cfg.Sx, 1.5, 0.5 * cfg.Sz), atol=1e-12)
    a = np.radians(30.0)
    d = x - x.mean(axis=1, keepdims=True)
    assert np.allclose(d, np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]) @ ref,
                       atol=1e-12)  # the reference is centred at the origin
    # the disk's axis (the reference's thin direction, x) now points at 30 degrees towards y
    w, v = np.linalg.eigh(d @ d.T)
    axis = v[:, np.argmin(w)]
    assert abs(abs(axis @ (np.cos(a), np.sin(a), 0.0)) - 1) < 1e-9
    # the energies are invariant under the turn: the start has the same (bending-only) forces, turned
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    f0 = eng.particle.forces(np.ascontiguousarray(ref))
    assert np.allclose(eng.particle.forces(np.ascontiguousarray(x)), R @ f0, atol=1e-12 * np.abs(f0).max())
    assert eng.particle.energy(x) == pytest.approx(eng.particle.energy(ref), rel=1e-12)
    # the default start is the mirror-symmetric one on the mid-plane
    eng0 = make(resolve(TINY))
    assert np.allclose(eng0.initial_positions().mean(axis=1), (0.5 * cfg.Sx, 0.0, 0.5 * cfg.Sz), atol=1e-12)


def test_gpu_backend_refused_without_gpu():
    with pytest.raises(ParameterError, match="^backend:"):
        simulate_rbc(resolve(dict(TINY, backend="gpu")))


def test_fig1_experiment_tiny(tmp_path):
    from softprop.apps.experiments import fig1

    # engine = "lbm": the walled figures run the slit engine unless told (decision 41)
    r = fig1.run({**{k: v for k, v in TINY.items() if k != "preset"}, "engine": "lbm", "periods": 2,
                  "snapshot_every": 5})
    assert len(r["minima_t_over_T"]) >= 1
    assert len(r["shape_forward"]) == 3
    paths = fig1.plot(r, tmp_path)
    assert all(p.exists() for p in paths)


def test_fig5_experiment_tiny_with_cache(tmp_path):
    from softprop.apps.experiments import fig5

    # two periods: the last-period step and the mean over the periods are different numbers
    params = {**{k: v for k, v in TINY.items() if k not in ("preset", "u1", "A")}, "engine": "lbm", "periods": 2,
              "C1": [0.1], "cache_dir": tmp_path}
    r = fig5.run(dict(params))
    assert set(r["series"]) == {"0.38", "0.5"}
    chis = [r["series"][k][0]["chi"] for k in ("0.38", "0.5")]
    assert chis[1] == pytest.approx(0.5, abs=0.03) and chis[0] < chis[1]
    assert r["series"]["0.38"][0]["C1"] == pytest.approx(0.1, rel=1e-9)
    assert len(list(tmp_path.glob("*.json"))) == 2
    again = fig5.run(dict(params))  # from the cache: identical
    assert again["series"] == r["series"]
    # both step definitions, each as Delta x/d0 and as the fraction of the forward stroke u1 T1, the stroke from
    # this test's inputs: T1 = 300 steps, and u1 from C1 = 2 r0 t_R u1 / w^2 = 0.1 in each channel (2w = 16 at
    # chi = 0.38, 2 r0 / 0.5 = 12 at chi = 0.5): at fixed C1 the narrower channel has the shorter stroke
    strokes = {}
    for label, ny in (("0.38", TINY["ny"]), ("0.5", 12)):
        p = r["series"][label][0]
        assert len(p["dx"]) == 2 and p["dx"][0] != p["dx"][1]
        u1 = 0.1 * (ny / 2) ** 2 / (2 * TINY["r0"] * p["t_R"])
        strokes[label] = stroke = u1 * TINY["T1"]
        assert p["u1"] == pytest.approx(u1, rel=1e-12)
        assert p["q"] == pytest.approx(p["dx"][-1] / stroke, rel=1e-12)
        assert p["q_mean"] == pytest.approx((p["dx"][0] + p["dx"][1]) / 2 / stroke, rel=1e-12)
        assert p["dx_over_d0"] == pytest.approx(p["dx"][-1] / p["d0"], rel=1e-12)
        assert p["dx_over_d0_mean"] == pytest.approx((p["dx"][0] + p["dx"][1]) / 2 / p["d0"], rel=1e-12)
    assert strokes["0.5"] == pytest.approx(strokes["0.38"] * (12 / 16) ** 2, rel=1e-12)
    (chi_check,) = fig5.checks(r)  # one C1 value: only the chi claim is judged
    assert all(name in chi_check["observed"] for _, name in fig5.MEASURES)
    fig5.plot(r, tmp_path)


def test_suspension_forces_and_figS1_tiny(tmp_path):
    from softprop.apps.experiments import figS1
    from softprop.models.particles.rbc import red_blood_cell
    from softprop.models.particles.suspension import Suspension

    a, b = red_blood_cell(r0=3.0, subdivisions=1), red_blood_cell(r0=3.0, kS=2e-3, subdivisions=1)
    s = Suspension([a, b], [(0, 0, 0), (10, 0, 0)])
    x = s.instance()
    rng = np.random.default_rng(0)
    y = np.ascontiguousarray(x + 0.05 * rng.normal(size=x.shape))
    F = s.forces(y)
    assert np.allclose(F[:, s.slices[0]], a.forces(np.ascontiguousarray(y[:, s.slices[0]])))
    assert np.allclose(F[:, s.slices[1]], b.forces(np.ascontiguousarray(y[:, s.slices[1]])))
    assert np.allclose(s.centres(x)[:, 0], [0, 10])
    r = figS1.run({"Sx": 48, "ny": 16, "Sz": 16, "r0": 3.0, "subdivisions": 1, "T1": 200, "periods": 1, "u1": 4e-3})
    assert np.asarray(r["x_over_d0"]).shape[1] == 4
    assert all(v > 0 for v in r["maxima_over_d0"][0])  # every cell is carried forward in the forward section
    # the per-period progress the claim is judged on adds up to the net displacement; one T1, two regimes
    assert np.allclose(np.sum(r["progress_over_d0"], axis=0), r["net_over_d0"], rtol=1e-12, atol=1e-15)
    assert r["T1_over_tR"][1] == pytest.approx(2 * r["T1_over_tR"][0]) == pytest.approx(r["T1_over_tR"][3])
    # the verdict is the claim on the last period's progress of the soft (1, 3) and stiff (2, 4) cells ...
    last = r["progress_over_d0"][-1]
    assert figS1.checks(r)[0]["agrees"] is (min(last[0], last[2]) > max(last[1], last[3]))
    # ... decided both ways on known data: soft ahead of stiff agrees, one stiff cell ahead of a soft one does not
    assert figS1.checks(dict(r, progress_over_d0=[[0.3, 0.1, 0.2, -0.1]]))[0]["agrees"] is True
    assert figS1.checks(dict(r, progress_over_d0=[[0.3, 0.25, 0.2, -0.1]]))[0]["agrees"] is False
    assert figS1.checks(dict(r, progress_over_d0=[[0.3, 0.1, 0.2, -0.1], [0.1, 0.3, 0.2, -0.1]]))[0]["agrees"] is False
    figS1.plot(r, tmp_path)


def test_capsule_lbm_against_stokesian_tiny():
    """The package's two methods on the same capsule in steady Poiseuille flow (42 nodes, chi = 0.33, 24^3 box):
    measured v/u~ 0.944 (LBM, walls) vs 0.960 (Stokesian, unbounded), Delta y/d0 1.028 vs 0.960."""
    from softprop.apps.experiments.validation import capsule_lbm_vs_stokes

    r = capsule_lbm_vs_stokes(C=0.5, ny=24, Sx=24, Sz=24, t_R_steps=400, relax=6, subdivisions=1, r0=4.0)
    assert r["lbm"]["v_over_u"] == pytest.approx(r["stokes"]["v_over_u"], rel=0.03)
    assert r["lbm"]["v_over_u"] < r["stokes"]["v_over_u"]  # the walls slow the capsule down
    assert r["lbm"]["dy_over_d0"] == pytest.approx(r["stokes"]["dy_over_d0"], rel=0.1)
    assert abs(r["volume_change_lbm"]) < 0.01


@pytest.mark.slow
def test_capsule_lbm_against_stokesian_wide_channel():
    """642 nodes, chi = 0.22, 64 x 60 x 64, 8 t_R: measured v/u~ 0.9535 (LBM) vs 0.9833 (Stokesian), -3.0%, the
    walls slowing the capsule; Delta y/d0 1.032 vs 0.987, +4.5%."""
    from softprop.apps.experiments.validation import capsule_lbm_vs_stokes

    r = capsule_lbm_vs_stokes(C=0.5)
    assert r["lbm"]["v_over_u"] == pytest.approx(r["stokes"]["v_over_u"], rel=0.05)
    assert r["lbm"]["v_over_u"] < r["stokes"]["v_over_u"]
    assert r["lbm"]["dy_over_d0"] == pytest.approx(r["stokes"]["dy_over_d0"], rel=0.06)


def test_periodic_fluid_start_removes_the_start_up_shift():
    """A stiff cell (20x the moduli) hardly deforms, so it should not progress; started in a fluid at rest it is
    shifted forward by the fluid's start-up (~(5/12)|u2| w^2/nu = 0.015 d0 here) in the first period, started in
    the periodic flow it is not."""
    from softprop.api import run

    base = {"preset": "quick", "Sx": 24, "ny": 12, "Sz": 24, "r0": 3.0, "subdivisions": 1, "T1": 300, "periods": 1,
            "u1": 4e-3, "kS": 20 * 6.51879e-4, "kalpha": 20 * 6.51879e-2}
    first = {s: run("rbc", dict(base, start=s))["dx"][0] / (2 * 3.0) for s in ("rest", "periodic")}
    assert first["rest"] > 0.005 and abs(first["periodic"]) < 0.15 * first["rest"], first


def test_two_level_piecewise_lattice_run_is_the_rectangular_pulse_and_four_levels_run():
    """The walled run takes piecewise waveforms: (1, -1/A) for (1, A) is the rectangular pulse step for step;
    a four-level waveform runs its four sections per period (starting in the periodic flow of its sections)."""
    rect = simulate_rbc(resolve(TINY))
    pw = simulate_rbc(resolve({**{k: v for k, v in TINY.items() if k != "A"}, "waveform": "piecewise",
                               "levels": "1,-0.5", "durations": "1,2"}))
    assert pw["dx"] == rect["dx"] and pw["steps"] == rect["steps"]
    four = simulate_rbc(resolve({**{k: v for k, v in TINY.items() if k != "A"}, "waveform": "piecewise",
                                 "levels": "1,-0.5,0.5,-0.25", "durations": "1,2,1,2", "start": "periodic"}))
    assert four["steps"] == 6 * 300 and len(four["v_over_u"]) == 4
    with pytest.raises(ParameterError, match="^durations"):
        resolve({**{k: v for k, v in TINY.items() if k != "A"}, "waveform": "piecewise", "levels": "1,-0.7",
                 "durations": "1,1.4285714285714286"})
    with pytest.raises(ParameterError, match="^levels"):
        resolve({**{k: v for k, v in TINY.items() if k != "A"}, "waveform": "piecewise", "levels": "30,-10",
                 "durations": "1,3"})


def test_capsule_is_the_same_at_fixed_groups_for_trt_tau_1_and_2():
    """At fixed C, chi, Re and t_R in viscous units a TRT channel at tau = 2 (3x fewer steps) gives the capsule of
    tau = 1: measured (162 nodes, 32^3) v/u~ 0.95116 vs 0.95103, Delta y/d0 1.0481 vs 1.0505 (benchmarks/
    tau_table.py --capsule); here the 42-node capsule in 24^3."""
    from softprop.apps.experiments.validation import capsule_lbm_vs_stokes

    out = {}
    for tau, t_R in ((1.0, 1200.0), (2.0, 400.0)):
        out[tau] = capsule_lbm_vs_stokes(C=0.5, ny=24, Sx=24, Sz=24, t_R_steps=t_R, relax=5, subdivisions=1, r0=4.0,
                                         tau=tau, collision="trt")
    assert out[2.0]["u"] == pytest.approx(3 * out[1.0]["u"])  # same Re: u scales with nu
    assert out[2.0]["lbm"]["v_over_u"] == pytest.approx(out[1.0]["lbm"]["v_over_u"], abs=1e-3)
    assert out[2.0]["lbm"]["dy_over_d0"] == pytest.approx(out[1.0]["lbm"]["dy_over_d0"], rel=0.01)
    # and the Stokesian reference (unbounded, same t_R) is the same run in both
    assert out[2.0]["stokes"]["v_over_u"] == pytest.approx(out[1.0]["stokes"]["v_over_u"], rel=1e-6)
