"""Regimes the rest of the suite never visits, against hand-derived values (issue 11):

- two different finite materials in one contact, for a pair and for a wall (E*, B*, G*, the
  Kuwabara-Kono coefficients and their LIGGGHTS mapping), including a case whose walls are of
  another material than its particles;
- spheres of different sizes: geometric contact detection at Ri + Rj, the force from overlap
  with R* = Ri Rj / (Ri + Rj), and the projection of their normals.

Every expected value is computed here from the formulas of PHYSICS.md written out by hand
(the paper's printed E* = Ei Ej / (Ei(1-νj) + Ej(1-νi)), Hertz's 1/((1-νi²)/Ei + (1-νj²)/Ej),
Mindlin's G*), and checked once against literal numbers worked out on paper.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.contacts import contacts_from_pairs, detect_contacts
from contactnet.analysis.projection import angles, project
from contactnet.case import parse_case
from contactnet.case.materials import Material
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.physics import contact_law, effective_modulus
from contactnet.physics.contact_law import effective_shear_modulus, effective_viscosity
from contactnet.physics.parameters import contact_laws, derive

from pathlib import Path

SOFT = Material("soft", youngs_modulus=8.7e6, poisson_ratio=0.17, bulk_viscosity=708.2, viscous_poisson=0.15,
                density=1050.0)
STIFF = Material("stiff", youngs_modulus=2.0e7, poisson_ratio=0.30, bulk_viscosity=1500.0, viscous_poisson=0.25,
                 density=2500.0)
# Float arithmetic of the same formula in another order differs by a few ulps: 1e-12 relative.
EXACT = 1e-12


def paper_star(ai, pi, aj, pj):
    """The paper's printed combination (eqs 3, 6): note each modulus meets the OTHER ratio."""
    return ai * aj / (ai * (1.0 - pj) + aj * (1.0 - pi))


def hertz_star(ai, pi, aj, pj):
    return 1.0 / ((1.0 - pi ** 2) / ai + (1.0 - pj ** 2) / aj)


def test_effective_properties_of_two_different_materials():
    # literal values worked out by hand (6-7 digits, hence rel 1e-6)
    assert effective_modulus(SOFT, STIFF, "paper") == pytest.approx(7.668576e6, rel=1e-6)
    assert effective_modulus(SOFT, STIFF, "standard") == pytest.approx(6.364534e6, rel=1e-6)
    assert effective_viscosity(SOFT, STIFF, "paper") == pytest.approx(588.1571, rel=1e-6)
    assert effective_shear_modulus(SOFT, STIFF) == pytest.approx(1.402118e6, rel=1e-6)
    for formula, star in (("paper", paper_star), ("standard", hertz_star)):
        e = star(SOFT.youngs_modulus, SOFT.poisson_ratio, STIFF.youngs_modulus, STIFF.poisson_ratio)
        b = star(SOFT.bulk_viscosity, SOFT.viscous_poisson, STIFF.bulk_viscosity, STIFF.viscous_poisson)
        assert effective_modulus(SOFT, STIFF, formula) == pytest.approx(e, rel=EXACT)
        assert effective_viscosity(SOFT, STIFF, formula) == pytest.approx(b, rel=EXACT)
        # symmetric in the two bodies (a swapped i/j in one term would break this)
        assert effective_modulus(STIFF, SOFT, formula) == pytest.approx(e, rel=EXACT)
        assert effective_viscosity(STIFF, SOFT, formula) == pytest.approx(b, rel=EXACT)
    # the pairing matters: with different ratios, Ei(1-νi) + Ej(1-νj) would give another number
    wrong = SOFT.youngs_modulus * STIFF.youngs_modulus / (SOFT.youngs_modulus * (1 - SOFT.poisson_ratio)
                                                          + STIFF.youngs_modulus * (1 - STIFF.poisson_ratio))
    assert abs(wrong / effective_modulus(SOFT, STIFF, "paper") - 1) > 0.01


@pytest.mark.parametrize("kind", ["pair", "wall"])
def test_contact_law_of_two_different_materials(kind):
    radius, mu = 1.3e-3, 0.4
    law = contact_law(kind, SOFT, STIFF, radius, mu, "paper", tangential_damping=True)
    m = 4.0 / 3.0 * math.pi * radius ** 3 * SOFT.density          # the particle's own mass
    r_star, m_star = (radius / 2, m / 2) if kind == "pair" else (radius, m)   # LIGGGHTS: a wall takes R, m
    e = paper_star(SOFT.youngs_modulus, SOFT.poisson_ratio, STIFF.youngs_modulus, STIFF.poisson_ratio)
    b = paper_star(SOFT.bulk_viscosity, SOFT.viscous_poisson, STIFF.bulk_viscosity, STIFF.viscous_poisson)
    gi = SOFT.youngs_modulus / (2 * (1 + SOFT.poisson_ratio))
    gj = STIFF.youngs_modulus / (2 * (1 + STIFF.poisson_ratio))
    g = 1.0 / ((2 - SOFT.poisson_ratio) / gi + (2 - STIFF.poisson_ratio) / gj)
    assert (law.R_star, law.M_star) == pytest.approx((r_star, m_star), rel=EXACT)
    assert law.k == pytest.approx(4 / 3 * e * math.sqrt(r_star), rel=EXACT)
    assert law.c == pytest.approx(2 * b * math.sqrt(r_star), rel=EXACT)
    assert law.kt == pytest.approx(8 * g * math.sqrt(r_star), rel=EXACT)
    assert law.kn_ij == pytest.approx(4 / 3 * e, rel=EXACT)
    assert law.kt_ij == pytest.approx(8 * g, rel=EXACT)
    assert law.gamman_ij == pytest.approx(2 * b / m_star, rel=EXACT)
    assert law.gammat_ij == pytest.approx(law.gamman_ij, rel=EXACT)
    assert law.friction == mu
    # LIGGGHTS's force from its per-type numbers equals the law's (LIGGGHTS.md):
    # Fn = kn_ij sqrt(R* x) x + gamman_ij M* sqrt(R* x) v
    x, v = 3e-6, 0.05
    liggghts = law.kn_ij * math.sqrt(r_star * x) * x + law.gamman_ij * m_star * math.sqrt(r_star * x) * v
    assert law.normal_force(x, v) == pytest.approx(liggghts, rel=EXACT)


CASE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cuboid_in_volume.toml"


def test_a_case_with_walls_of_another_material():
    wall_table = ('material = { youngs_modulus = 2.0e7, poisson_ratio = 0.30, bulk_viscosity = 1500.0, '
                  'viscous_poisson = 0.25, density = 2500.0 }')
    text = CASE.read_text().replace('[walls]\nmaterial = "rapeseed"\nfriction = 0.3',
                                    f'[walls]\n{wall_table}\nfriction = 0.5')
    case = parse_case(text, "walls_of_steel.toml")
    assert case.walls.material.youngs_modulus == 2.0e7
    pair, wall = contact_laws(case)
    p = case.particles.material
    radius = case.particles.radius
    e_wall = paper_star(p.youngs_modulus, p.poisson_ratio, 2.0e7, 0.30)
    e_pair = paper_star(p.youngs_modulus, p.poisson_ratio, p.youngs_modulus, p.poisson_ratio)
    assert wall.k == pytest.approx(4 / 3 * e_wall * math.sqrt(radius), rel=EXACT)
    assert pair.k == pytest.approx(4 / 3 * e_pair * math.sqrt(radius / 2), rel=EXACT)     # untouched by the wall
    assert (pair.friction, wall.friction) == (0.3, 0.5)
    params = derive(case, check_timestep=False)
    assert params.wall.kn_ij == pytest.approx(4 / 3 * e_wall, rel=EXACT)
    assert params.pair.kn_ij == pytest.approx(4 / 3 * e_pair, rel=EXACT)


# --------------------------------------------------------------------------- unequal spheres

def _atoms(positions, radii, ids=None) -> AtomFrame:
    positions = np.asarray(positions, float)
    n = len(positions)
    return AtomFrame(0, np.asarray(ids if ids is not None else np.arange(1, n + 1), np.int64), positions,
                     np.asarray(radii, float))


def test_unequal_spheres_touch_at_the_sum_of_their_radii():
    small, large = 0.5e-3, 2.0e-3
    d = small + large
    # particle 1 (large) at the origin; 2 (small) just inside Ri + Rj along a tilted direction;
    # 3 (small) beyond Ri + Rj but within 2 R_large (a mean- or max-radius rule would take it);
    # 4 (large) at 2 R_large (touching 1 exactly: eq 7 is <=); 3 and 2 are apart
    u = np.array([1.0, 2.0, 2.0]) / 3.0
    positions = [[0, 0, 0], (d * (1 - 1e-3)) * u, [0.0, -(d * 1.05), 0.0], [0.0, 0.0, -2 * large]]
    atoms = _atoms(positions, [large, small, small, large])
    contacts = detect_contacts(atoms, relative_tolerance=0.0)
    assert contacts.pair_set() == {(1, 2), (1, 4)}
    by_pair = {(int(i), int(j)): k for k, (i, j) in enumerate(zip(contacts.id_i, contacts.id_j))}
    k12, k14 = by_pair[1, 2], by_pair[1, 4]
    assert contacts.overlap[k12] == pytest.approx(d * 1e-3, rel=1e-9)
    assert contacts.overlap[k14] == pytest.approx(0.0, abs=1e-18)
    np.testing.assert_allclose(contacts.normal[k12], u, rtol=0, atol=1e-15)
    # the projection sees only the direction: φ = atan2(2, 1), θ = arccos(2/3)
    phi, theta = angles(contacts.normal[[k12]])
    assert phi[0] == pytest.approx(math.atan2(2.0, 1.0), abs=1e-12)
    assert theta[0] == pytest.approx(math.acos(2.0 / 3.0), abs=1e-12)
    cmap = project(contacts.normal[[k12]])
    row, col = int(math.degrees(math.acos(2 / 3)) // 2), int(math.degrees(math.atan2(2, 1)) // 2)
    mirror_row, mirror_col = 89 - row, (col + 90) % 180          # -n: θ → π - θ, φ → φ + π
    assert cmap.counts[row, col] == 1 and cmap.counts[mirror_row, mirror_col] == 1 and cmap.total == 2


def test_force_from_overlap_uses_the_reduced_radius_of_unequal_spheres():
    small, large = 0.5e-3, 2.0e-3
    law = contact_law("pair", SOFT, SOFT, 1.0e-3, 0.0, "paper")       # the law of the mean sphere
    e = paper_star(SOFT.youngs_modulus, SOFT.poisson_ratio, SOFT.youngs_modulus, SOFT.poisson_ratio)
    delta = 4e-6
    atoms = _atoms([[0, 0, 0], [small + large - delta, 0, 0], [0, 0, 2 * small - delta]], [small, large, small])
    contacts = detect_contacts(atoms, relative_tolerance=0.0, law=law, force_from="overlap")
    assert contacts.force_source == "overlap"
    force = dict(zip(zip(contacts.id_i.tolist(), contacts.id_j.tolist()), contacts.normal_force))
    r_small_large = small * large / (small + large)
    r_small_small = small / 2
    assert force[1, 2] == pytest.approx(4 / 3 * e * math.sqrt(r_small_large) * delta ** 1.5, rel=1e-6)
    assert force[1, 3] == pytest.approx(4 / 3 * e * math.sqrt(r_small_small) * delta ** 1.5, rel=1e-6)
    # (rel 1e-6: the overlaps come from positions of ~1e-3 m, known to ~1e-19 m, i.e. 1e-13 of δ,
    # raised to 1.5; 1e-6 leaves room and still fails for any wrong radius, which is a factor > 1.1)
    # the same from a pair dump without delta: the overlap from the atoms' own radii
    frame = ContactFrame(0, np.array([1, 1]), np.array([2, 3]))
    from_pairs = contacts_from_pairs(frame, atoms, force_from="overlap", law=law)
    np.testing.assert_allclose(from_pairs.overlap, [delta, delta], rtol=1e-9)
    np.testing.assert_allclose(from_pairs.normal_force, [force[1, 2], force[1, 3]], rtol=1e-12)
