"""Atomic file writes: every output goes to a temporary name unique to this process, then is renamed.

A reader (or a second run sharing the folder) therefore sees either the old complete file or the new complete
file, never a torn one, and two processes writing the same file cannot interleave their bytes: the last
rename wins whole. The temporary name keeps the target's suffix, so writers that pick a format from the
extension (matplotlib, meshio, h5py) work unchanged.
"""
from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path
from typing import Iterator


def temp_name(path: str | os.PathLike) -> Path:
    """A sibling of ``path`` unique to this process and call: ``.<name>.<pid>.<random>.tmp<suffix>``."""
    path = Path(path)
    return path.with_name(f".{path.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, fsync: bool = False) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it is removed.

    Parameters
    ----------
    path : path
        The final file.
    fsync : bool
        Flush the temporary file to disk before the rename (checkpoints: survive a power cut, not only a kill).
    """
    path = Path(path)
    tmp = temp_name(path)
    try:
        yield tmp
        if fsync:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def savefig(fig, path: str | os.PathLike, **kw) -> None:
    """``fig.savefig(path)`` through a temporary file (the format follows the suffix of ``path``)."""
    path = Path(path)
    kw.setdefault("format", path.suffix.lstrip(".") or None)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kw)
