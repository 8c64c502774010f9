"""Solid spheres and free fall: the mass, moment of inertia and fall kinematics every part of
the project takes from here (contact laws, both engines, the settle criterion, the study)."""

from __future__ import annotations

import math

STANDARD_GRAVITY = 9.81
# Solid sphere: I = 2/5 m R^2 (LIGGGHTS fix nve/sphere uses the same INERTIA = 0.4).
SPHERE_INERTIA_FACTOR = 0.4


def sphere_mass(radius, density):
    """Mass of a solid sphere, 4/3 pi R^3 rho (floats or arrays of radii)."""
    return 4.0 / 3.0 * math.pi * radius ** 3 * density


def sphere_inertia(mass, radius):
    """Moment of inertia of a solid sphere about a diameter, 2/5 m R^2."""
    return SPHERE_INERTIA_FACTOR * mass * radius ** 2


def free_fall_speed(height: float, initial_speed: float = 0.0, gravity: float = STANDARD_GRAVITY) -> float:
    """Speed after falling `height` from `initial_speed` (energy: v^2 = v0^2 + 2 g h)."""
    return math.sqrt(initial_speed ** 2 + 2.0 * gravity * max(height, 0.0))


def free_fall_time(height: float, initial_speed: float = 0.0, gravity: float = STANDARD_GRAVITY) -> float:
    """Time to fall `height` starting downwards at `initial_speed`: the positive root of
    h = v0 t + g t^2 / 2. Without gravity the fall is uniform (a speed of at least 1 mm/s, the
    slowest stream LIGGGHTS inserts, keeps the time finite)."""
    height = max(height, 0.0)
    if gravity <= 0.0:
        return height / max(initial_speed, 1e-3)
    return (free_fall_speed(height, initial_speed, gravity) - initial_speed) / gravity
