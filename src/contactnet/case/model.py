"""The case model: a scene (container, filling, particles, contact, numerics, effects, output)
as frozen dataclasses, with the geometry a case implies (capacity, expected fill height).
The reader that builds a `Case` from a TOML file is `contactnet.case.reader`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from contactnet.case.container_mesh import TriangleMesh, enclosed_volume
from contactnet.case.materials import Material

CONTAINER_SHAPES = ("cuboid", "cylinder", "mesh")
# How LIGGGHTS builds the container walls: analytic planes and cylinders, or triangle meshes
# (needed for particle-wall contacts, compute wall/gran/local). A user's mesh is always "mesh".
WALL_KINDS = ("primitive", "mesh")
FILLING_METHODS = ("centric", "dispersed", "in_volume")
CONTACT_MODELS = ("kuwabara_kono", "hertz_restitution")
EFFECTS = ("gravity", "walls", "friction", "tangential_damping", "rolling_resistance")
DUMP_KINDS = ("atoms", "pairs")
# Densest random packing of equal spheres: a container holds at most this volume fraction.
RANDOM_CLOSE_PACKING = 0.64
# Fill-height estimate for a poured bed (random loose packing, PHYSICS.md 0.55-0.60).
POURED_PACKING = 0.58
# The largest case seed: LIGGGHTS refuses seeds above INT_MAX (2147483647); the margin leaves
# room for the deck's three primes and for `contactnet paper`'s seed + 1000 k of hundreds of seeds.
MAX_SEED = 2_147_000_000
# The most particles a case may ask for. LIGGGHTS's ids are 32-bit, but long before that a run
# stops being feasible: one frame of the two dumps takes about 1.3 kB a particle (16 atom columns
# and ~2.5 contacts of 17 columns at %.16g), 13 GB a frame at 1e7, and at the measured
# ~1.7e7 particle-steps per second of one core (LIGGGHTS.md: 3000 spheres) a 1e7 bed settles in weeks.
MAX_PARTICLES = 10_000_000


@dataclass(frozen=True)
class Particles:
    count: int
    diameter: float
    material: Material
    friction: float
    rolling_friction: float = 0.0

    @property
    def radius(self) -> float:
        return self.diameter / 2.0

    @property
    def volume(self) -> float:
        return math.pi / 6.0 * self.diameter ** 3

    @property
    def mass(self) -> float:
        return self.volume * self.material.density


SIZE_DISTRIBUTIONS = ("discrete", "normal", "lognormal", "uniform")
# Each size class is a LIGGGHTS atom type with its own row in every per-type-pair matrix: beyond
# 24 classes the deck grows as classes^2 for a gain in the moments far below 1 %.
MAX_SIZE_CLASSES = 24
MIN_SIZE_CLASSES = 2
FRACTION_BASES = ("number", "mass")


@dataclass(frozen=True)
class SizeDistribution:
    """The diameters of one particle type: a discrete mixture (diameters with number or mass
    fractions) or a continuous law cut off to [minimum, maximum] [m]. normal: mean and std of d;
    lognormal: median of d and log_std, the standard deviation of ln d; uniform: minimum to maximum.
    classes: how many size classes a continuous law is discretised into (None: enough for the
    moment errors of contactnet.physics.size_distribution to stay below its tolerance)."""

    kind: str
    diameters: tuple[float, ...] = ()
    fractions: tuple[float, ...] = ()
    basis: str = "number"
    mean: float | None = None
    std: float | None = None
    median: float | None = None
    log_std: float | None = None
    minimum: float | None = None
    maximum: float | None = None
    classes: int | None = None

    @property
    def largest(self) -> float:
        """The largest diameter the distribution gives (its cut-off for a continuous law) [m]."""
        return max(self.diameters) if self.kind == "discrete" else float(self.maximum)


@dataclass(frozen=True)
class ParticleType:
    """One kind of particle of a mixture: its material, its share of the particle count (or
    mass, see Mixture.basis), its sizes and its friction against the walls."""

    name: str
    material: Material
    fraction: float
    size: SizeDistribution
    wall_friction: float


@dataclass(frozen=True)
class Mixture:
    """Several particle types or a size distribution. friction[a][b] is the Coulomb friction
    between types a and b (symmetric); basis says whether the types' fractions count particles
    ("number") or mass ("mass"). A case without a mixture has one type of one diameter."""

    types: tuple[ParticleType, ...]
    friction: tuple[tuple[float, ...], ...]
    basis: str = "number"


@dataclass(frozen=True)
class Walls:
    material: Material
    friction: float


@dataclass(frozen=True)
class Container:
    """A container, axis z, floor (lowest point) at z = 0, centred on x = y = 0.

    width_in_diameters is the side of a cuboid's square base or a cylinder's diameter; for a
    user's mesh (shape "mesh") the diameter of the smallest cylinder on the axis around it.
    walls: "primitive" or "mesh" (WALL_KINDS). mesh: a user's mesh in metres, moved to the
    conventions above; mesh_file: where it was read from (as the case file gives it).
    """

    shape: str
    width_in_diameters: float
    height_in_diameters: float
    walls: str = "primitive"
    mesh: TriangleMesh | None = field(default=None, repr=False, compare=False)
    mesh_file: str | None = None

    def base_area(self, d: float) -> float:
        """Cross-section [m²]; a user's mesh: that of its enclosing cylinder (its top for a silo)."""
        w = self.width_in_diameters * d
        return w * w if self.shape == "cuboid" else math.pi * w * w / 4.0

    def volume(self, d: float) -> float:
        if self.mesh is not None:
            return enclosed_volume(self.mesh)
        return self.base_area(d) * self.height_in_diameters * d

    @property
    def mesh_walls(self) -> bool:
        """Whether LIGGGHTS builds the walls from triangles (and can report wall contacts)."""
        return self.walls == "mesh"


@dataclass(frozen=True)
class Filling:
    """How particles enter. centric: one by one on the axis; dispersed: a stream over
    `stream_fraction` of the cross-section; in_volume: random positions below
    `fill_height_in_diameters`, then released. Speeds in m/s, rate in particles per second."""

    method: str
    rate: float
    drop_height_in_diameters: float
    initial_speed: float
    stream_fraction: float
    fill_height_in_diameters: float


# A settlement step lowers the floor by at most this many diameters: a few tenths of a diameter
# make every wall contact slide (the tangential springs yield at mu Fn / kt, microns), and a bed
# lowered by more than 2 d is being discharged, not settled.
MAX_FLOOR_DROP_IN_DIAMETERS = 2.0
# ... at a speed no faster than this [m/s], a tenth of the slowest impact speed the restitution
# tables list (0.1 m/s): the bed follows the floor quasi-statically instead of falling off it.
MAX_FLOOR_SPEED = 0.1


@dataclass(frozen=True)
class Settlement:
    """What a silo engineer does after filling: once the bed has settled, the floor is lowered by
    floor_drop_in_diameters at floor_speed [m/s] and stopped, and the bed settles again. The bed
    slides down along the walls, which turns their friction upward everywhere (Janssen's state
    of "filling then a small discharge"). Needs mesh walls of a generated cuboid or cylinder."""

    floor_drop_in_diameters: float
    floor_speed: float

    def drop(self, d: float) -> float:
        """How far the floor is lowered [m]."""
        return self.floor_drop_in_diameters * d

    def drop_time(self, d: float) -> float:
        """How long the floor moves [s]."""
        return self.drop(d) / self.floor_speed


@dataclass(frozen=True)
class Contact:
    model: str
    effective_modulus: str
    limit_force: bool
    restitution_speed: float


@dataclass(frozen=True)
class Numerics:
    """Time step (seconds, or a fraction of the Rayleigh time), neighbour skin, and when to stop.

    A check every check_interval of simulated time is quiet when every particle is inserted and
    the maximum particle speed is below settle_max_speed (and the mean kinetic energy per
    particle below settle_kinetic_energy when that is given); the run is settled after enough
    quiet checks, no earlier than the free fall from the release height after the last
    insertion (contactnet.physics.settle defines it for both engines), or stops at max_time.
    """

    timestep: float | None
    timestep_rayleigh_fraction: float | None
    skin_in_diameters: float
    settle_max_speed: float
    settle_kinetic_energy: float | None
    check_interval: float
    max_time: float
    allow_unstable_timestep: bool


@dataclass(frozen=True)
class Output:
    dumps: tuple[str, ...]
    every: float | None      # simulated seconds between frames; None: the final frame only
    vtk: bool


# How Case.replace reads its edited text back: the reader's parse_case, which registers itself
# here (the reader imports this module, so this module cannot import the reader).
TEXT_READER: list[Any] = []


@dataclass(frozen=True)
class Case:
    """A validated case file: the scene (particles, walls, container, filling), the contact law,
    the numerics, the effects simulated and the outputs; `text` is the file it was read from.
    Make one with contactnet.load_case, change it with Case.replace."""

    name: str
    description: str
    seed: int
    particles: Particles
    walls: Walls
    container: Container
    filling: Filling
    contact: Contact
    numerics: Numerics
    effects: frozenset[str]
    gravity: float
    output: Output
    # None: one type of one diameter (particles); added last so that older cases hash as before
    mixture: Mixture | None = None
    # None: the bed is analysed as it settled after the filling (no settlement step)
    settlement: Settlement | None = None
    source: Path | None = None
    text: str = field(default="", repr=False, compare=False)

    def has(self, effect: str) -> bool:
        """Whether `effect` (gravity, walls, friction, ...) is simulated."""
        return effect in self.effects

    def with_changes(self, **sections: Any) -> "Case":
        """A copy with whole sections or top-level fields replaced (used by studies)."""
        return replace(self, **sections)

    def replace(self, changes: "dict[str, Any] | None" = None, /, **top_level: Any) -> "Case":
        """A new Case with keys of the case file changed, validated as a loaded case is.

        Keys are the file's dotted names, `case.replace({"particles.count": 100,
        "numerics.max_time": 2.0})`, and top-level keys may be given by name,
        `case.replace(seed=7)`. The case text is edited (comments kept) and read again, so a bad
        value raises the ContactnetError a case file with it would, and the text a run records
        says what was run.
        """
        from contactnet.case.edit import edit_text

        text = edit_text(self.text, {**(changes or {}), **top_level})
        return TEXT_READER[0](text, self.source if self.source is not None else "<case>")

