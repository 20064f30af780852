"""``softprop orbit``: the relative periodic orbit by Newton-Krylov shooting on the period map (issue 40).

Physics: the orbit's step is the long plain run's settled step; A = 1 (the symmetric waveform) steps zero; the
multipliers of a settling capsule lie inside the unit circle. Machinery: a search stopped by its budget of period
maps resumes to the same iterate (the stored maps are replayed by key); the orbit state continues as a plain run;
bad keys are refused in one line.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from softprop.api import run as run_api
from softprop.cli import JSON_SCHEMA_VERSIONS, app
from softprop.apps.orbit import SCHEMA_VERSION, find_orbit

runner = CliRunner()

#: a quicker scheme of the minimal model for the tests of the machinery (rk4 at 10x the default Euler step)
FAST = {"integrator": "rk4", "dt": 2e-4}


def cli(*args):
    return runner.invoke(app, list(args), prog_name="softprop")


def test_minimal_orbit_is_the_settled_step_of_a_long_run():
    plain = run_api("minimal", {"periods": 4}).summary["dx_over_d0"]  # settled after 2 (docs/orbit.md)
    o = find_orbit("minimal", {"start_periods": 1, "multipliers": 0})
    assert o["converged"] and o["residual_over_d0"] <= 1e-9
    assert o["period_maps"] <= 3
    assert abs(o["dx_over_d0"] - plain) <= 1e-6 * abs(plain)
    # from the undeformed start (no plain period): Newton leaves the start transient, still in a few maps
    o0 = find_orbit("minimal", {"start_periods": 0, "multipliers": 0})
    assert o0["converged"] and o0["newton_steps"] >= 1 and o0["period_maps"] <= 6
    assert abs(o0["dx_over_d0"] - plain) <= 1e-6 * abs(plain)
    assert o0["dz_over_d0"] == 0.0


def test_ring_orbit_is_the_settled_step_of_a_long_run():
    keys = {"integrator": "rk4", "dt": 1e-3}
    plain = run_api("ring", {**keys, "periods": 4}).summary["dx_over_d0"]
    o = find_orbit("ring", {**keys, "start_periods": 1, "multipliers": 0})
    assert o["converged"] and o["period_maps"] <= 3
    assert abs(o["dx_over_d0"] - plain) <= 1e-6 * abs(plain)


@pytest.mark.parametrize("model, keys", [("minimal", {}), ("minimal", {"integrator": "rk4", "dt": 2e-4}),
                                         ("ring", {"integrator": "rk4", "dt": 1e-3})])
def test_symmetric_waveform_steps_zero(model, keys):
    """A = 1: the backward section mirrors the forward one, so the orbit's step is zero -- to the residual and
    the floating-point floor of the cancelling strokes (u1 T1 forward, as far back: 0.6 d0 for minimal, 75 d0 for
    the ring), steps x machine epsilon x stroke."""
    o = find_orbit(model, {"A": 1.0, "start_periods": 1, "multipliers": 0, **keys})
    assert o["converged"]
    p = o["params"]
    stroke = p["u1"] * p["T1"] / o["d0"]
    floor = (o["period"] / p["dt"]) * np.finfo(float).eps * stroke
    assert abs(o["dx_over_d0"]) <= 10 * o["residual_over_d0"] + floor, (o["dx_over_d0"], floor)


def test_minimal_multipliers_project_out_the_translations():
    o = find_orbit("minimal", {**FAST, "start_periods": 1, "multipliers": 6})
    m = o["multipliers"]
    assert len(m) == 6 and o["multiplier_maps"] == 9 + 2  # the dense Jacobian (3N = 9) and the two translations
    # the translations are exact symmetries of the unbounded flow: DP e_x = e_x, DP e_z = e_z
    assert [n["axis"] for n in o["neutral"]] == ["x", "z"] and all(n["deviation"] < 1e-6 for n in o["neutral"])
    # beside them the rotation about the flow axis is neutral at linear order (u depends on y alone, which the
    # rotation changes only at second order): a multiplier on the unit circle, counted as marginal; the others
    # (the in-plane tilt 0.93, the shape modes) are inside: the orbit of the paper's point is stable
    assert abs(m[0]["abs"] - 1.0) < 1e-6 and o["marginal"] == 1 and o["stable"] is True
    assert all(q["abs"] < 0.95 for q in m[1:])


def test_minimal_orbit_at_short_period_is_unstable_to_tilt():
    """At T1 = 2 t_R the symmetric orbit loses the in-plane tilt: a multiplier 1.0137 (any difference step), which
    a plain run from the symmetric start never excites -- it settles to the symmetric orbit at 0.667 per period."""
    o = find_orbit("minimal", {"T1": 0.0628, "start_periods": 1, "multipliers": 4, "orbit_tol": 1e-11})
    assert o["converged"] and o["newton_steps"] <= 5
    m = o["multipliers"]
    assert abs(m[0]["abs"] - 1.0137) < 1e-3 and m[0]["imag"] == 0.0 and o["stable"] is False


def test_killed_search_resumes_to_the_same_iterate(tmp_path):
    # the line-search Newton's budget arithmetic (the hookstep's: tests/unit/test_orbit_hookstep.py)
    keys = {**FAST, "start_periods": 0, "multipliers": 0, "solver": "newton"}
    whole = find_orbit("minimal", keys, out=tmp_path / "whole")
    part = tmp_path / "part"
    # stopped after one period map beyond the start (the residual), then after four (a Newton step cut to the
    # one product the budget leaves, GMRES's check of its true residual, the step's residual)
    first = find_orbit("minimal", {**keys, "max_maps": 1}, out=part)
    assert not first["converged"] and first["period_maps"] == 1 and first["maps_computed"] == 1
    second = find_orbit("minimal", {**keys, "max_maps": 4}, out=part)
    assert second["period_maps"] == 4 and second["maps_replayed"] == 1 and second["maps_computed"] == 3
    assert second["residual_history"][0] == whole["residual_history"][0]
    # the full search replays the residual and the first product (the Arnoldi vectors do not depend on the cap)
    done = find_orbit("minimal", keys, out=part)
    assert done["maps_replayed"] >= 2 and done["maps_replayed"] + done["maps_computed"] == whole["period_maps"]
    assert done["converged"] and done["dx"] == whole["dx"] and done["residual_history"] == whole["residual_history"]
    # a rerun of the finished search computes nothing
    again = find_orbit("minimal", keys, out=part)
    assert again["maps_computed"] == 0 and again["dx"] == whole["dx"]


def test_orbit_state_continues_as_a_plain_run(tmp_path):
    o = find_orbit("minimal", {**FAST, "start_periods": 1, "multipliers": 0, "periods": 2}, out=tmp_path)
    assert o["continue"].endswith("checkpoint.npz")
    s = run_api("minimal", {**FAST, "periods": 2}, out_dir=tmp_path).summary
    # every period of the continued run is the orbit's step (it starts on the orbit)
    assert np.allclose(np.array(s["dx"]) / s["d0"], o["dx_over_d0"], rtol=1e-9, atol=0)
    assert json.loads((tmp_path / "orbit.json").read_text())["dx"] == o["dx"]
    # the run's progress (period 2) is not replaced by a later search in the folder
    again = find_orbit("minimal", {**FAST, "start_periods": 1, "multipliers": 0, "periods": 2}, out=tmp_path)
    assert "not replaced" in again["continue"]


def test_cli_json_and_progress_lines(tmp_path):
    r = cli("orbit", "minimal", "--set", "start_periods=1", "--set", "multipliers=0", "--set", "integrator=rk4",
            "--set", "dt=2e-4", "--json")
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert obj["schema_version"] == SCHEMA_VERSION == JSON_SCHEMA_VERSIONS["orbit"]
    assert obj["units"]["keys"]["dx"] == "L" and obj["units"]["keys"]["dx_over_d0"] == "1"
    assert obj["converged"] and obj["period_maps"] == 1
    assert "orbit: period map 1 (start 1/1)" in r.stderr and "orbit: period map 2 (newton 0: residual)" in r.stderr


@pytest.mark.parametrize("args, names", [
    (["--set", "orbit_tol=-1"], "orbit_tol"),
    (["--set", "max_maps=many"], "max_maps"),
    (["--set", "solver=broyden"], "solver"),
    (["--set", "nonsense=1"], "nonsense"),
    (["--set", "integrator=dopri5"], "integrator"),
])
def test_bad_keys_are_refused_in_one_line(args, names):
    r = cli("orbit", "minimal", *args)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("softprop: error: ") and names in lines[0], r.output


def test_engines_without_a_period_map_are_refused():
    r = cli("orbit", "rbc", "--set", "engine=lbm")
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and "engine" in lines[0] and "fluid state" in lines[0], r.output
    r = cli("orbit", "rbc_stokes")  # its default scheme is the adaptive dopri5
    assert r.exit_code == 2 and "integrator" in r.output and "adaptive" in r.output, r.output


def test_capsule_multipliers_inside_the_unit_circle_where_the_run_settles():
    """The coarse capsule (42 nodes) at T1 = 2 t_R, where a plain run needs 5 periods to settle to 1e-9 d0. Its
    radius is that of edge 1 on this mesh (2.59: the default capsule keeps the paper's 6.63 on every mesh)."""
    from softprop.models.particles.capsule import edge_for_radius

    keys = {"subdivisions": 1, "r0": 1.0 / edge_for_radius(1.0, 1), "T1": 17.2}
    o = find_orbit("capsule", {**keys, "start_periods": 1, "multipliers": 8, "orbit_tol": 1e-9})
    assert o["converged"] and o["newton_steps"] == 1, o["residual_history"]
    # the spherical capsule's three material rotations are neutral (|m| = 1 to 4e-5: the mesh breaks the
    # sphere's symmetry), counted as marginal; every other multiplier is inside the unit circle
    m = [q["abs"] for q in o["multipliers"]]
    assert o["marginal"] == 3 and o["stable"] is True
    assert all(a < 0.9995 for a in m[3:]) and max(m[4:]) < 0.1
    plain = run_api("capsule", {**keys, "periods": 10}).summary["dx"]
    # the step is small here (2.3e-7 d0): the two agree to the tolerance, 1e-9 d0
    assert abs(plain[-1] / o["d0"] - o["dx_over_d0"]) <= 1e-9


def test_search_starts_from_a_plain_runs_state(tmp_path):
    """``start_from``: the search starts from a run folder's checkpoint of the same configuration (any number of
    periods), here two plain periods, and finds the orbit of the search that runs those periods itself."""
    run_api("minimal", {**FAST, "periods": 2}, out_dir=tmp_path / "plain")
    own = find_orbit("minimal", {**FAST, "start_periods": 2, "multipliers": 0})
    o = find_orbit("minimal", {**FAST, "start_from": str(tmp_path / "plain"), "start_periods": 0, "multipliers": 0,
                               "periods": 7})
    assert o["converged"] and o["start_run_periods"] == 2 and o["start_from"] == str(tmp_path / "plain")
    assert o["dx_over_d0"] == pytest.approx(own["dx_over_d0"], rel=1e-9)
    # it starts where the run ended: the first residual is the one after two plain periods
    assert o["residual_history"][0] == pytest.approx(own["residual_history"][0], rel=1e-9)
    r = cli("orbit", "minimal", *sum((["--set", f"{k}={v}"] for k, v in FAST.items()), []), "--set", "A=3",
            "--set", f"start_from={tmp_path / 'plain'}")
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2 and len(lines) == 1 and "start_from" in lines[0] and "another configuration" in lines[0]
    r = cli("orbit", "minimal", "--set", f"start_from={tmp_path / 'nothing'}")
    assert r.exit_code == 2 and "start_from" in r.output


def test_ritz_multipliers_from_one_arnoldi_space_match_arpack(tmp_path):
    """``multiplier_products = m``: the Ritz values of one Arnoldi space of m products (the start vector ARPACK's)
    with their residual bounds. On the coarse capsule (above) 24 products give ARPACK's leading multipliers (the
    three neutral material rotations and the next) to 1e-6, with bounds that say so; the JSON names the method.
    The search writes the Ritz vectors (modes.npz) and their content: the three neutral modes are rigid rotations
    of the spherical capsule; a later search without Ritz vectors in the same folder removes the file."""
    from softprop.apps.orbit import MODES
    from softprop.models.particles.capsule import edge_for_radius

    keys = {"subdivisions": 1, "r0": 1.0 / edge_for_radius(1.0, 1), "T1": 17.2, "start_periods": 1,
            "multipliers": 4, "orbit_tol": 1e-9}
    ref = find_orbit("capsule", keys)
    o = find_orbit("capsule", {**keys, "multiplier_products": 24}, out=tmp_path)
    with np.load(tmp_path / MODES) as d:
        assert d["vectors"].shape == (4, *d["x"].shape)
        assert np.allclose(d["multipliers"], [complex(q["real"], q["imag"]) for q in o["multipliers"]])
    neutral = [q for m, q in zip(o["multipliers"], o["modes"]) if abs(m["abs"] - 1.0) < 1e-4]
    assert len(neutral) == 3 and all(sum(q["rotation"]) > 0.99 for q in neutral), o["modes"]
    again = find_orbit("capsule", keys, out=tmp_path)
    assert again["modes"] is None and not (tmp_path / MODES).exists()
    assert ref["multiplier_bounds"] is None and ref["tolerances"]["multiplier_products"] == 0
    assert o["multiplier_maps"] == 24 + len(o["neutral"]) and len(o["multiplier_bounds"]) == 4
    a = sorted(q["abs"] for q in ref["multipliers"])
    b = sorted(q["abs"] for q in o["multipliers"])
    assert np.allclose(a, b, atol=1e-6), (a, b)
    assert max(o["multiplier_bounds"]) < 1e-4, o["multiplier_bounds"]
