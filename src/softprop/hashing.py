"""One normal form for hashing parameter sets: checkpoint config hashes and sweep cache keys.

Two spellings of the same parameters hash alike: keys are sorted, tuples are lists, numpy scalars and arrays are
Python numbers and lists, a float with an integral value is that integer (``40`` and ``40.0`` are one value),
and non-finite floats are their text (JSON has no NaN).
"""
from __future__ import annotations

import hashlib
import json
import math
from typing import Any


def normal_form(obj: Any) -> Any:
    """The JSON-stable normal form of ``obj`` (see the module docstring)."""
    if isinstance(obj, dict):
        return {str(k): normal_form(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [normal_form(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy scalars and arrays
        return normal_form(obj.tolist())
    if isinstance(obj, float):
        if not math.isfinite(obj):
            return repr(obj)
        if obj == int(obj) and abs(obj) < 2**53:
            return int(obj)
    return obj


def digest(obj: Any, length: int = 16) -> str:
    """SHA-256 (``length`` hex digits) of ``obj`` in its normal form."""
    blob = json.dumps(normal_form(obj), sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:length]
