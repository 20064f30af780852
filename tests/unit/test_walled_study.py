"""The walled study's entry of `softprop reproduce`: its packaged table is the benchmark's runs, a run counts as
settled only when its step does, and each of the paper's walled claims can be decided either way by the data."""
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from benchmarks.walled_controls import BASE, BIM_BASE, CASES, SLIT_BASE, params_of
from softprop.analysis.observables import stroke_fraction
from softprop.cli import app
from softprop.apps.experiments import walled


def test_packaged_rows_are_cases_of_the_benchmark_with_their_parameters():
    data = walled.load()
    assert data["base"] == BASE and data["bases"] == {"lbm": BASE, "slit": SLIT_BASE, "bim": BIM_BASE}
    for case, row in data["rows"].items():
        assert case in CASES, case
        assert row["params"] == params_of(case), case
        if "error" not in row:
            assert row["d0"] == 2 * row["lattice"]["r0"]
            assert len(row["dx_over_d0"]) == row["params"]["periods"], case


def test_fig5_covers_the_issue_range_at_chi_038():
    res = walled.assemble({}, [])["engines"]["lbm"]
    c1 = [s["C1"] for s in res["fig5"]["0.375"]]
    assert len(c1) >= 9 and min(c1) <= 0.0101 and max(c1) >= 0.299  # the issue: >= 8 C1 in 0.01-0.3
    assert len(res["fig5"]["0.500"]) >= 3
    # the resolution series of the reference point: three radii, the factor the docs quote (~3)
    assert [s["r0"] for s in res["resolution"]] == [3.375, 4.5, 6.75]
    assert all(s["engine"] == "lbm" for pts in res["fig5"].values() for s in pts)


def test_slit_rows_form_their_own_engine_block():
    """The slit runs of the table are judged apart from the lattice ones (never one engine's point in the other's
    figure), and a slit case giving the preset's own r0 explicitly still counts as a Fig. 5 point."""
    res = walled.assemble({}, [])
    slit = res["engines"]["slit"]
    pts = [s for v in slit["fig5"].values() for s in v]
    assert pts and all(s["engine"] == "slit" and s["case"].startswith("slit_") for s in pts)
    assert {round(s["C1"], 6) for s in pts} >= {0.03, 0.06}
    controls = [c["A1"]["case"] for c in slit["controls"]]
    assert "slit_r45_C03_A1" in controls and all(c.startswith("slit_") for c in controls)
    claims = [c["claim"] for c in walled.checks(res)]
    assert any(c.startswith("[slit] Fig. 5") for c in claims) and any(c.startswith("[lattice] Fig. 5") for c in claims)


def test_extrapolation_recovers_a_second_order_limit():
    pts = [{"r0": r, "mean": 0.02 - 0.05 / r**2} for r in (3.375, 4.5, 6.75, 9.0)]
    ex = walled.extrapolate(pts)
    assert ex["value"] == pytest.approx(0.02, abs=1e-12) and ex["method"] == "fit 1/r0^2"
    # two points: the finest, with the difference as its uncertainty
    two = walled.extrapolate(pts[-2:])
    assert two["value"] == pts[-1]["mean"] and two["error"] == pytest.approx(abs(pts[-1]["mean"] - pts[-2]["mean"]))
    assert walled.extrapolate(pts[:1]) is None
    # a non-monotonic series gets an uncertainty at least its scatter about the fit
    bumpy = [{"r0": r, "mean": m} for r, m in ((3.375, 0.0074), (4.5, 0.0137), (6.75, 0.0045))]
    ex = walled.extrapolate(bumpy)
    assert ex["error"] > abs(ex["value"] - 0.0045) - 1e-12
    assert not ex["monotone"] and walled.extrapolate(pts)["monotone"] and two["monotone"]


def _row(dx, C1=0.03, chi=0.375, A=4.0, T1_over_tR=87.0, **params):
    r0, u1, T1 = 4.5, 3e-3, 13000
    return {"params": {**BASE, "preset": "half", "C1": C1, "periods": len(dx), **params},
            "groups": {"C1": C1, "chi": chi, "T1_over_tR": T1_over_tR, "Re": 0.45, "box_x": 7.1, "box_z": 7.1},
            "lattice": {"r0": r0, "u1": u1, "T1": T1, "A": A, "tau": 1.0}, "d0": 2 * r0, "dx_over_d0": list(dx),
            "wall_s": 1.0}


def test_settled_needs_ten_periods_one_sign_and_a_small_spread():
    steady = _row([0.05] + [0.01 + 1e-4 * (-1) ** k for k in range(11)])
    s = walled.settled(steady)
    assert s["settled"] and s["averaged"] == 8 and s["mean"] == pytest.approx(0.01, rel=1e-3)
    assert s["q"] == pytest.approx(stroke_fraction(s["mean"] * 9.0, 3e-3, 13000))
    assert not walled.settled(_row([0.01] * 8))["settled"]  # too short
    assert not walled.settled(_row([0.02, -0.01] * 6))["settled"]  # wanders in sign
    assert not walled.settled(_row([0.01, 0.03] * 6))["settled"]  # one sign, spread 70% of the mean


def _table(tmp_path, rows):
    path = tmp_path / "study.json"
    path.write_text(json.dumps({"source": "test", "base": BASE, "rows": rows}))
    return path


def test_the_claims_are_decided_by_the_data_either_way(tmp_path):
    """A synthetic study with the paper's signs (negative branch, larger |Delta x| at chi = 0.38, soft ahead of
    stiff at one T1, healthy ahead of sickle, A = 1 at rest) agrees; the same with the signs reversed does not."""
    rng = np.random.default_rng(1)

    def steps(v):
        return [3 * v] + list(v * (1 + 0.01 * rng.standard_normal(11)))

    def study(a, b, stiff, a1, healthy, sickle):
        rows = {}
        for C1, va, vb in zip((0.01, 0.03, 0.06), a, b):
            rows[f"a{C1}"] = _row(steps(va), C1=C1, tau=1.0)
            rows[f"b{C1}"] = _row(steps(vb), C1=C1, chi=0.5, tau=0.7)
        rows["stiff"] = _row(steps(stiff), C1=0.03, T1_over_tR=174.0)  # beside the soft C1 = 0.06 at 87 t_R
        rows["A1"] = _row(steps(a1), C1=0.06, A=1.0)
        rows["healthy"] = _row(steps(healthy), C1=0.199, T1_over_tR=87.0)
        rows["sickle"] = _row(steps(sickle), C1=0.139, T1_over_tR=124.0)
        return {k: {**v, "case": k} for k, v in rows.items()}

    paper = study(a=(-0.002, 0.02, 0.04), b=(-0.001, 0.01, 0.02), stiff=0.01, a1=1e-6, healthy=0.05, sickle=0.01)
    other = study(a=(0.002, 0.03, 0.02), b=(0.004, 0.06, 0.04), stiff=0.05, a1=0.01, healthy=0.01, sickle=0.05)
    good = walled.checks(walled.assemble({}, [], path=_table(tmp_path, paper)))
    bad = walled.checks(walled.assemble({}, [], path=_table(tmp_path, other)))
    for g, b in zip(good, bad):
        assert g["claim"] == b["claim"]
        assert (g["agrees"], b["agrees"]) == (True, False), (g, b)
    res = walled.assemble({}, [], path=_table(tmp_path, paper))["engines"]["lbm"]
    mm = res["sickle"]["progress_mm"]
    assert mm["healthy"] > mm["sickle"] > 0  # the planner's conversion of q to mm after 250 s


def test_reproduce_only_walled_reports_the_claims(tmp_path):
    r = CliRunner().invoke(app, ["reproduce", "--only", "walled", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "report.json").read_text())
    checks = rep["figures"]["walled"]["checks"]
    assert len(checks) >= 5 and rep["computed"] == 0
    assert (tmp_path / "figures" / "walled.png").exists()
    assert "half_C03_tau1" in (tmp_path / "report.md").read_text()


def test_an_unsettled_run_is_ordered_only_where_every_period_is_beyond_the_other(tmp_path):
    soft = _row([0.05] + [0.02] * 11, C1=0.06, tau=1.0)  # settled
    rows = {"soft": soft, "far": _row([0.05] + [0.01 + 0.008 * k for k in range(11)], C1=0.03, T1_over_tR=174.0)}
    claim = "[lattice] Fig. S1 at one T1"

    def verdict(rows):
        res = walled.assemble({}, [], path=_table(tmp_path, {k: {**v, "case": k} for k, v in rows.items()}))
        (c,) = [c for c in walled.checks(res) if c["claim"].startswith(claim)]
        return c["agrees"], res["engines"]["lbm"]["figS1_one_T1"][0]["stiff"]["settled"]

    assert verdict(rows) == (False, False)  # the stiff cell wanders, but above the soft one in every period
    rows["far"] = _row([0.05] + [0.03 * (-1) ** k for k in range(11)], C1=0.03, T1_over_tR=174.0)
    assert verdict(rows) == (None, False)  # the ranges overlap: undecided


def test_a_drifting_step_is_not_settled_and_its_trend_counts_in_the_error():
    """One sign and a small spread are not enough: a step still falling across the averaged periods (the slit
    run at C1 = 0.03, r0 = 4.5, falls from +0.017 to +0.008 d0 over periods 5-12) is not settled, and the
    uncertainty of a mean counts the trend."""
    falling = _row([0.002] + [0.02 - 0.0012 * k for k in range(11)])
    s = walled.settled(falling)
    assert s["std"] <= walled.SPREAD * abs(s["mean"]) and not s["settled"]
    assert s["error"] >= abs(s["trend"]) > s["sem"]
    flat = walled.settled(_row([0.002] + [0.01 + 1e-4 * (-1) ** k for k in range(11)]))
    assert flat["settled"] and flat["error"] == pytest.approx(flat["sem"], rel=0.2)


@pytest.mark.parametrize("P", [12, 20])
def test_the_slow_mode_recovers_a_known_cycle_and_its_mean(P):
    """A step oscillating with a period of P flow periods (plus noise) over 3 cycles: the period found is P and the
    mean over whole cycles is the oscillation's centre, well within the mode's amplitude."""
    rng = np.random.default_rng(1)
    k = np.arange(3 * P)
    dx = 0.1 + 0.08 * np.sin(2 * np.pi * k / P + 0.3) + 0.01 * rng.standard_normal(k.size)
    m = walled.slow_mode({"dx_over_d0": dx.tolist()})
    assert m["period"] == P and m["cycles"] == 3
    assert m["mean"] == pytest.approx(0.1, abs=0.01) and m["amplitude"] > 0.07 and m["spread"] < 0.01


def test_the_slow_mode_needs_a_long_run_and_a_cycle():
    assert walled.slow_mode({"dx_over_d0": [0.1] * 20}) is None                       # too short
    assert walled.slow_mode({"dx_over_d0": np.linspace(0, 1, 40).tolist()}) is None   # a ramp: no cycle
    assert walled.slow_mode({"dx_over_d0": [0.1] * 40}) is None                       # constant: no mode


def test_a_long_runs_mean_counts_the_correlation_of_its_periods():
    """An AR(1) series (correlation 0.8 between periods): the long-run error is the correlated standard error,
    about 3x the naive one, and the mean is within it of the true mean 0.05."""
    rng = np.random.default_rng(2)
    x, out = 0.0, []
    for _ in range(400):
        x = 0.8 * x + 0.02 * rng.standard_normal()
        out.append(0.05 + x)
    lg = walled.long_run({"dx_over_d0": out})
    naive = lg["std"] / np.sqrt(lg["averaged"])
    assert 2.0 < lg["error"] / naive < 4.5 and abs(lg["mean"] - 0.05) < 3 * lg["error"]
    assert walled.long_run({"dx_over_d0": out[:20]}) is None


def test_a_long_run_quiet_only_at_its_end_is_not_settled():
    """A 46-period run that wanders in sign through its later half but holds still for its last 8 periods (as
    slit_r45_C2_long did) is not settled, and the report compares it on its long-run mean; a run that settles
    after a long transient (slit_r45_C03_48: quiet from period ~26) stays settled."""
    wander = [0.1 + 0.3 * np.sin(2 * np.pi * k / 20) for k in range(38)] + [0.16 + 0.01 * (-1) ** k for k in range(8)]
    row = _row(wander)
    assert walled.settled({**row, "dx_over_d0": wander[-12:]})["settled"]  # its last 12 alone would pass
    assert not walled.settled(row)["settled"] and walled.long_run(row) is not None
    transient = [0.03 * np.exp(-k / 8) * np.cos(k / 3) + 0.02 * (1 - np.exp(-k / 6)) for k in range(48)]
    assert walled.settled(_row(transient))["settled"]


def test_the_quick_fig5_points_are_the_walled_studys_cases():
    """`reproduce --quick`'s Fig. 5 on the slit engine runs the walled study's own cases (the half preset at
    C1 = 0.03, 0.06, the paper's 0.12 and 0.3, both chi), for three periods instead of 12-48: the study's
    resolution table states the quick preset's error, and its first periods are the quick run's."""
    from softprop.apps.experiments import fig1, fig5
    from softprop.config import resolve_rbc_lbm as resolve

    pts = {p.label: p for p in fig5.points({"quick": True})}
    assert all(p.resolved["engine"] == "slit" and p.resolved["r0"] == 4.5 for p in pts.values())
    for label, case in (("RBC chi=0.38 C1=0.03 (slit)", "slit_r45_C03"), ("RBC chi=0.38 C1=0.06 (slit)", "slit_r45_C06"),
                        ("RBC chi=0.38 C1=0.3 (slit)", "slit_f5_C3"), ("RBC chi=0.5 C1=0.03 (slit)", "slit_f5_chi05_C03")):
        got = resolve(pts[label].kwargs["values"]).as_dict()
        want = resolve({**params_of(case), "periods": 3}).as_dict()
        assert {k: v for k, v in got.items() if k != "integrator"} == {k: v for k, v in want.items() if k != "integrator"}
        assert got["integrator"] == "auto" and want["integrator"] == "heun"  # auto is heun at r0 = 4.5
    # Fig. 1's run is Fig. 5's factor-1 point at chi = 0.38: one cache key
    assert fig1.points({"quick": True})[0].key == pts["RBC chi=0.38 C1=0.12 (slit)"].key


@pytest.mark.slow
def test_the_quick_fig1_run_repeats_the_first_periods_of_the_study():
    """Fig. 1's quick run (slit, half preset, C1 = 0.12, three periods; ~2 min) steps as the first three periods
    of the packaged slit_r45_C12_long row: the same case, so integrator auto is the case's heun."""
    from softprop.apps.experiments import fig1

    r = fig1.run({"quick": True})
    got = [d / r["summary"]["d0"] for d in r["summary"]["dx"]]
    want = walled.load()["rows"]["slit_r45_C12_long"]["dx_over_d0"][:3]
    # 2e-6 apart (2026-12-22): the row was run by an earlier build (floating-point order), not another scheme
    assert got == pytest.approx(want, rel=2e-5)


def test_a_lattice_value_on_the_slit_figures_preset_is_refused_naming_the_group():
    from softprop.errors import ParameterError
    from softprop.apps.experiments import fig5

    with pytest.raises(ParameterError, match=r"^u1: .*set C1 instead.*engine = \"lbm\""):
        fig5.points({"quick": True, "u1": 2e-3})
    with pytest.raises(ParameterError, match=r"^T1: .*set T1_over_tR instead"):
        fig5.points({"quick": True, "T1": 2000})
    assert len(fig5.points({"quick": True, "engine": "lbm", "T1": 11600})) == 6  # the lattice takes them


def test_a_kernel_or_mesh_variant_is_judged_against_the_same_periods_of_its_grid_run(tmp_path):
    """A 12-period run with another kernel (or mesh) is compared with the first 12 periods of the 48-period run at
    its grid, not with that run's end (a start transient would otherwise pass for a kernel effect); the check can
    fail."""
    base = [0.01] * 12 + [0.03] * 36  # the transient: 0.01 for 12 periods, then 0.03
    for variant, agrees in (([0.0102] * 12, True), ([0.02] * 12, False)):
        rows = {"series": _row(base, tau=1.0), "other": _row(variant, tau=1.0, kernel="roma3"),
                "mesh": _row(variant, tau=1.0, subdivisions=4), "tau": _row(variant, tau=0.8)}
        for k in ("kernel", "subdivisions"):  # a run's table row records them with its lattice values
            for r in rows.values():
                if k in r["params"]:
                    r["lattice"][k] = r["params"][k]
        rows = {k: {**v, "case": k} for k, v in rows.items()}
        res = walled.assemble({}, [], path=_table(tmp_path, rows))["engines"]["lbm"]
        got = {v["variant"]["case"]: v for v in res["variants"]}
        assert set(got) == {"other", "mesh"}  # tau is not a kernel or mesh change
        assert got["other"]["base"]["mean"] == pytest.approx(0.01) and got["other"]["changed"] == ["kernel"]
        assert got["mesh"]["changed"] == ["subdivisions"]
        checks = [c for c in walled.checks({"engines": {"lbm": res}}) if "numerics at C1" in c["claim"]]
        assert len(checks) == 2 and all(c["agrees"] is agrees for c in checks), checks
        assert any("kernel roma3 instead of kernel peskin4" in c["claim"] for c in checks)
        assert any("2562 membrane nodes instead of 642" in c["claim"] for c in checks)


def _slit_row(dx, r0=4.5, **params):
    row = _row(dx, **params)
    row["params"] = {**SLIT_BASE, "preset": "half", "C1": row["params"]["C1"], "periods": len(dx), **params}
    row["lattice"] = {**row["lattice"], "r0": r0, "engine": "slit", "integrator": params.get("integrator"),
                      "subdivisions": params.get("subdivisions", 3), "kernel": params.get("kernel", "peskin4")}
    if r0 != 4.5:
        row["params"]["r0"] = r0
    return row


def test_the_integrator_is_a_variant_and_runs_are_compared_over_their_common_periods(tmp_path):
    """On the slit engine the study's scheme (heun below r0 = 9) makes the series point; an rkc2 run at the same
    grid is its variant, compared over the periods both have (the longer one cut, its long-run mean dropped); an
    unsettled pair is the same step where it follows the base period by period (within 10% each), a change where
    the periods' ranges do not overlap, and undecided otherwise."""
    rng = np.random.default_rng(3)
    series = list(0.02 + 0.01 * np.sin(np.arange(40) / 3.0))  # 40 periods, wandering: no settled mean
    rows = {"heun": _slit_row(series, integrator="heun"),
            "rkc2": _slit_row(list(np.array(series[:44]) + 1e-4 * rng.standard_normal(40)) + [0.5] * 4,
                              integrator="rkc2"),  # longer than its base: the last four periods are not compared
            "far": _slit_row([0.2] * 12, integrator="rkc2", subdivisions=4),
            # the same wandering, one period in twelve 30% off: neither the same trajectory nor a disjoint range
            "roma3": _slit_row([v * (1.3 if i == 5 else 1.0) for i, v in enumerate(series[:12])],
                               kernel="roma3", integrator="heun"),
            # within 10% in every period but drifting away (gap 0 -> 9.9%): not one trajectory
            "hat2": _slit_row([v * (1 + 0.099 * i / 11) for i, v in enumerate(series[:12])],
                              kernel="hat2", integrator="heun")}
    rows = {k: {**v, "case": k} for k, v in rows.items()}
    path = tmp_path / "study.json"
    path.write_text(json.dumps({"source": "test", "base": BASE, "bases": {"lbm": BASE, "slit": SLIT_BASE},
                                "rows": rows}))
    res = walled.assemble({}, [], path=path)["engines"]["slit"]
    assert [s["case"] for s in res["resolution_by_C1"].get("0.03", {"runs": []})["runs"]] == []  # one r0 only
    got = {v["variant"]["case"]: v for v in res["variants"]}
    assert set(got) == {"rkc2", "far", "roma3", "hat2"} and got["rkc2"]["changed"] == ["integrator"]
    assert got["far"]["changed"] == ["subdivisions", "integrator"]
    assert got["rkc2"]["periods"] == 40 and got["far"]["periods"] == 12
    assert got["far"]["base"]["long"] is None and len(got["far"]["base"]["dx_over_d0"]) == 12
    verdicts = {c["claim"].split(": ")[1].split(" instead")[0]: c for c in walled.checks({"engines": {"slit": res}})
                if "numerics at C1" in c["claim"]}
    # rkc2 over the 40 common periods: the same wandering to 1e-4 in every period, neither settled: the same step
    assert verdicts["integrator rkc2"]["agrees"] is True
    assert "over the same 40 periods" in verdicts["integrator rkc2"]["observed"]
    # one period off by 30%: a paired difference of ~2.5% +- 2.5%, which neither passes nor fails the 5% test
    assert verdicts["kernel roma3"]["agrees"] is None
    assert verdicts["kernel hat2"]["agrees"] is None
    # 2562 nodes on rkc2 at 0.2 d0 per period, every period beyond the base's: it changes the step
    far = verdicts["2562 membrane nodes and integrator rkc2"]
    assert far["agrees"] is False and "long-run" not in far["observed"]


def test_a_variant_that_follows_a_negative_or_sign_changing_series_is_judged_per_period():
    """decision 47 on the step's sign: a variant tracking a negative series within 1% is the same step (its paired
    difference is 1% at no scatter); a series crossing zero has a mean not resolved from zero, where a relative
    difference is undefined: undecided."""
    def summary(dx):
        dx = list(dx)
        return {**walled.settled_steps(dx, {"d0": 1.0, "u1": 1.0, "T1": 1.0}), "dx_over_d0": dx}

    neg = -0.02 - 0.01 * np.sin(np.arange(12) / 3.0)
    a, b = summary(neg * 1.01), summary(neg)
    assert not a["settled"] and not b["settled"]
    assert walled._same_step(a, b) is True
    cross = 0.01 * np.cos(np.arange(12) / 2.0)
    assert walled._same_step(summary(cross + 1e-4), summary(cross)) is None
