"""Progress of long commands: :class:`LazyProgress`, a rich bar for one run that appears only once the run has taken
> 2 s, on a terminal; :class:`PointLines`, a line per finished sweep point with the time left (``sort``, ``design``)."""
from __future__ import annotations

import time


class LazyProgress:
    """A rich progress bar that appears only once a run has taken > 2 s, on a TTY."""

    def __init__(self, label: str, enabled: bool):
        self.label = label
        self.enabled = enabled
        self.t0 = time.perf_counter()
        self.bar = None
        self.task = None

    def __call__(self, frac: float):
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.t0 < 2.0:
                return
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(TextColumn(self.label), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                                TimeRemainingColumn(), transient=True)
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=1.0)
        self.bar.update(self.task, completed=frac)

    def close(self):
        if self.bar is not None:
            self.bar.stop()


def _duration(s: float) -> str:
    """A duration in words: ``42 s``, ``3.5 min``, ``1.2 h``."""
    if s < 100:
        return f"{s:.0f} s"
    if s < 6000:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


class PointLines:
    """One line per finished sweep point: ``[i/n] LABEL: point: state (wall); elapsed E, about L left``.

    An ``on_done(point, record, from_cache)`` for :func:`softprop.core.sweep.run_points`, printed through ``write`` (a
    function of one line: the CLI writes to stderr). The time left is the wall time elapsed since :meth:`start`
    (or the construction) per computed point, times the points left: with several workers in parallel the elapsed
    wall time already counts them. Cached points are counted, not timed. Lines, not a
    redrawn display: each point leaves one line, also where stderr is a pipe or a log file.
    """

    def __init__(self, total: int, write, label: str = "", clock=time.perf_counter):
        self.total, self.write, self.label, self.clock = int(total), write, label, clock
        self.t0 = clock()
        self.done = 0
        self.computed = 0
        self.cached = 0

    def start(self) -> None:
        """Say how many points there are; the elapsed time and the estimate count from here."""
        self.t0 = self.clock()
        self.write(f"{self.label + ': ' if self.label else ''}{self.total} point(s), cached ones read back; a line "
                   "per finished point")

    def __call__(self, point, rec: dict, cached: bool) -> None:
        self.done += 1
        if cached:
            self.cached += 1
            state = "cached"
        else:
            self.computed += 1
            state = rec.get("status", "done")
            if rec.get("wall_s") is not None:
                state += f" in {_duration(float(rec['wall_s']))}"
        elapsed = self.clock() - self.t0
        todo_left = max(self.total - self.done, 0)
        if todo_left == 0:
            left = "done"
        elif self.computed:
            left = f"about {_duration(elapsed / self.computed * todo_left)} left"
        else:
            left = "time left not known yet"
        name = getattr(point, "label", "") or getattr(point, "key", "")
        self.write(f"[{self.done}/{self.total}] {self.label + ': ' if self.label else ''}{name}: {state}; "
                   f"elapsed {_duration(elapsed)}, {left}")
