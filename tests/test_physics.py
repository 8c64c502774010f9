"""physics.py against hand-computed values and known solutions of the single-contact problem.

Expected values are computed here from the printed formulas (PHYSICS.md, LIGGGHTS.md), not by
calling the functions under test.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from contactnet import physics
from contactnet.case.materials import RAPESEED, RIGID

E, NU, B, SIGMA, RHO = 8.7e6, 0.17, 708.2, 0.15, 1050.0   # the paper's rapeseed
R = 0.001                                                  # d = 2 mm
MASS = 4.0 / 3.0 * math.pi * R ** 3 * RHO
# Float formulas evaluated two ways agree to rounding; 1e-12 relative leaves room for it.
EXACT = 1e-12


def _law(kind="pair", other=RAPESEED, formula="paper", friction=0.3):
    return physics.contact_law(kind, RAPESEED, other, R, friction, formula)


def test_paper_effective_modulus_equal_particles():
    # paper formula with equal materials: E* = E^2 / (2 E (1 - nu)) = E / (2 (1 - nu)) = 5.2410e6 Pa
    law = _law()
    assert law.E_star == pytest.approx(E / (2 * (1 - NU)), rel=EXACT)
    assert law.E_star == pytest.approx(5.2410e6, rel=1e-4)   # PHYSICS.md prints 5 digits
    assert law.B_star == pytest.approx(B / (2 * (1 - SIGMA)), rel=EXACT)


def test_paper_and_standard_rigid_wall_limits():
    # Ej -> inf: paper E* = E / (1 - nu), standard E* = E / (1 - nu^2)
    assert _law("wall", RIGID, "paper").E_star == pytest.approx(E / (1 - NU), rel=EXACT)
    assert _law("wall", RIGID, "standard").E_star == pytest.approx(E / (1 - NU ** 2), rel=EXACT)


def test_standard_effective_modulus_has_squares():
    law = _law(formula="standard")
    assert law.E_star == pytest.approx(E / (2 * (1 - NU ** 2)), rel=EXACT)
    # the two formulas differ by (1 + nu) = 17 % for nu = 0.17 (PHYSICS.md)
    assert _law().E_star / law.E_star == pytest.approx(1 + NU, rel=EXACT)


def test_liggghts_mapping_pair_and_wall():
    pair, wall = _law("pair"), _law("wall")
    e_star = E / (2 * (1 - NU))
    b_star = B / (2 * (1 - SIGMA))
    # pair: M* = m/2, R* = R/2; wall: M* = m, R* = R (fix_wall_gran_base.h, LIGGGHTS.md)
    assert pair.M_star == pytest.approx(MASS / 2, rel=EXACT)
    assert wall.M_star == pytest.approx(MASS, rel=EXACT)
    assert pair.R_star == pytest.approx(R / 2, rel=EXACT) and wall.R_star == pytest.approx(R, rel=EXACT)
    for law in (pair, wall):
        assert law.kn_ij == pytest.approx(4 / 3 * e_star, rel=EXACT)
        assert law.gamman_ij == pytest.approx(2 * b_star / law.M_star, rel=EXACT)
        assert law.k == pytest.approx(4 / 3 * e_star * math.sqrt(law.R_star), rel=EXACT)
        assert law.c == pytest.approx(2 * b_star * math.sqrt(law.R_star), rel=EXACT)
    # the wall's gamman_ij is half the pair's: M* doubles
    assert wall.gamman_ij == pytest.approx(pair.gamman_ij / 2, rel=EXACT)


def test_normal_force_is_kuwabara_kono_and_clipped():
    law = _law()
    x, v = 5e-6, 0.3
    expected = law.k * x ** 1.5 + law.c * math.sqrt(x) * v
    assert float(law.normal_force(x, v)) == pytest.approx(expected, rel=EXACT)
    # separating fast: the viscous term would pull; limitForce clips it to zero
    assert float(law.normal_force(x, -10.0)) == 0.0
    assert float(law.normal_force(x, -10.0, limit_force=False)) < 0.0


def test_rayleigh_time_of_rapeseed():
    g = E / (2 * (1 + NU))
    t_r = math.pi * R * math.sqrt(RHO / g) / (0.1631 * NU + 0.8766)
    assert physics.rayleigh_time(R, RAPESEED) == pytest.approx(t_r, rel=EXACT)
    assert t_r == pytest.approx(58.4e-6, abs=0.05e-6)     # PHYSICS.md: "t_R = 58.4 us", 3 digits


@pytest.mark.parametrize("speed", [0.01, 0.1, 1.0])
def test_undamped_collision_is_exact_hertz(speed):
    law = dataclasses.replace(_law(), c=0.0)
    col = physics.kuwabara_kono_collision(law, speed)
    assert col.restitution == pytest.approx(1.0, abs=1e-9)   # energy conserved to the integrator's rtol 1e-12
    # t = 3.2180 (m*/k)^(2/5) v^(-1/5): the constant is printed to 5 digits, hence 1e-4
    assert col.contact_time == pytest.approx(3.2180 * (law.M_star / law.k) ** 0.4 * speed ** -0.2, rel=1e-4)
    # x_max = (5 m* v^2 / (4 k))^(2/5); the peak is read from dense output sampled at 2e4 points: 1e-6
    assert col.peak_overlap == pytest.approx((5 * law.M_star * speed ** 2 / (4 * law.k)) ** 0.4, rel=1e-6)


def test_weak_damping_matches_ramirez_series():
    base = _law(formula="standard")
    law = dataclasses.replace(base, c=1e-6 * base.k)   # c/k = 1e-6 s
    v = 1.0
    a = 2 * law.c / (3 * law.k)
    beta = 1.5 * a * (law.k / law.M_star) ** 0.4
    series = 1 - 1.15344 * beta * v ** 0.2 + 0.79826 * beta ** 2 * v ** 0.4
    col = physics.kuwabara_kono_collision(law, v, limit_force=False)
    # PHYSICS.md: series 0.976605 vs ODE 0.976600; the series' next term bounds the gap to ~1e-5
    assert col.restitution == pytest.approx(series, abs=2e-5)
    assert series == pytest.approx(0.976605, abs=1e-6)


@pytest.mark.parametrize("speed, expected", [(0.01, 0.38), (0.1, 0.26), (1.0, 0.16)])
def test_paper_rapeseed_pair_restitution(speed, expected):
    col = physics.kuwabara_kono_collision(_law(), speed)
    # PHYSICS.md gives 2 significant digits: +-0.006 covers the rounding of the last one
    assert col.restitution == pytest.approx(expected, abs=0.006)
    assert 200e-6 <= col.contact_time <= 450e-6          # PHYSICS.md: 200-450 us
    # PHYSICS.md: 0.9-25 um, printed to 1 and 2 significant digits: [0.85, 25.5] um
    assert 0.85e-6 <= col.peak_overlap <= 25.5e-6


def test_paper_rapeseed_wall_restitution():
    col = physics.kuwabara_kono_collision(_law("wall"), 1.0)
    assert col.restitution == pytest.approx(0.18, abs=0.006)   # PHYSICS.md, 2 significant digits


def test_restitution_falls_with_speed():
    # velocity-dependent restitution is a property of the KK model (PHYSICS.md)
    es = [c.restitution for c in physics.restitution_curve(_law(), [0.01, 0.1, 1.0])]
    assert es[0] > es[1] > es[2]
