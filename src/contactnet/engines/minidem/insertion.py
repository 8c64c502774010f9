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
from dataclasses import dataclass, replace

import numpy as np

from contactnet.case import Case, particle_classes
from contactnet.case.size_distribution import draw_class_counts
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


def place_without_overlap(rng: np.random.Generator, region: Region, radii: np.ndarray,
                          existing: np.ndarray, existing_radius: np.ndarray,
                          attempts: int = MAX_ATTEMPTS) -> np.ndarray:
    """Centres for spheres of `radii` (in that order) in `region`, each wholly inside it (its own
    radius from the region's edges) and overlapping neither the others nor the existing spheres,
    each tried `attempts` times (random sequential addition). Returns the (k,) indices into radii
    that were placed and their centres (k, 3)."""
    radii = np.asarray(radii, float)
    largest = float(radii.max()) if radii.size else region.radius
    nearby = existing[np.abs(existing[:, 2] - 0.5 * sum(region.z)) < 0.5 * (region.z[1] - region.z[0]) + 4 * largest] \
        if existing.size else existing.reshape(0, 3)
    fixed = None
    if len(nearby):
        # here, not at the top: only an insertion beside spheres already in place needs the tree,
        # and scipy.spatial costs a mini DEM run ~0.12 s and ~20 MB (an in-volume fill never needs it)
        from scipy.spatial import cKDTree
        fixed = cKDTree(nearby)
    most_existing = float(existing_radius.max()) if existing_radius.size else largest
    placed: list[np.ndarray] = []
    placed_radius: list[float] = []
    chosen: list[int] = []
    cell = 2.0 * largest
    grid: dict[tuple[int, int, int], list[int]] = {}
    for k, r in enumerate(radii):
        own = region if r == region.radius else replace(region, radius=float(r))
        for p in own.sample(rng, attempts):
            if fixed is not None and fixed.query_ball_point(p, r + most_existing, return_length=True) > 0:
                continue
            key = tuple(np.floor(p / cell).astype(int))
            if not _clashes(p, r, key, grid, placed, placed_radius):
                grid.setdefault(key, []).append(len(placed))
                # a copy: the row p is a view that would keep the whole `attempts`-row sample
                # alive (48 kB per placed sphere at 2000 attempts, 1.4 GB for 30k spheres)
                placed.append(p.copy())
                placed_radius.append(float(r))
                chosen.append(k)
                break
    return np.array(chosen, dtype=np.int64), np.array(placed).reshape(-1, 3)


# the 27 grid cells around and including a cell
_CELL_OFFSETS = tuple(itertools.product((-1, 0, 1), repeat=3))


def _clashes(p: np.ndarray, radius: float, key: tuple[int, ...], grid: dict[tuple[int, int, int], list[int]],
             placed: list[np.ndarray], placed_radius: list[float]) -> bool:
    """Whether a sphere already placed in the cells around `key` overlaps a sphere of `radius` at p
    (cells are as wide as the largest diameter, so no overlapping sphere lies further out)."""
    for dx, dy, dz in _CELL_OFFSETS:
        for k in grid.get((key[0] + dx, key[1] + dy, key[2] + dz), ()):
            if np.sum((placed[k] - p) ** 2) < (radius + placed_radius[k]) ** 2:
                return True
    return False


class Inserter:
    """Creates the particles of a case over time. `due(step, state)` returns the particles to add
    at that step (possibly none); `done` tells when every requested particle exists."""

    def __init__(self, case: Case, params: CaseParameters):
        self.requested = self.count = case.particles.count
        table = params.classes if params.classes is not None else particle_classes(case)
        self.fractions = table.number_fractions
        self.class_radius = np.array([c.radius for c in table.classes])
        self.class_density = np.array([c.material.density for c in table.classes])
        self.class_type = np.array([c.atom_type for c in table.classes], np.int64)
        self.radius = float(self.class_radius.max())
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
        self._waiting = np.zeros(0, np.int64)     # classes of particles an event could not place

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
        classes = self._classes(want)
        placed, x = place_without_overlap(self.rng, self.region, self.class_radius[classes], state.x, state.radius,
                                          MAX_ATTEMPTS_IN_VOLUME if self.method == "in_volume" else MAX_ATTEMPTS)
        # a particle that found no room waits for the next event with its class: redrawing it
        # would favour the classes that fit more easily (the small ones in a narrow inlet)
        unplaced = np.ones(len(classes), bool)
        unplaced[placed] = False
        self._waiting = classes[unplaced]
        classes = classes[placed]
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
        new = State.spheres(x, self.class_radius[classes], self.class_density[classes], v=v,
                            ids=np.arange(first, first + len(x)), types=self.class_type[classes])
        self.inserted += len(x)
        return new

    def _classes(self, want: int) -> np.ndarray:
        """The classes (0-based) of the `want` particles of one event, the largest first as
        LIGGGHTS inserts them: those left waiting by the last event, then new draws; one class draws nothing (the seed's sequence stays the one of
        the single-size runs)."""
        if len(self.fractions) == 1:
            return np.zeros(want, np.int64)
        waiting = self._waiting[:want]
        counts = draw_class_counts(self.fractions, want - len(waiting), self.rng) + \
            np.bincount(waiting, minlength=len(self.fractions))
        by_size = np.argsort(-self.class_radius, kind="stable")
        return np.repeat(by_size, counts[by_size])


def _region(geometry: Geometry, radius: float) -> Region:
    return Region(geometry.insertion_shape, geometry.insertion_half_width, geometry.insertion_z, radius)

