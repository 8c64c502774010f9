"""The three filling modes, with the meaning they have in the LIGGGHTS decks.

in_volume: every particle at once at a random non-overlapping position inside the region
(LIGGGHTS insert/pack with all_in yes), at rest. centric: one particle per event on the axis,
in the inlet cylinder of the geometry, at `filling.rate`, moving down at the inlet speed
(insert/rate/region). dispersed: a stream over the cross-section: batches of rate x interval
particles at random in the inlet slab, moving down (insert/stream); the interval is the time a
particle takes to leave the slab, so batches do not overlap. All draws come from the case seed.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from contactnet.case import Case
from contactnet.physics.bodies import free_fall_time
from contactnet.physics.parameters import CaseParameters, Geometry, centric_insert_every_steps
from contactnet.engines.minidem.state import State

# LIGGGHTS's default number of attempts to place one particle (fix insert: maxattempt 50)
MAX_ATTEMPTS = 50
# In-volume filling places everything at once near the random-sequential-addition limit (the
# case file allows up to a volume fraction of 0.3): there 50 attempts leave ~1 % unplaced in the
# smoke cases, so the one-off in-volume placement may try much longer.
MAX_ATTEMPTS_IN_VOLUME = 2000


@dataclass(frozen=True)
class Region:
    """A vertical cylinder (on the z axis) or square block, for the centres of spheres of
    `radius` that must lie wholly inside (all_in)."""

    shape: str
    half_width: float
    z: tuple[float, float]
    radius: float

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        reach = self.half_width - self.radius
        z = rng.uniform(self.z[0] + self.radius, self.z[1] - self.radius, n)
        if self.shape == "cylinder":
            rho = reach * np.sqrt(rng.uniform(0.0, 1.0, n))
            phi = rng.uniform(0.0, 2.0 * math.pi, n)
            return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)
        return np.stack([rng.uniform(-reach, reach, n), rng.uniform(-reach, reach, n), z], axis=1)


def place_without_overlap(rng: np.random.Generator, region: Region, count: int,
                          existing: np.ndarray, existing_radius: np.ndarray,
                          attempts: int = MAX_ATTEMPTS) -> np.ndarray:
    """Up to `count` centres in `region` overlapping neither each other nor the existing spheres,
    each tried `attempts` times (random sequential addition). Returns (k, 3), k <= count."""
    r = region.radius
    nearby = existing[np.abs(existing[:, 2] - 0.5 * sum(region.z)) < 0.5 * (region.z[1] - region.z[0]) + 4 * r] \
        if existing.size else existing.reshape(0, 3)
    fixed = cKDTree(nearby) if len(nearby) else None
    reach_fixed = r + (float(existing_radius.max()) if existing_radius.size else r)
    placed: list[np.ndarray] = []
    cell = 2.0 * r
    grid: dict[tuple[int, int, int], list[int]] = {}
    for _ in range(count):
        for p in region.sample(rng, attempts):
            if fixed is not None and fixed.query_ball_point(p, reach_fixed, return_length=True) > 0:
                continue
            key = tuple(np.floor(p / cell).astype(int))
            if not _clashes(p, key, grid, placed, (2.0 * r) ** 2):
                grid.setdefault(key, []).append(len(placed))
                # a copy: the row p is a view that would keep the whole `attempts`-row sample
                # alive (48 kB per placed sphere at 2000 attempts, 1.4 GB for 30k spheres)
                placed.append(p.copy())
                break
    return np.array(placed).reshape(-1, 3)


# the 27 grid cells around and including a cell
_CELL_OFFSETS = tuple(itertools.product((-1, 0, 1), repeat=3))


def _clashes(p: np.ndarray, key: tuple[int, ...], grid: dict[tuple[int, int, int], list[int]],
             placed: list[np.ndarray], min_distance_sq: float) -> bool:
    """Whether a sphere already placed in the cells around `key` lies closer to p than the
    squared centre distance min_distance_sq."""
    for dx, dy, dz in _CELL_OFFSETS:
        for k in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
            if np.sum((placed[k] - p) ** 2) < min_distance_sq:
                return True
    return False


class Inserter:
    """Creates the particles of a case over time. `due(step, state)` returns the particles to add
    at that step (possibly none); `done` tells when every requested particle exists."""

    def __init__(self, case: Case, params: CaseParameters):
        self.requested = self.count = case.particles.count
        self.radius = case.particles.radius
        self.density = case.particles.material.density
        self.method = case.filling.method
        self.rng = np.random.default_rng(case.seed)
        self.speed = case.filling.initial_speed
        self.inserted = 0
        self.failed_events = 0
        self.region = _region(params.geometry, self.radius)
        dt = params.timestep
        if self.method == "in_volume":
            self.interval, self.per_event = 1, float(self.count)
        elif self.method == "centric":
            self.interval, self.per_event = centric_insert_every_steps(case, params), 1.0
        else:
            g = case.gravity if case.has("gravity") else 0.0
            clear = free_fall_time(self.region.z[1] - self.region.z[0], self.speed, g)
            self.interval = max(1, math.ceil(clear / dt))
            self.per_event = case.filling.rate * self.interval * dt
        self._owed = 0.0

    @property
    def done(self) -> bool:
        return self.inserted >= self.count

    def is_due(self, step: int) -> bool:
        """Whether `step` is an insertion event (due() draws and places at it, and only at it)."""
        return not self.done and step % self.interval == 0

    def due(self, step: int, state: State) -> State | None:
        if not self.is_due(step):
            return None
        self._owed += self.per_event
        want = min(int(self._owed + 1e-9), self.count - self.inserted)
        if want <= 0:
            return None
        x = place_without_overlap(self.rng, self.region, want, state.x, state.radius,
                                  MAX_ATTEMPTS_IN_VOLUME if self.method == "in_volume" else MAX_ATTEMPTS)
        if len(x) < want:
            self.failed_events += 1
        self._owed -= len(x)
        if self.method == "in_volume":
            self.count = self.inserted + len(x)    # insert/pack: one attempt, what fits is all
        if len(x) == 0:
            return None
        first = int(state.ids.max(initial=0)) + 1
        v = np.zeros_like(x)
        v[:, 2] = -self.speed
        new = State.spheres(x, self.radius, self.density, v=v, ids=np.arange(first, first + len(x)))
        self.inserted += len(x)
        return new


def _region(geometry: Geometry, radius: float) -> Region:
    return Region(geometry.insertion_shape, geometry.insertion_half_width, geometry.insertion_z, radius)

