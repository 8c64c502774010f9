"""The particle classes of a case: one size of one particle type each, with its share of all
particles; and the geometry that follows from them (how many particles a container holds, how
high a poured bed stands).

A class is what both engines create: LIGGGHTS gives each class its own atom type (1..K, the
walls K + 1), so that its per-type-pair `gamman_ij = 2 B*/M*` is exact for that pair's M*
(hertz/stiffness multiplies gamman_ij by the M* of each contact, while Kuwabara-Kono's damping
does not depend on the masses); the mini DEM uses the same classes as its particle types. A case
without a mixture has one class: the particles' diameter and material.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contactnet.case.container_mesh import height_holding
from contactnet.case.materials import Material
from contactnet.case.model import POURED_PACKING, RANDOM_CLOSE_PACKING, Case, Mixture, ParticleType, SizeDistribution
from contactnet.case.size_distribution import Discretisation, discretise

# the one type of a case without a mixture (and the name its dumps' type 1 is shown under)
SINGLE_TYPE_NAME = "particles"


def _sphere_volume(diameter: float) -> float:
    return math.pi / 6.0 * diameter ** 3


@dataclass(frozen=True)
class ParticleClass:
    """One size of one particle type. atom_type: its type in the dumps (1-based); species: the
    index of its ParticleType (0-based); number_fraction: its share of all particles."""

    atom_type: int
    species: int
    species_name: str
    diameter: float
    material: Material
    number_fraction: float
    wall_friction: float

    @property
    def radius(self) -> float:
        return self.diameter / 2.0

    @property
    def volume(self) -> float:
        return _sphere_volume(self.diameter)

    @property
    def mass(self) -> float:
        return self.volume * self.material.density


@dataclass(frozen=True)
class ClassTable:
    """Every class of a case, the Coulomb friction between them (K, K) and the discretisation of
    each particle type's sizes (whose moment errors `check` and the deck state)."""

    classes: tuple[ParticleClass, ...]
    friction: np.ndarray
    discretisations: tuple[tuple[str, Discretisation], ...]

    @property
    def count(self) -> int:
        return len(self.classes)

    @property
    def largest(self) -> ParticleClass:
        return max(self.classes, key=lambda c: c.diameter)

    @property
    def number_fractions(self) -> np.ndarray:
        return np.array([c.number_fraction for c in self.classes])

    @property
    def mean_volume(self) -> float:
        """The number-weighted mean particle volume [m^3]."""
        return float(sum(c.number_fraction * c.volume for c in self.classes))

    def extreme_classes(self) -> tuple[int, ...]:
        """Indices (0-based) of the smallest and the largest class of each particle type: the
        contacts that bound the time step (within a type, stiffness over mass grows as the size falls)."""
        out: set[int] = set()
        for s in {c.species for c in self.classes}:
            mine = [k for k, c in enumerate(self.classes) if c.species == s]
            out.update((min(mine, key=lambda k: self.classes[k].diameter), max(mine, key=lambda k: self.classes[k].diameter)))
        return tuple(sorted(out))

    def species_of_type(self) -> dict[int, str]:
        """The particle type's name of each atom type."""
        return {c.atom_type: c.species_name for c in self.classes}

    def describe(self) -> list[str]:
        """Lines for `check` and the deck header: the classes and each type's discretisation error."""
        lines = [f"{name}: {disc.describe()}" for name, disc in self.discretisations]
        for c in self.classes:
            lines.append(f"type {c.atom_type}: {c.species_name}, d = {c.diameter:.6g} m, "
                         f"number fraction {c.number_fraction:.6g}, material {c.material.name}")
        return lines


def _single_type(case: Case) -> Mixture:
    p = case.particles
    size = SizeDistribution("discrete", (p.diameter,), (1.0,))
    return Mixture((ParticleType(SINGLE_TYPE_NAME, p.material, 1.0, size, case.walls.friction),), ((p.friction,),))


def particle_classes(case: Case) -> ClassTable:
    """The classes of a case: each type's size classes, with number fractions of the whole
    (a mass basis divides each type's mass fraction by its mean particle mass)."""
    mixture = case.mixture or _single_type(case)
    discretised = [discretise(t.size, t.material.density) for t in mixture.types]
    shares = np.array([t.fraction for t in mixture.types], float)
    if mixture.basis == "mass":
        shares = shares / np.array([sum(f * _sphere_volume(d) * t.material.density
                                        for d, f in zip(disc.diameters, disc.number_fractions))
                                    for t, disc in zip(mixture.types, discretised)])
    shares = shares / shares.sum()
    classes, owner = [], []
    for s, (t, disc) in enumerate(zip(mixture.types, discretised)):
        for d, f in zip(disc.diameters, disc.number_fractions):
            classes.append(ParticleClass(len(classes) + 1, s, t.name, d, t.material, float(shares[s] * f),
                                         t.wall_friction))
            owner.append(s)
    friction = np.asarray(mixture.friction, float)[np.ix_(owner, owner)]
    return ClassTable(tuple(classes), friction, tuple((t.name, disc) for t, disc in zip(mixture.types, discretised)))


def mixture_key(case: Case) -> str:
    """The dotted key a case's mixture is given at, for located errors: particles.size for one
    type with a size distribution, else the first [types.NAME]."""
    first = case.mixture.types[0].name if case.mixture is not None else SINGLE_TYPE_NAME
    return "particles.size" if first == SINGLE_TYPE_NAME else f"types.{first}"


def mean_particle_volume(case: Case) -> float:
    """The number-weighted mean volume of a case's particles [m^3] (the one volume without a mixture)."""
    return case.particles.volume if case.mixture is None else particle_classes(case).mean_volume


def capacity(case: Case, packing_fraction: float = RANDOM_CLOSE_PACKING) -> int:
    """How many particles fit in the container at `packing_fraction`."""
    d = case.particles.diameter
    return int(case.container.volume(d) * packing_fraction / mean_particle_volume(case))


def expected_fill_height(case: Case, packing_fraction: float = POURED_PACKING) -> float:
    """Bed height [m] of the requested particles at a poured packing fraction."""
    d = case.particles.diameter
    bed = case.particles.count * mean_particle_volume(case) / packing_fraction
    if case.container.mesh is not None:
        # a user's mesh (a hopper): the height that holds the bed's volume, not volume / base area
        return height_holding(case.container.mesh, bed)
    return bed / case.container.base_area(d)
