"""Noise of the network measures that respects the correlation of a particle's contacts
(issue 13, item 7; analysis.measure_noise).

Known answers (module docstring of measure_noise): for a linear statistic the dyadic variance
is A - C. H hubs with k contacts each to leaves of their own, all of a hub's contacts alike:
A = (k² + k) Σ_h y_h², C = k Σ_h y_h², so Var_dyadic / Var_contacts = k. Contacts that share no
particle: A = 2C, the ratio is 1. These hold for a_c's components, which are linear in the
weights to first order; a_c's magnitude is a norm, and its bootstrap distribution is skewed by
the hubs' weights: measured over seeds, its ratio is 0.75-0.95 k, so it is held to be wider
than the contact bootstrap's by more than sqrt(k)/1.2.

Tolerances: a variance from B resamples has a relative standard error sqrt(2/(B-1)), 3.2 % for
B = 2000. The dyadic variance is Var_p - Var_c of two independent estimates, so its relative
error is 3.2 % · sqrt((A/C)² + 1)/(A/C - 1): 3.7 % for the hubs (A/C = 7), 7.1 % for A/C = 2;
the ratio to Var_c adds the 3.2 % in quadrature: 4.9 % and 7.8 %. Four of those (false alarm
below 1e-4 each) make the 20 % and 32 % bounds.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from contactnet.analysis.anisotropy import anisotropy_tensors, magnitudes
from contactnet.analysis.measure_noise import Z_95, dyadic_bootstrap, particle_bootstrap, weighted_mean
from contactnet.analysis.pipeline import analyze_frames
from contactnet.analysis.stats import ContainerGeometry
from contactnet.io.frames import AtomFrame

from test_network_measures import AXIAL, sample_from

B = 2000


def _a_c_statistic(normals: np.ndarray):
    """a^c_zz and the magnitude of a^c, per row of weights."""
    def statistic(weights: np.ndarray) -> np.ndarray:
        a_c = anisotropy_tensors(normals, None, None, weights)[0]
        return np.column_stack([a_c[:, 2, 2], magnitudes(a_c)])
    return statistic


def test_particle_bootstrap_sees_k_times_the_variance_of_hubs_contacts():
    hubs, k = 300, 6
    rng = np.random.default_rng(8)
    hub_normals = sample_from(rng, 0.4 * AXIAL, hubs)
    normals = np.repeat(hub_normals, k, axis=0)
    index_i = np.repeat(np.arange(hubs), k)
    index_j = hubs + np.arange(hubs * k)
    se, se_contacts = dyadic_bootstrap(_a_c_statistic(normals), index_i, index_j, hubs + hubs * k, B, seed=3)
    ratio = (se / se_contacts) ** 2
    assert ratio[0] == pytest.approx(k, rel=0.20)
    assert se[1] > math.sqrt(k) / 1.2 * se_contacts[1]


def test_contacts_that_share_no_particle_get_the_contact_bootstraps_noise():
    m = 1800
    rng = np.random.default_rng(9)
    normals = sample_from(rng, 0.4 * AXIAL, m)
    index_i, index_j = np.arange(m), m + np.arange(m)
    se, se_contacts = dyadic_bootstrap(_a_c_statistic(normals), index_i, index_j, 2 * m, B, seed=4)
    assert (se / se_contacts) ** 2 == pytest.approx([1.0, 1.0], rel=0.32)


def test_particle_bootstrap_of_a_mean_is_the_standard_error_of_the_mean():
    n = 3000
    values = np.random.default_rng(2).uniform(0.5, 0.8, n)
    se = particle_bootstrap(lambda w: weighted_mean(values, w)[:, None], n, B, seed=5)
    # the bootstrap's variance of a mean is var(v)(1 - 1/n)/n; its relative error is 3.2 % (see above)
    assert se[0] ** 2 == pytest.approx(values.var() / n, rel=4 * math.sqrt(2 / (B - 1)))


def _jittered_bed(side: int = 10, radius: float = 0.001):
    grid = np.array([[i, j, k] for i in range(side) for j in range(side) for k in range(side)], float)
    rng = np.random.default_rng(1)
    positions = (grid + 0.5) * (2 * radius * 0.999) + rng.normal(scale=2e-5, size=grid.shape)
    positions[:, :2] -= side * radius
    atoms = AtomFrame(0, np.arange(1, len(grid) + 1), positions, np.full(len(grid), radius))
    return atoms, ContainerGeometry.from_geometry("cuboid", side * radius)


def test_every_new_measure_has_a_standard_error_and_band_in_summary_json():
    atoms, box = _jittered_bed()
    result = analyze_frames(atoms, None, None, container=box, bootstrap=40, figures=False, progress=lambda _m: None)
    measures = result.summary["network_measures"]
    noise = measures["noise"]
    json.dumps(noise, allow_nan=False)
    assert noise["resamples"] == 40
    spreads = []
    for region in ("whole", "bulk", "wall_layer"):
        block = noise["regions"][region]
        assert set(block) == {"a_c", "a_n", "a_t", "strong_pressure_share", "strong_deviator_share"}
        assert block["a_c"]["value"] == pytest.approx(measures["regions"][region]["anisotropy"]["a_c"]["magnitude"],
                                                      rel=1e-9)
        spreads += list(block.values())
        spreads += list(noise["voronoi"][region].values())
    layers = noise["janssen_ratio_layers"]
    assert len(layers) == len(measures["stress_layers"])
    spreads += [layer for layer in layers if layer["value"] is not None]
    assert set(noise["bond_order"]) == {"mean_q6", "fcc_fraction", "hcp_fraction"}
    assert noise["bond_order"]["mean_q6"]["value"] == pytest.approx(measures["bond_order"]["mean_q6"], rel=1e-12)
    assert noise["voronoi"]["bulk"]["packing_fraction"]["value"] == pytest.approx(
        measures["voronoi"]["regions"]["bulk"]["packing_fraction"], rel=1e-12)
    spreads += list(noise["bond_order"].values())
    for s in spreads:
        assert s["se"] is not None and s["se"] >= 0
        assert s["band_95"][0] == pytest.approx(s["value"] - Z_95 * s["se"], rel=1e-12, abs=1e-15)
        assert s["band_95"][1] == pytest.approx(s["value"] + Z_95 * s["se"], rel=1e-12, abs=1e-15)
    # the jittered lattice's particles differ: their Voronoi cells and q6 have a spread
    assert noise["voronoi"]["whole"]["mean_local_fraction"]["se"] > 0
    assert noise["bond_order"]["mean_q6"]["se"] > 0
