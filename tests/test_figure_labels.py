"""Figures that read at a glance: log axes with numbers on them, labels with units."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from contactnet.analysis.plots import log_axes_with_labels  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _labels(axis) -> list[str]:
    lo, hi = sorted(axis.get_view_interval())
    return [t.get_text() for t in axis.get_ticklabels() if t.get_text() and lo <= t.get_position()[0 if axis.axis_name == "x" else 1] <= hi]


@pytest.mark.parametrize("x, y", [((1.2, 2.8), (0.06, 0.1)),        # less than a decade on both axes
                                  ((2.0, 60.0), (0.007, 0.3))])    # over a decade
def test_log_axes_carry_at_least_three_numbers(x, y):
    fig, ax = plt.subplots()
    ax.scatter(x, y)
    log_axes_with_labels(ax)
    fig.canvas.draw()
    for axis in (ax.xaxis, ax.yaxis):
        shown = _labels(axis)
        assert len(shown) >= 3, shown
        assert all("10^" not in s and "$" not in s for s in shown)      # plain numbers
    plt.close(fig)


def test_committed_study_figures_are_drawn_from_their_tables():
    sys.path.insert(0, str(ROOT / "docs/study"))
    try:
        import make_figures
    finally:
        sys.path.pop(0)
    markdown = (ROOT / "docs/study/timestep.md").read_text(encoding="utf-8")
    noise = make_figures.stated_noise(markdown)
    # the numbers the table prints, which the figure's dotted lines are 2x of
    assert noise["packing_fraction_core"] == 0.0278 and noise["theta_profile_rms"] == 0.468
    assert make_figures.reference_of(markdown) == "dt=0.02 tR"


def test_3d_panels_have_short_tick_labels_and_padded_axis_labels():
    """The collision seen in the 3-D panels came from long tick labels (0.0035, -0.015) under a
    default label pad: the bars' heights now read in units of 10^e and the deposit in mm."""
    import numpy as np

    from contactnet.analysis.plots import LABEL_PAD_3D, network_panels
    from contactnet.analysis.projection import project

    rng = np.random.default_rng(5)
    normals = rng.normal(size=(3000, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    positions = rng.uniform([-0.01, -0.01, 0.0], [0.01, 0.01, 0.02], size=(500, 3))
    fig = network_panels(project(normals, rng.uniform(size=3000)), positions, np.full(500, 0.001), "t")
    fig.canvas.draw()
    panels = [ax for ax in fig.axes if ax.name == "3d"]
    assert len(panels) == 2
    for ax in panels:
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            shown = [t.get_text() for t in axis.get_ticklabels() if t.get_text()]
            assert shown and max(len(s) for s in shown) <= 4, shown
            assert axis.labelpad >= LABEL_PAD_3D
    bars = panels[1]
    assert "×$10^{-3}$" in bars.zaxis.label.get_text()      # P per 10° cell of 3000 normals: ~1e-3
    plt.close(fig)


def test_profile_rows_without_contacts_are_not_drawn_on_a_log_axis():
    import numpy as np

    from contactnet.analysis.projection import project
    from contactnet.analysis.stats import theta_profile
    from contactnet.paper.report import profile_for_log_axis

    # normals only near the equator and the poles: most θ rows hold no contact
    rng = np.random.default_rng(2)
    phi = rng.uniform(0, 2 * np.pi, 200)
    theta = np.concatenate([rng.normal(np.pi / 2, 0.02, 100), rng.uniform(0, 0.1, 100)])
    normals = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
    cmap = project(normals)
    shown = profile_for_log_axis(cmap.probability, cmap.binning)
    density = theta_profile(cmap.probability, cmap.binning).density
    assert np.isnan(shown[density == 0]).all() and (density == 0).sum() > 10
    np.testing.assert_array_equal(shown[density > 0], density[density > 0])


def test_the_measures_figure_keeps_its_laid_out_panels_clear_of_each_other_in_every_format(tmp_path, monkeypatch):
    """The constrained layout is solved at the first format's draw and kept for the next (the
    PDF): the panels, with their titles, tick labels and axis labels, do not overlap, and the
    layout is not matplotlib's default grid (which would mean no layout ran)."""
    from contactnet.analysis import measure_plots
    from contactnet.analysis.pipeline import analyze
    from test_small_analysis import _lattice_dump

    result = analyze([_lattice_dump(tmp_path / "atoms.dump", side=6)], tmp_path / "a", figures=False,
                     progress=lambda _m: None)
    figures = []
    monkeypatch.setattr(measure_plots.plt, "close", figures.append)
    written = measure_plots.measures_figure(result.measures, result.contacts.normal_force, tmp_path, "footer")
    assert [p.suffix for p in written] == [".png", ".pdf"] and all(p.stat().st_size > 0 for p in written)
    [fig] = figures
    panels = fig.axes[:6]
    renderer = fig.canvas.get_renderer()
    boxes = [ax.get_tightbbox(renderer) for ax in panels]
    for a in range(6):
        for b in range(a + 1, 6):
            width = min(boxes[a].x1, boxes[b].x1) - max(boxes[a].x0, boxes[b].x0)
            height = min(boxes[a].y1, boxes[b].y1) - max(boxes[a].y0, boxes[b].y0)
            assert width <= 0 or height <= 0, (a, b, width, height)     # no common area
    default = plt.figure(figsize=fig.get_size_inches()).subplotpars
    assert panels[0].get_position().x0 < default.left - 0.01         # constrained: tighter than 0.125
    plt.close("all")
