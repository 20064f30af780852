"""A killed run resumes to exactly the uninterrupted run: every output, bit for bit (issue: nothing lost)."""
import json

import numpy as np
import pytest

from tests.reliability.killing import assert_same_outputs, cli, run_with_kills, strip_timing

MINIMAL = ["run", "minimal", "--set", "periods=6"]
RING_ADAPTIVE = ["run", "ring", "--set", "integrator=dopri5", "--set", "rtol=1e-10", "--set", "periods=6"]
LBM_TINY = ["run", "rbc"] + sum((["--set", f"{k}={v}"] for k, v in dict(
    preset="quick", Sx=24, ny=16, Sz=24, r0=3.0, subdivisions=1, T1=100, periods=6, A=2.0, u1=4e-3,
    drive="pi").items()), [])
# the in-place pattern in single precision, with an odd period (303 steps): checkpoints alternate between the
# parities, one of them with PDFs in the ghost layers
LBM_AA = ["run", "rbc"] + sum((["--set", f"{k}={v}"] for k, v in dict(
    preset="quick", Sx=24, ny=16, Sz=24, r0=3.0, subdivisions=1, T1=101, periods=6, A=2.0, u1=4e-3,
    streaming="aa", precision="single").items()), [])
# the slit engine (steady Stokes, no fluid state) with the stabilised scheme: positions, time and samples resume
SLIT_RKC = ["run", "rbc"] + sum((["--set", f"{k}={v}"] for k, v in dict(
    preset="quick", engine="slit", Sx=24, ny=16, Sz=24, r0=3.0, subdivisions=1, T1=400, periods=6, A=2.0,
    u1=4e-3, integrator="rkc2", dt_over_tR=0.5).items()), [])
CKPT = {"rbc": "checkpoint.npz"}


def reference(args, out):
    p = cli([*args, "--out", str(out), "--json"])
    assert p.returncode == 0, p.stderr
    ref = json.loads(p.stdout)
    return ref, ref["wall_s"] / len(ref["dx"])


def killed(args, out, kills, seed, period_s):
    return run_with_kills(args, out, kills=kills, seed=seed, period_s=period_s,
                          checkpoint=CKPT.get(args[1], "checkpoint.npz"))


@pytest.mark.parametrize("args,kills", [(MINIMAL, 3), (RING_ADAPTIVE, 3), (LBM_TINY, 3), (LBM_AA, 3),
                                        (SLIT_RKC, 3)],
                         ids=["minimal-euler", "ring-dopri5", "lbm-pi-drive", "lbm-aa-single", "slit-rkc2"])
def test_killed_runs_resume_bit_for_bit(tmp_path, args, kills):
    ref, period_s = reference(args, tmp_path / "ref")
    got, applied = killed(args, tmp_path / "killed", kills, len(args), period_s)
    assert len(applied) >= 2, f"only {len(applied)} kill(s) landed before the run finished"
    assert len(got["dx"]) == len(ref["dx"])
    assert strip_timing(got) == strip_timing(ref)
    assert_same_outputs(tmp_path / "ref", tmp_path / "killed")


class Stop(Exception):
    """Raised by the writer :func:`stop_after_checkpoint` adds (a run stopped as if killed)."""


def stop_after_checkpoint(monkeypatch, period: int) -> None:
    """Every run's writers (:func:`softprop.core.writers.standard_writers`, what ``execute`` attaches for an
    output folder) get one more, after the checkpoint writer, that raises :class:`Stop` once ``period`` periods
    are done and checkpointed."""
    from softprop.core import writers as W

    real = W.standard_writers

    class StopAt:
        trigger = W.Periodic(1)

        def write(self, state, engine, summary=None):
            if state.period == period:
                raise Stop

    monkeypatch.setattr(W, "standard_writers", lambda *a, **kw: [*real(*a, **kw), StopAt()])


def ckpt_period(out) -> int:
    with np.load(out / "checkpoint.npz") as d:
        return int(d["period"])


def test_minima_after_resume_are_the_uninterrupted_ones(tmp_path, monkeypatch):
    """The reported case: minimal model, 6 periods, stopped after period 4 and rerun."""
    from softprop.config import RunConfig
    from softprop.core.simulate import simulate

    full = simulate(RunConfig.from_flat("minimal", dict(periods=6)))
    out = tmp_path / "run"
    stop_after_checkpoint(monkeypatch, 4)
    with pytest.raises(Stop):
        simulate(RunConfig.from_flat("minimal", dict(periods=6)), out_dir=out)
    monkeypatch.undo()
    assert ckpt_period(out) == 4  # stopped where asked, with period 4's checkpoint written
    resumed = simulate(RunConfig.from_flat("minimal", dict(periods=6)), out_dir=out)
    assert resumed["dx_minima"] == full["dx_minima"]
    assert resumed["minima_t"] == full["minima_t"]
    assert resumed["dx_minima_over_d0"] == full["dx_minima_over_d0"]
    assert len(full["dx_minima"]) == 5 and np.ptp(np.asarray(full["dx_minima"][1:]) / full["d0"]) < 1e-6
    # counters cover the whole run, not the last process only
    assert resumed["rhs_evaluations"] == full["rhs_evaluations"]
    assert resumed["steps"] == full["steps"]


def test_other_config_into_same_folder_is_refused_and_restart_starts_afresh(tmp_path):
    out = tmp_path / "run"
    assert cli([*MINIMAL, "--set", "periods=2", "--out", str(out), "--json"]).returncode == 0
    longer = cli([*MINIMAL, "--set", "periods=3", "--out", str(out), "--json"])
    assert longer.returncode == 2 and "Traceback" not in longer.stderr
    # (MINIMAL's periods given again: reported on a line of its own, `--set periods given 2 times`)
    errors = [ln for ln in longer.stderr.strip().splitlines() if not ln.startswith("softprop: --set ")]
    assert len(errors) == 1 and "--out" in longer.stderr and "--restart" in longer.stderr
    # a longer run of the same parameters is named as such, with the option that continues it
    assert "--extend" in longer.stderr and "another number of periods" in longer.stderr
    other = cli([*MINIMAL, "--set", "periods=3", "--set", "A=3", "--out", str(out), "--json", "--extend"])
    assert other.returncode == 2 and "another run" in other.stderr and "--extend" not in other.stderr
    fresh = cli([*MINIMAL, "--set", "periods=3", "--out", str(out), "--json", "--restart"])
    assert fresh.returncode == 0, fresh.stderr
    direct = cli([*MINIMAL, "--set", "periods=3", "--json"])
    assert strip_timing(json.loads(fresh.stdout)) == strip_timing(json.loads(direct.stdout))
    # the same value spelled as int or float is the same configuration
    again = cli([*MINIMAL, "--set", "periods=3", "--set", "u1=40", "--set", "T1=0.6", "--out", str(out), "--json"])
    assert again.returncode == 0, again.stderr


@pytest.mark.parametrize("args", [MINIMAL, LBM_AA, SLIT_RKC], ids=["minimal", "lbm-aa-single", "slit-rkc2"])
def test_extended_run_is_the_uninterrupted_longer_run(tmp_path, args):
    """A finished 2-period run continued with --extend to 4 periods gives every output of a 4-period run."""
    ref, _ = reference([*args, "--set", "periods=4"], tmp_path / "ref")
    out = tmp_path / "ext"
    assert cli([*args, "--set", "periods=2", "--out", str(out), "--json"]).returncode == 0
    ext = cli([*args, "--set", "periods=4", "--out", str(out), "--json", "--extend"])
    assert ext.returncode == 0, ext.stderr
    got = json.loads(ext.stdout)
    assert len(got["dx"]) == 4 and strip_timing(got) == strip_timing(ref)
    assert_same_outputs(tmp_path / "ref", out)


def test_extend_refuses_to_shorten_and_conflicting_options(tmp_path):
    out = tmp_path / "run"
    assert cli([*MINIMAL, "--set", "periods=3", "--out", str(out), "--json"]).returncode == 0
    before = (out / "checkpoint.npz").read_bytes()
    cases = {"periods": [*MINIMAL, "--set", "periods=2", "--out", str(out), "--extend"],
             "--extend": [*MINIMAL, "--set", "periods=4", "--out", str(out), "--extend", "--restart"]}
    for name, args in cases.items():
        p = cli(args)
        assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
        errors = [ln for ln in p.stderr.strip().splitlines() if not ln.startswith("softprop: --set ")]  # notes
        assert len(errors) == 1 and f"error: {name}:" in p.stderr, p.stderr
    p = cli([*MINIMAL, "--set", "periods=4", "--extend"])
    assert p.returncode == 2 and "--extend: needs --out" in p.stderr
    # the refused runs left the 3-period checkpoint as it was
    assert (out / "checkpoint.npz").read_bytes() == before


@pytest.mark.slow
@pytest.mark.parametrize("args", [MINIMAL, RING_ADAPTIVE, LBM_TINY], ids=["minimal", "ring-dopri5", "lbm"])
@pytest.mark.parametrize("seed", range(5))
def test_kill_campaign(tmp_path, args, seed):
    """The long campaign: many kills at seeded random moments, every output compared."""
    ref, period_s = reference(args, tmp_path / "ref")
    got, applied = killed(args, tmp_path / "killed", 6, 1000 + seed, period_s)
    assert strip_timing(got) == strip_timing(ref)
    assert_same_outputs(tmp_path / "ref", tmp_path / "killed")


def test_an_interrupted_restart_leaves_nothing_of_the_old_run(tmp_path):
    """--restart discards the old run's files before its first write: killed before its first checkpoint, it leaves
    no old summary, trajectory or plot beside (nothing of) the new state, so neither a plain rerun nor ``load``
    returns the discarded run."""
    from softprop.api import load, run

    out = tmp_path / "run"
    run("minimal", {"periods": 2}, out_dir=out)
    assert {"summary.json", "trajectory.h5", "xc.png", "checkpoint.npz"} <= {p.name for p in out.iterdir()}

    class Killed(Exception):
        pass

    def kill(*args, **kwargs):
        raise Killed  # a kill at the first progress report: inside period 1, before any write of the new run

    with pytest.raises(Killed):
        run("minimal", {"periods": 3, "A": 3.0}, out_dir=out, restart=True, progress=kill)
    left = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert not left & {"summary.json", "trajectory.h5", "xc.png", "checkpoint.npz", "checkpoint.prev.npz"}, left
    with pytest.raises(FileNotFoundError, match="no finished run"):
        load(out)
    # the rerun starts afresh and is the uninterrupted run
    again = run("minimal", {"periods": 3, "A": 3.0}, out_dir=out).summary
    direct = run("minimal", {"periods": 3, "A": 3.0}).summary
    assert strip_timing(again) == strip_timing(direct)
