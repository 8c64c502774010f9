"""Time scales of a contact: the Rayleigh time and the stability limit of velocity Verlet on
the stiffest contact mode (free-fall kinematics are in physics.bodies)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from contactnet.case.materials import Material
from contactnet.physics.collision import kuwabara_kono_collision
from contactnet.physics.contact_law import ContactLaw

def rayleigh_time(radius: float, material: Material) -> float:
    """t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), as LIGGGHTS's check/timestep/gran."""
    nu = material.poisson_ratio
    return math.pi * radius * math.sqrt(material.density / material.shear_modulus) / (0.1631 * nu + 0.8766)


@dataclass(frozen=True)
class TimestepLimit:
    """The largest stable time step and why: velocity Verlet on the stiffest contact mode."""

    limit: float
    rayleigh_time: float
    impact_speed: float
    omega_max: float
    governing_kind: str
    reason: str


# Safety factor on the linear Verlet bound: a particle in a packing carries several contacts at
# once, which raises its effective stiffness above that of the single contact.
VERLET_SAFETY = 0.5


def damped_verlet_bound(omega: float, gamma: float) -> float:
    """Largest stable step of velocity Verlet for x'' = -omega^2 x - gamma x'.

    The central-difference bound (2/omega)(sqrt(1 + zeta^2) - zeta), zeta = gamma/(2 omega):
    2/omega without damping, and 2/gamma when damping dominates (an explicit velocity update
    overshoots once gamma dt > 2).
    """
    if omega <= 0.0:
        return math.inf if gamma <= 0.0 else 2.0 / gamma
    zeta = gamma / (2.0 * omega)
    return 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta)


def timestep_limit(laws: list[ContactLaw], material: Material, radius: float,
                   impact_speed: float) -> TimestepLimit:
    """Stability limit of the time step for the given contact laws at the largest impact speed.

    Each contact is linearised at the peak overlap x_p of a Kuwabara-Kono collision at the
    impact speed (the stiffest and most damped state it reaches): normal mode with stiffness
    1.5 k sqrt(x_p) and damping c sqrt(x_p) on M*, tangential-rotational mode with kt sqrt(x_p)
    (and the tangential damping, if any) on the reduced mass 2 M*/7 of a sphere that rolls
    (1/m_t = 1/M* + R^2/I with I = 2/5 m R^2). Velocity Verlet is stable for each mode below
    damped_verlet_bound; the limit is VERLET_SAFETY times the smallest of them.
    """
    t_r = rayleigh_time(radius, material)
    best: tuple[float, str, str, float, float] | None = None
    for law in laws:
        # three digits of the peak overlap fix the bound; rtol 1e-8 halves the cost of derive()
        x_p = kuwabara_kono_collision(law, impact_speed, rtol=1e-8).peak_overlap
        root = math.sqrt(x_p)
        m_t = 2.0 * law.M_star / 7.0
        modes = {
            "normal": (math.sqrt(1.5 * law.k * root / law.M_star), law.c * root / law.M_star),
            "tangential": (math.sqrt(law.kt * root / m_t),
                           law.gammat_ij * law.M_star * math.sqrt(law.R_star) * root / m_t),
        }
        for mode, (omega, gamma) in modes.items():
            bound = damped_verlet_bound(omega, gamma)
            if best is None or bound < best[0]:
                best = (bound, law.kind, mode, omega, gamma)
    assert best is not None
    bound, kind, mode, omega, gamma = best
    limit = VERLET_SAFETY * bound
    reason = (f"velocity Verlet is stable only below (2/w)(sqrt(1+z^2)-z), z = g/(2w); the tightest "
              f"mode is the {mode} one of a {kind} contact at its peak overlap at {impact_speed:.3g} m/s "
              f"(w = {omega:.4g} rad/s, damping g = {gamma:.4g} 1/s, bound {bound:.4g} s), and a safety "
              f"factor {VERLET_SAFETY} covers several simultaneous contacts: dt_max = {limit:.4g} s "
              f"= {limit / t_r:.3f} t_R")
    return TimestepLimit(limit, t_r, impact_speed, omega, kind, reason)
