"""No unhandled input, nothing silently dropped (issue 37, item 7): every float key of every model's config (read
from the schema, walled engines included), the SI options of ``sort`` and ``design`` and the float options of
``theory``, ``quasistatic``, ``orbit`` and ``lattice``, driven through subnormal, huge, infinite and nan values,
their range boundaries, wrong types and repeated keys.

The property: the Python API raises :class:`softprop.errors.ParameterError` (one line, naming a parameter) or
accepts, never ValueError, TypeError, AttributeError, OverflowError or ZeroDivisionError; the CLI exits 2 with one
line naming the key, or reaches its computation, never a traceback; where the API refuses, the CLI refuses with
the same message. Nothing is integrated: the API side is each command's validation path, which computes every
derived quantity a run computes before its first step (:func:`softprop.core.simulate.prepare`: step counts, samples,
time scales, d0, t_R, C1, C2, chi, T1/t_R, snapshot memory; :func:`softprop.config.lattice.plan` for the walled runs;
:func:`softprop.apps.design.check_job`), and on the CLI side the entry points of every computation (the run loop,
the sweep, the lattice and slit solvers) are stubs that raise :class:`WouldCompute`: an input that gets there
was accepted. Also here: a repeated ``--set`` key is reported, design's zeros are used or refused, the program
handles SIGINT and SIGTERM from its first instruction, ``orbit`` exits 1 when it does not converge.
"""
from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from softprop import api
from softprop.cli import app
from softprop.engines import walled_engines
from softprop.config import (CONCERNS, PARTICLE_CONFIGS, WALLED_MODELS, RunConfig, base_type, field_meta,
                             walled_fields, walled_keys)
from softprop.errors import ParameterError

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]


def _real_runs():
    """The run loop's entry points as they are before the module's stubs (the orbit test runs for real)."""
    import softprop.core.execute as ex
    import softprop.core.loop as loop

    return loop.run, ex.run


REAL_LOOP_RUN, REAL_EXECUTE_RUN = _real_runs()


class WouldCompute(Exception):
    """Raised where a command would start computing: its inputs were accepted."""


def _stub(*a, **k):
    raise WouldCompute()


@pytest.fixture(scope="module", autouse=True)
def _no_computing(tmp_path_factory):
    """The computing entry points stubbed (the run loop, the sweep, the lattice and slit solvers), in a scratch
    working directory; softprop's regime warnings (valid inputs outside the paper's regime) silenced."""
    import softprop.core.execute as ex
    import softprop.core.loop as loop
    import softprop.hydro.slit as slit
    import softprop.lbm.channel as channel
    import softprop.core.sweep as sweep

    import typer.testing

    old = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    group = typer.main.get_command(app)
    with pytest.MonkeyPatch.context() as mp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # the click group built once: typer's runner rebuilds it from the signatures at every call (20 ms, most
        # of this file's time otherwise)
        mp.setattr(typer.testing, "_get_command", lambda a: group if a is app else typer.main.get_command(a))
        for mod, name in ((ex, "run"), (loop, "run"), (sweep, "run_points"), (channel, "Channel"),
                          (slit, "SlitStokes")):
            mp.setattr(mod, name, _stub)
        yield
    os.chdir(old)


# -- the values --------------------------------------------------------------------------------------------------

#: hostile values of any float key: subnormal, huge, not finite (as numbers and as text), wrong types
HOSTILE = [5e-324, -5e-324, "5e-324", "1e-310", 1e308, -1e308, "1e308", "-1e308", "1.7976931348623157e308",
           math.inf, -math.inf, math.nan, "inf", "-inf", "nan", [1.0], True, False, "abc", "", {"a": 1}]


def boundaries(info) -> list:
    """A field's range ends and the floats just inside and outside them."""
    m = field_meta(info)
    out = []
    for end in ("lo", "hi"):
        x = m.get(end) if m else None
        if x is not None and not isinstance(x, bool):
            x = float(x)
            out += [x, math.nextafter(x, math.inf), math.nextafter(x, -math.inf)]
    return out


def cli_text(v) -> str | None:
    """A value as a --set item writes it (None: no text form)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(map(repr, v)) + "]"
    if isinstance(v, str):
        return v
    return None


def float_keys(model: str) -> list[tuple[str | None, str, object]]:
    """(engine, key, field info) of every float key of ``model``: its config's (the schema: RunConfig.valid_keys
    and the concerns' fields, or the walled config's flat keys for rbc on each walled engine) and, for a model that also runs on
    the walled engines, the walled keys on each of them."""
    out = []
    if model == "rbc":
        for engine in walled_engines():
            out += [(engine, k, i) for k, i in walled_fields().items() if base_type(i.annotation)[0] is float]
        return out
    fields = {}
    for c in (*CONCERNS.values(), PARTICLE_CONFIGS[model]):
        fields.update(c.model_fields)
    assert set(fields) == set(RunConfig.valid_keys(model))
    out += [(None, k, i) for k, i in fields.items() if base_type(i.annotation)[0] is float]
    if model in WALLED_MODELS:
        for engine in walled_engines():
            out += [(engine, k, i) for k, i in walled_keys().items() if base_type(i.annotation)[0] is float]
    return out


# -- the validation paths ----------------------------------------------------------------------------------------

def validate(model: str, params: dict):
    """The API's validation path of ``softprop run``: the resolved config and every derived quantity of its run
    before the first step; returns the derived numbers (to check they are finite)."""
    from softprop.config.lattice import groups_of, plan
    from softprop.core.simulate import derived, prepare
    from softprop.engines import fluid_lattice_engines

    cfg = api.resolve(model, params)
    if isinstance(cfg, RunConfig):
        system, opts, reg = prepare(cfg)
        return [*derived(cfg, system).values(), *vars(reg).values()]
    if cfg.engine not in fluid_lattice_engines():  # no lattice to size: the groups and time scales of the run
        return [*groups_of(cfg).values(), cfg.t_R, cfg.period, cfg.eta]
    p = plan(cfg)
    from softprop.engines.common import check_step_cap

    check_step_cap(cfg, cfg.make_waveform(), 1.0, "T1")  # what the lattice engine checks first
    return [*p["groups"].values(), p["mach"], p["t_R_steps"], p["steps"], p["node_updates"], p["field_bytes"]]


def outcome(fn):
    """("accepted", numbers) or ("refused", the ParameterError); any other exception fails the test."""
    try:
        return "accepted", fn()
    except ParameterError as e:
        assert e.name and "\n" not in str(e), repr(str(e))
        return "refused", e


def invoke(args):
    return runner.invoke(app, [str(a) for a in args])


def cli_outcome(args) -> tuple[str, str]:
    """("accepted", "") where the command reached its computation or finished, else ("refused", its one line);
    any other outcome (a traceback, several lines, another exit status) fails the test."""
    r = invoke(args)
    if isinstance(r.exception, WouldCompute) or (r.exit_code == 0 and r.exception is None):
        return "accepted", ""
    assert r.exception is None or isinstance(r.exception, SystemExit), f"{type(r.exception).__name__}: {r.exception}"
    err = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("softprop: warning: ")]
    assert r.exit_code == 2 and len(err) == 1 and err[0].startswith("softprop: error: "), (args, r.exit_code,
                                                                                            r.output)
    assert "Traceback" not in r.output
    return "refused", err[0].removeprefix("softprop: error: ")


def check_pair(api_out, args, key: str | None, same: bool = True):
    """The API's outcome and the CLI's agree: a refusal is the same line on both (``same``; an option that click
    parses as a number refuses text in its own words); the line names ``key``."""
    kind, res = api_out
    ckind, line = cli_outcome(args)
    if kind == "refused":
        assert ckind == "refused" and (line == str(res) or not same), (args, str(res), line)
    if ckind == "refused" and key is not None:
        assert re.search(rf"(?<![\w.]){re.escape(key)}(?![\w])", line), (args, line)
    return ckind


# -- every float key of every model ------------------------------------------------------------------------------

@pytest.mark.parametrize("model", api.MODELS)
def test_every_float_key_of_every_model(model):
    refused = accepted = 0
    for engine, key, info in float_keys(model):
        base = {} if engine is None else {"engine": engine}
        if model == "rbc":
            base["preset"] = "quick"  # the paper's lattice is 770k nodes; the keys are the same
        edges = boundaries(info)
        for v in [*HOSTILE, *edges, None]:
            kind, res = outcome(lambda: validate(model, {**base, key: v}))
            if kind == "accepted":
                accepted += 1
                assert all(math.isfinite(x) for x in res if isinstance(x, (int, float))), (model, key, v, res)
            else:
                refused += 1
                assert res.name == key or key in str(res), (model, engine, key, v, str(res))
            text = cli_text(v)
            # the command line of every refusal, and of every hostile value (an accepted range boundary runs the
            # same validation path on the command line as above: the mesh of a capsule takes 10 ms)
            if text is not None and (kind == "refused" or v not in edges):
                args = ["run", model, *(x for k, val in base.items() for x in ("--set", f"{k}={val}")),
                        "--set", f"{key}={text}"]
                api_text = (kind, res) if text == v else outcome(lambda: validate(model, {**base, key: text}))
                check_pair(api_text, args, key)
    assert refused and accepted


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(model=st.sampled_from(["minimal", "ring", "capsule", "rbc_stokes"]), data=st.data())
def test_two_extreme_keys_together(model, data):
    """Two keys at once (a square or a ratio of two inputs is what overflows): a refusal or a finite run."""
    keys = [k for e, k, _ in float_keys(model) if e is None]
    k1, k2 = data.draw(st.lists(st.sampled_from(keys), min_size=2, max_size=2, unique=True))
    ext = st.sampled_from([1e-300, 1e-150, 1e-100, 1e-50, 1e50, 1e100, 1e150, 1e300, -1e300, 2.0, 0.5])
    params = {k1: data.draw(ext), k2: data.draw(ext)}
    kind, res = outcome(lambda: validate(model, params))
    if kind == "accepted":
        assert all(math.isfinite(x) for x in res if isinstance(x, (int, float))), (params, res)


def test_derived_quantities_are_refused_naming_the_key():
    """The faults found: a length whose square or cube leaves the floats (w = 1e-300 divided by zero at the first
    step, w = 1e160 overflowed in the summary), a subnormal modulus, periods whose sample count is beyond a float
    (its message raised OverflowError), an RBC so small that its volume underflowed (ZeroDivisionError), a period
    beyond a float (named dt, "dt must be >= inf"), a lattice viscosity beyond a float (named the group C1 the
    capsule has no key for), a lattice modulus whose group is inf (accepted)."""
    for model, params, key in [("minimal", {"w": 1e-300}, "w"), ("minimal", {"w": 1e160}, "w"),
                               ("minimal", {"k": 5e-324}, "k"), ("minimal", {"periods": 1e308}, "samples_per_period"),
                               ("rbc_stokes", {"r0": 1e-300}, "r0"), ("rbc", {"periods": "1e308"}, "samples_per_period"),
                               ("minimal", {"A": 1e308}, "A"), ("capsule", {"engine": "lbm", "tau": 1e308}, "tau"),
                               ("capsule", {"engine": "lbm", "Re": 5.0}, "Re"), ("rbc", {"kalpha": 1e308}, "kalpha")]:
        with pytest.raises(ParameterError) as e:
            validate(model, params)
        assert e.value.name == key, (params, str(e.value))
        assert cli_outcome(["run", model, *(x for k, v in params.items() for x in ("--set", f"{k}={v}"))]) == \
            ("refused", str(e.value))


def test_the_checked_helper():
    from softprop.errors import checked, extreme_key

    assert checked("w", 2.0, "w^2") == 2.0 and checked("x", 0.0, "x", zero=True) == 0.0
    for v in (math.inf, math.nan, 5e-324, 0.0, lambda: 1e160 ** 2, lambda: 1 / 0.0, 10 ** 400, "abc"):
        with pytest.raises(ParameterError) as e:
            checked("w", v, "1/w^2")
        assert e.value.name == "w"
    with pytest.raises(ParameterError):
        checked("t_R", -1.0, "t_R", sign=False)
    assert extreme_key({"u1": 40.0, "w": 3.0, "kS": 1e-300, "name": "x", "flag": True}) == "kS"


# -- theory, lattice, orbit, quasistatic ---------------------------------------------------------------------------

def test_theory_every_float_key():
    from softprop.theory.minimal import all_forms, params_for_flow

    def theory(params):
        cfg = RunConfig.from_flat("minimal", params, check_steps=False)
        return list(v for v in all_forms(params_for_flow(cfg.flat(), cfg.flow)).values() if isinstance(v, float))

    for _, key, info in float_keys("minimal"):
        for v in [*HOSTILE, *boundaries(info)]:
            text = cli_text(v)
            if text is None:
                continue
            res = outcome(lambda: theory({key: text}))
            if res[0] == "accepted":
                assert all(math.isfinite(x) for x in res[1]), (key, v)
            check_pair(res, ["theory", "minimal", "--set", f"{key}={text}", "--json"], key)


def test_lattice_every_float_key_and_group():
    from softprop.config.lattice import GROUPS, plan

    keys = [k for _, k, _ in float_keys("rbc")] + list(GROUPS)
    for key in dict.fromkeys(keys):
        info = walled_fields().get(key)
        for v in [*HOSTILE, *(boundaries(info) if info is not None else [])]:
            text = cli_text(v)
            if text is None:
                continue
            res = outcome(lambda: plan(api.resolve("rbc", {"preset": "quick", key: text})))
            if res[0] == "accepted":
                nums = [*res[1]["groups"].values(), res[1]["mach"], res[1]["steps"], res[1]["field_bytes"]]
                assert all(math.isfinite(x) for x in nums), (key, v, nums)
            check_pair(res, ["lattice", "--no-measure", "--json", "--set", "preset=quick", "--set", f"{key}={text}"],
                       key)


def test_orbit_float_options():
    from softprop.apps.orbit import ORBIT_KEYS, build, split_keys

    for key, (default, typ, rng, _) in ORBIT_KEYS.items():
        if typ is not float:
            continue
        lo, hi = rng
        for v in [*HOSTILE, lo, hi, math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)]:
            text = cli_text(v)
            res = outcome(lambda: build("minimal", split_keys({key: v})[1]))
            if text is not None:
                check_pair(outcome(lambda: build("minimal", split_keys({key: text})[1])),
                           ["orbit", "minimal", "--set", f"{key}={text}"], key)
            assert res[0] == "accepted" or res[1].name == key


def test_quasistatic_options():
    from softprop.apps.quasistatic import theory_check

    def qs(values, T1_over_tR=(10.0, 30.0, 100.0)):
        try:
            theory_check("minimal", values, T1_over_tR)
        except WouldCompute:  # the sweep is a stub: its inputs were accepted
            return None

    for v in [5e-324, -1e308, math.inf, math.nan, 0.0, -1.0, 1e308]:
        res = outcome(lambda: qs({}, (v,)))
        assert res[0] == "refused" or v == 1e308, (v, res)
        check_pair(res, ["quasistatic", "minimal", "--T1-tR", repr(v)], "T1_over_tR")
    for _, key, _ in float_keys("minimal"):
        for text in ("5e-324", "1e308", "-1e308", "nan", "abc", "[1.0]"):
            check_pair(outcome(lambda: qs({key: text})), ["quasistatic", "minimal", "--set", f"{key}={text}"], key)


# -- sort and design: the SI options ------------------------------------------------------------------------------

CELLS = ["a:d0=8um,kS=7uN/m", "b:d0=8um,kS=10uN/m"]
SORT_SI = {"height": ("21um", "um"), "u1": ("4.8mm/s", "mm/s"), "time": ("250s", "s"), "T1": (None, "ms"),
           "viscosity": (None, "mPa*s"), "distance": (None, "um")}
SORT_NUM = {"A": (None, [1.0, math.nextafter(1.0, 0.0)]), "cycles": (None, [])}


def si_values(unit: str) -> list[str]:
    return [f"5e-324{unit}", f"1e-310{unit}", f"1e308{unit}", f"-1e308{unit}", f"1.7976931348623157e308{unit}",
            f"inf{unit}", f"nan{unit}", f"0{unit}", "1e308", "abc", "", "[1.0]", f"1e308{unit}**2"]


def num_values(extra) -> list:
    return [5e-324, 1e308, -1e308, math.inf, math.nan, 0.0, True, [1.0], "abc", "", *extra]


def sort_validate(cli: dict):
    """The sort's validation path: its job, every cell's regime and the parameters of each cell's simulation,
    resolved and prepared as a run is."""
    from softprop.core.simulate import prepare
    from softprop.apps.sorting import SortJob, regimes, simulation_points

    job = SortJob.from_inputs({}, cli, {})
    regs, T1 = regimes(job.study)
    for p in simulation_points(regs, job.method, "quick", None):
        prepare(api.resolve("rbc_stokes", p.kwargs["values"]))
    return [T1, *(r.C1 for r in regs), *(r.T1_over_tR for r in regs)]


def test_sort_si_options():
    base = {"cells": CELLS, "height": "21um", "u1": "4.8mm/s", "time": "250s"}
    args = ["sort", *(x for c in CELLS for x in ("--cell", c)), "--height", "21um", "--u1", "4.8mm/s"]
    for key, (_, unit) in SORT_SI.items():
        for v in si_values(unit):
            cli = {**base, key: v}
            res = outcome(lambda: sort_validate(cli))
            if res[0] == "accepted":
                assert all(math.isfinite(x) and x > 0 for x in res[1]), (key, v, res)
            extra = [] if key in ("height", "u1") else (["--time", "250s"] if key != "time" else [])
            rest = [x for x in args if True]
            if key in ("height", "u1"):
                i = rest.index(f"--{key}")
                rest = rest[:i] + rest[i + 2:] + ["--time", "250s"]
            check_pair(res, [*rest, *extra, f"--{key}", v], key)
    for key, (_, extra_values) in SORT_NUM.items():
        for v in num_values(extra_values):
            cli = {**base, key: v}
            if key == "cycles":
                cli.pop("time")
            res = outcome(lambda: sort_validate(cli))
            text = cli_text(v)
            if text is not None and not isinstance(v, (bool, list)):  # click parses --A and --cycles as floats
                check_pair(res, [*args, *(["--time", "250s"] if key != "cycles" else []), f"--{key}", text], key,
                           same=not isinstance(v, str))
    for field, unit in (("d0", "um"), ("kS", "uN/m"), ("kB", "J")):
        for v in si_values(unit):
            spec = {"d0": "8um", "kS": "7uN/m", field: v}
            cell = "c:" + ",".join(f"{k}={x}" for k, x in spec.items())
            res = outcome(lambda: sort_validate({**base, "cells": [cell]}))
            check_pair(res, ["sort", "--cell", cell, "--height", "21um", "--u1", "4.8mm/s", "--time", "250s"],
                       field)


DESIGN_BASE = {"cells": "a:d0=8um,kS=7uN/m;b:d0=8um,kS=10uN/m", "height": "21um", "max_wall_shear": "1Pa"}
DESIGN_SI = {"height": "um", "max_wall_shear": "Pa", "max_u": "mm/s", "min_section": "ms", "max_frequency": "Hz",
             "channel_length": "mm", "distance": "um", "time": "s", "paper_u1": "mm/s", "paper_T1": "ms",
             "viscosity": "mPa*s"}
DESIGN_NUM = ("min_section_tR", "max_asymmetry", "paper_A", "budget", "steady_tR")


def design_validate(values: dict):
    from softprop.cli import design_value  # the CLI's own reading of a --set value
    from softprop.apps.design import DesignJob, check_job

    job = DesignJob.from_inputs({}, {k: design_value(k, v) if isinstance(v, str) else v for k, v in values.items()},
                                {}, quick=True)
    check_job(job)
    return None


def test_design_si_and_number_options():
    pytest.importorskip("optuna")
    for key in [*DESIGN_SI, *DESIGN_NUM]:
        vals = si_values(DESIGN_SI[key]) if key in DESIGN_SI else [cli_text(v) for v in num_values([])]
        for text in vals:
            values = {**DESIGN_BASE, key: text}
            res = outcome(lambda: design_validate(values))
            args = ["design", "--out", "design-out", *(x for k, v in values.items() for x in ("--set", f"{k}={v}"))]
            check_pair(res, args, key)


def test_design_zeros_are_used_or_refused_never_replaced():
    from softprop.apps.design import DesignJob

    base = {"cells": CELLS, "height": "21 um", "max_wall_shear": "1 Pa"}
    for key, zero in (("distance", "0 um"), ("paper_u1", "0 mm/s"), ("time", "0 s"), ("paper_T1", "0 ms"),
                      ("max_u", "0 mm/s"), ("channel_length", "0 m"), ("max_frequency", "0 Hz")):
        with pytest.raises(ParameterError, match=r"\(0, inf\)") as e:
            DesignJob.from_inputs({**base, key: zero})
        assert e.value.name == key
    job = DesignJob.from_inputs({**base, "min_section": "0 ms"})
    assert job.constraints.min_section_s == 0.0  # 0 is in min_section's range [0, inf): used as given
    for key, text in (("cells", "a:d0=8um,kS=7uN/m;;b:d0=8um,kS=10uN/m"), ("cells", CELLS[0] + ";"),
                      ("pair", "a,"), ("pair", "")):
        cells = [] if key == "cells" else ["--set", f"cells={';'.join(CELLS)}"]
        kind, line = cli_outcome(["design", "--out", "design-out", *cells, "--set", "height=21um",
                                  "--set", "max_wall_shear=1Pa", "--set", f"{key}={text}"])
        assert kind == "refused" and line.startswith(f"{key}: "), line


def test_design_given_storage_is_never_replaced_by_the_default(tmp_path):
    pytest.importorskip("optuna")
    from softprop.apps.design import DesignJob, design

    job = DesignJob.from_inputs({"cells": CELLS, "height": "21 um", "max_wall_shear": "1 Pa"}, quick=True)
    for storage in ("", "design.db", 5):
        with pytest.raises(ParameterError) as e:
            design(job, tmp_path / "d", storage=storage)
        assert e.value.name == "storage"


# -- wrong types at every Python entry point ------------------------------------------------------------------------

WRONG = [[1, 2], True, 5, 1.5, "abc", ("a", 1), b"x", 0, [], False]


def test_api_entry_points_given_wrong_types():
    from softprop.apps import design, orbit, sorting

    ok_cli = {"cells": CELLS, "height": "21um", "u1": "4.8mm/s", "time": "1s"}
    for b in [*WRONG, None]:
        calls = [lambda: api.resolve(b, {}), lambda: api.run(b, {}),
                 lambda: sorting.Study.from_inputs(b, "21um", u1="4.8mm/s", time="250s"),
                 lambda: sorting.Study.from_inputs(CELLS, b, u1="4.8mm/s", time="250s"),
                 lambda: sorting.Study.from_inputs(CELLS, "21um", u1=b, time="250s"),
                 lambda: sorting.Study.from_inputs(CELLS, "21um", u1="4.8mm/s", time=b),
                 lambda: sorting.CellType.parse(b), lambda: sorting.plan(b, simulate=False),
                 lambda: sorting.SortJob.from_inputs({}, {**ok_cli, "cells": b}, {}),
                 lambda: sorting.SortJob.from_inputs({}, ok_cli, {}, method=b if b is not None else "stoke"),
                 lambda: design.DesignJob.from_inputs({"cells": b, "height": "21um", "max_u": "1mm/s"}),
                 lambda: orbit.split_keys({"solver": b}), lambda: orbit.find_orbit(b, {})]
        if b is not None:  # None is "no parameters" for the mappings
            calls += [lambda: api.resolve("minimal", b), lambda: api.resolve("rbc", b), lambda: api.run("minimal", b),
                      lambda: sorting.SortJob.from_inputs(b, {}, {}), lambda: sorting.SortJob.from_inputs({}, b, {}),
                      lambda: sorting.SortJob.from_inputs({}, ok_cli, b), lambda: design.DesignJob.from_inputs(b),
                      lambda: design.DesignJob.from_inputs({}, b), lambda: orbit.split_keys(b),
                      lambda: orbit.build("minimal", b), lambda: orbit.find_orbit("minimal", b),
                      lambda: api.resolve("minimal", {b if isinstance(b, (int, float, bytes)) else "x": 1})]
        for i, call in enumerate(calls):
            try:
                call()
            except ParameterError as e:
                assert e.name and "\n" not in str(e), (b, i, str(e))
            except WouldCompute:
                pass
            else:
                raise AssertionError(f"entry {i} accepted {b!r}")


def test_api_message_is_the_cli_line():
    cases = [("minimal", "dt", "abc"), ("minimal", "w", "1e-300"), ("ring", "kappa", "-1"),
             ("capsule", "kS", "nan"), ("rbc_stokes", "r0", "1e308")]
    for model, key, text in cases:
        with pytest.raises(ParameterError) as e:
            api.run(model, {key: text})
        assert cli_outcome(["run", model, "--set", f"{key}={text}"]) == ("refused", str(e.value))


# -- a repeated key -------------------------------------------------------------------------------------------------

def test_a_repeated_set_key_is_reported_and_the_last_used():
    r = runner.invoke(app, ["theory", "minimal", "--set", "u1=10", "--set", "A=3", "--set", "u1=20", "--json"])
    last = runner.invoke(app, ["theory", "minimal", "--set", "A=3", "--set", "u1=20", "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout) == json.loads(last.stdout)
    assert r.stderr.splitlines() == ["softprop: --set u1 given 2 times (10, 20); using the last (20)"]
    assert last.stderr == ""
    r = runner.invoke(app, ["run", "minimal", "--set", "periods=2", "--set", "periods=5", "--json"])
    assert isinstance(r.exception, WouldCompute)  # the run itself is stubbed here
    assert r.stderr.splitlines()[0] == "softprop: --set periods given 2 times (2, 5); using the last (5)"
    r = runner.invoke(app, ["sort", "--cell", CELLS[0], "--height", "21um", "--u1", "4.8mm/s", "--time", "1s",
                            "--sim", "periods=2", "--sim", "periods=3", "--sim", "periods=4"])
    assert isinstance(r.exception, WouldCompute)
    assert "softprop: --sim periods given 3 times (2, 3, 4); using the last (4)" in r.stderr.splitlines()


def test_a_key_given_twice_in_one_toml_is_refused(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("u1 = 10.0\n[flow]\nu1 = 20.0\n")
    kind, line = cli_outcome(["run", "minimal", "--config", str(p)])
    assert kind == "refused" and line.startswith("u1: is given twice"), line


def test_config_then_set_takes_the_set_value_without_a_note(tmp_path):
    """--set is the documented override of a --config file (docs/reliability.md): no note."""
    p = tmp_path / "c.toml"
    p.write_text("[flow]\nu1 = 10.0\n")
    r = runner.invoke(app, ["theory", "minimal", "--config", str(p), "--set", "u1=20", "--json"])
    last = runner.invoke(app, ["theory", "minimal", "--set", "u1=20", "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout) == json.loads(last.stdout) and r.stderr == ""


# -- small ones: a switch's values in the help, orbit's exit status -------------------------------------------------

def test_a_switch_shows_its_values_not_a_numeric_range():
    r = runner.invoke(app, ["run", "rbc", "--help"])
    line = next(ln for ln in r.stdout.splitlines() if ln.strip().startswith("frozen "))
    assert "true or false" in line and "inf" not in line


def test_an_orbit_that_does_not_converge_exits_1_and_still_writes_its_result(tmp_path, monkeypatch):
    import softprop.core.execute as ex
    import softprop.core.loop as loop

    monkeypatch.setattr(loop, "run", REAL_LOOP_RUN)
    monkeypatch.setattr(ex, "run", REAL_EXECUTE_RUN)
    out = tmp_path / "orb"
    r = runner.invoke(app, ["orbit", "minimal", "--set", "max_maps=1", "--set", "start_periods=0",
                            "--set", "samples_per_period=40", "--set", "multipliers=0", "--json", "--out", str(out)])
    assert r.exit_code == 1, r.output
    res = json.loads(r.stdout)
    assert res["converged"] is False and json.loads((out / "orbit.json").read_text())["converged"] is False
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("softprop: error: ")]
    assert len(errors) == 1 and "not converged" in errors[0] and "max_maps = 1" in errors[0], r.stderr


# -- signals from the first instruction -----------------------------------------------------------------------------

def test_the_console_script_is_the_entry_that_handles_signals_first():
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["softprop"] == "softprop.__main__:main"


@pytest.mark.parametrize("sig,code,name", [(signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")])
def test_a_signal_during_the_start_up_is_one_line(tmp_path, sig, code, name):
    """Within the first half second of `softprop run minimal` (the imports: typer, then numpy, numba): the exit
    status of docs/reliability.md and one line, never a traceback, never a silent exit."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    # `python -m softprop` once the interpreter has started (its own start-up, before any instruction of
    # softprop, takes 20-60 ms on a loaded machine: a signal there is the interpreter's): "up" on stdout, then
    # runpy runs softprop's __main__ as -m does; 500 periods outlast the last delay (3 finished inside 0.5 s on an
    # unloaded machine, and the signal then met a finished run) and stay under max_steps (2000 periods at dt = 2e-5
    # were refused before the run started: on a fast machine that refusal, exit 2, came before the 0.5 s signal)
    script = ("import runpy, sys; sys.stdout.write('up\\n'); sys.stdout.flush(); "
              "sys.argv = ['softprop', 'run', 'minimal', '--set', 'periods=500']; "
              "runpy.run_module('softprop', run_name='__main__', alter_sys=True)")
    for delay in (0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5):
        p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=tmp_path, env=env)
        try:
            assert p.stdout.readline() == "up\n"
            time.sleep(delay)
            p.send_signal(sig)
            _, err = p.communicate(timeout=60)
        finally:
            if p.poll() is None:
                p.kill()
        lines = err.strip().splitlines()
        assert p.returncode == code, (delay, p.returncode, err)
        assert len(lines) == 1 and lines[0].startswith(f"softprop: interrupted ({name})"), (delay, err)
