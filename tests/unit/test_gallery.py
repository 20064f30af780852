"""The docs' gallery (scripts/gallery.py): its page has one section per figure, each image link resolving to a
file of the gallery folder, with a paragraph of what it shows and the claims' verdicts in words; the shipped page
is the script's output for the shipped images (no simulation here: fake PNGs)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.scripts import load_script

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def gallery():
    return load_script("gallery")


def _fake_pngs(folder: Path, stems, dpi: int = 20) -> None:
    from matplotlib.figure import Figure

    folder.mkdir(parents=True)
    for s in stems:
        fig = Figure(figsize=(1, 1))
        fig.savefig(folder / f"{s}.png", dpi=dpi)


def test_page_has_one_section_per_figure(gallery, tmp_path):
    stems = ["walled", "fig3", "fig1", "fig1_3d", gallery.RBC_SHAPES, "extra_plot"]
    _fake_pngs(tmp_path / "docs" / "gallery", stems)
    report = {"figures": {"fig3": {"checks": [{"claim": "capsule: Delta x < 0", "observed": "-0.01",
                                               "agrees": True},
                                              {"claim": "ring: Delta x < 0", "observed": "+0.01", "agrees": False}]},
                          "fig1": {"checks": [{"claim": "RBC: Delta x > 0", "observed": "?", "agrees": None}]}}}
    page = tmp_path / "docs" / "gallery.md"
    text = gallery.write_page(tmp_path / "docs" / "gallery", page, report)
    assert page.read_text() == text
    sections = re.split(r"^## ", text, flags=re.M)[1:]
    assert len(sections) == len(stems)
    images = [re.search(r"!\[[^]]*\]\(([^)]+)\)", s).group(1) for s in sections]
    # every section shows its own image, by a link relative to the page that resolves
    assert sorted(Path(i).stem for i in images) == sorted(stems)
    assert all((page.parent / i).is_file() for i in images)
    # the known figures in the report's order, the slit RBC's 3-D shapes after them, an unknown PNG last
    assert [Path(i).stem for i in images] == ["fig1", "fig1_3d", "fig3", "walled", gallery.RBC_SHAPES, "extra_plot"]
    for s in sections:
        body = s.split("\n", 1)[1]
        paragraph = [ln for ln in body.split("\n\n") if ln.strip() and not ln.startswith("!")][0]
        assert len(paragraph) > 40 or "extra_plot" in s
    fig3 = next(s for s in sections if s.startswith("Fig. 3"))
    assert "Read off" in fig3
    assert "- capsule: Delta x < 0: reproduced (-0.01)" in fig3 and "- ring: Delta x < 0: **not reproduced**" in fig3
    assert "undecided" in next(s for s in sections if s.startswith("Fig. 1:"))
    assert "[x]" not in text and "[+]" not in text


def test_every_figure_of_reproduce_has_a_paragraph(gallery):
    from softprop.apps.experiments import FIGURES

    assert set(FIGURES) <= set(gallery.TEXT) and gallery.RBC_SHAPES in gallery.TEXT
    assert all("Read off" in text for _, text in gallery.TEXT.values())


def test_shipped_gallery_page_lists_every_shipped_image():
    folder = ROOT / "docs" / "gallery"
    page = (ROOT / "docs" / "gallery.md").read_text()
    pngs = sorted(p.name for p in folder.glob("*.png"))
    assert pngs and sorted(re.findall(r"\]\(gallery/([^)]+\.png)\)", page)) == pngs
    assert sum((folder / p).stat().st_size for p in pngs) < 3e6  # small enough for the repository


def test_one_figure_is_replaced_and_the_rest_of_the_page_kept(gallery, tmp_path):
    """--only: the section of one figure (its claims included) is rebuilt from a new report; every other section
    stays byte for byte, and a page without that section is refused."""
    stems = ["fig1", "walled", gallery.RBC_SHAPES]
    _fake_pngs(tmp_path / "gallery", stems)
    old = {"figures": {"fig1": {"checks": [{"claim": "RBC: Delta x > 0", "observed": "+1", "agrees": True}]},
                       "walled": {"checks": [{"claim": "walled: no branch", "observed": "old", "agrees": None}]}}}
    page = tmp_path / "gallery.md"
    text = gallery.write_page(tmp_path / "gallery", page, old)
    new = {"figures": {"walled": {"checks": [{"claim": "walled: no branch", "observed": "new", "agrees": False}]}}}
    out = gallery.replace_section(text, "walled", gallery.section("walled", "gallery", new))
    assert "walled: no branch: **not reproduced** (new)" in out and "(old)" not in out
    assert "0 reproduced, 1 not reproduced, 0 undecided" in out
    before, after = (re.split(r"(?m)^(?=## )", t) for t in (text, out))
    changed = [i for i, (a, b) in enumerate(zip(before, after)) if a != b]
    assert len(before) == len(after) and changed == [2]  # the preamble, fig1, walled (changed), the shapes
    with pytest.raises(ValueError, match="0 sections"):
        gallery.replace_section("# Gallery\n", "walled", [])


def test_replacing_a_section_by_the_same_report_gives_the_page_back(gallery, tmp_path):
    """replace_section keeps the blank lines between sections: the page of write_page is its fixed point, for a
    section in the middle and for the last one."""
    stems = ["fig1", "fig1_3d", "walled", gallery.RBC_SHAPES]
    _fake_pngs(tmp_path / "gallery", stems)
    rep = {"figures": {"fig1": {"checks": [{"claim": "RBC: Delta x > 0", "observed": "+1", "agrees": True}]},
                       "walled": {"checks": [{"claim": "walled: no branch", "observed": "x", "agrees": None}]}}}
    text = gallery.write_page(tmp_path / "gallery", tmp_path / "gallery.md", rep)
    for s in stems:
        assert gallery.replace_section(text, s, gallery.section(s, "gallery", rep)) == text


def test_only_replaces_a_figure_and_its_companions_and_refuses_bad_input(gallery, tmp_path, capsys):
    """main(--only fig1): fig1.png and fig1_3d.png and their sections come from the reproduce folder, each saying
    where it came from; the walled section stays byte for byte; an unknown figure, a missing --reproduce and a
    folder without the figure exit 2 with one line naming the parameter."""
    import json

    docs = tmp_path / "docs"
    _fake_pngs(docs / "gallery", ["fig1", "fig1_3d", "walled"])
    old = {"figures": {"fig1": {"checks": [{"claim": "RBC: Delta x > 0", "observed": "old", "agrees": True}]}}}
    text = gallery.write_page(docs / "gallery", docs / "gallery.md", old)
    rep = tmp_path / "rep"
    _fake_pngs(rep / "figures", ["fig1", "fig1_3d", "fig2"], dpi=65)
    new = {"quick": True,
           "figures": {"fig1": {"checks": [{"claim": "RBC: Delta x > 0", "observed": "new", "agrees": False}]}}}
    (rep / "report.json").write_text(json.dumps(new))
    assert gallery.main(["--only", "fig1", "--reproduce", str(rep), "--docs", str(docs)]) == 0
    out = (docs / "gallery.md").read_text()
    before, after = (re.split(r"(?m)^(?=## )", t) for t in (text, out))
    assert [i for i, (a, b) in enumerate(zip(before, after)) if a != b] == [1, 2] and before[3] == after[3]
    assert "RBC: Delta x > 0: **not reproduced** (new)" in after[1] and "(old)" not in out
    assert all("`softprop reproduce --only fig1 --quick`" in p for p in after[1:3])
    # the images come from the reproduce folder: 65 px drawn at 130 dpi, copied at 100 dpi (the page's were 20 px)
    from PIL import Image

    assert all(Image.open(docs / "gallery" / f"{s}.png").size == (50, 50) for s in ("fig1", "fig1_3d"))
    assert Image.open(docs / "gallery" / "walled.png").size == (20, 20)
    (rep / "figures" / "fig1.png").unlink()  # a companion alone is not the figure
    with pytest.raises(SystemExit) as e:
        gallery.main(["--only", "fig1", "--reproduce", str(rep), "--docs", str(docs)])
    assert e.value.code == 2 and "fig1.png" in capsys.readouterr().err
    for args, name in [(["--only", "fig9", "--reproduce", str(rep)], "--only"),
                       (["--only", "fig1"], "--reproduce"),
                       (["--only", "fig5", "--reproduce", str(rep), "--docs", str(docs)], "--reproduce")]:
        with pytest.raises(SystemExit) as e:
            gallery.main(args)
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and name in err[0] and "Traceback" not in err[0]
