"""Scaling a case's stiffness while keeping its restitution: Young's modulus times a factor,
the bulk viscosity B rescaled by the root find that keeps the Kuwabara-Kono restitution of
the particle-particle collision at an impact speed (used by `study --vary stiffness`)."""

from __future__ import annotations

from dataclasses import replace

from scipy.optimize import brentq

from contactnet.case import Case
from contactnet.case.materials import Material
from contactnet.errors import ContactnetError
from contactnet.physics.collision import kuwabara_kono_collision
from contactnet.physics.parameters import contact_laws


def _scaled_material(m: Material, stiffness: float, damping: float) -> Material:
    if m.is_rigid:
        return m      # a rigid wall stays rigid: E* already takes the particle's modulus only
    return replace(m, name=f"{m.name} E x{stiffness:g}", youngs_modulus=m.youngs_modulus * stiffness,
                   bulk_viscosity=m.bulk_viscosity * damping)


def scale_stiffness(case: Case, stiffness: float, damping: float) -> Case:
    """The case with every deformable material's E multiplied by `stiffness` and B by `damping`:
    the particles', the walls' and, in a mixture, every particle type's (its classes' laws are
    built from the types' materials, so scaling particles.material alone would change nothing).
    One factor on B keeps the restitution of every pair of materials, not only of the pair the
    root find matches: e depends on c/k (k/M*)^(2/5) v^(1/5) alone, which E x s, B x s^0.6
    leaves as it is for any E*, B*, R*, M*."""
    p, w, mixture = case.particles, case.walls, case.mixture
    if mixture is not None:
        mixture = replace(mixture, types=tuple(replace(t, material=_scaled_material(t.material, stiffness, damping))
                                               for t in mixture.types))
    return case.with_changes(
        particles=replace(p, material=_scaled_material(p.material, stiffness, damping)),
        walls=replace(w, material=_scaled_material(w.material, stiffness, damping)), mixture=mixture)


def _pair_law(case: Case):
    # the law alone: a full derive would also integrate the time-step limit's collisions at
    # every step of the root find below
    return contact_laws(case)[0]


def damping_for_restitution(case: Case, stiffness: float, impact_speed: float) -> float:
    """The factor on B that keeps the particle-particle restitution at `impact_speed` when E is
    multiplied by `stiffness`: a 1-D root find of physics.kuwabara_kono_collision in log B.

    Restitution falls monotonically with B, so the bracket is widened by decades from B x1
    until it holds the target. (Dimensional analysis says the answer is stiffness^0.6, since
    e depends on c/k (k/m*)^(2/5) v^(1/5) alone; the tests check the root find against it.)
    """
    if stiffness == 1.0:
        return 1.0
    target = kuwabara_kono_collision(_pair_law(case), impact_speed).restitution

    def excess(log_b: float) -> float:
        law = _pair_law(scale_stiffness(case, stiffness, 10.0 ** log_b))
        return kuwabara_kono_collision(law, impact_speed, rtol=1e-10).restitution - target

    lo, hi = -1.0, 1.0
    for _ in range(8):
        if excess(lo) > 0 > excess(hi):
            break
        lo, hi = lo - 1.0, hi + 1.0
    else:
        raise ContactnetError(f"no damping keeps the restitution {target:.4g} at E x{stiffness:g}",
                              "contactnet study --vary stiffness", "choose a stiffness factor nearer 1")
    return 10.0 ** brentq(excess, lo, hi, xtol=1e-10)
