"""``softprop reproduce``: every figure's sweep on one (Dask) pool with the point cache, then figures, data and a
report that puts each figure beside the paper's caption, the paper's claims tested on the data, and the known
deviations."""
from __future__ import annotations

import json
import math
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Any

from softprop.errors import ParameterError, did_you_mean
from softprop.apps.experiments import FIGURES
from softprop.io.atomic import safe_mkdir, write_text

#: the figures in the report's order (the experiments' registry)
ORDER = FIGURES


def module(name: str):
    import importlib

    if name not in ORDER:
        raise ParameterError("only", f"must be a comma-separated subset of {','.join(ORDER)}, got {name!r}"
                             + did_you_mean(name, ORDER))
    return importlib.import_module(f"softprop.apps.experiments.{name}")


def check_figure_params(name: str, params: Any) -> dict:
    """Validate one figure's table of a reproduce config; a one-line ParameterError naming ``[name] key``.

    ``quick`` must be a boolean. A figure module with a ``PARAMS`` declaration (kinds ``float``, ``float_list``,
    ``table_of_float_lists``) accepts exactly those keys; the lattice and RBC figures pass their other keys on
    to the model's own validated config (``softprop run rbc`` / ``rbc_stokes`` keys).
    """
    if not isinstance(params, dict):
        raise ParameterError(name, f"must be a table [{name}] of the figure's parameters, got {params!r}")
    decl = getattr(module(name), "PARAMS", None)
    out = dict(params)
    for k, v in params.items():
        where = f"[{name}] {k}"
        if k == "quick":
            if not isinstance(v, bool):
                raise ParameterError(where, f"must be true or false, got {v!r}")
            continue
        if decl is None:
            continue
        if k not in decl:
            raise ParameterError(where, "unknown key; valid: " + ", ".join(sorted(decl)))
        out[k] = _check_kind(where, v, decl[k])
    return out


def _number(where: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(where, f"must be a finite number, got {v!r}")
    return float(v)


def _check_kind(where: str, v, kind: str):
    if kind == "float":
        return _number(where, v)
    if kind == "float_list":
        if not isinstance(v, list) or not v:
            raise ParameterError(where, f"must be a non-empty list of numbers, got {v!r}")
        return [_number(where, x) for x in v]
    if kind == "table_of_float_lists":
        if not isinstance(v, dict):
            raise ParameterError(where, f"must be a table of lists of numbers, got {v!r}")
        return {kk: _check_kind(f"{where}.{kk}", vv, "float_list") for kk, vv in v.items()}
    raise AssertionError(kind)  # pragma: no cover - a declaration error in a figure module


def read_config(values: dict) -> tuple[bool | None, list[str] | None, dict]:
    """(quick, only, per-figure overrides) of a reproduce TOML, every table and key validated."""
    unknown = set(values) - set(ORDER) - {"reproduce"}
    if unknown:
        raise ParameterError(sorted(unknown)[0], f"tables must be figure names {', '.join(ORDER)} or [reproduce]")
    top = values.get("reproduce", {})
    if not isinstance(top, dict):
        raise ParameterError("reproduce", f"must be a table [reproduce], got {top!r}")
    bad = set(top) - {"quick", "only"}
    if bad:
        raise ParameterError(f"[reproduce] {sorted(bad)[0]}", "unknown key; valid: only, quick")
    quick = top.get("quick")
    if quick is not None and not isinstance(quick, bool):
        raise ParameterError("[reproduce] quick", f"must be true or false, got {quick!r}")
    only = top.get("only")
    if only is not None:
        if not isinstance(only, list) or not only or not all(isinstance(n, str) for n in only):
            raise ParameterError("[reproduce] only", f"must be a non-empty list of figure names, got {only!r}")
        for n in only:
            module(n)
    overrides = {n: check_figure_params(n, v) for n, v in values.items() if n != "reproduce"}
    for n, params in overrides.items():  # the model-level keys: build the points (cheap), computing nothing
        figure_points(n, {"quick": True if quick is None else quick, **params})
    return quick, only, overrides


def figure_points(name: str, params: dict) -> list:
    """The sweep points of one figure; a parameter the figure's model refuses is named as ``[name] key``."""
    try:
        return module(name).points(params)
    except ParameterError as e:
        raise ParameterError(f"[{name}] {e.name}", str(e).partition(": ")[2]) from None
    except (TypeError, ValueError, KeyError) as e:
        raise ParameterError(f"[{name}]", f"invalid parameters ({type(e).__name__}: {e})") from None


def _on_fluid_lattice(resolved: dict) -> bool:
    """Does a walled point (its resolved parameters) step a fluid lattice (not the slit engine)?"""
    from softprop.config import DEFAULT_ENGINE
    from softprop.engines import fluid_lattice_engines

    return resolved.get("engine", DEFAULT_ENGINE) in fluid_lattice_engines()


def lattice_updates(points: list) -> tuple[int, float]:
    """(number, node updates) of the walled-lattice points among ``points``, each point counted once (Fig. 1's run
    is also a Fig. 5 point, the sickle example's lattice rows are Fig. 5's): the size of a run before it starts.
    A four-cell run (Fig. S1) counts its lattice once."""
    from softprop.config import RbcLbmConfig, walled_fields
    from softprop.config.lattice import plan

    seen: dict[str, float] = {}
    fields = walled_fields()
    for p in points:
        r = dict(p.resolved or {})
        if (r.pop("model", None) not in ("rbc", "rbc-suspension") or p.key in seen
                or not _on_fluid_lattice(r)):
            continue  # not a lattice point (a Stokesian one, or a walled run on the slit engine)
        cfg = RbcLbmConfig(**{k: v for k, v in r.items() if k in fields})
        seen[p.key] = float(plan(cfg)["node_updates"])
    return len(seen), sum(seen.values())


def parse_only(text: str | None) -> list[str] | None:
    """The figure names of ``--only A,B`` (None: all); an empty or unknown name is refused."""
    if text is None:
        return None
    names = [n.strip() for n in text.split(",")]
    if not any(names) or not all(names):
        raise ParameterError("only", f"must be a comma-separated subset of {','.join(ORDER)}, got {text!r}")
    for n in names:
        module(n)
    return names


def _progress(groups: dict[str, int], total: int, enabled: bool, point_groups: dict[str, list[str]]):
    """A per-figure and overall progress display; a line per point on stderr when not on a terminal."""
    if enabled:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        bar = Progress(TextColumn("{task.description:>8}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        tasks = {g: bar.add_task(g, total=n) for g, n in groups.items()}
        overall = bar.add_task("all", total=total)
        bar.start()

        def on_done(point, rec, cached):
            for g in point_groups.get(point.key, [point.group]):
                bar.advance(tasks[g])
            bar.advance(overall)

        return on_done, bar.stop
    done = [0]

    def on_done(point, rec, cached):
        done[0] += 1
        state = "cached" if cached else rec["status"]
        wall = "" if cached or rec.get("wall_s") is None else f" {rec['wall_s']:.0f} s"
        print(f"[{done[0]}/{total}] {point.group}: {point.label}: {state}{wall}", file=sys.stderr, flush=True)

    return on_done, lambda: None


def reproduce(quick: bool = True, only: list[str] | None = None, scheduler: str | None = None,
              out: Path = Path("softprop-reproduce"), workers: int | None = None, cache_dir: Path | None = None,
              progress: bool = False, overrides: dict | None = None) -> dict:
    """Run the selected figures; write ``figures/``, ``data/`` and ``report.md`` under ``out``.

    ``overrides`` maps a figure name to extra parameters of its ``points``/``assemble`` (tests use it for tiny
    grids). Returns the report's data (per figure: result, checks, failed points).
    """
    from softprop.io.hdf5 import write_nested
    from softprop.io.summary import to_json
    from softprop.core.sweep import run_points

    names = list(only or ORDER)
    mods = {n: module(n) for n in names}
    out = Path(out)
    cache = Path(cache_dir) if cache_dir is not None else out / "cache"
    params = {n: {"quick": quick, **check_figure_params(n, (overrides or {}).get(n, {}))} for n in names}
    pts = {n: figure_points(n, params[n]) for n in names}
    point_groups: dict[str, list[str]] = {}  # a point shared by figures advances each figure's bar
    for n in names:
        for p in pts[n]:
            point_groups.setdefault(p.key, [])
            if n not in point_groups[p.key]:
                point_groups[p.key].append(n)
    all_pts = [p for n in names for p in pts[n]]
    if not quick:
        from softprop.config.lattice import CPU_CORE_MLUPS

        n_lat, updates = lattice_updates(all_pts)
        if n_lat:
            warnings.warn(f"--full runs {n_lat} walled-lattice point(s) at the paper's lattice, {updates:.3g} node "
                          f"updates: about {updates / (CPU_CORE_MLUPS * 1e6 * 3600):.0f} core-hours at "
                          f"{CPU_CORE_MLUPS} MLUPS (one CPU core, measured; docs/performance.md); the points are "
                          "cached, a killed run continues", stacklevel=2)
        slit = {p.key: p.resolved for p in all_pts if (p.resolved or {}).get("model") == "rbc"
                and not _on_fluid_lattice(p.resolved)}
        if slit:
            periods = sum(int(r["periods"]) for r in slit.values())
            r0 = ", ".join(sorted({f"{float(r['r0']):g}" for r in slit.values()}))
            warnings.warn(f"--full runs {len(slit)} walled slit-engine point(s) at r0 = {r0}, {periods} periods in "
                          "all: at r0 = 9 about 6 minutes per period and point on one core (the walled study's "
                          "runs, docs/slit.md); the points are cached, a killed run continues", stacklevel=2)
    unique = {p.key: p for p in all_pts}
    counts = {n: len({p.key for p in pts[n]}) for n in names}
    on_done, stop = _progress(counts, len(unique), progress, point_groups)
    # longest first (the four-cell run, then the single RBCs, then the seconds-long Stokesian points): with as
    # many workers as cores the sweep then ends when the longest chain does
    rank = {"suspension_point": 0, "rbc_lbm_row": 1, "rbc_stokes_row": 2}
    order = sorted(unique.values(), key=lambda p: rank.get(p.fn.rpartition(":")[2], 3))
    t0 = time.perf_counter()
    try:
        sw = run_points(order, cache_dir=cache, client=scheduler, workers=workers, on_done=on_done)
    finally:
        stop()
    by_key = {r["key"]: r for r in sw.records}
    figs_dir, data_dir = out / "figures", out / "data"
    safe_mkdir(data_dir)
    report = {"quick": quick, "figures": {}, "computed": sw.computed, "cached": sw.cached,
              "sweep_wall_s": sw.wall_s, "points": len(unique), "machine": platform.platform(),
              "python": sys.version.split()[0]}
    for n in names:
        recs = [by_key[p.key] for p in pts[n]]
        results = [r.get("result") if r.get("status") == "ok" else None for r in recs]
        entry = {"failed_points": [{k: r.get(k) for k in ("label", "params", "error", "traceback")}
                                   for r in recs if r.get("status") != "ok"]}
        try:
            res = mods[n].assemble(params[n], results)
            entry["checks"] = mods[n].checks(res)
            res["checks"] = entry["checks"]
            res["failed_points"] = entry["failed_points"]
            write_text(data_dir / f"{n}.json", to_json(res))
            write_nested(data_dir / f"{n}.h5", res)
            entry["paths"] = [str(p) for p in mods[n].plot(res, figs_dir)]
            entry["caption"] = res.get("caption", "")
            entry["result"] = res
        except Exception as e:  # a figure that cannot be assembled is reported, the others still are
            import traceback

            entry.update(error=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(), checks=[])
        entry["point_wall_s"] = sum((r.get("wall_s") or 0.0) for r in recs)
        report["figures"][n] = entry
    report["wall_s"] = time.perf_counter() - t0
    write_report(report, out)
    summary = {n: {k: v for k, v in e.items() if k != "result"} for n, e in report["figures"].items()}
    write_text(out / "report.json", to_json({**{k: v for k, v in report.items() if k != "figures"},
                                            "figures": summary}))
    return report


def _cell(text: str) -> str:
    """A Markdown table cell: pipes escaped (|Delta x| would split the row)."""
    return str(text).replace("|", "\\|")


#: a check's verdict in words: the report's "reproduced" column and the command's summary lines (never marks
#: such as ``[x]``, which reads as "checked" where it meant "not reproduced")
VERDICTS = {True: "yes", False: "no", None: "undecided"}
#: the verdicts explained, the report's legend line
VERDICT_LEGEND = ("Verdicts: **yes**: this run's data reproduce the paper's claim; **no**: they contradict it "
                  "(not reproduced); **undecided**: the data decide neither way (too few points, a run whose step "
                  "has not settled, or a difference within the uncertainty).")


def _mark(a) -> str:
    """A verdict's cell in the report: yes, **no** (bold: a failure stands out) or undecided."""
    return "**no**" if a is False else VERDICTS[a]


def claims_counts(checks: list) -> dict:
    """Per verdict in words (reproduced, not reproduced, undecided), how many of ``checks``."""
    words = {True: "reproduced", False: "not reproduced", None: "undecided"}
    out = {w: 0 for w in words.values()}
    for c in checks:
        out[words[c["agrees"]]] += 1
    return out


def check_line(c: dict) -> str:
    """One check as ``softprop figure`` prints it: the verdict in words first (``reproduced``, ``NOT reproduced``,
    ``undecided``), then the claim and what this run observed."""
    verdict = {True: "reproduced", False: "NOT reproduced", None: "undecided"}[c["agrees"]]
    return f"  {verdict}: {c['claim']}: {c['observed']}"


def summary_lines(report: dict) -> list[str]:
    """The lines ``softprop reproduce`` prints at the end: per figure its claims counted in words (``fig3: claims:
    3 reproduced, 1 not reproduced, 0 undecided``), failed points and assembly errors, then the totals."""
    lines = []
    for n, e in report["figures"].items():
        counts = claims_counts(e.get("checks", []))
        claims = ", ".join(f"{v} {k}" for k, v in counts.items())
        fail = f"; {len(e['failed_points'])} failed point(s)" if e.get("failed_points") else ""
        err = f"; not assembled: {e['error']}" if e.get("error") else ""
        lines.append(f"{n:>7}: claims: {claims}{fail}{err}")
    return lines


def write_report(report: dict, out: Path) -> Path:
    """report.md: per figure the image, the paper's caption, checks of the paper's claims, deviations, failures."""
    from softprop.apps.experiments.deviations import DEVIATIONS

    L = ["# softprop: reproduction of Schmidt, Förtsch, Laumann, Zimmermann, *Oscillating, non-progressing flows "
         "induce directed cell motion*", "",
         f"Preset: **{'quick' if report['quick'] else 'full (paper parameters)'}**. {report['points']} sweep points "
         f"({report['computed']} computed now, {report['cached']} from the cache), wall time {report['wall_s']:.0f} s "
         f"on {report['machine']}, Python {report['python']}.", "",
         "Each figure: the paper's caption, the figure from this run, the paper's claims tested on this run's data, "
         "and the deviations from the paper found so far (with the documents that hold the evidence).", ""]
    tot = claims_counts([c for e in report["figures"].values() for c in e.get("checks", [])])
    L += [f"Claims reproduced: {tot['reproduced']}; not reproduced: {tot['not reproduced']}; undecided: "
          f"{tot['undecided']}.", "", VERDICT_LEGEND, ""]
    for n, e in report["figures"].items():
        L += [f"## {n}", "", f"*Paper:* {e.get('caption', '')}", ""]
        for p in e.get("paths", []):
            if p.endswith(".png"):
                L += [f"![{n}]({Path(p).relative_to(out)})", ""]
        if e.get("error"):
            L += [f"**The figure could not be assembled:** `{e['error']}`", "", "```", e["traceback"], "```", ""]
        if e.get("checks"):
            L += ["| paper's claim | this run | reproduced |", "| --- | --- | --- |"]
            L += [f"| {_cell(c['claim'])} | {_cell(c['observed'])} | {_mark(c['agrees'])} |" for c in e["checks"]]
            L += [""]
        res = e.get("result") or {}
        if res.get("table"):
            L += ["```", res["table"], "```", ""]
        if DEVIATIONS.get(n):
            L += ["Deviations from the paper found so far:", ""] + [f"- {d}" for d in DEVIATIONS[n]] + [""]
        for f in e.get("failed_points", []):
            L += [f"<details><summary>failed point: {f['label']}: {f['error']}</summary>", "", "```",
                  json.dumps(f["params"], indent=1)[:4000], "", f.get("traceback") or "", "```", "</details>", ""]
        L += [f"Points' compute time: {e.get('point_wall_s', 0):.0f} s.", ""]
    path = out / "report.md"
    write_text(path, "\n".join(L))
    return path
