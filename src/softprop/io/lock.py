"""One run per output folder: an advisory lock held for the whole run.

Two runs in one folder (a run started twice by hand, two sweeps sharing a cache, a task that a cluster scheduler
re-submitted while its first copy still runs) would each resume from the other's checkpoints and write the same
HDF5 trajectory; atomic writes (:mod:`softprop.io.atomic`) keep every file whole but not the run's history
consistent. :func:`folder_lock` takes an exclusive ``flock`` on ``<folder>/.softprop.lock`` and refuses, on one
line, a folder whose lock another process holds.

The kernel drops the lock when its holder exits in any way (SIGKILL included), so a killed run never leaves a
stale lock: the file that stays behind is only a note of its last holder. Where the file system does not support
``flock`` (some Lustre mounts without ``-o flock``) or on a platform without :mod:`fcntl`, the run goes ahead
unlocked, as it did before the lock existed.
"""
from __future__ import annotations

import contextlib
import errno
import os
import socket
import time
from pathlib import Path
from typing import Iterator

from softprop.errors import ParameterError

#: the lock file's name inside an output folder
LOCK_NAME = ".softprop.lock"


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike, name: str = "--out") -> Iterator[None]:
    """Hold the run lock of ``folder`` (which must exist) for the ``with`` block.

    Parameters
    ----------
    folder : path
        The output folder.
    name : str
        The parameter that chose the folder, for the error message.

    Raises
    ------
    ParameterError
        Another process holds the folder's lock; the message names its pid and host as the holder recorded them.
    """
    try:
        import fcntl
    except ImportError:  # not POSIX: no advisory locks to take
        yield
        return
    path = Path(folder) / LOCK_NAME
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            locked = True
        except OSError as e:
            if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                locked = False  # flock unsupported here (ENOLCK, ENOSYS, EINVAL): run unlocked
            else:
                holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "unknown"
                raise ParameterError(name, f"{Path(folder)} is in use by another softprop run ({holder}); wait "
                                           f"for it to end or choose a folder no run is using") from None
        if locked:
            note = f"pid {os.getpid()} on {socket.gethostname()} since {time.strftime('%Y-%m-%d %H:%M:%S')}"
            os.ftruncate(fd, 0)
            os.pwrite(fd, note.encode(), 0)
        yield
    finally:
        os.close(fd)  # closing the only descriptor releases the flock
