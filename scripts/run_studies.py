"""Run or resume committed long studies, a fixed number at a time (one per core), each as its own process.

    python scripts/run_studies.py bim_r45_C12 bim_r45_C03 bim_r45_C015 bim_r45_C06 [--jobs 2] [--dry-run]

Each case runs as ``python -m benchmarks.walled_controls --out studies/walled_controls_CASE.json --keep --case
CASE`` with one numba thread (studies/README.md), its output in logs/run_CASE.log; a case whose row is already in
its JSON is finished and skipped, any other resumes from its committed checkpoint (studies/walled_runs/CASE). When
one process ends the next case starts, so a session's cores stay busy. The script waits for its processes; run it
in the background (``setsid nohup python scripts/run_studies.py ... &``). A killed queue is restarted by the same
command: the runs resume from their last checkpoints.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def result_path(case: str) -> Path:
    return ROOT / "studies" / f"walled_controls_{case}.json"


def finished(case: str) -> bool:
    """Whether the case's row is in its study JSON (walled_controls writes it when the last period ends)."""
    path = result_path(case)
    if not path.is_file():
        return False
    try:
        return case in json.loads(path.read_text())
    except ValueError:
        return False


def command(case: str) -> list[str]:
    return [sys.executable, "-m", "benchmarks.walled_controls", "--out", str(result_path(case).relative_to(ROOT)),
            "--keep", "--case", case]


def main(argv=None) -> int:
    from benchmarks.walled_controls import CASES

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("cases", nargs="+", help="walled_controls cases, run in this order")
    ap.add_argument("--jobs", type=int, default=2, help="processes at once (one per core; default 2)")
    ap.add_argument("--dry-run", action="store_true", help="print what would run, start nothing")
    args = ap.parse_args(argv)
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        print(f"cases: not in benchmarks/walled_controls.py: {', '.join(unknown)}", file=sys.stderr)
        return 2
    if args.jobs < 1:
        print(f"--jobs: must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    todo = [c for c in args.cases if not finished(c)]
    for c in args.cases:
        if c not in todo:
            print(f"{c}: finished (its row is in {result_path(c).relative_to(ROOT)})", flush=True)
    if args.dry_run:
        for c in todo:
            print(" ".join(command(c)))
        return 0
    env = {**os.environ, "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS", "1")}
    (ROOT / "logs").mkdir(exist_ok=True)
    running: dict[str, subprocess.Popen] = {}
    failed = []
    while todo or running:
        while todo and len(running) < args.jobs:
            case = todo.pop(0)
            with open(ROOT / "logs" / f"run_{case}.log", "a") as log:
                running[case] = subprocess.Popen(command(case), cwd=ROOT, env=env, stdout=log,
                                                 stderr=subprocess.STDOUT)
            print(f"{case}: started (pid {running[case].pid})", flush=True)
        time.sleep(5)
        for case, p in list(running.items()):
            if p.poll() is not None:
                del running[case]
                print(f"{case}: ended, exit {p.returncode}", flush=True)
                if p.returncode != 0:
                    failed.append(case)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
