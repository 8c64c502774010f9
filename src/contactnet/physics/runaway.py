"""Physical bounds a healthy run stays within: the box particles must stay in, the fastest a
particle can move, and the mechanical energy the system can hold. Both engines check them
(the mini DEM in engines/minidem/guard.py, LIGGGHTS in settle.j2) so that an escape or a blow-up
stops the run within seconds, naming the particles, instead of ending "settled" or in a
MemoryError.

The speed bound. Nothing in a pour adds energy after insertion: gravity turns the height a
particle is released from into speed, contacts only dissipate, and the walls stand still. So a
particle reaches at most its free-fall speed from the release height, sqrt(v0^2 + 2 g h), plus
what it is given by others in collisions (and, for an initial set, by the elastic energy of its
initial overlaps). Among equal spheres a collision shares the momentum; to move RUNAWAY_SPEED_FACTOR
= 3 times its free-fall speed a sphere would have to hold 9 times its own share of the energy, the
whole of eight others', which damped contacts (e < 1) do not gather. An instability (a time step
above the limit, a sphere started inside a wall) grows speeds exponentially, so it passes
the bound within a few steps of starting.

The energy bound (EnergyBudget). Kinetic plus gravitational energy, sum_i (m v^2/2 + I w^2/2 +
m g z), can only fall below what the particles brought in: for a filling, at most
m v0^2/2 + m g h each (h the top of the release), for an initial set its own start values plus
its initial elastic energy; ENERGY_GROWTH_TOLERANCE of the release energy is allowed for the
integrator. Both engines compare the same sum with the same limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contactnet.case import Case
from contactnet.physics.contact_law import ContactLaw
from contactnet.physics.parameters import CaseParameters
from contactnet.physics.bodies import free_fall_speed, sphere_inertia, sphere_mass
from contactnet.physics.settle import Release, SettleCriterion, filling_release, initial_release, settle_criterion

RUNAWAY_SPEED_FACTOR = 3.0
# What a user can change when a run runs away, for both engines' messages.
RUNAWAY_FIX = ("lower the time step (numerics.timestep_rayleigh_fraction), check that the filling starts above "
               "the floor (filling.drop_height_in_diameters >= 1) and inside the container, or raise "
               "container.height_in_diameters if spheres bounce out over the open top")
# The smallest speed bound: a case with neither gravity nor start speeds would otherwise flag
# the numerical noise of particles at rest (the same floor as parameters.largest_impact_speed).
MIN_SPEED_BOUND = 0.1
# Velocity Verlet's energy error at a time step within the limit is below 1e-3 of the impact
# energy per collision (tests/test_stability.py measures |e^2 - 1| of an undamped collision);
# 10 % of the release energy is a hundred times that, and an instability passes it in steps.
ENERGY_GROWTH_TOLERANCE = 0.1


@dataclass(frozen=True)
class RunawayBounds:
    """The box [m] as ((xlo, xhi), (ylo, yhi), (zlo, zhi)), the container a particle centre
    must not pass through (shape, half width, None without walls), the speed bound [m/s] and
    the reference speed it is a multiple of."""

    box: tuple[tuple[float, float], ...]
    container_shape: str
    container_half_width: float | None
    release_speed: float
    elastic_speed: float
    speed: float

    def reason(self) -> str:
        """Where the speed bound comes from, in words."""
        elastic = (f" + {self.elastic_speed:.3g} m/s from the initial overlaps" if self.elastic_speed > 0 else "")
        return (f"{RUNAWAY_SPEED_FACTOR:g} x the free-fall speed from the release height "
                f"({self.release_speed:.3g} m/s{elastic}), at least {MIN_SPEED_BOUND:g} m/s: no particle of a "
                "dissipative pour gathers that much of the others' energy")

    def outside_box(self, x: np.ndarray) -> np.ndarray:
        """Rows of x (N, 3) outside the simulation box: LIGGGHTS loses such particles."""
        box = np.asarray(self.box)
        return np.flatnonzero(((x < box[:, 0]) | (x > box[:, 1])).any(axis=1))

    def through_walls(self, x: np.ndarray) -> np.ndarray:
        """Rows of x (N, 3) whose centre is beyond a wall (below the floor or past the side):
        an overlap of more than a radius, which no contact force at these speeds allows."""
        if self.container_half_width is None:
            return np.zeros(0, np.int64)
        h = self.container_half_width
        if self.container_shape in ("cylinder", "mesh"):   # a mesh: its enclosing cylinder
            side = np.hypot(x[:, 0], x[:, 1]) > h
        else:
            side = (np.abs(x[:, 0]) > h) | (np.abs(x[:, 1]) > h)
        return np.flatnonzero(side | (x[:, 2] < 0.0))

    def too_fast(self, v: np.ndarray) -> np.ndarray:
        """Rows of v (N, 3) faster than the speed bound (NaN counts as too fast)."""
        speed_sq = np.einsum("ij,ij->i", v, v)
        return np.flatnonzero(~(speed_sq <= self.speed ** 2))


def stored_elastic_energy(positions: np.ndarray, radii: np.ndarray, pair: ContactLaw,
                          wall: ContactLaw | None = None) -> float:
    """Elastic energy [J] of the overlaps of a particle set: 2/5 k x^(5/2) per pair overlap
    (the integral of k x^(3/2)), and per overlap with the floor z = 0 when `wall` is given."""
    from scipy.spatial import cKDTree

    x = np.asarray(positions, float).reshape(-1, 3)
    r = np.asarray(radii, float).reshape(-1)
    energy = 0.0
    if len(x) > 1:
        pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
        if len(pairs):
            i, j = pairs[:, 0], pairs[:, 1]
            depth = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
            energy += float(np.sum(0.4 * pair.k * np.maximum(depth, 0.0) ** 2.5))
    if wall is not None and len(x):
        energy += float(np.sum(0.4 * wall.k * np.maximum(r - x[:, 2], 0.0) ** 2.5))
    return energy


def runaway_bounds(case: Case, params: CaseParameters, release: Release,
                   stored_energy: float = 0.0, lightest_mass: float | None = None) -> RunawayBounds:
    """The bounds of a run of `case` released as `release`; `stored_energy` [J] (an initial set's
    elastic energy) may all go into the lightest particle, which adds sqrt(2 E / m) to the speed."""
    g = case.gravity if case.has("gravity") else 0.0
    v_release = free_fall_speed(release.height, release.speed, g)
    v_elastic = 0.0
    if stored_energy > 0.0:
        m = lightest_mass if lightest_mass is not None else case.particles.mass
        v_elastic = math.sqrt(2.0 * stored_energy / m)
    geo = params.geometry
    return RunawayBounds(
        box=tuple(tuple(float(a) for a in side) for side in geo.box), container_shape=geo.shape,
        container_half_width=geo.half_width if case.has("walls") else None,
        release_speed=v_release, elastic_speed=v_elastic,
        speed=max(RUNAWAY_SPEED_FACTOR * (v_release + v_elastic), MIN_SPEED_BOUND))


def mechanical_energy(mass: np.ndarray, inertia: np.ndarray, x: np.ndarray, v: np.ndarray, omega: np.ndarray,
                      gravity: float) -> np.ndarray:
    """Kinetic (translation and rotation) plus gravitational energy m g z of each particle, (N,) [J]."""
    return (0.5 * mass * np.einsum("ij,ij->i", v, v) + 0.5 * inertia * np.einsum("ij,ij->i", omega, omega)
            + mass * gravity * x[:, 2])


@dataclass(frozen=True)
class EnergyBudget:
    """The most mechanical energy [J] (kinetic, rotational, m g z above the floor z = 0) the
    particles of a run may hold: what an initial set holds at the start (with its stored elastic
    energy), `initial`, plus for each inserted particle the most one brings in, `per_inserted`
    (m v0^2 / 2 + m g h at the top of the release), each with ENERGY_GROWTH_TOLERANCE of the
    release energy (`tolerance_initial`, `tolerance_per_inserted`) for the integrator."""

    initial: float
    per_inserted: float
    tolerance_initial: float
    tolerance_per_inserted: float

    def limit(self, inserted: int) -> float:
        """The energy the run may hold with `inserted` particles in."""
        return self.initial + self.tolerance_initial + inserted * (self.per_inserted + self.tolerance_per_inserted)

    def liggghts_limit(self, number) -> str:
        """limit() over the deck's variable v_inserted, numbers formatted by `number`."""
        return (f"{number(self.initial + self.tolerance_initial)} + v_inserted * "
                f"{number(self.per_inserted + self.tolerance_per_inserted)}")


@dataclass(frozen=True)
class RunLimits:
    """What both engines check during a run: when it has settled, what counts as a runaway,
    the energy the particles may hold, and the elastic energy [J] an initial set starts with."""

    settle: SettleCriterion
    runaway: RunawayBounds
    energy: EnergyBudget
    stored_energy: float


def run_limits(case: Case, params: CaseParameters, initial_positions=None, initial_velocities=None,
               initial_radii=None, initial_omegas=None) -> RunLimits:
    """The limits of a run of `case`: from its filling, or from an initial particle set given by
    its positions (N, 3), velocities (N, 3), radii (N,) and spins (N, 3)."""
    g = case.gravity if case.has("gravity") else 0.0
    rho = case.particles.material.density
    if initial_positions is None:
        release = filling_release(case)
        bounds = runaway_bounds(case, params, release)
        # the heaviest class brings the most energy in (the only one without a mixture)
        m = case.particles.mass if params.classes is None else max(c.mass for c in params.classes.classes)
        per = 0.5 * m * release.speed ** 2 + m * g * release.height
        energy = EnergyBudget(0.0, per, 0.0, ENERGY_GROWTH_TOLERANCE * 0.5 * m * bounds.release_speed ** 2)
        return RunLimits(settle_criterion(case, params, release), bounds, energy, 0.0)
    radii = np.asarray(initial_radii, float).reshape(-1)
    x = np.asarray(initial_positions, float).reshape(-1, 3)
    v = np.zeros_like(x) if initial_velocities is None else np.asarray(initial_velocities, float).reshape(-1, 3)
    w = np.zeros_like(x) if initial_omegas is None else np.asarray(initial_omegas, float).reshape(-1, 3)
    release = initial_release(x, v, len(radii))
    stored = stored_elastic_energy(x, radii, params.pair, params.wall if case.has("walls") else None)
    mass = sphere_mass(radii, rho)
    bounds = runaway_bounds(case, params, release, stored, float(mass.min()) if len(mass) else None)
    held = float(np.sum(mechanical_energy(mass, sphere_inertia(mass, radii), x, v, w, g))) + stored
    reference = bounds.release_speed + bounds.elastic_speed
    energy = EnergyBudget(held, 0.0, ENERGY_GROWTH_TOLERANCE * 0.5 * float(mass.sum()) * reference ** 2, 0.0)
    return RunLimits(settle_criterion(case, params, release), bounds, energy, stored)
