"""The documentation site builds, and the numbers of docs/units.md are the code's.

* ``mkdocs build --strict`` into a temporary folder: a page missing from the nav's files, a broken link or anchor,
  an API-reference target that no longer exists or a docstring griffe cannot parse fails the suite.
* docs/units.md: every table of the page between ``<!-- units:NAME -->`` markers is generated here, from
  :mod:`softprop.units`, :mod:`softprop.apps.sorting` and :mod:`softprop.config.lattice` with the models' defaults (the seed
  paper's parameter list); the test compares the page with what the code computes now. After a change of a
  default or a formula, rewrite the tables with ``python tests/unit/test_docs_site.py --write``.
"""
from __future__ import annotations

import importlib.util
import math
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
UNITS_PAGE = ROOT / "docs" / "units.md"
SEED = ROOT.parent / "shared" / "seed" / "000_01de01dcf1c61684.txt"


# ---------------------------------------------------------------------------------------------------------------
# the site

@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None,
                    reason="the docs extra (mkdocs, mkdocstrings-python) is not installed")
def test_site_builds_strict(tmp_path):
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    site = tmp_path / "site"
    for page in ("index.html", "getting-started/index.html", "units/index.html", "reference/api/index.html",
                 "reference/sorting/index.html", "performance-log/index.html"):
        assert (site / page).is_file(), page
    # the reference is generated from the docstrings, not empty headings
    api = (site / "reference" / "api" / "index.html").read_text()
    assert "dx_over_d0" in api and "to_json" in api
    # ~4 s of CPU time here (wall time depends on the machine's load): the build stays cheap
    assert cpu < 60, f"the docs build took {cpu:.0f} s of CPU time"


def test_every_docs_page_is_in_the_nav():
    """A page under docs/ that the nav does not list is not reachable on the site."""
    text = (ROOT / "mkdocs.yml").read_text()
    listed = set(re.findall(r"([\w./-]+\.md)\s*$", text, flags=re.M))
    pages = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").rglob("*.md")}
    assert pages - listed == set(), f"add these pages to the nav of mkdocs.yml: {sorted(pages - listed)}"
    assert listed - pages == set(), f"the nav lists missing pages: {sorted(listed - pages)}"


# ---------------------------------------------------------------------------------------------------------------
# docs/units.md

def _num(x: float, digits: int = 4) -> str:
    """A number for the page: plain between 1e-3 and 1e5, else mantissa x 10^n."""
    if x == 0 or not math.isfinite(x):
        return str(x)
    if 1e-3 <= abs(x) < 1e5:
        s = f"{x:.{digits}g}"
        return s if "e" not in s else f"{x:.0f}"
    e = int(math.floor(math.log10(abs(x))))
    m = f"{x / 10**e:.{digits}g}"
    return f"{m} × 10<sup>{e}</sup>"


def _si(value: float, unit: str, show: str, digits: int = 4) -> str:
    """``value`` (in SI ``unit``) in the unit ``show``."""
    from softprop.units import ureg

    q = ureg().Quantity(value, unit).to(show)
    text = ("µ" + show[1:] if show.startswith("u") else show).replace("*", " ").replace("^3", "³")
    return f"{_num(float(q.magnitude), digits)} {text}"


def _table(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


#: a dimension's unit in the model's scales L, T, ETA
_DIM_TEXT = {"length": "L", "time": "T", "viscosity": "ETA", "velocity": "L / T", "rate": "1 / T",
             "stress": "ETA / T", "force": "ETA L² / T", "energy": "ETA L³ / T", "spring_constant": "ETA L / T",
             "surface_modulus": "ETA L / T", "force_density": "ETA / (L T)"}


def units_page_blocks() -> dict[str, str]:
    """Every generated table of docs/units.md, by marker name."""
    from softprop.analysis.observables import capillary_number, membrane_relaxation_time, velocity_for_capillary
    from softprop.api import resolve
    from softprop.config import resolve_rbc_lbm
    from softprop.config.lattice import CPU_CORE_MLUPS, CS, groups_of, plan
    from softprop.apps.sorting import PAPER_EXAMPLE, PAPER_T1_OVER_TR, Study, lattice_values, regimes
    from softprop.units import DIMENSIONS, UnitSystem

    blocks = {}
    # the dimensions of softprop.units, with what one simulation unit is
    rows = []
    for name, ((p, q, r), si) in DIMENSIONS.items():
        rows.append([f"`{name}`", _DIM_TEXT[name], f"L<sup>{p}</sup> T<sup>{q}</sup> ETA<sup>{r}</sup>", f"`{si}`"])
    blocks["dimensions"] = _table(["dimension", "one simulation unit", "exponents", "SI unit"], rows)

    # each model's defaults (the paper's parameter list) in its own units: size, relaxation time, regime
    rows = []
    for model in ("minimal", "ring", "capsule", "rbc_stokes"):
        cfg = resolve(model, {})
        part = cfg.particle.make_particle()
        eta, t_R = cfg.fluid.eta, part.relaxation_time(cfg.fluid.eta)
        C1 = capillary_number(cfg.flow.u1, part.r0, t_R, cfg.flow.w)
        rows.append([f"`{model}`", _num(eta), _num(2 * part.r0), _num(t_R), _num(cfg.flow.w), _num(cfg.flow.u1),
                     _num(cfg.flow.T1), _num(C1), _num(cfg.flow.T1 / t_R)])
    blocks["models"] = _table(["model", "η", "d0", "t_R", "w", "u1", "T1", "C1", "T1 / t_R"], rows)

    # the worked example: the paper's healthy cell, in softprop sort's units (1 um, 1 ms, the fluid's viscosity)
    study = Study.from_inputs(**PAPER_EXAMPLE)
    regs, T1_s = regimes(study)
    h = regs[0]
    cell = study.cells[0]
    us = study.units()
    s = h.sim
    blocks["example-inputs"] = _table(["input", "value", "from"], [
        ["d0", _si(cell.d0_m, "m", "um"), "paper, main text"],
        ["kS", _si(cell.kS_Npm, "N/m", "uN/m"), "paper, main text"],
        ["2w", _si(study.height_m, "m", "um"), "paper, main text"],
        ["u1", _si(study.u1_mps, "m/s", "mm/s"), "paper, main text"],
        ["A", _num(study.A), "paper, main text"],
        ["duration", _si(study.time_s, "s", "s"), "paper, main text"],
        ["η", _si(study.viscosity_pas, "Pa*s", "mPa*s"), "`softprop sort`'s default (the paper gives none)"],
    ])
    T_s = T1_s * study.period_over_T1

    def sim_si(label, formula, sim, dim, show):
        return [label, formula, _num(sim), _si(float(us.to_si(sim, dim).magnitude), DIMENSIONS[dim][1], show)]

    blocks["example-scales"] = _table(["scale", "SI"], [
        ["L", _si(us.scale("length"), "m", "um")], ["T", _si(us.scale("time"), "s", "ms")],
        ["ETA", _si(us.scale("viscosity"), "Pa*s", "mPa*s")],
        ["velocity L / T", _si(us.scale("velocity"), "m/s", "mm/s")],
        ["modulus ETA L / T", _si(us.scale("surface_modulus"), "N/m", "uN/m")],
        ["energy ETA L³ / T", _si(us.scale("energy"), "J", "J")]])
    assert math.isclose(T1_s, PAPER_T1_OVER_TR * h.t_R_s)
    blocks["example-regime"] = _table(["quantity", "formula", "simulation units", "SI"], [
        sim_si("r0", "d0 / 2", s["r0"], "length", "um"),
        sim_si("w", "2w / 2", s["w"], "length", "um"),
        sim_si("kS", "", s["kS"], "surface_modulus", "uN/m"),
        sim_si("u1", "", s["u1"], "velocity", "mm/s"),
        sim_si("t_R", "η r0 / kS", s["t_R"], "time", "ms"),
        ["C1", "2 u1 r0 t_R / w²", _num(h.C1), "-"],
        ["C2", "C1 / A", _num(h.C2), "-"],
        ["chi", "d0 / 2w", _num(h.chi), "-"],
        sim_si("T1", f"{_num(PAPER_T1_OVER_TR)} t_R (the paper's lattice T1 / t_R)", s["T1"], "time", "ms"),
        sim_si("T", "(1 + A) T1", s["T1"] * study.period_over_T1, "time", "ms"),
        sim_si("u1 T1", "forward stroke", s["u1"] * s["T1"], "length", "um"),
        ["cycles", "duration / T", _num(study.time_s / T_s), "-"],
    ])

    # the paper's lattice (its parameter list) read as the healthy cell: dx from r0, ETA from eta, dt from kS
    paper = resolve_rbc_lbm({"preset": "paper"})
    dx = (0.5 * cell.d0_m) / paper.r0
    ETA = study.viscosity_pas / paper.eta
    dt = paper.kS * ETA * dx / cell.kS_Npm
    lat = UnitSystem(dx, dt, ETA)
    assert math.isclose(paper.t_R * dt, h.t_R_s, rel_tol=1e-12)
    rho_si = ETA * dt / dx**2  # the lattice's rho = 1 in units of mass / L^3, mass = ETA L T
    g = groups_of(paper)
    u1_si = float(lat.to_si(paper.u1, "velocity").magnitude)

    def lat_row(label, value, dim, show, note=""):
        return [label, _num(value, 6), _si(float(lat.to_si(value, dim).magnitude), DIMENSIONS[dim][1], show), note]

    blocks["example-lattice-scales"] = _table(["scale", "from", "SI"], [
        ["dx = L", "r0 = 9 dx is the cell's d0 / 2", _si(dx, "m", "um")],
        ["ETA", "η = (τ - 1/2) / 3 = 1/6 is the fluid's viscosity", _si(ETA, "Pa*s", "mPa*s")],
        ["dt = T", "kS = 6.51879 × 10<sup>-4</sup> is the cell's kS", _si(dt, "s", "us")],
        ["mass ETA L T", "ρ = 1 (the lattice fluid's density)", _si(rho_si, "kg/m^3", "kg/m^3")],
    ])
    blocks["example-lattice"] = _table(["paper's lattice value", "lattice units", "SI for the healthy cell", "note"], [
        lat_row("r0", paper.r0, "length", "um"),
        lat_row("2w (ny)", paper.ny, "length", "um", f"chi = {_num(g['chi'])}"),
        lat_row("Sx = Sz", paper.Sx, "length", "um"),
        lat_row("η", paper.eta, "viscosity", "mPa*s"),
        lat_row("kS", paper.kS, "surface_modulus", "uN/m"),
        lat_row("kα", paper.kalpha, "surface_modulus", "mN/m"),
        lat_row("kB", paper.kB, "energy", "J", f"kB / (kS r0²) = {_num(g['kB_over_kS_r0sq'])}"),
        lat_row("kV", paper.kV, "stress", "Pa"),
        lat_row("t_R", paper.t_R, "time", "ms", "η r0 / kS"),
        lat_row("u1", paper.u1, "velocity", "mm/s", f"C1 = {_num(g['C1'])}; Mach u1 / c_s = "
                f"{_num(abs(paper.u1) / CS)}"),
        lat_row("T1", paper.T1, "time", "ms", f"T1 / t_R = {_num(g['T1_over_tR'])}"),
        ["Re", _num(g["Re"]), "-", f"u1 2w / ν; in water (ρ = 1000 kg/m³) at this u1 and 2w: "
                                   f"{_num(u1_si * study.height_m * 1000.0 / study.viscosity_pas)}"],
    ])

    # the healthy cell's own run on the paper's lattice (softprop sort --method lbm --full)
    vals = lattice_values(h, "paper")
    cfg = resolve_rbc_lbm(vals)
    gh = groups_of(cfg)
    assert math.isclose(cfg.u1, velocity_for_capillary(h.C1, cfg.r0, cfg.t_R, 0.5 * cfg.ny), rel_tol=1e-12)
    pl = plan(cfg, mlups=CPU_CORE_MLUPS)
    lat_h = UnitSystem(dx, dt, ETA)
    blocks["example-run"] = _table(["key", "lattice value", "SI", "from"], [
        ["ny", _num(cfg.ny), _si(float(lat_h.to_si(cfg.ny, "length").magnitude), "m", "um"),
         f"round(d0 / chi) nodes; chi = {_num(gh['chi'])}"],
        ["u1", _num(cfg.u1, 4), _si(float(lat_h.to_si(cfg.u1, "velocity").magnitude), "m/s", "mm/s"),
         f"C1 w² / (2 r0 t_R); C1 = {_num(gh['C1'])}"],
        ["T1", _num(cfg.T1), _si(float(lat_h.to_si(cfg.T1, "time").magnitude), "s", "ms"),
         f"the preset's; T1 / t_R = {_num(gh['T1_over_tR'])}"],
        ["node updates", _num(float(pl["node_updates"]), 3), "-", f"{cfg.Sx} × {cfg.ny} × {cfg.Sz} nodes, "
                                                                   f"{cfg.periods} periods"],
        ["wall time", "-", _si(pl["wall_s_estimate"], "s", "h", 3),
         f"one CPU core at {_num(CPU_CORE_MLUPS)} MLUPS (`softprop.config.lattice.CPU_CORE_MLUPS`)"],
    ])
    blocks["example-run-command"] = ("```bash\nsoftprop run rbc --set preset=paper "
                                     f"--set ny={cfg.ny} --set u1={cfg.u1:.6g}\n```")
    return blocks


_MARK = re.compile(r"<!-- units:(?P<name>[\w-]+) -->\n(?:(?P<body>.*?)\n)?<!-- /units:(?P=name) -->", re.S)


def _page_blocks(text: str) -> dict[str, str]:
    return {m["name"]: m["body"] or "" for m in _MARK.finditer(text)}


def write_units_page() -> None:
    """Rewrite the generated tables of docs/units.md in place."""
    blocks = units_page_blocks()
    text = UNITS_PAGE.read_text()
    missing = set(blocks) - set(_page_blocks(text))
    if missing:
        raise SystemExit(f"docs/units.md lacks the markers of {sorted(missing)}")
    new = _MARK.sub(lambda m: f"<!-- units:{m['name']} -->\n{blocks[m['name']]}\n<!-- /units:{m['name']} -->", text)
    UNITS_PAGE.write_text(new)


def test_units_page_numbers_are_the_codes():
    page = _page_blocks(UNITS_PAGE.read_text())
    want = units_page_blocks()
    assert set(page) == set(want), f"markers on the page {sorted(page)} != generated {sorted(want)}"
    for name, body in want.items():
        assert page[name] == body, (f"docs/units.md table {name!r} differs from the code's numbers; rewrite with "
                                    f"python tests/unit/test_docs_site.py --write\npage:\n{page[name]}\ncode:\n{body}")


def test_units_page_code_runs(capsys):
    """The page's Python blocks run as written."""
    blocks = re.findall(r"```python\n(.*?)```", UNITS_PAGE.read_text(), flags=re.S)
    assert len(blocks) >= 3
    for code in blocks:
        exec(compile(code, str(UNITS_PAGE), "exec"), {})
    assert "millimeter / second" in capsys.readouterr().out


@pytest.mark.skipif(not SEED.is_file(), reason="the seed paper is not beside the repository")
def test_units_page_lattice_is_the_papers_parameter_list():
    """The lattice values the page converts are the paper's list (``all_parameters``), not only our defaults."""
    from softprop.config import resolve_rbc_lbm

    text = SEED.read_text()
    start = text.index("Parameters for the RBC", text.index("]{all_parameters}"))
    item = text[start:text.index("BibitemShut", start)]

    def val(pattern):
        m = re.search(pattern + r"\s*=\s*([\d.]+)(?:\s*\\times\s*10\^\{?(-?\d+)\}?)?", item)
        assert m, pattern
        return float(m[1]) * 10 ** int(m[2] or 0)

    paper = resolve_rbc_lbm({"preset": "paper"})
    assert paper.r0 == val(r"\$r_0")
    assert paper.ny == val(r"\$2 w")
    assert paper.Sx == paper.Sz == val(r"S_x = S_z")
    assert paper.tau == val(r"\\tau")
    assert math.isclose(paper.kS, val(r"\\kappa_\\text\{S\}"))
    assert math.isclose(paper.kalpha, val(r"\\kappa_\\alpha"))
    assert math.isclose(paper.kB, val(r"\\kappa_\\text\{B\}"))
    assert math.isclose(paper.kV, val(r"\\kappa_\\text\{V\}"))
    assert math.isclose(paper.u1, val(r"u_1"))
    assert paper.T1 == val(r"T_1")


if __name__ == "__main__":
    if sys.argv[1:] == ["--write"]:
        write_units_page()
        print(f"rewrote the generated tables of {UNITS_PAGE}")
    else:
        for k, v in units_page_blocks().items():
            print(f"<!-- units:{k} -->\n{v}\n<!-- /units:{k} -->\n")
