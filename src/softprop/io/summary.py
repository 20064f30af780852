"""JSON summaries (the CLI contract)."""
from __future__ import annotations

import json
import math

import numpy as np

from softprop.io.atomic import write_text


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
    """Write the summary JSON atomically."""
    write_text(path, to_json(summary) + "\n")
