"""Named materials. A case may name one of these or give the properties explicitly."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Material:
    """Elastic and viscous properties of a sphere or wall material (SI units).

    bulk_viscosity is Kuwabara-Kono's B [N s m^-2] and viscous_poisson its sigma; a rigid wall
    has youngs_modulus = inf (then the rigid-wall limit of each effective-property formula is used).
    """

    name: str
    youngs_modulus: float
    poisson_ratio: float
    bulk_viscosity: float
    viscous_poisson: float
    density: float

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def is_rigid(self) -> bool:
        return math.isinf(self.youngs_modulus)


# Rapeseed after Molenda & Stasiak (2002), Wojtkowski et al. (2010), as used by the paper.
RAPESEED = Material("rapeseed", youngs_modulus=8.7e6, poisson_ratio=0.17,
                    bulk_viscosity=708.2, viscous_poisson=0.15, density=1050.0)
# A rigid wall: the limit E -> inf of the effective-modulus formulas; B -> inf likewise.
RIGID = Material("rigid", youngs_modulus=math.inf, poisson_ratio=0.0,
                 bulk_viscosity=math.inf, viscous_poisson=0.0, density=math.inf)

NAMED_MATERIALS: dict[str, Material] = {m.name: m for m in (RAPESEED, RIGID)}
