"""Velocity Verlet for spheres, as LIGGGHTS `fix nve/sphere`: half-kick v and omega, drift x,
compute forces, half-kick again. The compiled loops of kernels.py are used where numba is
installed; they evaluate the same expressions element by element."""

from __future__ import annotations

from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.state import State


def half_kick(state: State, dt: float) -> None:
    """v += dt/2 F/m and omega += dt/2 T/I: the two half-steps of nve/sphere."""
    if kernels.AVAILABLE:
        kernels.half_kick(state.v, state.omega, state.force, state.torque, state.mass, state.inertia, 0.5 * dt)
        return
    state.v += (0.5 * dt / state.mass)[:, None] * state.force
    state.omega += (0.5 * dt / state.inertia)[:, None] * state.torque


def drift(state: State, dt: float) -> None:
    """x += dt v with the half-step velocity."""
    if kernels.AVAILABLE:
        kernels.drift(state.x, state.v, dt)
        return
    state.x += dt * state.v
