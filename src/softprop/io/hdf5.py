"""HDF5 trajectory: time, centre, lateral extension, bead snapshots, minima, sections.

Every resolved parameter is stored as a root attribute; the summary as a JSON
string attribute ``summary``.
"""
from __future__ import annotations

import json

import h5py
import numpy as np

from softprop.hydro.stokesian import SECTION_COLUMNS
from softprop.io.atomic import atomic_path


def write_trajectory(path, state, params: dict, summary: dict | None = None) -> None:
    from softprop.io.summary import to_json

    a = state.to_arrays()
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for k, v in params.items():
            f.attrs[k] = "none" if v is None else v
        if summary is not None:
            f.attrs["summary"] = to_json(summary)
        f["time"] = a["sample_t"]
        f["centre"] = a["sample_c"]
        f["dy"] = a["sample_dy"]
        f["snapshots/time"] = a["snap_t"]
        f["snapshots/positions"] = a["snap_x"]
        f["snapshots/positions"].attrs["layout"] = "(n_snapshots, 3, n_beads)"
        f["minima/time"] = a["minima_t"]
        f["minima/x"] = a["minima_x"]
        f["stroboscopic_x"] = a["strobe_x"]
        f["sections"] = a["sections"]
        f["sections"].attrs["columns"] = ",".join(SECTION_COLUMNS)


def read_trajectory(path) -> dict:
    with h5py.File(path, "r") as f:
        out = {k: np.asarray(f[k]) for k in ("time", "centre", "dy", "stroboscopic_x", "sections")}
        out["snapshot_time"] = np.asarray(f["snapshots/time"])
        out["snapshots"] = np.asarray(f["snapshots/positions"])
        out["minima_t"] = np.asarray(f["minima/time"])
        out["minima_x"] = np.asarray(f["minima/x"])
        out["attrs"] = dict(f.attrs)
    return out


def write_nested(path, data: dict) -> None:
    """Write nested figure data to HDF5: dicts become groups, lists of dicts numbered subgroups, numeric lists
    datasets, strings and scalars attributes (written atomically)."""
    def put(g, key, v):
        key = str(key).replace("/", "_")
        if isinstance(v, dict):
            sub = g.create_group(key)
            for k, x in v.items():
                put(sub, k, x)
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v):
            sub = g.create_group(key)
            for i, x in enumerate(v):
                put(sub, i, x)
        elif isinstance(v, (list, tuple)):
            try:
                arr = np.asarray(v, dtype=float)
            except (TypeError, ValueError):
                g.attrs[key] = json.dumps(v)
                return
            g[key] = arr
        elif v is None:
            g.attrs[key] = "none"
        elif isinstance(v, (bool, int, float, str, np.floating, np.integer)):
            g.attrs[key] = v
        else:
            g.attrs[key] = str(v)

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        for k, v in data.items():
            put(f, k, v)
