"""Nothing written through a planted link (issue 30, item 1).

A link planted at any output or lock name of a run's --out folder (or at a sweep cache entry), pointing at a
victim file outside the folder or dangling, is refused on one line with exit 2: the victim is unchanged and no
dangling target is created. The write paths themselves (:mod:`softprop.io.atomic`, the lock) refuse a link
planted after the run's first check, and a planted temporary name is never followed.
"""
import os

import numpy as np
import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.errors import UnsafePathError
from tests.reliability.killing import cli

runner = CliRunner()

TINY = ["--set", "periods=1", "--set", "samples_per_period=20"]
RUN_NAMES = ["summary.json", "trajectory.h5", "xc.png", "checkpoint.npz", "checkpoint.prev.npz", ".softprop.lock",
             "final.vtu", "membrane.pvd", "last_good_state.npz"]
VICTIM = b"DATA\n"


def plant(folder, name, tmp_path, kind):
    """A link at ``folder/name``: to a victim file outside the folder, or dangling (to a name outside it)."""
    folder.mkdir(parents=True, exist_ok=True)
    target = tmp_path / ("victim" if kind == "victim" else "nowhere")
    if kind == "victim":
        target.write_bytes(VICTIM)
    os.symlink(target, folder / name)
    return target


def assert_unharmed(target, kind):
    if kind == "victim":
        assert target.read_bytes() == VICTIM
    else:
        assert not os.path.lexists(target), "a dangling link's target was created"


def assert_one_line_refusal(code, text, path):
    assert code == 2, text
    lines = [ln for ln in text.strip().splitlines() if not ln.startswith("softprop: warning:")]
    assert len(lines) == 1 and "Traceback" not in text, text
    assert lines[0].startswith("softprop: error: ") and str(path) in lines[0] and "symbolic link" in lines[0]


@pytest.mark.parametrize("kind", ["victim", "dangling"])
@pytest.mark.parametrize("name", RUN_NAMES)
def test_run_refuses_a_link_at_every_output_and_lock_name(tmp_path, name, kind):
    out = tmp_path / "d"
    target = plant(out, name, tmp_path, kind)
    r = runner.invoke(app, ["run", "minimal", *TINY, "--out", str(out), "--json"])
    assert_one_line_refusal(r.exit_code, r.output, out / name)
    assert_unharmed(target, kind)
    assert not (out / "summary.json").exists() or name == "summary.json"


@pytest.mark.parametrize("kind", ["victim", "dangling"])
def test_lock_link_reproduction_of_the_issue(tmp_path, kind):
    """The issue's command, as a separate process: `ln -s victim d/.softprop.lock; softprop run minimal --out d`."""
    out = tmp_path / "d"
    target = plant(out, ".softprop.lock", tmp_path, kind)
    r = cli(["run", "minimal", *TINY, "--out", str(out), "--json"])
    assert_one_line_refusal(r.returncode, r.stderr, out / ".softprop.lock")
    assert_unharmed(target, kind)


@pytest.mark.parametrize("kind", ["victim", "dangling"])
def test_membrane_series_folder_link_is_refused(tmp_path, kind):
    """The snapshot folder ``membrane/`` a membrane run creates: a link there would put its files elsewhere."""
    out = tmp_path / "d"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere"
    if kind == "victim":
        elsewhere.mkdir()
        (elsewhere / "snap_00000.vtu").write_bytes(VICTIM)
    os.symlink(elsewhere, out / "membrane")
    r = runner.invoke(app, ["run", "capsule", "--set", "subdivisions=1", *TINY, "--out", str(out), "--json"])
    assert_one_line_refusal(r.exit_code, r.output, out / "membrane")
    if kind == "victim":
        assert [p.name for p in elsewhere.iterdir()] == ["snap_00000.vtu"]
        assert (elsewhere / "snap_00000.vtu").read_bytes() == VICTIM
    else:
        assert not os.path.lexists(elsewhere)


def test_a_hard_link_at_the_lock_name_is_refused(tmp_path):
    from softprop.io.lock import LOCK_NAME, folder_lock

    victim = tmp_path / "victim"
    victim.write_bytes(VICTIM)
    out = tmp_path / "d"
    out.mkdir()
    os.link(victim, out / LOCK_NAME)
    with pytest.raises(UnsafePathError, match="hard links"):
        with folder_lock(out):
            pass
    assert victim.read_bytes() == VICTIM


@pytest.mark.parametrize("kind", ["victim", "dangling"])
def test_sweep_cache_entry_link_is_refused(tmp_path, kind):
    cache = tmp_path / "cache"
    args = ["quasistatic", "minimal", "--T1-tR", "3", "--set", "samples_per_period=20", "--workers", "1",
            "--cache", str(cache), "--json"]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    entries = sorted(cache.glob("*.json"))
    assert entries
    entry = entries[0]
    entry.unlink()
    target = plant(cache, entry.name, tmp_path, kind)
    r = runner.invoke(app, args)
    assert_one_line_refusal(r.exit_code, r.output, entry)
    assert_unharmed(target, kind)


def test_sweep_work_folder_link_is_refused(tmp_path):
    from softprop.core.sweep import run_points

    cache = tmp_path / "cache"
    cache.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    os.symlink(elsewhere, cache / "work")
    with pytest.raises(UnsafePathError, match="symbolic link"):
        run_points([], cache_dir=cache, workers=1)


# --- the write paths themselves (a link planted after the run's first check) ---------------------------------

def writers():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from softprop.io import atomic, checkpoint, hdf5, summary

    fig = plt.figure()
    return {
        "text": ("a.json", lambda p: atomic.write_text(p, "{}")),
        "summary": ("s.json", lambda p: summary.write_summary(p, {"x": 1.0})),
        "png": ("x.png", lambda p: atomic.savefig(fig, p)),
        "checkpoint": ("c.npz", lambda p: checkpoint.save(p, {"x": np.zeros(3)}, config_hash="h", engine="e")),
        "h5": ("n.h5", lambda p: hdf5.write_nested(p, {"a": [1.0, 2.0]})),
    }


@pytest.mark.parametrize("which", ["text", "summary", "png", "checkpoint", "h5"])
@pytest.mark.parametrize("kind", ["victim", "dangling"])
def test_every_writer_refuses_a_link_at_its_name(tmp_path, which, kind):
    name, write = writers()[which]
    target = plant(tmp_path / "d", name, tmp_path, kind)
    with pytest.raises(UnsafePathError) as e:
        write(tmp_path / "d" / name)
    assert str(tmp_path / "d" / name) in str(e.value) and "\n" not in str(e.value)
    assert_unharmed(target, kind)
    assert [p.name for p in (tmp_path / "d").iterdir()] == [name]  # no temporary file left


def test_checkpoint_rotation_refuses_a_link_at_the_previous_name(tmp_path):
    from softprop.io import checkpoint

    d = tmp_path / "d"
    d.mkdir()
    checkpoint.save(d / "c.npz", {"x": np.zeros(3)}, config_hash="h", engine="e")
    target = plant(d, "c.prev.npz", tmp_path, "victim")
    with pytest.raises(UnsafePathError):
        checkpoint.save(d / "c.npz", {"x": np.ones(3)}, config_hash="h", engine="e")
    assert_unharmed(target, "victim")


@pytest.mark.parametrize("which", ["text", "png", "checkpoint", "h5"])
def test_a_planted_temporary_name_is_not_followed(tmp_path, monkeypatch, which):
    """The temporary file is created O_EXCL | O_NOFOLLOW: a link planted at the next temporary name makes the
    creation pick another name; the victim is not written."""
    from softprop.io import atomic

    tokens = iter(["deadbeef", "deadbeef", "cafef00d"])
    monkeypatch.setattr(atomic.secrets, "token_hex", lambda n: next(tokens))
    name, write = writers()[which]
    d = tmp_path / "d"
    d.mkdir()
    planted = atomic.temp_name(d / name)  # consumes the first token: the writer's first try gets this name
    victim = plant(d, planted.name, tmp_path, "victim")
    write(d / name)
    assert_unharmed(victim, "victim")
    assert (d / name).is_file() and not (d / name).is_symlink()
    assert os.path.islink(planted)  # left alone


def test_a_temporary_file_swapped_for_a_link_is_not_renamed_into_place(tmp_path):
    from softprop.io import atomic

    d = tmp_path / "d"
    d.mkdir()
    victim = tmp_path / "victim"
    victim.write_bytes(VICTIM)
    with pytest.raises(UnsafePathError, match="replaced"):
        with atomic.atomic_path(d / "f.vtu") as p:
            tmp = next(q for q in d.iterdir() if q.name.startswith(".f."))
            with open(p, "w") as fh:  # the descriptor's file, whatever its name is now
                fh.write("mine")
            tmp.unlink()
            os.symlink(victim, tmp)
    assert victim.read_bytes() == VICTIM
    assert not (d / "f.vtu").exists()


@pytest.mark.parametrize("name", ["design.db", "design.db-journal", "design.db-wal"])
def test_design_database_link_is_refused(tmp_path, name):
    """SQLite opens its files by name (following links): the default study storage refuses a planted one."""
    from softprop.apps.design import _study_storage

    target = plant(tmp_path / "d", name, tmp_path, "victim")
    with pytest.raises(UnsafePathError):
        _study_storage(tmp_path / "d")
    assert_unharmed(target, "victim")
    assert _study_storage(tmp_path / "ok") == f"sqlite:///{tmp_path / 'ok' / 'design.db'}"
