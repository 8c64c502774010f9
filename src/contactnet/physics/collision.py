"""A high-accuracy single head-on collision under a contact law: the restitution, contact
time and peak overlap that every engine must reproduce (docs/physics.md)."""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass
from typing import Callable

import numpy as np

from contactnet.physics import collision_cache
from contactnet.physics.contact_law import (HERTZ_MODEL_MIN_RESTITUTION, HERTZ_TIME_PREFACTOR, ContactLaw,
                                            hertz_contact_time, kk_normal_force, liggghts_hertz_force)


@dataclass(frozen=True)
class CollisionResult:
    """Outcome of one head-on collision: restitution e = -v_out/v_in, time in contact (overlap > 0)
    and peak overlap."""

    impact_speed: float
    restitution: float
    contact_time: float
    peak_overlap: float


def integrate_collision(mass: float, force: Callable[[float, float], float], impact_speed: float,
                        time_scale: float, limit_force: bool = True,
                        rtol: float = 1e-12) -> CollisionResult:
    """High-accuracy head-on collision of an effective mass under a signed force(x, dx/dt).

    Integrates m x'' = -F(x, x') from x = 0, x' = v with an 8th-order Runge-Kutta (DOP853) at
    tolerance rtol, ending when the overlap returns to zero. With limit_force the force is
    clipped at zero: once it vanishes while the bodies separate they fly apart at constant
    speed (for Kuwabara-Kono k x + c x' keeps falling, so no force arises again); that instant
    fixes the restitution and the rest of the contact time is x/|x'|. Without it the pull at
    the end of a damped contact is integrated. time_scale estimates the contact time.
    """
    def rhs(_t, y):
        f = force(max(y[0], 0.0), y[1])
        return (y[1], -(max(f, 0.0) if limit_force else f) / mass)

    def overlap_gone(_t, y):
        return y[0]
    overlap_gone.terminal, overlap_gone.direction = True, -1

    def force_released(_t, y):
        # only a release while separating counts; approaching, the force is positive anyway
        return force(max(y[0], 0.0), y[1]) if y[1] < 0 else 1.0
    force_released.terminal, force_released.direction = True, -1

    def turning_point(_t, y):
        return y[1]
    turning_point.terminal, turning_point.direction = False, -1

    # the peak overlap is where the approach speed changes sign: an event gives it exactly
    events = (overlap_gone, turning_point) + ((force_released,) if limit_force else ())
    # Start a hair inside the contact so that x = 0 at t = 0 is not taken for the end.
    t0 = time_scale * 1e-9
    from scipy.integrate import solve_ivp  # here: scipy.integrate costs ~0.5-1 s to import, and few commands integrate

    sol = solve_ivp(rhs, (t0, 50.0 * time_scale), (impact_speed * t0, impact_speed),
                    method="DOP853", rtol=rtol,
                    atol=(impact_speed * time_scale * 1e-14, impact_speed * 1e-14),
                    events=events)
    if sol.status != 1:
        raise RuntimeError("single-contact integration did not end within 50 contact-time estimates")
    peak = float(sol.y_events[1][0][0]) if sol.t_events[1].size else float(np.max(sol.y[0]))
    if limit_force and sol.t_events[2].size:
        x_rel, v_rel = sol.y_events[2][0]
        contact_time = float(sol.t_events[2][0]) + x_rel / -v_rel
        v_out = -v_rel
    else:
        contact_time = float(sol.t_events[0][0])
        v_out = -float(sol.y_events[0][0][1])
    return CollisionResult(impact_speed, float(v_out) / impact_speed, float(contact_time), peak)


def kuwabara_kono_collision(law: ContactLaw, impact_speed: float, limit_force: bool = True,
                            rtol: float = 1e-12) -> CollisionResult:
    """Head-on collision under the Kuwabara-Kono law of `law` (pair or wall); the integrated
    numbers are kept in collision_cache, so a case checked or run again does not integrate."""
    inputs = (*astuple(law), impact_speed, limit_force, rtol)
    if (cached := collision_cache.lookup("kuwabara_kono_collision", inputs)) is not None:
        return CollisionResult(impact_speed, *cached)

    def force(x: float, v: float) -> float:
        return float(kk_normal_force(law.k, law.c, x, v, False))    # signed: the integrator clips it
    scale = hertz_contact_time(law, impact_speed)
    result = integrate_collision(law.M_star, force, impact_speed, scale, limit_force, rtol)
    collision_cache.store("kuwabara_kono_collision", inputs,
                          [result.restitution, result.contact_time, result.peak_overlap])
    return result


def restitution_curve(law: ContactLaw, speeds, limit_force: bool = True) -> list[CollisionResult]:
    """Kuwabara-Kono collisions at each impact speed: restitution falls as speed rises."""
    return [kuwabara_kono_collision(law, float(v), limit_force) for v in speeds]


def equivalent_restitution(law: ContactLaw, impact_speed: float) -> float:
    """The restitution of Kuwabara-Kono at `impact_speed`: the target of `model hertz`."""
    return kuwabara_kono_collision(law, impact_speed, limit_force=True).restitution


def hertz_model_collision(law: ContactLaw, youngs_star: float, restitution: float, impact_speed: float,
                          limit_force: bool = True) -> CollisionResult:
    """Head-on collision under LIGGGHTS `model hertz` with input restitution `restitution`."""
    force = liggghts_hertz_force(youngs_star, law.R_star, law.M_star, restitution)
    elastic = 4.0 / 3.0 * youngs_star * math.sqrt(law.R_star)
    scale = HERTZ_TIME_PREFACTOR * (law.M_star / elastic) ** 0.4 * impact_speed ** -0.2
    return integrate_collision(law.M_star, force, impact_speed, scale, limit_force)


def hertz_input_restitution(law: ContactLaw, youngs_star: float, target: float, impact_speed: float,
                            limit_force: bool = True) -> float:
    """The coefficientRestitution to give LIGGGHTS `model hertz` so that a collision at
    impact_speed rebounds with `target`. The Tsuji-type damping yields e only approximately for
    a Hertz spring (strongly damped: measured 0.29 for an input of 0.16), so the input is found
    by a root search on the integrated collision. Raises ValueError if no input in
    (0.05, 1] reaches the target. The input found is kept in collision_cache."""
    inputs = (*astuple(law), youngs_star, target, impact_speed, limit_force)
    if (cached := collision_cache.lookup("hertz_input_restitution", inputs)) is not None:
        return cached[0]
    from scipy.optimize import brentq

    def miss(e_in: float) -> float:
        return hertz_model_collision(law, youngs_star, e_in, impact_speed, limit_force).restitution - target
    lo, hi = HERTZ_MODEL_MIN_RESTITUTION * 1.0001, 1.0 - 1e-9
    if miss(lo) > 0.0:
        raise ValueError(f"model hertz cannot rebound as slowly as e = {target:.4g}: its smallest input "
                         f"e = {HERTZ_MODEL_MIN_RESTITUTION} already gives "
                         f"{miss(lo) + target:.4g}")
    found = brentq(miss, lo, hi, xtol=1e-10, rtol=1e-10)
    collision_cache.store("hertz_input_restitution", inputs, [found])
    return found
