"""The typed result of a run in the Python API (beside the summary dict of the JSON contract)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from softprop.core.state import RunState


@dataclass(frozen=True)
class Result:
    """One finished run: its summary (keys of :data:`softprop.core.summary.KEYS`), final state and folder.

    Attributes
    ----------
    summary : dict
        The summary dict (what ``softprop run --json`` prints).
    state : RunState or None
        The final run state (positions, samples, minima, sections) when the run happened in this process.
    out_dir : Path or None
        The output folder, if the run wrote one.
    """

    summary: dict
    state: RunState | None = None
    out_dir: Path | None = None

    def __getitem__(self, key: str):
        return self.summary[key]

    @property
    def model(self) -> str:
        return self.summary["model"]

    @property
    def engine(self) -> str:
        return self.summary["engine"]

    @property
    def d0(self) -> float:
        """Undeformed diameter (simulation units)."""
        return self.summary["d0"]

    @property
    def dx_over_d0(self) -> float:
        """Net step of the last period over d0 (stroboscopic)."""
        return self.summary["dx_over_d0"]

    @property
    def dx(self) -> np.ndarray:
        """Net step per period (stroboscopic), (P,), simulation length units."""
        return np.asarray(self.summary["dx"], float)

    @property
    def C1(self) -> float:
        return self.summary["C1"]

    @property
    def C2(self) -> float:
        return self.summary["C2"]

    @property
    def chi(self) -> float:
        return self.summary["chi"]

    @property
    def t_R(self) -> float:
        return self.summary["t_R"]

    def to_json(self) -> str:
        """The summary as strict JSON (NaN and inf as null), as ``softprop run --json`` prints it."""
        from softprop.io.summary import to_json

        return to_json(self.summary)

    def trajectory(self) -> dict:
        """The trajectory arrays: ``time (T,), centre (T, 3), dy (T,), snapshot_time (S,), snapshots (S, 3, N),
        minima_t, minima_x, stroboscopic_x, sections`` -- from the state of this process's run, else from the
        folder's ``trajectory.h5``."""
        if self.state is not None:
            a = self.state.to_arrays()
            return {"time": a["sample_t"], "centre": a["sample_c"], "dy": a["sample_dy"],
                    "snapshot_time": a["snap_t"], "snapshots": a["snap_x"], "minima_t": a["minima_t"],
                    "minima_x": a["minima_x"], "stroboscopic_x": a["strobe_x"], "sections": a["sections"]}
        if self.out_dir is None:
            raise ValueError("this result has neither a run state nor an output folder")
        from softprop.core.writers import TRAJECTORY
        from softprop.io.hdf5 import read_trajectory

        tr = read_trajectory(self.out_dir / TRAJECTORY)
        tr.pop("attrs")
        return tr

    @classmethod
    def load(cls, out_dir) -> "Result":
        """The result of a finished run from its output folder (``summary.json``)."""
        import json

        from softprop.core.writers import SUMMARY

        out = Path(out_dir)
        return cls(summary=json.loads((out / SUMMARY).read_text()), out_dir=out)
