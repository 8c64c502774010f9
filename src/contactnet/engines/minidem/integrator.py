"""Velocity Verlet for spheres, as LIGGGHTS `fix nve/sphere`: half-kick v and omega, drift x,
compute forces, half-kick again."""

from __future__ import annotations

from .state import State


def half_kick(state: State, dt: float) -> None:
    """v += dt/2 F/m and omega += dt/2 T/I: the two half-steps of nve/sphere."""
    state.v += (0.5 * dt / state.mass)[:, None] * state.force
    state.omega += (0.5 * dt / state.inertia)[:, None] * state.torque


def drift(state: State, dt: float) -> None:
    """x += dt v with the half-step velocity."""
    state.x += dt * state.v
