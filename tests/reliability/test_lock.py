"""One run per output folder: a second run in a folder another process is running in is refused on one line."""
import errno
import os
import signal
import subprocess
import sys

import pytest

from softprop.errors import ParameterError
from softprop.io.lock import LOCK_NAME, folder_lock
from tests.reliability.killing import cli

HOLD = ("import sys, time\nfrom softprop.io.lock import folder_lock\n"
        "with folder_lock(sys.argv[1]):\n    print('held', flush=True)\n    time.sleep(120)\n")


def test_second_lock_is_refused_until_the_first_is_released(tmp_path):
    with folder_lock(tmp_path):
        assert f"pid {os.getpid()}" in (tmp_path / LOCK_NAME).read_text()
        # flock conflicts between open file descriptions, so a second taker in this process is refused too
        with pytest.raises(ParameterError) as e:
            with folder_lock(tmp_path, name="work_dir"):
                pass
        msg = str(e.value)
        assert msg.startswith("work_dir: ") and "in use" in msg and f"pid {os.getpid()}" in msg
        assert "\n" not in msg
    with folder_lock(tmp_path):  # released at the end of the block
        pass


def test_cli_refuses_a_folder_in_use_and_a_killed_holder_leaves_no_lock(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        busy = cli(["run", "minimal", "--set", "periods=1", "--out", str(out), "--json"])
        assert busy.returncode == 2, busy.stderr
        lines = busy.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in busy.stderr
        assert lines[0].startswith("softprop: error: --out: ") and f"pid {holder.pid}" in lines[0]
        assert not (out / "summary.json").exists()  # the refused run wrote nothing
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # the kernel dropped the killed holder's lock: the folder is free, its note file notwithstanding
    assert (out / LOCK_NAME).exists()
    done = cli(["run", "minimal", "--set", "periods=1", "--out", str(out), "--json"])
    assert done.returncode == 0, done.stderr
    assert (out / "summary.json").exists()


def test_a_file_system_without_flock_runs_unlocked(tmp_path, monkeypatch):
    import fcntl

    def unsupported(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", unsupported)
    with folder_lock(tmp_path):
        with folder_lock(tmp_path):  # nothing to conflict with: both go ahead, as before the lock existed
            pass
