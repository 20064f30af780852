"""Figures a reader understands at a glance (issue 29, item 4): the run plot of a short run has no offset text and
no empty minima entry, the demo's and the walled study's figures say what their marks and bars are, and the
report of `softprop reproduce` gives its verdicts in words and states the thresholds of its checks."""
from __future__ import annotations

import numpy as np
import pytest

from softprop.apps.experiments import fig3


def _drawn(fig):
    """Draw the figure (the tick labels and offset texts are set at draw time)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


def _legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    return [t.get_text() for t in leg.get_texts()] if leg is not None else []


def _one_period_run(minima: bool = False):
    """A one-period run that moved by 3e-18 from a start at 1e-18 (the reported xc.png), state layout."""
    T = 2.0
    t = np.linspace(0.0, T, 41)
    x = 1e-18 + 3e-18 * t / T
    arr = {"sample_t": t, "sample_c": np.stack([x, 0 * x, 0 * x], axis=1), "strobe_x": np.array([1e-18, 4e-18]),
           "minima_t": np.array([0.5, 1.5]) if minima else np.array([]),
           "minima_x": np.array([2e-18, 3e-18]) if minima else np.array([])}
    summary = {"d0": 1.0, "period": T, "model": "ring", "C1": 0.5, "dx_over_d0": 3e-18,
               "params": {"A": 2.0, "periods": 1}}
    return arr, summary


def test_run_plot_of_one_period_has_no_offset_text_and_says_no_minima():
    from softprop.io.plots import centre_figure

    fig = _drawn(centre_figure(*_one_period_run()))
    top, bottom = fig.axes
    for ax in (top, bottom):
        for axis in (ax.xaxis, ax.yaxis):
            assert axis.get_offset_text().get_text() == "", axis.get_offset_text().get_text()
        # every tick written out in full: the values of the run, not a multiplier above the axis
        labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
        assert "0" in labels and any(s.endswith(("e-18", "e-19")) for s in labels), labels
    # no legend entry for minima that are not there; the title says so
    assert not any("minima" in s for s in _legend_texts(top)), _legend_texts(top)
    assert "no local minima yet (1 period)" in fig._suptitle.get_text()
    # the net-step panel: the centre at t = 0 and T (two points, one step), labelled as the net step
    (line,) = bottom.get_lines()
    assert len(line.get_xdata()) == 2 and list(line.get_xdata()) == [0, 1]
    assert np.allclose(line.get_ydata(), [0.0, 3e-18])
    assert any("net step" in s for s in _legend_texts(bottom))
    assert any("net step" in t.get_text() and "+3e-18" in t.get_text() for t in bottom.texts)


def test_run_plot_lists_the_minima_where_there_are_some():
    from softprop.io.plots import centre_figure

    fig = _drawn(centre_figure(*_one_period_run(minima=True)))
    top, bottom = fig.axes
    assert any(s.startswith("local minima") and "(2)" in s for s in _legend_texts(top))
    assert "no local minima" not in fig._suptitle.get_text() and "2 local minima" in fig._suptitle.get_text()
    assert len(bottom.get_lines()) == 2  # the period boundaries and the minima


def test_run_plot_of_a_cell_far_from_the_origin_has_no_offset_text():
    """A walled cell starts at the box centre: its positions 7.1 d0 +- 1e-3 gave a "+7.1" offset text."""
    from softprop.io.plots import centre_figure

    arr, s = _one_period_run()
    arr = dict(arr, sample_c=arr["sample_c"] * 1e15 + [7.1, 0, 0], strobe_x=arr["strobe_x"] * 1e15 + 7.1)
    fig = _drawn(centre_figure(arr, s))
    assert all(a.yaxis.get_offset_text().get_text() == "" for a in fig.axes)


def test_demo_figure_has_math_labels_and_explains_the_dots():
    from softprop.apps.experiments.demo import demo_figure

    t = np.linspace(0, 6.0, 61)
    tr = {"time": t, "centre": np.stack([np.sin(t) + 0.01 * t, 0 * t, 0 * t], axis=1),
          "minima_t": np.array([4.7]), "minima_x": np.array([-0.95])}
    s = {"period": 2.0, "d0": 1.0, "dx_over_d0": 0.02, "C1": 0.5}
    res = {"models": {"minimal": s, "ring": s}}
    fig = _drawn(demo_figure(res, {"minimal": tr, "ring": tr}))
    for ax in fig.axes:
        assert ax.get_xlabel().startswith("$t / T$") and ax.get_ylabel() == r"$x_c / d_0$"
        assert r"$\Delta x / d_0$" in ax.get_title() and "dx/d0" not in ax.get_title()
        assert ax.yaxis.get_offset_text().get_text() == ""
    # one legend for both panels says what the line and the dots are
    (leg,) = fig.legends
    texts = [t.get_text() for t in leg.get_texts()]
    assert any("minima" in s and "net step" in s for s in texts) and any("x_c(t)" in s for s in texts), texts


def test_walled_figure_says_what_the_bars_are_in_words():
    from softprop.apps.experiments import walled

    fig = _drawn(walled.figure(walled.assemble({}, [])))
    title = fig.axes[0].get_title(loc="left")
    assert "bars: spread" not in title and "x0.33" not in title
    assert "standard deviation of the step over the averaged periods" in title
    assert "lowest to the highest step" in title and "grid resolutions" in title
    assert "Walled RBC" in fig._suptitle.get_text()
    assert "continuum estimate" in fig.axes[2].get_title(loc="left")


def test_fig3_row_states_the_threshold_below_which_the_sign_is_not_tested():
    res = {"series": {"capsule": [{"C1": 0.25, "dx_over_d0": 0.00012}, {"C1": 0.5, "dx_over_d0": -0.004},
                                  {"C1": 1.0, "dx_over_d0": -0.01}]}}
    (c,) = [c for c in fig3.checks(res) if c["claim"].startswith("capsule")]
    assert c["agrees"] is True  # the criterion is unchanged ...
    assert "|Delta x| < 1e-3 d0 counted as zero" in c["claim"]  # ... and the row says it
    assert "+0.00012 at C1 = 0.25" in c["observed"] and "sign not tested" in c["observed"]
    # without a small step the row lists no exemption
    res["series"]["capsule"][0]["dx_over_d0"] = -0.002
    (c,) = [c for c in fig3.checks(res) if c["claim"].startswith("capsule")]
    assert "sign not tested" not in c["observed"]


def _report(tmp_path):
    from softprop.apps.reproduce import write_report

    checks = [{"claim": "a claim that holds", "observed": "1", "agrees": True},
              {"claim": "a claim that fails", "observed": "2", "agrees": False},
              {"claim": "a claim the data cannot decide", "observed": "3", "agrees": None}]
    rep = {"quick": True, "points": 3, "computed": 3, "cached": 0, "wall_s": 1.0, "machine": "test", "python": "3",
           "figures": {"fig4": {"checks": checks, "caption": "c", "paths": [], "failed_points": [],
                                "point_wall_s": 0.0}}}
    return rep, write_report(rep, tmp_path).read_text()


def test_report_gives_verdicts_in_words_with_a_legend(tmp_path):
    _, md = _report(tmp_path)
    for mark in ("[x]", "[+]", "[?]", "| ? |"):
        assert mark not in md
    rows = {ln.split(" | ")[0].lstrip("| "): ln for ln in md.splitlines() if ln.startswith("| a claim")}
    assert rows["a claim that holds"].endswith("| yes |")
    assert rows["a claim that fails"].endswith("| **no** |")
    assert rows["a claim the data cannot decide"].endswith("| undecided |")
    legend = [ln for ln in md.splitlines() if ln.startswith("Verdicts:")]
    assert legend and "not reproduced" in legend[0] and "undecided" in legend[0]
    assert md.index("Verdicts:") < md.index("## fig4")  # at the top, before the first figure
    assert "Claims reproduced: 1; not reproduced: 1; undecided: 1." in md


def test_reproduce_summary_lines_count_claims_in_words(tmp_path):
    from softprop.apps.reproduce import summary_lines

    rep, _ = _report(tmp_path)
    rep["figures"]["fig4"]["failed_points"] = [{"label": "p"}]
    (line,) = summary_lines(rep)
    assert line == "   fig4: claims: 1 reproduced, 1 not reproduced, 1 undecided; 1 failed point(s)"
    assert "[" not in line


@pytest.mark.parametrize("agrees", [True, False, None])
def test_no_verdict_reads_as_a_checkbox(agrees, tmp_path):
    from softprop.apps.reproduce import VERDICTS, check_line, summary_lines

    assert VERDICTS[agrees] in ("yes", "no", "undecided")
    c = {"claim": "c", "observed": "o", "agrees": agrees}
    rep = {"figures": {"fig3": {"checks": [c]}}}
    for line in (summary_lines(rep)[0], check_line(c)):
        assert not any(m in line for m in ("[x]", "[+]", "[?]")), line
    assert check_line(c) == "  " + {True: "reproduced", False: "NOT reproduced", None: "undecided"}[agrees] + ": c: o"


def test_reproduce_command_prints_the_verdicts_in_words(tmp_path):
    """`softprop reproduce` ends with one line per figure counting its claims in words (was `claims [xx+?]`)."""
    import re

    from typer.testing import CliRunner

    from softprop.cli import app

    r = CliRunner().invoke(app, ["reproduce", "--only", "walled", "--out", str(tmp_path)])  # packaged data: seconds
    assert r.exit_code == 0, r.output
    (line,) = [ln for ln in r.output.splitlines() if ln.strip().startswith("walled:")]
    assert re.fullmatch(r"\s*walled: claims: \d+ reproduced, \d+ not reproduced, \d+ undecided", line), line
    assert not any(m in r.output for m in ("[x]", "[+]", "[?]", "claims ["))
