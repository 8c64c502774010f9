"""The contact law written once (physics.contact_law.kk_normal_force, mindlin_history_force):
the same Python function evaluated on floats, on arrays and compiled by numba, each against
the formulas written out here; the mini DEM's two force paths use it; the time-step limit with
tangential damping, derived here from the material constants; sphere and free-fall helpers.

Expected values come from the printed formulas (PHYSICS.md, LIGGGHTS.md), not from the code
under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from contactnet import physics
from contactnet.case import parse_case
from contactnet.case.materials import RAPESEED
from contactnet.engines.minidem import kernels
from contactnet.physics.contact_law import kk_normal_force, mindlin_history_force
from contactnet.physics.parameters import derive

E, NU, B, SIGMA, RHO = 8.7e6, 0.17, 708.2, 0.15, 1050.0   # the paper's rapeseed
R = 0.001
# Float formulas evaluated two ways agree to rounding; 1e-12 relative leaves room for it.
EXACT = 1e-12


def test_normal_force_floats_arrays_and_compiled_agree_with_the_formula():
    k, c = 1.7e5, 3.1
    x = np.array([0.0, 1e-7, 5e-6, 2e-5])
    v = np.array([0.3, -0.2, 0.05, -40.0])
    expected = k * x ** 1.5 + c * np.sqrt(x) * v
    clipped = np.maximum(expected, 0.0)
    assert clipped[-1] == 0.0 and expected[-1] < 0.0      # the data visit the clipped regime
    np.testing.assert_allclose(kk_normal_force(k, c, x, v, False), expected, rtol=EXACT)
    np.testing.assert_allclose(kk_normal_force(k, c, x, v, True), clipped, rtol=EXACT)
    for xi, vi, want in zip(x, v, clipped):
        assert float(kk_normal_force(k, c, float(xi), float(vi), True)) == pytest.approx(want, rel=EXACT, abs=0.0)
    if kernels.AVAILABLE:
        compiled = kernels._kk_normal_force
        for xi, vi, want in zip(x, v, clipped):
            assert compiled(k, c, float(xi), float(vi), True) == pytest.approx(want, rel=EXACT, abs=0.0)
    # a negative overlap is no contact
    assert float(kk_normal_force(k, c, -1e-6, 1.0, False)) == 0.0


def _history_by_hand(h, t, n, dt, kt, gammat, mu, fn):
    """LIGGGHTS tangential_model_history.h as LIGGGHTS.md prints it, with plain branches."""
    h = np.asarray(h, float) + np.asarray(t, float) * dt
    h = h - np.dot(h, n) * np.asarray(n)
    ft = -kt * h
    if np.linalg.norm(ft) > mu * abs(fn):
        ft = ft * (mu * abs(fn) / np.linalg.norm(ft))
        h = -ft / kt
    else:
        ft = ft - gammat * np.asarray(t)
    return ft, h


@pytest.mark.parametrize("case", ["stick", "slide"])
def test_mindlin_history_force_sticks_and_slides_like_liggghts(case):
    n = np.array([0.0, 0.6, 0.8])
    t = np.array([0.02, -0.03, 0.0225])          # has a normal part, which the history must lose
    h0 = np.array([1e-7, 2e-7, -1.5e-7])
    kt, gammat, mu, dt = 2.0e3, 0.01, 0.3, 1e-5
    fn = 10.0 if case == "stick" else 1e-4         # a small normal force lets the spring slide
    want_ft, want_h = _history_by_hand(h0, t, n, dt, kt, gammat, mu, fn)
    sliding = np.linalg.norm(want_ft) == pytest.approx(mu * fn, rel=1e-9)
    assert sliding == (case == "slide")
    for fn_value in (fn, -fn):                     # Coulomb takes |Fn|
        got = mindlin_history_force(*h0, *t, *n, dt, kt, gammat, mu, fn_value)
        np.testing.assert_allclose(got[:3], want_ft, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(got[3:], want_h, rtol=1e-12, atol=1e-22)
    # arrays of contacts, and numba's compilation of the same function, give the same numbers
    cols = [np.array([a, a]) for a in (*h0, *t, *n)]
    got = mindlin_history_force(*cols, dt, kt, gammat, mu, np.array([fn, fn]))
    np.testing.assert_allclose(np.stack(got[:3], axis=1), [want_ft, want_ft], rtol=1e-12, atol=1e-18)
    if kernels.AVAILABLE:
        got = kernels._mindlin_history_force(*h0, *t, *n, dt, kt, gammat, mu, fn)
        np.testing.assert_allclose(got[:3], want_ft, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(got[3:], want_h, rtol=1e-12, atol=1e-22)


def test_compiled_pair_kernel_is_the_hertz_stiffness_force_of_two_unequal_spheres():
    """Two spheres of different radii and masses: the kernel's normal force is
    kn_ij sqrt(R* x) x - gamman_ij M* sqrt(R* x) vn with that pair's own R* and M*."""
    law = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
    ri, rj = 1.0e-3, 0.6e-3
    mi, mj = physics.sphere_mass(ri, RHO), physics.sphere_mass(rj, RHO)
    overlap = 3e-6
    x = np.array([[0.0, 0.0, 0.0], [ri + rj - overlap, 0.0, 0.0]])
    v = np.array([[0.1, 0.0, 0.0], [-0.05, 0.0, 0.0]])     # approaching at 0.15 m/s
    force, torque = np.zeros((2, 3)), np.zeros((2, 3))
    touch, f, fn, ov = np.zeros(1, np.bool_), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1)
    kernels.pair_forces(x, v, np.zeros((2, 3)), np.array([ri, rj]), np.array([mi, mj]), np.array([0]), np.array([1]),
                        np.zeros((1, 3)), force, torque,
                        *(np.array([[value]]) for value in (law.kn_ij, law.kt_ij, law.gamman_ij, 0.0, 0.3)), True,
                        False, False, 1e-6, touch, f, fn, ov, np.zeros(2, np.int64))   # per class pair: one class
    r_star, m_star = ri * rj / (ri + rj), mi * mj / (mi + mj)
    poly = math.sqrt(r_star * overlap)
    expected = law.kn_ij * poly * overlap + law.gamman_ij * m_star * poly * 0.15
    # the force on sphere 0 points away from sphere 1 (-x)
    assert force[0, 0] == pytest.approx(-expected, rel=EXACT)
    assert force[1, 0] == pytest.approx(expected, rel=EXACT)


def test_timestep_limit_with_tangential_damping():
    """The limit of a case with tangential damping, derived here from the material constants.

    The tangential mode of a pair at its peak overlap x_p has stiffness kt sqrt(x_p) on the
    reduced mass 2 M*/7 of a rolling sphere and damping gammat_ij M* sqrt(R* x_p) (gammat_ij =
    gamman_ij = 2 B*/M*); velocity Verlet is stable below (2/w)(sqrt(1+z^2)-z), z = g/(2w); the
    limit is half the smallest bound of the normal and tangential modes of pair and wall."""
    text = f"""
name = "damped"
[particles]
count = 10
diameter = {2 * R}
material = "rapeseed"
friction = 0.3
[container]
shape = "cuboid"
side_in_diameters = 5
height_in_diameters = 8
[filling]
method = "in_volume"
[contact]
effective_modulus = "paper"
[effects]
enabled = ["gravity", "walls", "friction", "tangential_damping"]
"""
    case = parse_case(text, "damped.toml")
    params = derive(case, check_timestep=False)      # 0.15 t_R is above this limit: that is the point
    v = math.sqrt(2 * 9.81 * case.filling.fill_height_in_diameters * 2 * R)
    g_mod = E / (2 * (1 + NU))
    bounds = []
    m = 4.0 / 3.0 * math.pi * R ** 3 * RHO
    # the walls are of rapeseed too (the default): the same E*, B*, G* as a pair (paper formulas,
    # Mindlin G*), with the wall's R* = R and M* = m
    e_star, b_star, g_star = E / (2 * (1 - NU)), B / (2 * (1 - SIGMA)), g_mod / (2 * (2 - NU))
    for r_star, m_star in ((R / 2, m / 2), (R, m)):
        k, c = 4 / 3 * e_star * math.sqrt(r_star), 2 * b_star * math.sqrt(r_star)

        def rhs(_t, y):
            return (y[1], -max(k * y[0] ** 1.5 + c * math.sqrt(max(y[0], 0.0)) * y[1], 0.0) / m_star)

        def turn(_t, y):
            return y[1]
        turn.terminal, turn.direction = True, -1
        sol = solve_ivp(rhs, (0, 1e-2), (0.0, v), events=turn, rtol=1e-10, atol=(1e-15, 1e-12))
        x_p = sol.y_events[0][0][0]
        m_t = 2 * m_star / 7
        omega_n, gamma_n = math.sqrt(1.5 * k * math.sqrt(x_p) / m_star), c * math.sqrt(x_p) / m_star
        gammat_ij = 2 * b_star / m_star
        omega_t = math.sqrt(8 * g_star * math.sqrt(r_star) * math.sqrt(x_p) / m_t)
        gamma_t = gammat_ij * m_star * math.sqrt(r_star * x_p) / m_t
        for omega, gamma in ((omega_n, gamma_n), (omega_t, gamma_t)):
            zeta = gamma / (2 * omega)
            bounds.append(2 / omega * (math.sqrt(1 + zeta ** 2) - zeta))
    expected = 0.5 * min(bounds)
    # the peak overlap is integrated to 1e-10 here and to 1e-8 by the code: the limit moves
    # as x_p^(-1/4), so 1e-6 relative is ample
    assert params.timestep_limit.limit == pytest.approx(expected, rel=1e-6)
    # tangential damping tightens the limit: without it the same case allows a longer step
    undamped = derive(case.with_changes(effects=case.effects - {"tangential_damping"}), check_timestep=False)
    assert undamped.timestep_limit.limit > params.timestep_limit.limit * 1.01


def test_sphere_mass_inertia_and_free_fall():
    assert physics.sphere_mass(R, RHO) == pytest.approx(4 / 3 * math.pi * R ** 3 * RHO, rel=EXACT)
    m = physics.sphere_mass(R, RHO)
    assert physics.sphere_inertia(m, R) == pytest.approx(0.4 * m * R ** 2, rel=EXACT)
    # h = v0 t + g t^2 / 2 at the returned time, and the speed there is v0 + g t
    h, v0, g = 0.023, 0.5, 9.81
    t = physics.free_fall_time(h, v0, g)
    assert v0 * t + 0.5 * g * t * t == pytest.approx(h, rel=1e-12)
    assert physics.free_fall_speed(h, v0, g) == pytest.approx(v0 + g * t, rel=1e-12)
    assert physics.free_fall_time(h, 0.0, g) == pytest.approx(math.sqrt(2 * h / g), rel=1e-12)
