"""The particle state of the mini DEM: positions, velocities, spins and what is derived from radii.

Arrays are (N,) or (N, 3), SI units. Particles are only ever appended (insertion), never
removed; a spatial sort (State.permute, at a neighbour-list rebuild of a large enough scene)
may move them to other places, and `origin` keeps the place each had in the order they came
in, the order in which frames list them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from contactnet.physics.bodies import SPHERE_INERTIA_FACTOR, sphere_inertia, sphere_mass

__all__ = ["State", "SPHERE_INERTIA_FACTOR"]

# The (N,) and (N, 3) arrays of a State, one entry per particle
_PER_PARTICLE = ("ids", "types", "x", "v", "omega", "radius", "mass", "inertia", "force", "torque")


@dataclass
class State:
    """Spheres with translation and rotation.

    ids, types: (N,) int64. x, v, omega, force, torque: (N, 3) float64. radius, mass,
    inertia: (N,) float64. origin: (N,) int64, each particle's place in the order the
    particles came in (appended or read), which State.permute carries along. time is the
    simulated time [s], step the number of steps taken.
    """

    ids: np.ndarray
    types: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    force: np.ndarray = field(default=None)   # type: ignore[assignment]
    torque: np.ndarray = field(default=None)  # type: ignore[assignment]
    origin: np.ndarray = field(default=None)  # type: ignore[assignment]
    step: int = 0
    time: float = 0.0

    def __post_init__(self) -> None:
        if self.force is None:
            self.force = np.zeros_like(self.x)
        if self.torque is None:
            self.torque = np.zeros_like(self.x)
        if self.origin is None:
            self.origin = np.arange(self.x.shape[0], dtype=np.int64)

    @property
    def n(self) -> int:
        return int(self.ids.shape[0])

    @classmethod
    def empty(cls) -> "State":
        z3 = np.zeros((0, 3))
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), z3, z3.copy(), z3.copy(), z, z.copy(), z.copy())

    @classmethod
    def spheres(cls, x, radius, density, v=None, omega=None, ids=None, types=None) -> "State":
        """Spheres at positions x (N, 3) with radii and densities (N,) or one each, of types (N,)
        (the particle classes, 1-based; default 1)."""
        x = np.array(x, dtype=float).reshape(-1, 3)
        n = x.shape[0]
        radius = np.broadcast_to(np.asarray(radius, dtype=float), (n,)).copy()
        mass = sphere_mass(radius, density)
        return cls(
            ids=np.arange(1, n + 1, dtype=np.int64) if ids is None else np.asarray(ids, np.int64).copy(),
            types=np.ones(n, np.int64) if types is None else np.asarray(types, np.int64).copy(),
            x=x,
            v=np.zeros((n, 3)) if v is None else np.array(v, dtype=float).reshape(n, 3),
            omega=np.zeros((n, 3)) if omega is None else np.array(omega, dtype=float).reshape(n, 3),
            radius=radius, mass=mass, inertia=sphere_inertia(mass, radius),
        )

    def append(self, other: "State") -> None:
        """Add the particles of `other` (already carrying their ids) at the end; they come in
        after every particle already here."""
        origin = np.concatenate([self.origin, self.n + other.origin])
        for name in _PER_PARTICLE:
            setattr(self, name, np.concatenate([getattr(self, name), getattr(other, name)]))
        self.origin = origin

    def permute(self, order: np.ndarray) -> None:
        """Move the particles to new places: new place p holds the particle that was at order[p]
        (every per-particle array alike, `origin` with them)."""
        for name in (*_PER_PARTICLE, "origin"):
            setattr(self, name, getattr(self, name)[order])

    def arrival_order(self) -> np.ndarray | None:
        """The permutation that lists the particles in the order they came in (the index array
        for frames), or None when they are in that order already."""
        if np.array_equal(self.origin, np.arange(self.n)):
            return None
        order = np.empty(self.n, np.int64)
        order[self.origin] = np.arange(self.n)
        return order

    def kinetic_energy(self) -> np.ndarray:
        """Translational plus rotational kinetic energy of each particle, (N,)."""
        return 0.5 * self.mass * np.einsum("ij,ij->i", self.v, self.v) + \
            0.5 * self.inertia * np.einsum("ij,ij->i", self.omega, self.omega)

    def max_speed(self) -> float:
        return float(np.sqrt(np.max(np.einsum("ij,ij->i", self.v, self.v)))) if self.n else 0.0
