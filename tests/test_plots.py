"""Figures: both are written as PNG and PDF, and the bar panel's coarse cells keep the total P."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from contactnet.analysis.plots import _coarsen, density_figure, network_figure
from contactnet.analysis.projection import project

from test_analysis_lattices import fcc
from test_projection import isotropic_normals


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    normals = isotropic_normals(5000, seed=12)
    cmap = project(normals, np.random.default_rng(1).random(5000))
    atoms = fcc(3)
    net = network_figure(cmap, atoms.positions, atoms.radii, "test", out / "network_0")
    profile = cmap.probability.sum(axis=1) / (cmap.binning.cell_solid_angle * cmap.binning.n_phi)
    den = density_figure(cmap, profile, np.full(90, 0.005), "test", out / "density_0")
    return net + den


def test_each_figure_is_a_png_and_a_pdf(figures):
    names = sorted(p.name for p in figures)
    assert names == ["density_0.pdf", "density_0.png", "network_0.pdf", "network_0.png"]
    for path in figures:
        if path.suffix == ".pdf":
            assert path.read_bytes()[:5] == b"%PDF-"
        else:
            image = mpimg.imread(path)
            # 14 × 10 in and 14 × 9 in at 130 dpi: legible at full size
            assert image.shape[1] == 14 * 130 and image.shape[0] >= 9 * 130
            # not blank: many distinct colours
            rgba = (image[..., :4] * 255).astype(np.uint8)
            assert np.unique(rgba.reshape(-1, 4).view(np.uint32)).size > 100


def test_coarse_bar_cells_sum_the_fine_ones():
    p = np.random.default_rng(0).random((90, 180))
    coarse = _coarsen(p, 5)
    assert coarse.shape == (18, 36)
    assert coarse.sum() == pytest.approx(p.sum(), rel=1e-12)
    assert coarse[0, 0] == pytest.approx(p[:5, :5].sum(), rel=1e-12)
