"""The capsule on the walled engines (``softprop run capsule --set engine=lbm|slit``, issue 26 item 2): the model's
groups carried exactly onto the lattice, keys of another engine refused naming it, and the symmetries of the
walled run (reversing the flow reverses the motion), and the two walled engines against each other. The A = 1
control is not here: at the default lattice the capsule's volume drifts past the 5% guard in period 2
(docs/lbm.md, "The capsule on the walled engines")."""
import json
import math

import pytest
from typer.testing import CliRunner

from softprop import cli
from softprop.analysis.observables import capillary_number, membrane_relaxation_time
from softprop.api import resolve, run
from softprop.config import RbcLbmConfig, RunConfig, walled_keys
from softprop.errors import ParameterError
from softprop.config.lattice import groups_of

# a short capsule period (T1 a tenth of the paper's: T1/t_R = 3.8) on the slit engine: a few seconds
SHORT = {"engine": "slit", "T1": 125.0, "periods": 1, "samples_per_period": 100}


@pytest.mark.parametrize("engine", ["lbm", "slit"])
@pytest.mark.parametrize("given", [{}, {"u1": 0.75, "w": 15.0, "kS": 0.1}, {"r0": 4.0, "tau": 1.0, "Re": 0.25}])
def test_the_lattice_carries_the_models_groups(engine, given):
    """chi, C1, T1/t_R (to whole lattice steps), kB / (kS r0^2) and kV r0 / kS are the Stokesian model's."""
    # on a walled engine r0 (a number) is the lattice's resolution in dx, not the capsule's radius
    model = {k: v for k, v in given.items() if k in RunConfig.valid_keys("capsule") and k not in walled_keys()}
    rc = RunConfig.from_flat("capsule", model, check_steps=False)
    cfg = resolve("capsule", {"engine": engine, **given})
    assert isinstance(cfg, RbcLbmConfig) and cfg.particle == "capsule" and cfg.engine == engine
    p = rc.particle.make_particle()
    r0, w = p.r0, rc.flow.w
    t_R = membrane_relaxation_time(rc.fluid.eta, r0, rc.particle.kS)
    g = groups_of(cfg)
    assert g["chi"] == pytest.approx(r0 / w, rel=1.0 / cfg.ny)  # ny is whole nodes
    # C1 of the lattice run from its own ny: the same to the rounding of ny
    assert g["C1"] == pytest.approx(capillary_number(rc.flow.u1, r0, t_R, w), rel=2.5 / cfg.ny)
    assert g["T1_over_tR"] == pytest.approx(rc.flow.T1 / t_R, rel=1e-3)
    assert g["kB_over_kS_r0sq"] == pytest.approx(rc.particle.kB / (rc.particle.kS * r0**2), rel=1e-12)
    assert cfg.kV * cfg.r0 / cfg.kS == pytest.approx(rc.particle.kV * r0 / rc.particle.kS, rel=1e-12)
    assert g["Re"] == pytest.approx(given.get("Re", 0.5), rel=1e-12)
    assert cfg.r0 == given.get("r0", 3.0) and cfg.A == rc.flow.A
    built = cfg.make_particle()
    assert built.name == "capsule" and built.r0 == pytest.approx(cfg.r0, rel=1e-12)
    assert "kalpha" not in cfg.as_dict() and cfg.as_dict()["particle"] == "capsule"


@pytest.mark.parametrize("values,key,words", [
    ({"tau": 1.0}, "tau", "walled engines"),                    # a lattice key without a walled engine
    ({"engine": "lbm", "dt": 0.1}, "dt", "engine=stokes"),       # the Stokesian step on the lattice
    ({"engine": "slit", "mobility": "oseen"}, "mobility", "engine=stokes"),
    ({"engine": "lbm", "integrator": "rk4"}, "integrator", "engine=slit"),
    ({"engine": "slit", "streaming": "pull"}, "streaming", "engine=lbm"),
    ({"engine": "slit", "waveform": "smoothed", "tau_s": 10.0}, "waveform", "rectangular, piecewise"),
    ({"engine": "lbm", "u2": -0.5}, "u2", "zero-mean"),
    ({"engine": "lbm", "Re": 50.0}, "Re", "(0, 5]"),
    ({"engine": "lbm", "w": 5.0}, "w", "fit the channel"),
    ({"engine": "gpu"}, "engine", "stokes, lbm, slit"),
])
def test_a_key_of_another_engine_is_refused_naming_it(values, key, words):
    with pytest.raises(ParameterError) as e:
        resolve("capsule", values)
    assert e.value.name == key and words in str(e.value), str(e.value)


def test_engine_stokes_is_the_stokesian_capsule():
    assert resolve("capsule", {"engine": "stokes"}) == resolve("capsule", {})


def test_the_rbc_config_refuses_the_capsule_particle():
    with pytest.raises(ParameterError, match="particle"):
        resolve("rbc", {"particle": "capsule"})


def test_the_rbc_parameters_and_hash_are_unchanged():
    """The RBC's parameters leave particle out (its checkpoints and cache keys are those of before)."""
    assert "particle" not in resolve("rbc", {"preset": "quick"}).as_dict()


def test_reversing_the_flow_reverses_the_motion():
    """On the slit engine u1 -> -u1 mirrors the run (the icosphere is symmetric under x -> -x): the step changes
    sign to round-off."""
    fwd = run("capsule", SHORT).summary
    back = run("capsule", {**SHORT, "u1": -1.5}).summary
    assert fwd["model"] == "capsule" and fwd["engine"] == "slit"
    step = fwd["dx"][0]
    assert abs(step) > 0.01 * fwd["d0"]  # the first period of a soft capsule (C1 = 1.65) does move it
    assert back["dx"][0] == pytest.approx(-step, rel=1e-9)


@pytest.mark.slow
def test_the_two_walled_engines_agree_on_the_capsule():
    """The lattice and the slit engine on the same grid, kernel and groups (Re 0.5 against 0): the default
    capsule's first period within 10% (measured 4.24 and 3.98 d0, docs/lbm.md 'the walled capsule')."""
    lbm = run("capsule", {"engine": "lbm", "periods": 1, "samples_per_period": 100}).summary
    slit = run("capsule", {"engine": "slit", "periods": 1, "samples_per_period": 100}).summary
    assert lbm["engine"] == "lbm" and slit["engine"] == "slit" and lbm["d0"] == slit["d0"]
    assert slit["dx"][0] == pytest.approx(lbm["dx"][0], rel=0.10)
    assert slit["v_over_u"][0] == pytest.approx(lbm["v_over_u"][0], rel=0.02)


def test_the_cli_runs_the_walled_capsule_and_reports_its_engine(tmp_path):
    r = CliRunner().invoke(cli.app, ["run", "capsule", *sum((["--set", f"{k}={v}"] for k, v in SHORT.items()), []),
                                     "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["model"] == "capsule" and s["engine"] == "slit" and s["params"]["particle"] == "capsule"
    assert math.isfinite(s["dx"][0]) and s["units"]["symbols"]["dx"]


def test_a_walled_capsule_config_file(tmp_path):
    """A TOML with engine at the top and the lattice in [walled]."""
    f = tmp_path / "c.toml"
    f.write_text('model = "capsule"\nengine = "slit"\n[flow]\nT1 = 125.0\n[walled]\nr0 = 3.5\nkernel = "roma3"\n')
    from softprop.config import load_toml

    cfg = resolve("capsule", load_toml(f, "capsule"))
    assert cfg.r0 == 3.5 and cfg.kernel == "roma3" and cfg.engine == "slit"
