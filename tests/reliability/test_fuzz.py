"""Property-based fuzzing of every config and CLI entry point: the outcome is a result, or exit 2 with one
line naming a parameter (exit 3 for a numerical stop) - never a traceback."""
import math

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from softprop.cli import app
from softprop.config import PARTICLE_CONFIGS, RunConfig
from softprop.errors import ParameterError

runner = CliRunner()
# the default suite draws the same examples every run (CI must not pass or fail by chance: hypothesis' own "ci"
# profile does the same); the slow campaigns below draw new ones each time
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture],
                derandomize=True)

numbers = st.one_of(st.integers(-10**400, 10**400), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, 1, -1, 0.5, 1e-300, 1e300, 2**63, 3.0]))
values = st.one_of(numbers, st.booleans(), st.none(), st.text(max_size=12),
                   st.lists(st.integers(-5, 5), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))
texts = st.one_of(st.text(max_size=15), st.from_regex(r"[-+]?[0-9.eE]{1,8}", fullmatch=True),
                  st.sampled_from(["inf", "nan", "-inf", "1e400", "true", "no", "", "  3  ", "2**2**2", "rpy"]))


@pytest.fixture(autouse=True, scope="module")
def _in_a_scratch_folder(tmp_path_factory):
    """A run that stops (exit 3) without --out writes its last good state into the working directory."""
    import os

    old = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(old)


def keys_of(model):
    return RunConfig.valid_keys(model) + ["model", "nope", ""]


@FUZZ
@given(model=st.sampled_from(sorted(PARTICLE_CONFIGS)), data=st.data())
def test_run_config_any_value_for_any_key(model, data):
    k = data.draw(st.sampled_from(keys_of(model)))
    v = data.draw(st.one_of(values, texts))
    try:
        cfg = RunConfig.from_flat(model, {k: v})
    except ParameterError as e:
        assert e.name and "\n" not in str(e)
        return
    for x in cfg.flat().values():  # whatever was accepted is finite and of its declared kind
        assert not (isinstance(x, float) and not math.isfinite(x))


@FUZZ
@given(data=st.data())
def test_lattice_config_any_value_for_any_key(data):
    from softprop.config import resolve_rbc_lbm as resolve, walled_fields

    k = data.draw(st.sampled_from([*walled_fields(), "preset", "nope"]))
    v = data.draw(st.one_of(values, texts))
    try:
        cfg = resolve({"preset": "quick", k: v})
    except ParameterError as e:
        assert e.name and "\n" not in str(e)
        event("refused")
        return
    event("accepted")
    # what was accepted is a run: every value finite and of its field's type, its lattice values (Mach, steps,
    # groups) finite, and its own parameters resolve to the same run (what a checkpoint or a sweep key holds)
    assert_accepted_lattice_config(cfg)


@pytest.mark.parametrize("values", [
    {"tau": 2.0}, {"Sx": "32"}, {"u1": 1e-3}, {"T1": 2000.0}, {"A": "2"}, {"collision": "trt", "tau": 0.8},
    {"C1": 0.05}, {"Re": 0.1}, {"T1_over_tR": 20}, {"chi": 0.5}, {"preset": "half"}, {"precision": "single"},
    {"engine": "slit"}, {"engine": "slit", "integrator": "rkc2", "dt_over_tR": 0.5}, {"fast_forward": 1e-4},
    {"waveform": "piecewise", "levels": "1,-0.5,0.5,-0.25", "durations": "1,2,1,2"}, {"y0": 1.0, "tilt": 5}])
def test_accepted_lattice_values_are_a_run(values):
    """The accepted branch of the fuzz test on inputs known to be valid (the fuzzer's draws are mostly refused)."""
    from softprop.config import resolve_rbc_lbm as resolve

    cfg = resolve({"preset": "quick", **values})
    assert_accepted_lattice_config(cfg)
    have = cfg.flat_dump()  # the engine's section flat beside the other keys
    for k, v in values.items():  # and the run is the one asked for
        if k in cfg.as_dict() and k not in ("levels", "durations"):
            assert str(have[k]) == str(type(have[k])(v)), (k, have[k], v)


def assert_accepted_lattice_config(cfg):
    from softprop.config.lattice import groups_of, plan
    from softprop.config import CS, MACH_MAX, resolve_rbc_lbm as resolve, walled_fields
    from softprop.engines import fluid_lattice_engines

    params = cfg.as_dict()
    fields = walled_fields()
    for name, x in params.items():
        kind = fields[name].annotation
        if kind in (int, float, str, bool):
            assert type(x) is kind, (name, x, kind)
        assert not (isinstance(x, float) and not math.isfinite(x)), (name, x)
    if cfg.engine in fluid_lattice_engines():
        p = plan(cfg)
        assert 0 <= p["mach"] <= MACH_MAX and p["t_R_steps"] > 0 and p["node_updates"] > 0, p
    assert all(math.isfinite(g) for g in groups_of(cfg).values()), groups_of(cfg)
    assert 0 <= abs(cfg.u1) / CS <= MACH_MAX and cfg.t_R > 0
    # the SI scale (radius, viscosity, modulus) is no parameter of the physics: given beside them, the same run
    scale = {k: getattr(cfg, k) for k in ("radius", "viscosity", "modulus")}
    assert resolve(params).as_dict() == params and resolve({**params, **scale}) == cfg


def _assert_clean(r):
    assert r.exit_code in (0, 2, 3), (r.exit_code, r.output)
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert "Traceback" not in r.output
    if r.exit_code in (2, 3):
        last = r.output.strip().splitlines()[-1]
        assert last.startswith("softprop: error: ")


@FUZZ
@given(data=st.data())
def test_cli_run_any_set(data):
    k = data.draw(st.sampled_from(keys_of("minimal")))
    v = data.draw(texts)
    # a bounded run whatever the values: 1 period, at most 3000 steps (exit 3 beyond)
    args = ["run", "minimal", "--set", "periods=1", "--set", "dt=1e-3", "--set", "max_steps=3000",
            "--set", f"{k}={v}", "--json"]
    _assert_clean(runner.invoke(app, args))


@FUZZ
@given(data=st.data())
def test_cli_theory_any_set(data):
    k = data.draw(st.sampled_from(keys_of("minimal")))
    _assert_clean(runner.invoke(app, ["theory", "minimal", "--set", f"{k}={data.draw(texts)}", "--json"]))


toml_scalars = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                         st.booleans(), st.text(alphabet="abcxyz019 .", max_size=6))


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    return '"' + v + '"'


@FUZZ
@given(tables=st.dictionaries(st.sampled_from(["", "fluid", "flow", "particle", "numerics", "output", "other"]),
                              st.dictionaries(st.sampled_from(keys_of("minimal")[:12] + ["model", "zzz"]),
                                              toml_scalars, max_size=3), max_size=3))
def test_cli_run_any_toml(tmp_path_factory, tables):
    lines = []
    for t, kv in sorted(tables.items()):  # top-level keys first
        if t:
            lines.append(f"[{t}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in kv.items()]
    p = tmp_path_factory.mktemp("toml") / "c.toml"
    p.write_text("\n".join(lines) + "\n")
    args = ["run", "minimal", "--config", str(p), "--set", "periods=1", "--set", "dt=1e-3", "--set",
            "max_steps=3000", "--json"]
    _assert_clean(runner.invoke(app, args))


si = st.one_of(st.text(alphabet="0123456789.e+-*/^() umsNJPa", max_size=20),
               st.sampled_from(["2**2**2**2**2**2 um", "1e400 um", "-3 um", "8 um", "7 uN/m", "inf s", "nan m",
                                "4.8 mm/s", "1 m**2/m", "2^-1 s", "(((((1)))))m"]))


@FUZZ
@given(d0=si, kS=si, height=si, u1=si, time=si)
def test_sorting_inputs_any_si_string(d0, kS, height, u1, time):
    from softprop.apps.sorting import Study, regimes

    try:
        study = Study.from_inputs([f"a:d0={d0},kS={kS}"], height=height, u1=u1, time=time)
    except ParameterError as e:
        assert e.name and "\n" not in str(e)
        return
    regs, T1 = regimes(study)
    assert all(math.isfinite(r.C1) and r.C1 > 0 for r in regs) and T1 > 0


@pytest.mark.slow
@settings(max_examples=2000, deadline=None)
@given(model=st.sampled_from(sorted(PARTICLE_CONFIGS)), data=st.data())
def test_run_config_campaign(model, data):
    test_run_config_any_value_for_any_key.hypothesis.inner_test(model, data)
