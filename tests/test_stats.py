"""Statistics: coordination (with iterative rattler removal), core packing fraction and its
profile, fabric tensor, θ profile, equator fraction and bootstrap noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from contactnet.analysis.contacts import ContactSet, detect_contacts
from contactnet.io.frames import AtomFrame
from contactnet.analysis.projection import binning, cells, project
from contactnet.analysis.stats import (ContainerGeometry, bootstrap_noise, coordination, equator_fraction, fabric,
                              packing_profile, theta_profile)

from test_analysis_lattices import D, fcc, simple_cubic
from test_projection import isotropic_normals


def _interior(frame: AtomFrame) -> np.ndarray:
    lo, hi = frame.positions.min(axis=0), frame.positions.max(axis=0)
    return np.all((frame.positions > lo + 0.5 * D) & (frame.positions < hi - 0.5 * D), axis=1)


def test_coordination_of_lattice_interiors_sc_6_fcc_12():
    sc = simple_cubic(6)
    z_sc = coordination(detect_contacts(sc), sc.n)
    assert np.all(z_sc.per_particle[_interior(sc)] == 6)
    assert z_sc.mean == pytest.approx(2 * 3 * 36 * 5 / 216)       # 2M/N
    face = fcc(3)
    z_fcc = coordination(detect_contacts(face), face.n)
    assert np.all(z_fcc.per_particle[_interior(face)] == 12)


def _contact_set(pairs: list[tuple[int, int]], n: int) -> ContactSet:
    i = np.array([p[0] for p in pairs])
    j = np.array([p[1] for p in pairs])
    m = len(pairs)
    normals = np.tile([[0.0, 0.0, 1.0]], (m, 1))
    return ContactSet(0, i + 1, j + 1, i, j, normals, np.zeros(m), np.zeros(m), "positions", "none")


def test_rattlers_are_removed_iteratively():
    # triangle 0-1-2, plus a chain 2-3-4 hanging from it, plus a lone particle 5
    contacts = _contact_set([(0, 1), (1, 2), (0, 2), (2, 3), (3, 4)], 6)
    z = coordination(contacts, 6)
    assert z.mean == pytest.approx(2 * 5 / 6)
    # 4 has one contact -> out; then 3 has one -> out; 5 has none: the triangle stays, Z = 2
    assert z.n_rattlers == 3
    assert z.mean_without_rattlers == pytest.approx(2.0)


def test_core_packing_fraction_of_a_simple_cubic_box_is_pi_over_6():
    frame = simple_cubic(10)                                  # fills [-5d, 5d]² × [0, 10d]
    profile = packing_profile(frame, ContainerGeometry.from_geometry("cuboid", 5 * D))
    # lattice cells align with the core edges (2 d in), so centre-counting is exact: only
    # float rounding remains (1e-12 relative)
    assert profile.core_fraction == pytest.approx(math.pi / 6, rel=1e-12)
    assert profile.core_z == pytest.approx((2 * D, 8 * D))
    np.testing.assert_allclose(profile.fraction, math.pi / 6, rtol=1e-12)


def test_slab_volumes_are_exact_sphere_caps():
    frame = simple_cubic(10)
    profile = packing_profile(frame, ContainerGeometry.from_geometry("cuboid", 5 * D), slab_in_diameters=0.25)
    r = D / 2
    # the first slab [2d, 2.25d] cuts the layer centred at 2.5d: a cap of height d/4, integrated
    # independently as ∫ π (R² - u²) du over u in [-R, -R/2]
    cap, _ = quad(lambda u: math.pi * (r * r - u * u), -r, -r / 2)
    assert profile.fraction[0] == pytest.approx(cap / (D * D * D / 4), rel=1e-9)   # quad accuracy
    assert profile.fraction[1] == pytest.approx((2 * math.pi * r ** 3 / 3 - cap) / (D ** 3 / 4), rel=1e-9)


def test_cylinder_core_uses_the_circular_cross_section():
    frame = simple_cubic(12)
    container = ContainerGeometry.from_geometry("cylinder", 6 * D)
    profile = packing_profile(frame, container)
    # core radius 4 d; the sphere columns whose centre lies inside it, each π/6 d² of solid
    # per unit height, over the disc area π (4 d)²
    xy = frame.positions[frame.positions[:, 2] == frame.positions[0, 2], :2]
    columns = int(np.sum(np.hypot(xy[:, 0], xy[:, 1]) < 4 * D))
    expected = columns * (math.pi / 6) * D * D / (math.pi * (4 * D) ** 2)
    assert profile.core_fraction == pytest.approx(expected, rel=1e-12)


def test_bounding_box_container_is_the_lattice_box():
    frame = simple_cubic(10)
    box = ContainerGeometry.from_bounding_box(frame)
    assert box.shape == "cuboid" and box.floor_z == pytest.approx(0.0, abs=1e-18)
    assert box.half_widths == pytest.approx((5 * D, 5 * D))
    assert packing_profile(frame, box).core_fraction == pytest.approx(math.pi / 6, rel=1e-12)


def test_fabric_of_simple_cubic_is_exactly_one_third_identity():
    f = fabric(detect_contacts(simple_cubic(4)).normal)
    np.testing.assert_allclose(f.tensor, np.eye(3) / 3, atol=1e-16)     # float division only
    assert f.anisotropy == pytest.approx(0.0, abs=1e-14)


def test_fabric_of_isotropic_normals_is_near_one_third_identity():
    m = 100_000
    f = fabric(isotropic_normals(m, seed=7))
    # Var(n_x²) = <n_x⁴> - 1/9 = 1/5 - 1/9 = 4/45 for uniform directions: 4σ bound per entry
    sigma = math.sqrt(4 / 45 / m)
    assert np.all(np.abs(np.diag(f.tensor) - 1 / 3) < 4 * sigma)
    assert np.trace(f.tensor) == pytest.approx(1.0, rel=1e-12)            # unit normals


def test_anisotropy_of_all_normals_along_z_is_15_over_2():
    f = fabric(np.tile([[0.0, 0.0, 1.0]], (10, 1)))
    # D = diag(-1/3, -1/3, 2/3), a = 15/2 D, sqrt(3/2 a:a) = 15/2 · sqrt(3/2 · 2/3) = 7.5
    assert f.anisotropy == pytest.approx(7.5, rel=1e-12)
    np.testing.assert_allclose(f.eigenvalues, [1, 0, 0], atol=1e-15)


def test_equator_fraction_of_isotropic_normals_is_cos_80():
    m = 200_000
    phi_theta = np.arccos(isotropic_normals(m, seed=8)[:, 2])
    frac = equator_fraction(phi_theta)
    p = math.cos(math.radians(80))        # (cos 80° - cos 100°)/2
    assert abs(frac - p) < 4 * math.sqrt(p * (1 - p) / m)                # binomial 4σ


def test_theta_profile_of_a_map_sums_to_one_and_matches_the_rows():
    cmap = project(isotropic_normals(5000, seed=9))
    profile = theta_profile(cmap.probability, cmap.binning)
    assert profile.probability.sum() == pytest.approx(1.0, abs=1e-12)
    ring = 2 * math.pi * (math.cos(math.radians(88)) - math.cos(math.radians(90)))
    assert profile.density[44] == pytest.approx(cmap.probability[44].sum() / ring, rel=1e-12)


def test_bootstrap_noise_matches_the_multinomial_prediction():
    m = 100_000
    grid = binning(10.0)
    grid_cells = cells(isotropic_normals(m, seed=4), grid)
    noise = bootstrap_noise(grid_cells, resamples=100, seed=3)
    # P of a cell = (X_c + X_mirror)/(2m); its variance ≈ p_c/(2m) with p_c = ΔΩ_c/4π.
    p_cell = np.broadcast_to(grid.cell_solid_angle[:, None] / (4 * math.pi), grid.shape)
    predicted = np.mean(np.sqrt(p_cell / (2 * m)))
    # std estimated from 100 resamples: ±7 % per cell, averaged over 648 cells -> well within 5 %
    assert noise.probability_std == pytest.approx(predicted, rel=0.05)
    again = bootstrap_noise(grid_cells, resamples=100, seed=3)
    assert again.probability_std == noise.probability_std               # seeded
    assert noise.theta_profile_std.shape == (18,) and np.all(noise.theta_profile_std > 0)
