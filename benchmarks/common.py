"""Helpers the benchmark scripts share: the best-of-N timer and the marked blocks of the docs that a benchmark
regenerates from its JSON (``<!-- MARK -->`` ... ``<!-- /MARK -->``)."""
from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np


def best_of(fn, repeat: int) -> float:
    """The shortest of ``repeat`` wall times of ``fn()`` (s), after one call that compiles and warms caches."""
    fn()
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def marked_block(mark: str, body: str) -> str:
    """``body`` between the docs markers of ``mark``."""
    return f"<!-- {mark} -->\n{body}\n<!-- /{mark} -->"


def write_blocks_from_json(doc: Path, json_path, tables: dict) -> None:
    """Regenerate the page ``doc``'s marked blocks from a benchmark's JSON: ``tables`` maps each block's mark to
    the function that renders its body from the loaded JSON (the ``--docs`` step of a benchmark)."""
    import json

    data = json.loads(Path(json_path).read_text())
    for mark, render in tables.items():
        write_marked_block(doc, mark, render(data))


def write_marked_block(doc: Path, mark: str, body: str) -> None:
    """Replace the block of ``mark`` in the page ``doc`` by ``body`` (the page must have the block)."""
    text = Path(doc).read_text()
    pat = re.compile(rf"<!-- {re.escape(mark)} -->.*?<!-- /{re.escape(mark)} -->", re.S)
    if not pat.search(text):
        raise SystemExit(f"{doc} has no <!-- {mark} --> block")
    Path(doc).write_text(pat.sub(lambda m: marked_block(mark, body), text))
