"""The contact law of every pair of particle classes and of every class against the walls,
from the one contact law of contactnet.physics.contact_law: E*, B*, G* of the two materials,
R* and M* of the two sizes, the Coulomb friction of the two types (contactnet.case.classes).
The deck writes them as per-type-pair matrices, the mini DEM indexes them as (K, K) arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from contactnet.case import Case, ClassTable
from contactnet.physics.contact_law import ContactLaw, contact_law, pair_contact_law


@dataclass(frozen=True)
class ClassLaws:
    """pair[a][b]: the law of classes a and b (0-based, symmetric, K x K); wall[a]: of class a
    against the walls."""

    pair: tuple[tuple[ContactLaw, ...], ...]
    wall: tuple[ContactLaw, ...]

    @property
    def count(self) -> int:
        return len(self.wall)

    def pair_array(self, attr: str) -> np.ndarray:
        """(K, K) array of one ContactLaw attribute (kn_ij, gamman_ij, friction, ...)."""
        return np.array([[getattr(law, attr) for law in row] for row in self.pair], float)

    def wall_array(self, attr: str) -> np.ndarray:
        """(K,) array of one wall-law attribute."""
        return np.array([getattr(law, attr) for law in self.wall], float)

    def elastic_force(self, type_i: np.ndarray, type_j: np.ndarray, overlap: np.ndarray,
                      radius_i: np.ndarray, radius_j: np.ndarray) -> np.ndarray:
        """The elastic Kuwabara-Kono force k δ^1.5 [N] of each contact with its own pair's law:
        k = 4/3 E*_ab sqrt(R*), E*_ab of the materials of the two classes (atom types a, b,
        1..K), R* = Ri Rj/(Ri + Rj) of the two radii as given [m]; 0 where δ <= 0."""
        a, b = np.asarray(type_i, np.int64) - 1, np.asarray(type_j, np.int64) - 1
        both = np.concatenate([a, b])
        bad = both[(both < 0) | (both >= self.count)]
        if bad.size:
            raise ValueError(f"atom type {int(bad[0]) + 1} is not one of the case's {self.count} particle classes")
        kn = self.pair_array("kn_ij")[a, b]          # 4/3 E*_ab (contact_law)
        r_i, r_j = np.asarray(radius_i, float), np.asarray(radius_j, float)
        r_star = r_i * r_j / (r_i + r_j)
        return kn * np.sqrt(r_star) * np.clip(np.asarray(overlap, float), 0.0, None) ** 1.5


def class_laws(case: Case, table: ClassTable) -> ClassLaws:
    """Every pair and wall law of a case's classes (friction 0 without the friction effect)."""
    formula = case.contact.effective_modulus
    damping = case.has("tangential_damping")
    rubs = case.has("friction")
    pair = tuple(tuple(pair_contact_law(a.material, a.radius, b.material, b.radius,
                                        float(table.friction[i, j]) if rubs else 0.0, formula, damping)
                       for j, b in enumerate(table.classes)) for i, a in enumerate(table.classes))
    wall = tuple(contact_law("wall", a.material, case.walls.material, a.radius,
                             a.wall_friction if rubs else 0.0, formula, damping) for a in table.classes)
    return ClassLaws(pair, wall)
