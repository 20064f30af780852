"""JSON summaries (the CLI contract)."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np


def _clean(o):
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def to_json(summary: dict) -> str:
    """Serialise with NaN/inf as null (strict JSON)."""
    return json.dumps(_clean(summary), indent=1, allow_nan=False)


def write_summary(path, summary: dict) -> None:
    path = Path(path)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(to_json(summary))
    os.replace(tmp, path)
