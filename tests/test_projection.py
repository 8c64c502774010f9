"""The (φ, θ) projection: exact cells of lattice normals, the edge and pole conventions, the
central symmetry, and the density of isotropic normals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactnet.analysis.contacts import detect_contacts
from contactnet.analysis.projection import ISOTROPIC_DENSITY, angles, binning, cells, project
from contactnet.analysis.stats import theta_profile

from test_analysis_lattices import fcc, simple_cubic


def occupied(cmap) -> set[tuple[int, int]]:
    return {(int(r), int(c)) for r, c in np.argwhere(cmap.counts > 0)}


def mirrored(counts: np.ndarray) -> np.ndarray:
    """counts at (π - θ, φ + π): rows flipped, columns rolled by half."""
    return np.roll(counts[::-1, :], counts.shape[1] // 2, axis=1)


def isotropic_normals(m: int, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(m, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def test_simple_cubic_normals_land_in_the_six_axis_cells():
    contacts = detect_contacts(simple_cubic(6))
    cmap = project(contacts.normal)
    # n = +x, +y, +z (ids in z, y, x order); θ = 90° is on an edge: lower edge included, so n
    # is in row 45 and its partner -n in the mirrored row 44; the poles are at φ = 0 for both.
    assert occupied(cmap) == {(45, 0), (44, 90), (45, 45), (44, 135), (0, 0), (89, 0)}
    per_direction = 3 * 36 * 5 // 3       # 3 n²(n-1) contacts, a third along each axis
    for cell in occupied(cmap):
        assert cmap.counts[cell] == per_direction


def test_fcc_normals_land_in_their_twelve_cells():
    contacts = detect_contacts(fcc(3))
    cmap = project(contacts.normal)
    # The six n (nz > 0, or nz = 0 and ny > 0) by literal (θ°, φ°) -> (floor θ/2, floor φ/2),
    # each with its mirror (89 - row, col + 90 mod 180).
    n_cells = {(45 // 2, 0), (45 // 2, 180 // 2), (45 // 2, 90 // 2), (45 // 2, 270 // 2),
               (90 // 2, 45 // 2), (90 // 2, 135 // 2)}
    expected = n_cells | {(89 - r, (c + 90) % 180) for r, c in n_cells}
    assert len(expected) == 12
    assert occupied(cmap) == expected


def test_cell_edges_lower_edge_included_and_theta_pi_in_last_row():
    grid = binning(2.0)
    t = math.radians(2.0)
    normals = np.array([
        [math.sin(t), 0.0, math.cos(t)],                 # θ = 2° exactly: row 1 (lower edge)
        [math.cos(t), math.sin(t), 0.0],                 # φ = 2°: column 1
        [1.0, -1e-20, 0.0],                              # φ = -1e-20 -> 2π - ε folds to column 0
        [math.sin(1e-3), 0.0, -math.cos(1e-3)],          # θ just below π: last row
        [0.0, -1.0, 0.0],                                # φ = 270°: column 135
    ])
    c = cells(normals, grid)
    assert c.row.tolist() == [1, 45, 45, 89, 45]
    assert c.col.tolist() == [0, 1, 0, 0, 135]


@pytest.mark.parametrize("normal", [(0.0, 0.0, 1.0), (0.0, 0.0, -1.0), (-0.0, 0.0, 1.0),
                                    (-0.0, -0.0, -1.0), (1e-17, -1e-17, 1.0), (-1e-17, 1e-17, -1.0)])
def test_contact_along_z_is_at_phi_zero_for_both_partners(normal):
    n = np.array([normal])
    phi, theta = angles(n)
    phi_minus, theta_minus = angles(-n)
    assert phi[0] == 0.0 and phi_minus[0] == 0.0
    assert np.isfinite(theta).all() and np.isfinite(theta_minus).all()
    cmap = project(n)
    assert not np.isnan(cmap.density).any() and not np.isnan(cmap.force_map).any()
    assert occupied(cmap) == {(0, 0), (89, 0)}


def test_map_is_exactly_centrally_symmetric_on_random_normals():
    normals = isotropic_normals(200_000, seed=11)
    cmap = project(normals, normal_force=np.random.default_rng(3).random(normals.shape[0]))
    assert np.array_equal(cmap.counts, mirrored(cmap.counts))
    assert np.array_equal(cmap.probability, mirrored(cmap.probability))
    assert np.array_equal(cmap.force_map, mirrored(cmap.force_map))


# Normals on cell edges (multiples of 2°) and anywhere else, off the exact poles.
edge_angles = st.integers(min_value=1, max_value=89).map(lambda k: math.radians(2.0 * k))
any_theta = st.floats(min_value=1e-6, max_value=math.pi - 1e-6)
any_phi = st.floats(min_value=-math.pi, max_value=3 * math.pi)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.one_of(edge_angles, any_theta), st.one_of(edge_angles.map(lambda a: 2 * a), any_phi)),
                min_size=1, max_size=50),
       st.sampled_from([1.0, 2.0, 5.0, 10.0]))
def test_symmetry_holds_for_any_normals_and_bin_size(theta_phi, bins):
    tp = np.array(theta_phi)
    normals = np.stack([np.sin(tp[:, 0]) * np.cos(tp[:, 1]), np.sin(tp[:, 0]) * np.sin(tp[:, 1]),
                        np.cos(tp[:, 0])], axis=1)
    cmap = project(normals, bins_deg=bins)
    assert np.array_equal(cmap.counts, mirrored(cmap.counts))
    assert cmap.counts.sum() == 2 * len(theta_phi)


def test_isotropic_density_is_one_over_four_pi_in_every_10_degree_band():
    m = 500_000
    cmap = project(isotropic_normals(m, seed=5), bins_deg=10.0)
    profile = theta_profile(cmap.probability, cmap.binning)
    band_counts = cmap.counts.sum(axis=1)
    # 2m normals, a fraction (cos θ1 - cos θ2)/2 of the sphere per band
    expected_counts = m * (np.cos(cmap.binning.theta_edges[:-1]) - np.cos(cmap.binning.theta_edges[1:]))
    # Band count = X_b + X_mirror(b), binomial counts of n: variance ≈ its expectation
    # (Poisson), so a 4σ bound on each of the 18 bands (false alarm ~1e-3 in all).
    z = (band_counts - expected_counts) / np.sqrt(expected_counts)
    assert np.all(np.abs(z) < 4.0), z
    sigma_density = ISOTROPIC_DENSITY / np.sqrt(expected_counts)
    assert np.all(np.abs(profile.density - ISOTROPIC_DENSITY) < 4.0 * sigma_density)


def test_density_integrates_to_one_and_p_sums_to_one():
    cmap = project(isotropic_normals(10_000, seed=2))
    grid = cmap.binning
    assert cmap.probability.sum() == pytest.approx(1.0, abs=1e-12)    # float summation only
    solid = np.broadcast_to(grid.cell_solid_angle[:, None], grid.shape)
    assert (cmap.density * solid).sum() == pytest.approx(1.0, abs=1e-12)
    assert solid.sum() == pytest.approx(4 * math.pi, rel=1e-12)        # cells tile the sphere


def test_force_map_is_cell_mean_normalised_to_one_and_empty_cells_zero():
    normals = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 1.0, 0]])
    forces = np.array([1.0, 3.0, 4.0])
    cmap = project(normals, forces)
    # cell of +x holds the mean (1 + 3)/2 = 2, cell of +y holds 4: normalised 0.5 and 1
    assert cmap.force_map[45, 0] == 0.5 and cmap.force_map[44, 90] == 0.5
    assert cmap.force_map[45, 45] == 1.0 and cmap.force_map.max() == 1.0
    assert np.count_nonzero(cmap.force_map) == 4 and not np.isnan(cmap.force_map).any()


def test_zero_forces_and_no_contacts_give_zero_maps_without_nan():
    zero = project(np.array([[0, 0, 1.0]]), np.array([0.0]))
    assert zero.force_map.max() == 0.0
    empty = project(np.zeros((0, 3)), np.zeros(0))
    assert empty.total == 0 and not np.isnan(empty.probability).any() and empty.counts.sum() == 0


def test_bin_size_must_divide_180():
    assert binning(3.0).shape == (60, 120)
    with pytest.raises(ValueError):
        binning(7.0)
