"""Every command, every class of hostile input (issue 30, item 6): one line on stderr, a documented exit status,
no traceback.

The classes, as hypothesis strategies: values so small or large that a derived quantity overflows or divides by
zero (subnormal and huge floats, in every numeric key and option of every command); input files in another
encoding, with huge fields, nested too deeply, or unbounded (``/dev/zero``, ``/dev/urandom``, a FIFO); paths
longer than the OS takes; environment variables that ``str.isdigit()`` accepts and ``int()`` does not; back-end
option strings that only look right (``--storage``, ``--scheduler``); click's own usage errors (a value of the
wrong type, an unknown option, a missing argument), which printed a four-line usage block.

In-process (typer's CliRunner), with the computing entry points replaced by a stub that raises
:class:`WouldCompute`: an input that gets that far was accepted, which is also a valid outcome (a refusal is
what is under test, not the run). Outcome of every example: accepted, or exit 2 (bad input; 3 and 4 are
documented too) with exactly one line ``softprop: error: ...`` on stderr and no traceback.
"""
from __future__ import annotations

import os
import signal
import stat
from contextlib import contextmanager

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from softprop.cli import app

runner = CliRunner()
FEW = settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
SOME = settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)


class WouldCompute(Exception):
    """Raised where a command would start computing: its inputs were accepted."""


def _stub(*a, **k):
    raise WouldCompute()


@pytest.fixture(scope="module", autouse=True)
def _no_computing(tmp_path_factory):
    """Stubs at the entry points of every computation (the run loop, the sweep, the lattice and slit solvers), in
    a scratch working directory (default output folders land there)."""
    import softprop.core.execute as ex
    import softprop.hydro.slit as slit
    import softprop.lbm.channel as channel
    import softprop.core.sweep as sweep

    old = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ex, "run", _stub)
        mp.setattr(sweep, "run_points", _stub)
        mp.setattr(channel, "Channel", _stub)
        mp.setattr(slit, "SlitStokes", _stub)
        yield
    os.chdir(old)


@contextmanager
def _deadline(seconds: int):
    """Fail instead of hanging (an unbounded input read without a bound would never return)."""
    def _alarm(signum, frame):
        raise AssertionError(f"no answer within {seconds} s")

    prev = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, prev)


def cli(args, env=None):
    with _deadline(120):
        return runner.invoke(app, [str(a) for a in args], prog_name="softprop", env=env)


def assert_one_line(r, codes=(2, 3, 4)):
    """Accepted (it reached a computation, or finished), or refused: ``codes``, one line, no traceback."""
    if isinstance(r.exception, WouldCompute) or (r.exit_code == 0 and r.exception is None):
        return "accepted"
    assert r.exception is None or isinstance(r.exception, SystemExit), \
        f"{type(r.exception).__name__}: {r.exception}"
    assert "Traceback" not in r.output
    err = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code in codes, (r.exit_code, r.output)
    assert len(err) == 1, r.stderr
    assert err[0].startswith("softprop: error: "), err[0]
    return "refused"


# -- values: subnormal, tiny, huge ----------------------------------------------------------------------------

extreme = st.one_of(
    st.sampled_from(["5e-324", "-5e-324", "1e-320", "2.2250738585072014e-308", "1e-310", "1e-300", "1e-200",
                     "1e200", "1e300", "1.7976931348623157e308", "-1e308", "0", "-0", "1e400", "9" * 400]),
    st.floats(min_value=5e-324, max_value=1e-290).map(repr),
    st.floats(min_value=1e290, max_value=1.7e308).map(repr),
    st.floats(min_value=-1e-290, max_value=-5e-324).map(repr),
)
SI = {"height": "um", "u1": "mm/s", "time": "s", "T1": "ms", "viscosity": "mPa*s", "distance": "um"}
DESIGN_SI = {"height": "um", "max_wall_shear": "Pa", "max_u": "mm/s", "min_section": "ms", "max_frequency": "Hz",
             "channel_length": "mm", "distance": "um", "time": "s", "paper_u1": "mm/s", "paper_T1": "ms",
             "viscosity": "mPa*s"}
DESIGN_NUM = ("min_section_tR", "max_asymmetry", "paper_A", "sections", "budget", "refine", "periods",
              "curve_points", "steady_tR", "seed")
SORT_CELLS = ["--cell", "a:d0=8um,kS=7uN/m", "--cell", "b:d0=8um,kS=10uN/m"]
SORT_SI = {"--height": "21um", "--u1": "4.8mm/s", "--time": "250s"}
SORT_BASE = [*SORT_CELLS, *(x for kv in SORT_SI.items() for x in kv)]
DESIGN_BASE = ["--set", "cells=a:d0=8um,kS=7uN/m;b:d0=8um,kS=10uN/m", "--set", "height=21um",
               "--set", "max_wall_shear=1Pa"]


def _numeric_keys(model):
    """The keys of ``model`` that take a number (``softprop run MODEL --help``), and for rbc its groups."""
    from softprop.config import describe

    keys = sorted(d["key"] for d in describe(model) if str(d["type"]).split()[0] in ("int", "float"))
    if model == "rbc":
        from softprop.config.lattice import GROUPS

        keys += list(GROUPS)
    return keys


@SOME
@given(model=st.sampled_from(["minimal", "ring", "capsule", "rbc_stokes", "rbc"]), data=st.data())
def test_run_extreme_value_in_any_numeric_key(model, data):
    key = data.draw(st.sampled_from(_numeric_keys(model)))
    extra = ["--set", "preset=quick"] if model == "rbc" else []
    assert_one_line(cli(["run", model, *extra, "--set", f"{key}={data.draw(extreme)}"]))


@SOME
@given(key=st.sampled_from(_numeric_keys("minimal")), value=extreme)
def test_theory_extreme_value_in_any_key(key, value):
    import json
    import math

    r = cli(["theory", "minimal", "--set", f"{key}={value}", "--json"])
    if assert_one_line(r) == "accepted":  # never a nan (a null in strict JSON) with exit status 0
        numbers = [v for v in json.loads(r.stdout).values() if not isinstance(v, (str, dict))]
        assert all(v is not None and math.isfinite(v) for v in numbers), r.stdout


@SOME
@given(key=st.sampled_from(_numeric_keys("rbc")), value=extreme)
def test_lattice_extreme_value_in_any_key(key, value):
    assert_one_line(cli(["lattice", "--no-measure", "--set", "preset=quick", "--set", f"{key}={value}"]))


@SOME
@given(data=st.data())
def test_sort_extreme_value_in_any_option(data):
    opt = data.draw(st.sampled_from([*SI, "A", "cycles", "d0", "kS", "kB"]))
    v = data.draw(extreme)
    if opt in SI:
        args = [*SORT_CELLS, *(x for kv in {**SORT_SI, f"--{opt}": f"{v}{SI[opt]}"}.items() for x in kv)]
    elif opt in ("A", "cycles"):
        args = [*SORT_BASE, f"--{opt}", v]
    else:
        unit = {"d0": "um", "kS": "uN/m", "kB": "J"}[opt]
        spec = {"d0": "8um", "kS": "7uN/m", opt: f"{v}{unit}"}
        args = ["--cell", "a:" + ",".join(f"{k}={x}" for k, x in spec.items()), *SORT_BASE[2:]]
    assert_one_line(cli(["sort", *args]))


@SOME
@given(data=st.data())
def test_design_extreme_value_in_any_key(data):
    key = data.draw(st.sampled_from([*DESIGN_SI, *DESIGN_NUM]))
    v = data.draw(extreme)
    value = f"{v}{DESIGN_SI[key]}" if key in DESIGN_SI else v
    # the drawn key replaces the base's (a key given twice is reported on a line of its own)
    base = [x for kv in DESIGN_BASE[1::2] if not kv.startswith(f"{key}=") for x in ("--set", kv)]
    assert_one_line(cli(["design", *base, "--set", f"{key}={value}", "--out", "design-out"]))


@FEW
@given(model=st.sampled_from(["minimal", "capsule", "rbc_stokes"]), data=st.data())
def test_quasistatic_extreme_values(model, data):
    if data.draw(st.booleans()):
        args = ["--T1-tR", data.draw(extreme)]
    else:
        args = ["--set", f"{data.draw(st.sampled_from(_numeric_keys(model)))}={data.draw(extreme)}"]
    assert_one_line(cli(["quasistatic", model, *args]))


# -- click's own usage errors, for every command ------------------------------------------------------------------

COMMANDS = {
    "run": ["minimal"], "config": [], "lattice": ["--no-measure"], "theory": ["minimal"],
    "quasistatic": ["minimal"], "figure": [], "reproduce": [], "sort": [], "design": [], "demo": [],
}
TYPED = [("sort", "--A"), ("sort", "--cycles"), ("sort", "--workers"), ("reproduce", "--workers"),
         ("design", "--workers"), ("quasistatic", "--T1-tR"), ("quasistatic", "--workers")]


@SOME
@given(data=st.data())
def test_click_usage_errors_are_one_line(data):
    kind = data.draw(st.sampled_from(["typed", "unknown", "missing", "extra"]))
    junk = data.draw(st.one_of(st.text(min_size=1, max_size=20).filter(lambda t: t.strip() and not t.startswith("-")),
                               st.sampled_from(["foo", "1.5", "1e400x", "--", "[]", "\n", "x\ny"])))
    if kind == "typed":
        cmd, opt = data.draw(st.sampled_from(TYPED))
        args = [cmd, *COMMANDS[cmd], opt, "x" + junk]  # never a number
    elif kind == "unknown":
        cmd = data.draw(st.sampled_from(sorted(COMMANDS)))
        args = [cmd, *COMMANDS[cmd], "--no-such-" + "".join(c for c in junk if c.isalnum())[:8] + "option"]
    elif kind == "missing":
        cmd = data.draw(st.sampled_from(["config", "theory", "quasistatic", "figure"]))
        args = [cmd]
    else:
        cmd = data.draw(st.sampled_from(["lattice", "reproduce", "sort", "design", "demo"]))
        args = [cmd, "unexpected-argument"]
    r = cli(args)
    assert r.exit_code == 2, (args, r.output)
    assert assert_one_line(r, codes=(2,)) == "refused"
    assert "Usage:" not in r.output and "╭" not in r.output


def test_a_bad_option_value_names_the_option_and_the_help():
    r = cli(["sort", "--A", "foo"])
    assert r.exit_code == 2
    assert r.stderr.strip() == ("softprop: error: Invalid value for '--A': Input should be a valid number, unable "
                                "to parse string as a number (see 'softprop sort -h')")


# -- files: encodings, huge fields, nesting, unbounded ------------------------------------------------------------

FILE_COMMANDS = [["run", "minimal"], ["theory", "minimal"], ["lattice", "--no-measure"], ["reproduce"], ["sort"],
                 ["design"], ["quasistatic", "minimal"]]
TOMLS = ['# caf\u00e9 \u00b5m \u65e5\u672c\nu1 = 20\n', '[sort]\ncells = ["a:d0=8\u00b5m,kS=7uN/m"]\n',
         '[reproduce]\nonly = ["fig1"]\n# \u00e9\n', "periods = 2 # \u2014\n"]
ENCODINGS = ["utf-16", "utf-16-le", "utf-32", "latin-1", "cp1252", "shift_jis", "utf-8-sig", "utf-8"]


@SOME
@given(text=st.sampled_from(TOMLS), enc=st.sampled_from(ENCODINGS), command=st.sampled_from(FILE_COMMANDS))
def test_toml_in_any_encoding(tmp_path_factory, text, enc, command):
    p = tmp_path_factory.mktemp("enc") / "c.toml"
    data = text.encode(enc, errors="replace")
    p.write_bytes(data)
    try:
        readable = "\x00" not in data.decode("utf-8-sig")
    except UnicodeDecodeError:
        readable = False
    r = cli([*command, "--config", p])
    outcome = assert_one_line(r)
    if not readable:  # UTF-16/32 (NUL bytes), Latin-1, cp1252, Shift JIS: refused as such, naming --config
        assert outcome == "refused" and "--config" in r.stderr, r.stderr


TRACE_COMMANDS = [lambda p: ["run", "minimal", "--set", f"table={p}"], lambda p: ["theory", "minimal", "--set",
                  f"table={p}"], lambda p: ["sort", *SORT_CELLS, "--height", "21um", "--time", "250s", "--table", p]]


@SOME
@given(enc=st.sampled_from(ENCODINGS), unit=st.sampled_from(["t/T1, u/u1", "t [ms], u [\u00b5m/s]"]),
       field=st.one_of(st.just(1), st.integers(131_073, 300_000)), which=st.integers(0, 2))
def test_trace_in_any_encoding_or_with_a_huge_field(tmp_path_factory, enc, unit, field, which):
    p = tmp_path_factory.mktemp("trace") / "trace.csv"
    big = "1" * field
    p.write_bytes(f"# \u00e9\n{unit}\n0,{big}\n0.5,-1\n1,1\n".encode(enc, errors="replace"))
    assert_one_line(cli(TRACE_COMMANDS[which](p)))


@FEW
@given(depth=st.integers(200, 5000), kind=st.sampled_from(["array", "inline", "dotted"]),
       command=st.sampled_from(FILE_COMMANDS))
def test_deeply_nested_toml(tmp_path_factory, depth, kind, command):
    body = {"array": "a = " + "[" * depth + "]" * depth, "inline": "a = " + "{b = " * depth + "1" + "}" * depth,
            "dotted": "[" + ".".join(["t"] * depth) + "]"}[kind]
    p = tmp_path_factory.mktemp("deep") / "c.toml"
    p.write_text(body + "\n")
    r = cli([*command, "--config", p])
    assert assert_one_line(r) == "refused"


@pytest.mark.parametrize("command", FILE_COMMANDS)
def test_unbounded_and_oversized_inputs_are_refused_by_size(tmp_path, command):
    from softprop.errors import MAX_INPUT_BYTES

    sparse = tmp_path / "huge.toml"
    with open(sparse, "wb") as fh:  # a sparse file: no disk used
        fh.truncate(MAX_INPUT_BYTES + 1)
    for src in ("/dev/zero", str(sparse)):
        r = cli([*command, "--config", src])
        assert assert_one_line(r) == "refused" and "limit" in r.stderr, r.stderr
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # nobody writes: read as empty at once, never a hang
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert_one_line(cli([*command, "--config", fifo]))


def test_random_bytes_and_unbounded_traces(tmp_path):
    for src in ("/dev/zero", "/dev/urandom"):
        for make in TRACE_COMMANDS:
            r = cli(make(src))
            assert assert_one_line(r) == "refused" and "table" in r.stderr, r.stderr


# -- paths the OS does not take ------------------------------------------------------------------------------------

long_paths = st.builds(lambda n, k, tail: "/".join(["d" * n] * k) + tail, st.integers(256, 400), st.integers(1, 3),
                       st.sampled_from(["", ".toml", "/x"])) | \
    st.builds(lambda k: "/".join(["d" * 200] * k), st.integers(21, 40))
PATH_OPTIONS = [["run", "minimal", "--out"], ["figure", "fig1", "--out"], ["reproduce", "--out"],
                ["reproduce", "--cache"], ["demo", "--out"], ["design", *DESIGN_BASE, "--out"],
                ["design", *DESIGN_BASE, "--cache"], ["sort", *SORT_BASE, "--cache"], ["sort", *SORT_BASE, "--sweep"],
                ["quasistatic", "minimal", "--cache"], ["run", "minimal", "--config"], ["sort", *SORT_BASE, "--table"],
                ["design", *DESIGN_BASE, "--storage"]]


@SOME
@given(path=long_paths, where=st.sampled_from(PATH_OPTIONS))
def test_paths_longer_than_the_os_takes(path, where):
    value = f"sqlite:///{path}.db" if where[-1] == "--storage" else path
    r = cli([*where, value])
    assert assert_one_line(r) == "refused", r.output


@pytest.mark.parametrize("where", [["run", "minimal", "--out"], ["figure", "fig1", "--out"], ["reproduce", "--out"],
                                   ["reproduce", "--cache"], ["demo", "--out"], ["design", *DESIGN_BASE, "--out"],
                                   ["sort", *SORT_BASE, "--cache"], ["sort", *SORT_BASE, "--sweep"],
                                   ["quasistatic", "minimal", "--cache"]])
def test_an_empty_folder_name_is_not_the_current_folder(tmp_path, monkeypatch, where):
    """``--out ""`` was ``Path("")``, the current folder: the run wrote there (issue 30, item 8)."""
    monkeypatch.chdir(tmp_path)
    r = cli([*where, ""])
    assert assert_one_line(r, codes=(2,)) == "refused"
    assert "empty path" in r.stderr and where[-1] in r.stderr
    assert list(tmp_path.iterdir()) == []


# -- back-end option strings ---------------------------------------------------------------------------------------

storages = st.one_of(st.sampled_from(["foo://x", "sqlite:", "sqlite:///", "mysql://h/db", "postgresql://u:pw@h/db",
                                      "sqlite:////nonexistent/x.db", "://", "sqlite:////dev/null", "a://b://c",
                                      "sqlite:///" + "x" * 300, "postgresql+nodriver://h/db", "sqlite://:memory:"]),
                     st.text(max_size=12).map(lambda t: t + "://" + t))


@SOME
@given(storage=storages)
def test_storage_urls(storage):
    r = cli(["design", *DESIGN_BASE, "--storage", storage, "--out", "design-storage"])
    if assert_one_line(r) == "refused":
        assert "storage" in r.stderr
        if "u:pw@" in storage:
            assert "pw" not in r.stderr  # a password is never shown


@SOME
@given(address=st.one_of(st.sampled_from(["tcp://", "tcp://h", "tcp://h:0", "tcp://h:99999", "tcp://:1",
                                          "inproc://x", "tls://h:notaport", "tcp://[::1", "ucx://h:-1"]),
                         st.text(max_size=20)),
       command=st.sampled_from([["reproduce"], ["design", *DESIGN_BASE]]))
def test_scheduler_addresses(address, command):
    r = cli([*command, "--scheduler", address])
    if assert_one_line(r) == "refused":
        assert "scheduler" in r.stderr


# -- environment variables read with str.isdigit() ----------------------------------------------------------------

odd_numbers = st.one_of(st.sampled_from(["\u00b2", "\u0661", "\u0663", "9" * 5000, "1e3", "-1", "0", "2.0", " ",
                                         "\U0001d7da", "0x2", "+2"]),
                        st.text(max_size=6).filter(lambda t: "\x00" not in t))  # an environment holds no NUL


@SOME
@given(value=odd_numbers)
def test_env_int(monkeypatch, value):
    from softprop.errors import ParameterError, env_int

    monkeypatch.setenv("SOFTPROP_TEST_THREADS", value)
    try:
        n = env_int("SOFTPROP_TEST_THREADS", 1, 1, 1024)
    except ParameterError as e:
        assert e.name == "SOFTPROP_TEST_THREADS" and "\n" not in str(e) and len(str(e)) < 200
    else:
        assert 1 <= n <= 1024 and (value.strip() == "" or int(value.strip()) == n)


LBM_RUN = ["run", "rbc", "--set", "preset=quick"]
SLIT_RUN = [*LBM_RUN, "--set", "engine=slit"]


@pytest.mark.parametrize("var,args,value", [
    ("SOFTPROP_LBM_THREADS", LBM_RUN, "0"), ("SOFTPROP_LBM_THREADS", LBM_RUN, "x"),
    ("SOFTPROP_LBM_THREADS", LBM_RUN, "\u00b2"), ("SOFTPROP_LBM_THREADS", LBM_RUN, "9" * 5000),
    ("SOFTPROP_SLIT_THREADS", SLIT_RUN, "0"), ("SOFTPROP_SLIT_THREADS", SLIT_RUN, "\u00b2"),
    ("SOFTPROP_SLIT_THREADS", SLIT_RUN, "9" * 5000),
])
def test_thread_variables_through_the_cli(var, args, value):
    r = cli(args, env={var: value})
    assert assert_one_line(r, codes=(2,)) == "refused" and var in r.stderr
