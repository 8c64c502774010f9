"""The time-step limit with damping, and the calibration of LIGGGHTS `model hertz`."""

from __future__ import annotations

import dataclasses

import pytest

from contactnet import physics
from contactnet.case.materials import RAPESEED

R = 0.001


def _verlet_growth(omega: float, gamma: float, dt: float, steps: int = 4000) -> float:
    """Amplitude after `steps` of LIGGGHTS-style velocity Verlet (the force sees the half-kicked
    velocity) on x'' = -omega^2 x - gamma x', from x = 1, v = 0."""
    x, v = 1.0, 0.0
    a = -omega ** 2 * x
    for _ in range(steps):
        v_half = v + 0.5 * dt * a
        x += dt * v_half
        a = -omega ** 2 * x - gamma * v_half
        v = v_half + 0.5 * dt * a
        if abs(x) > 1e6:
            break
    return abs(x) + abs(v) / omega


@pytest.mark.parametrize("zeta", [0.0, 0.3, 1.0, 5.0, 50.0])
def test_damped_verlet_bound_separates_stable_from_unstable_steps(zeta):
    omega = 1.0
    gamma = 2.0 * zeta * omega
    bound = physics.damped_verlet_bound(omega, gamma)
    # 1 % either side of the bound: the scheme decays below it and explodes above it
    assert _verlet_growth(omega, gamma, 0.99 * bound) < 10.0
    assert _verlet_growth(omega, gamma, 1.01 * bound) > 1e3


def test_heavy_damping_lowers_the_limit_to_about_one_over_gamma():
    pair = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
    wall = physics.contact_law("wall", RAPESEED, RAPESEED, R, 0.3, "paper")
    normal = physics.timestep_limit([pair, wall], RAPESEED, R, 1.0)
    heavy = [dataclasses.replace(law, c=100 * law.c, gamman_ij=100 * law.gamman_ij) for law in (pair, wall)]
    damped = physics.timestep_limit(heavy, RAPESEED, R, 1.0)
    # B x 100 makes the damping rate dominate: the limit falls by more than 10x and names it
    assert damped.limit < normal.limit / 10.0
    assert "damping" in damped.reason and "normal" in damped.reason


@pytest.mark.parametrize("e_in", [0.1, 0.5, 0.9])
def test_model_hertz_without_limit_force_rebounds_with_its_input(e_in):
    # The Tsuji-type damping of LIGGGHTS model hertz is built so that e is exactly the input
    # for a Hertz spring without force clipping, at every speed (tolerance: integrator, 1e-8).
    pair = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
    y_star = physics.effective_modulus(RAPESEED, RAPESEED, "standard")
    for v in (0.1, 1.0, 5.0):
        e = physics.hertz_model_collision(pair, y_star, e_in, v, limit_force=False).restitution
        assert e == pytest.approx(e_in, abs=1e-8)


def test_model_hertz_calibration_with_limit_force_hits_the_target_at_every_speed():
    pair = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
    y_star = physics.effective_modulus(RAPESEED, RAPESEED, "standard")
    target = 0.5
    e_in = physics.hertz_input_restitution(pair, y_star, target, 1.0, limit_force=True)
    # limitForce shortens the damped phase, so the input must be lower than the target
    assert e_in < target
    # the model's restitution does not depend on speed (dimensional analysis of F ~ x^1.5, x^0.25 x'),
    # so the input found at 1 m/s hits the target at 0.1 and 5 m/s too (root-finder tolerance 1e-8)
    for v in (0.1, 5.0):
        e = physics.hertz_model_collision(pair, y_star, e_in, v, limit_force=True).restitution
        assert e == pytest.approx(target, abs=1e-7)


def test_model_hertz_cannot_rebound_as_slowly_as_rapeseed_with_limit_force():
    pair = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
    y_star = physics.effective_modulus(RAPESEED, RAPESEED, "standard")
    target = physics.equivalent_restitution(pair, 1.0)
    with pytest.raises(ValueError, match="cannot rebound as slowly"):
        physics.hertz_input_restitution(pair, y_star, target, 1.0, limit_force=True)
