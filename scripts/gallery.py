"""The documentation's gallery (docs/gallery.md, docs/gallery/*.png) from `softprop reproduce --quick`'s figures.

    python scripts/gallery.py                                  # runs reproduce --quick and the slit RBC run first
    python scripts/gallery.py --reproduce DIR [--rbc-run DIR]  # reuses finished folders (no simulation)
    python scripts/gallery.py --only walled --reproduce DIR    # one figure from `softprop reproduce --only walled`

``--reproduce DIR``: a finished ``softprop reproduce`` output folder (its ``figures/*.png`` and ``report.json``);
without it the script runs ``softprop reproduce --quick --out WORK/reproduce`` (the point cache there makes a
second call cheap). ``--rbc-run DIR``: a finished ``softprop run rbc --set engine=slit --set preset=half --set
periods=1 --out DIR`` folder, whose trajectory.h5 gives the 3-D picture of the walled RBC's forward and backward
shapes; without it the script runs that command into ``WORK/rbc-slit``. ``WORK`` is ``--work`` (default
``gallery-work/`` in the current folder).

The PNGs are copied scaled to ``--dpi`` (default 100; the figures are drawn at 130) and palette-quantized, so
the gallery stays small (about 1-2 MB in all). The page has one section per PNG of the gallery folder, each with
a paragraph saying what the figure shows and what to read off it (:data:`TEXT`), and, where the report has them,
the paper's claims tested on the run with their verdicts in words.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import NoReturn

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: the 3-D picture of the walled RBC made here (not by reproduce)
RBC_SHAPES = "rbc_slit_shapes"
#: the commands whose outputs the gallery shows
REPRODUCE_CMD = ["reproduce", "--quick"]
RBC_CMD = ["run", "rbc", "--set", "engine=slit", "--set", "preset=half", "--set", "periods=1"]

#: per figure (the PNG's stem): its section title and the paragraph of what it shows and what to read off it
TEXT = {
    "fig1": ("Fig. 1: a red blood cell in the walled channel",
             "One red blood cell in the walled channel over three periods of the asymmetric flow (A = 4: a short "
             "fast forward section, then a four times longer, four times slower backward one; zero mean flow), on "
             "the slit Stokes engine (steady Stokes flow between the two walls on the lattice's grid, "
             "[docs/slit.md](slit.md)) at the paper's T1 = 87 t_R, on half the paper's grid (r0 = 4.5 grid "
             "spacings, 642 membrane nodes). Left: the centre x_c(t) in cell diameters d0, the first period (the "
             "start from the rest shape) shaded; the dots are the local minima of x_c. Second panel: the minima "
             "from the start, and the run's end (open marker); their rise from one period to the next is the net "
             "step Delta x the paper is about (the title gives the last period's). Right: the cell's outline at "
             "the end of the forward (purple) and the backward (orange) section, cut by the mid-plane and seen "
             "along z. Read off: the minima climb, so the cell steps forward although the flow has no mean; the "
             "first period's step carries the start from rest, and the later ones are the step per period (three "
             "periods are not yet a settled step: the walled study below has the long runs); the two outlines "
             "differ, the cell bends one way in the forward flow and the other way in the backward flow."),
    "fig1_3d": ("Fig. 1e: the cell's shapes in 3-D",
                "The same run's membrane at the end of the forward (left) and the backward (right) section of the "
                "last period, in d0 and centred on the cell. Read off: how differently the cell is shaped in the "
                "two sections (the difference that makes its speed relative to the flow differ, hence the net "
                "step): at the paper's T1 = 87 t_R the cell has time to take the shape each section's flow gives "
                "it."),
    "fig2": ("Fig. 2: shape-dependent entrainment of a capsule in steady flow",
             "A capsule in steady Poiseuille flow. a) Its lateral extension Delta y (its size across the stream) "
             "after the flow is switched on at t = 0, at two capillary numbers C (flow strength over the capsule's "
             "elasticity); b) the two stationary shapes, cut by the mid-plane; c) the plateau Delta y (blue, left "
             "axis; an open marker: no plateau reached) and the capsule's speed relative to the flow's, v/u~ (red, "
             "right axis), against C. Read off: where Delta y rises v/u~ falls: the wider the capsule across the "
             "stream, the more it lags the flow. A shape that changes with the flow's strength changes the speed, "
             "the mechanism behind the net step in the oscillating flow."),
    "fig3": ("Fig. 3: net step against the forward capillary number",
             "Net step per period Delta x / d0 against the capillary number of the forward section C1 (the flow's "
             "strength over the particle's elasticity) at A = 2 in the unbounded flow, for the minimal model "
             "(three beads, black), the ring polymer (red) and the capsule (blue); orange: the minimal model's "
             "quasi-static theory and its expansion. Read off: the sign depends on the particle (the minimal model "
             "steps forward, ring and capsule backward) and the size grows with C1, from almost nothing at C1 = "
             "0.1-0.25; the report does not test the sign of steps below 1e-3 d0, which are at the level of the "
             "start-up transient."),
    "fig4": ("Fig. 4: net step against the asymmetry A",
             "Net step per period Delta x / d0 against the asymmetry A = T2/T1 of the flow (T1 and u1 fixed, "
             "u2 = -u1/A, so the mean flow stays zero), for the particles of Fig. 3, with the minimal model's "
             "quasi-static theory (orange). Read off: at A = 1 (a symmetric flow) no particle moves; as soon as "
             "the forward and backward sections differ each particle steps, with the sign of Fig. 3, by more the "
             "more asymmetric the flow, levelling off towards large A."),
    "fig5": ("Fig. 5: the red blood cell's step in the walled channel",
             "Net step of the red blood cell in the walled channel (slit Stokes engine, the paper's T1 = 87 t_R, "
             "r0 = 4.5, three periods as in the paper) against C1 at A = 4, for two confinements chi = d0/2w (the "
             "cell's diameter over the channel's height; blue 0.38, orange 0.5), left in d0, right as the "
             "fraction q = Delta x/(u1 T1) of the forward stroke; filled markers and solid lines: the last "
             "period's step, open and dotted: the mean over the three periods, which includes the start from "
             "rest. Read off: on the stiff side (C1 <= 0.12) the step is positive and grows with C1 at both "
             "confinements, so the paper's negative branch at small C1 is not reproduced (see [Deviations from "
             "the paper](deviations.md)); in d0 the two confinements step alike, and as a fraction of the stroke "
             "the narrower channel (chi = 0.5) steps about twice as far, so |Delta x| is not larger at chi = "
             "0.38. At C1 = 0.3 three periods do not give a step: on the soft side it wanders over tens of "
             "periods (the walled study below)."),
    "fig5u": ("Fig. 5, unbounded: the red blood cell without walls",
              "The red blood cell in the unbounded Stokesian flow at the paper's regime (T1 = 87 t_R, A = 4): its "
              "net step in the last period against C1, in d0 (left) and as the fraction of the forward stroke "
              "q = Delta x/(u1 T1) (right, logarithmic axes). Read off: without walls the step is positive and "
              "grows with C1, also as a fraction of the stroke: the paper's mechanism, here apart from the walls."),
    "figS1": ("Fig. S1: four cells, two stiffnesses",
              "Four red blood cells on the channel's axis in one walled lattice channel (the quick lattice preset, "
              "T1 = 10 t_R of a soft cell), 1 and 3 soft, 2 and 4 "
              "twice as stiff (only the shear modulus kS differs). a) Each cell's x_c(t) minus its start x0: the "
              "four curves lie on top of each other; b) the maximum of x_c - x0 in each period, where the "
              "differences show (about 1e-3 d0). Read off: which cells get further and by how much; the report "
              "judges the paper's claim (the soft cells progress further) on the progress per period, x_c at the "
              "end of a period minus at its start, not on these maxima, which include the forward stroke."),
    "sickle": ("Sorting estimate: healthy against sickle-cell red blood cells",
               "The paper's sorting example: the net progress after 250 s of healthy (kS = 7 uN/m) and sickle-cell "
               "(10 uN/m) red blood cells, d0 = 8 um, u1 = 4.8 mm/s, A = 4, 2w = 21 um, on a logarithmic axis: "
               "the paper's numbers (blue, 3.6 mm and 1.3 mm), the planner's estimate from each cell simulated at "
               "its own regime in the unbounded flow (orange), and the one interpolated in C1 from Fig. 5's walled "
               "chi = 0.38 points (green; slit engine at T1 = 87 t_R, three periods each). Read off: whether the healthy cells get "
               "further than the sickle cells (the flow would sort them) and how far each estimate is from the "
               "paper's distances and ratio."),
    "walled": ("Walled study: the step per period, settled runs and the grid",
               "The walled study's runs, packaged with softprop (lattice and slit engines, T1 = 87 t_R as in the "
               "paper, A = 4, 10 or more periods each): left, the step per period against C1 in d0; middle, the "
               "same as q = Delta x/(u1 T1); right, the step against the grid spacing squared, 1/r0^2, at two C1, with the "
               "continuum estimate (star, at 0). Filled markers: runs whose step has settled; open: not settled. "
               "The figure's titles say in words what each error bar is. Read off: the settled steps are small and "
               "positive at small C1 (no negative branch); the unsettled runs at larger C1 do not decide the sign; "
               "the right panel shows how much the step still changes with the grid, i.e. how far the r0 = 4.5 "
               "runs are from the continuum."),
    RBC_SHAPES: ("The walled red blood cell's shapes in 3-D (slit engine)",
                 "One period of the walled red blood cell on the slit Stokes engine, at the paper's T1 = 87 t_R "
                 "(`softprop run rbc --set engine=slit --set preset=half --set periods=1`: r0 = 4.5 grid spacings, "
                 "642 membrane nodes, C1 = 0.12, A = 4, chi = 0.375): the membrane at the end of the forward "
                 "section (left) and at the end of the backward section (middle), the trajectory's snapshots "
                 "nearest those times, in d0 and centred on the cell; right, the two mid-plane sections "
                 "overlaid. Read off: the cell bends into a cup that opens against the flow, one way in the "
                 "fast forward flow and the other way in the slow backward flow, and is narrower across the "
                 "channel going forward: the shape asymmetry behind its net step."),
}

#: the page's order: reproduce's figures in the report's order, then the slit RBC's shapes
ORDER = ["fig1", "fig1_3d", "fig2", "fig3", "fig4", "fig5", "fig5u", "figS1", "sickle", "walled", RBC_SHAPES]
#: the dpi at which reproduce draws its figures
DRAWN_AT = 130.0
_VERDICT = {True: "reproduced", False: "**not reproduced**", None: "undecided"}


def _softprop(args: list[str]) -> None:
    """Run a softprop command (this Python's), echoing it; a failure stops the script."""
    cmd = [sys.executable, "-m", "softprop", *args]
    print("$ softprop " + " ".join(args), flush=True)
    subprocess.run(cmd, check=True)


def shrink(src: Path, dest: Path, factor: float = 1.0) -> None:
    """``src`` (a PNG) scaled by ``factor`` (when below 1) and palette-quantized (256 colours) into ``dest``."""
    from PIL import Image

    img = Image.open(src).convert("RGB")
    if factor < 1:
        img = img.resize((max(1, round(img.width * factor)), max(1, round(img.height * factor))), Image.LANCZOS)
    img.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dest, optimize=True)


def copy_figures(figures: Path, dest: Path, dpi: float = 100.0, drawn_at: float = DRAWN_AT) -> list[str]:
    """Every PNG of ``figures`` into ``dest`` scaled by ``dpi / drawn_at`` (:func:`shrink`); the stems."""
    dest.mkdir(parents=True, exist_ok=True)
    names = []
    for p in sorted(figures.glob("*.png")):
        shrink(p, dest / p.name, dpi / drawn_at)
        names.append(p.stem)
    return names


def section_ends(tr: dict) -> tuple[float, float]:
    """(end of the forward section, end of the backward section) of the trajectory's last period."""
    sec = np.asarray(tr["sections"], float)
    last = sec[sec[:, 0] == sec[-1, 0]]
    return float(last[0, 3]), float(last[-1, 3])


def shapes_figure(run_dir: Path):
    """The walled RBC at the end of its last forward and backward sections: two 3-D views and the overlaid
    mid-plane sections (a matplotlib Figure); the snapshots nearest the section ends of trajectory.h5."""
    from matplotlib.figure import Figure

    from softprop.apps.experiments.common import draw_mesh_3d, draw_outline
    from softprop.io.hdf5 import read_trajectory

    run_dir = Path(run_dir)
    tr = read_trajectory(run_dir / "trajectory.h5")
    s = json.loads((run_dir / "summary.json").read_text())
    d0, T = s["d0"], s["period"]
    faces = tr["triangles"]
    st = np.asarray(tr["snapshot_time"], float)
    fig = Figure(figsize=(11, 3.6))
    shapes = []
    for t_end, c, lab in zip(section_ends(tr), ("tab:purple", "tab:orange"), ("end of forward", "end of backward")):
        i = int(np.argmin(np.abs(st - t_end)))
        shapes.append((tr["position"][i].T, c, f"{lab} section (t/T = {st[i] / T:.2f})"))
    for n, (x, c, lab) in enumerate(shapes, start=1):
        a3 = fig.add_subplot(1, 3, n, projection="3d")
        draw_mesh_3d(a3, x, faces, d0, color=c)
        a3.view_init(elev=25, azim=-60)
        a3.set_title(lab, fontsize=9)
    ax = fig.add_subplot(1, 3, 3)
    for x, c, lab in shapes:
        draw_outline(ax, x, faces, d0, "section", color=c, label=lab)
    ax.set_xlabel(r"$(x - x_c)/d_0$ (flow direction)")
    ax.set_ylabel(r"$y / d_0$ (across the channel)")
    ax.set_title("mid-plane sections z = z_c", fontsize=9)
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.08), frameon=False)
    fig.suptitle(f"walled RBC, slit engine: C1 = {s['C1']:.3g}, A = {s['params']['A']:g}, chi = {s['chi']:.3g}, "
                 f"1 period; net step " + r"$\Delta x/d_0$" + f" = {s['dx_over_d0']:+.3g}", fontsize=10)
    fig.subplots_adjust(left=0.02, right=0.98, top=0.78, bottom=0.14, wspace=0.25)
    return fig


def shapes_numbers(run_dir: Path) -> str:
    """The slit RBC run's numbers in words: its net step and its width across the channel in the two sections."""
    s = json.loads((Path(run_dir) / "summary.json").read_text())
    dy = s.get("dy_over_d0") or []
    width = (f"; its extension across the channel Delta y/d0 = {dy[0]:.3g} at the end of the forward section and "
             f"{dy[-1]:.3g} at the end of the backward one") if len(dy) >= 2 else ""
    return f"In the run shown the net step is Delta x/d0 = {s['dx_over_d0']:+.3g}{width}."


def _claims(report: dict | None, name: str) -> list[str]:
    """The claims of the figure ``name`` (a reproduce figure's PNG stem) as a collapsed admonition of bullets."""
    entry = ((report or {}).get("figures") or {}).get(name)
    if not entry or not entry.get("checks"):
        return []
    n = {v: sum(1 for c in entry["checks"] if c["agrees"] is k) for k, v in _VERDICT.items()}
    head = ", ".join(f"{c} {v.strip('*')}" for v, c in n.items())
    return ([f'??? note "The paper\'s claims tested on this run ({head})"', ""]
            + [f"    - {c['claim']}: {_VERDICT[c['agrees']]} ({c['observed']})" for c in entry["checks"]])


def write_page(gallery: Path, page: Path, report: dict | None = None, source: str = "",
               extra: dict | None = None) -> str:
    """docs/gallery.md: one section per PNG of ``gallery`` (the known figures in :data:`ORDER`, then any other),
    each with its title, the image, the paragraph of :data:`TEXT` (followed by ``extra[stem]`` where given: the
    numbers of the run shown) and, from ``report`` (a reproduce report.json), the claims tested on that figure's
    data with their verdicts in words. Returns the page's text (also written)."""
    gallery, page = Path(gallery), Path(page)
    stems = sorted(p.stem for p in gallery.glob("*.png"))
    stems = [s for s in ORDER if s in stems] + [s for s in stems if s not in ORDER]
    rel = Path(gallery).resolve().relative_to(page.parent.resolve()).as_posix()
    L = ["# Gallery", "",
         "The figures of `softprop reproduce --quick` (the quick presets: short, coarse runs, about half an hour "
         "on 2 cores) and a 3-D picture of the walled red blood cell, each with what it shows and what to "
         "read off it. The full report, with the paper's captions and the known deviations, is the `report.md` "
         "that `softprop reproduce` writes; the deviations are also collected in "
         "[Deviations from the paper](deviations.md).", "",
         "Regenerate the page and its images with `python scripts/gallery.py` (runs the simulations), or "
         "`python scripts/gallery.py --reproduce DIR --rbc-run DIR` on finished folders."]
    if source:
        L += ["", source]
    L += [""]
    for stem in stems:
        L += section(stem, rel, report, (extra or {}).get(stem))
    text = "\n".join(L)
    page.write_text(text)
    return text


def section(stem: str, rel: str, report: dict | None = None, more: str | None = None) -> list[str]:
    """The page's lines for the figure ``stem``: its title, the image (``rel``: the gallery folder relative to the
    page), the paragraph of :data:`TEXT` (then ``more``) and the claims of ``report`` on it; ends with a blank."""
    title, text = TEXT.get(stem, (stem, f"A figure of the reproduction, `{stem}.png`."))
    L = [f"## {title}", "", f"![{title}]({rel}/{stem}.png)", "", text + (f" {more}" if more else ""), ""]
    claims = _claims(report, stem)
    return L + (claims + [""] if claims else [])


def replace_section(page_text: str, stem: str, lines: list[str]) -> str:
    """``page_text`` (a page of :func:`write_page`) with the section of ``stem`` (from its ``## `` title to the
    next one) replaced by ``lines``; the blank lines that separate it from the next section are kept, so replacing
    a section by :func:`section` of the same report gives the page back byte for byte. A page without exactly one
    section of that title is refused (ValueError)."""
    title = TEXT.get(stem, (stem, ""))[0]
    parts = re.split(r"(?m)^(?=## )", page_text)
    hits = [i for i, p in enumerate(parts) if p.startswith(f"## {title}\n")]
    if len(hits) != 1:
        raise ValueError(f"the page has {len(hits)} sections titled {title!r} (expected one)")
    old = parts[hits[0]]
    parts[hits[0]] = "\n".join(lines).rstrip("\n") + old[len(old.rstrip("\n")):]
    return "".join(parts)


def stems_of(figure: str, figures: Path) -> list[str]:
    """The gallery's images that ``softprop reproduce --only figure`` draws into ``figures``: ``figure.png`` and
    the known companions ``figure_*.png`` of :data:`ORDER` (fig1's 3-D shapes ``fig1_3d``), in page order."""
    return [s for s in ORDER if (s == figure or s.startswith(f"{figure}_")) and (figures / f"{s}.png").is_file()]


def update_one(figure: str, rep_dir: Path, docs: Path, dpi: float = 100.0) -> list[str]:
    """Replace one figure of the shipped gallery (its PNGs and their sections, claims included) by that of the
    finished ``softprop reproduce --only figure`` folder ``rep_dir``, keeping every other section as it is; each
    replaced section says which folder it came from (the page's source line is the rest's). Returns the stems
    replaced; exits with a one-line message (code 2) on a folder or page that does not fit."""
    figures = rep_dir / "figures"
    stems = stems_of(figure, figures)
    rj = rep_dir / "report.json"
    if figure not in stems or not rj.is_file():
        _refuse(f"--reproduce: {rep_dir} has no figures/{figure}.png and report.json (run `softprop reproduce "
                f"--only {figure} --out {rep_dir}` first)")
    page, gallery = docs / "gallery.md", docs / "gallery"
    if not page.is_file() or not gallery.is_dir():
        _refuse(f"--docs: {docs} has no gallery.md and gallery/ (build the whole page first: python "
                f"scripts/gallery.py)")
    report = json.loads(rj.read_text())
    made = time.strftime("%Y-%m-%d", time.gmtime(rj.stat().st_mtime))
    cmd = f"softprop reproduce --only {figure}{' --quick' if report.get('quick') else ''}"
    note = f"(This section: `{cmd}`, {made}; the rest of the page: the source above.)"
    rel = gallery.resolve().relative_to(page.parent.resolve()).as_posix()
    text = page.read_text()
    try:
        for s in stems:
            text = replace_section(text, s, section(s, rel, report, note))
    except ValueError as e:
        _refuse(f"--only {figure}: {e}; a figure not yet on the page needs the whole page rebuilt")
    for s in stems:
        shrink(figures / f"{s}.png", gallery / f"{s}.png", dpi / DRAWN_AT)
    from softprop.io.atomic import write_text

    write_text(page, text)
    return stems


def _refuse(msg: str) -> NoReturn:
    print(f"gallery: {msg}", file=sys.stderr)
    raise SystemExit(2)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reproduce", type=Path, metavar="DIR", help="a finished `softprop reproduce` folder")
    ap.add_argument("--rbc-run", type=Path, metavar="DIR", help="a finished walled-RBC slit run folder")
    ap.add_argument("--work", type=Path, default=Path("gallery-work"), metavar="DIR",
                    help="where the simulations run when no folder is given (default gallery-work)")
    ap.add_argument("--docs", type=Path, default=ROOT / "docs", metavar="DIR", help="the docs folder")
    ap.add_argument("--dpi", type=float, default=100.0)
    ap.add_argument("--only", metavar="FIGURE",
                    help="replace only this figure's image and section (with its claims) from --reproduce DIR, a "
                         "`softprop reproduce --only FIGURE` folder; the rest of the page stays as shipped")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    if a.only is not None:
        from softprop.errors import did_you_mean
        from softprop.apps.experiments import FIGURES

        if a.only not in FIGURES:
            _refuse(f"--only: must be one of {', '.join(FIGURES)}, got {a.only!r}" + did_you_mean(a.only, FIGURES))
        if a.reproduce is None:
            _refuse("--reproduce: --only needs a finished `softprop reproduce --only FIGURE` folder")
        stems = update_one(a.only, a.reproduce, a.docs, a.dpi)
        print(f"updated {', '.join(stems)} in {a.docs / 'gallery.md'} in {time.perf_counter() - t0:.0f} s")
        return 0
    rep_dir = a.reproduce
    if rep_dir is None:
        rep_dir = a.work / "reproduce"
        _softprop([*REPRODUCE_CMD, "--out", str(rep_dir)])
    rbc_dir = a.rbc_run
    if rbc_dir is None:
        rbc_dir = a.work / "rbc-slit"
        _softprop([*RBC_CMD, "--out", str(rbc_dir)])
    if not (rep_dir / "figures").is_dir():
        sys.exit(f"gallery: {rep_dir} has no figures/ (not a finished `softprop reproduce` folder)")
    gallery = a.docs / "gallery"
    if gallery.exists():
        shutil.rmtree(gallery)
    copy_figures(rep_dir / "figures", gallery, a.dpi)
    from softprop.io.atomic import savefig

    shapes = gallery / f"{RBC_SHAPES}.png"
    savefig(shapes_figure(rbc_dir), shapes, dpi=a.dpi)
    shrink(shapes, shapes)
    rj = rep_dir / "report.json"
    report = json.loads(rj.read_text()) if rj.is_file() else None
    source = ""
    if report:
        source = (f"Made from a `softprop reproduce {'--quick' if report['quick'] else '--full'}` folder "
                  f"({report['points']} sweep points) on {report['machine']}, Python {report['python']}.")
    write_page(gallery, a.docs / "gallery.md", report, source, {RBC_SHAPES: shapes_numbers(rbc_dir)})
    size = sum(p.stat().st_size for p in gallery.glob("*.png"))
    print(f"wrote {a.docs / 'gallery.md'} and {len(list(gallery.glob('*.png')))} PNGs ({size / 1e6:.2f} MB) in "
          f"{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
