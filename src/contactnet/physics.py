"""The contact model, in one place: Kuwabara-Kono parameters, their LIGGGHTS mapping,
time scales, the time-step limit and a high-accuracy single-contact integrator.

The deck generator, the mini DEM, the analysis (forces from overlaps) and the study all take
their numbers from here. Formulas follow ../shared/PHYSICS.md:

    F = k x^(3/2) + c x^(1/2) v,   k = 4/3 E* sqrt(R*),   c = 2 B* sqrt(R*)

and LIGGGHTS `hertz/stiffness` computes F = kn_ij sqrt(R* x) x + gamman_ij M* sqrt(R* x) v,
so kn_ij = 4/3 E*, gamman_ij = 2 B* / M*.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np
from scipy.integrate import solve_ivp

from .materials import Material

ModulusFormula = Literal["paper", "standard"]
MODULUS_FORMULAS: tuple[str, ...] = ("paper", "standard")

# The elastic Hertz collision's duration (the damped one is integrated, kuwabara_kono_collision).
# t = 2 (x_max/v) int_0^1 du/sqrt(1-u^(5/2)) = 3.21807 (m*/k)^(2/5) v^(-1/5) (quadrature)
HERTZ_TIME_PREFACTOR = 3.2180654597
STANDARD_GRAVITY = 9.81


# --------------------------------------------------------------------------- effective properties

def _combine(a_i: float, p_i: float, a_j: float, p_j: float, formula: str) -> float:
    """Effective value of a modulus-like property a with a Poisson-like ratio p.

    `paper`:    a* = ai aj / (ai (1-pj) + aj (1-pi))            (paper eqs 3 and 6, printed)
    `standard`: a* = 1 / ((1-pi^2)/ai + (1-pj^2)/aj)           (Hertz theory)
    An infinite a (rigid body) takes the limit of the chosen formula.
    """
    if formula not in MODULUS_FORMULAS:
        raise ValueError(f"unknown effective-modulus formula {formula!r}")
    if formula == "paper":
        wi, wj = 1.0 - p_i, 1.0 - p_j
    else:
        wi, wj = 1.0 - p_i ** 2, 1.0 - p_j ** 2
    # ai aj / (ai wj + aj wi) == 1 / (wi/ai + wj/aj): the second form has clean rigid limits.
    inv = (wi / a_i if math.isfinite(a_i) else 0.0) + (wj / a_j if math.isfinite(a_j) else 0.0)
    return math.inf if inv == 0.0 else 1.0 / inv


def effective_modulus(mi: Material, mj: Material, formula: ModulusFormula) -> float:
    """E* of two materials under the `paper` or `standard` formula (rigid limits included)."""
    return _combine(mi.youngs_modulus, mi.poisson_ratio, mj.youngs_modulus, mj.poisson_ratio, formula)


def effective_viscosity(mi: Material, mj: Material, formula: ModulusFormula) -> float:
    """B* of two materials: the same combination as E*, with B and sigma in place of E and nu."""
    return _combine(mi.bulk_viscosity, mi.viscous_poisson, mj.bulk_viscosity, mj.viscous_poisson, formula)


def effective_shear_modulus(mi: Material, mj: Material) -> float:
    """Mindlin's G* = 1 / ((2-nui)/Gi + (2-nuj)/Gj); one formula serves both modulus choices
    because the paper prints no tangential law."""
    inv = 0.0
    for m in (mi, mj):
        if not m.is_rigid:
            inv += (2.0 - m.poisson_ratio) / m.shear_modulus
    return math.inf if inv == 0.0 else 1.0 / inv


def sphere_mass(radius: float, density: float) -> float:
    return 4.0 / 3.0 * math.pi * radius ** 3 * density


# --------------------------------------------------------------------------- contact parameters

@dataclass(frozen=True)
class ContactLaw:
    """Kuwabara-Kono law of one contact kind (particle-particle or particle-wall).

    k [N m^-3/2] and c [N s m^-3/2] are the coefficients of F = k x^1.5 + c x^0.5 v;
    kt [N m^-3/2] gives the Mindlin tangential stiffness kt sqrt(x); the *_ij values are the
    per-type-pair numbers LIGGGHTS `hertz/stiffness` takes.
    """

    kind: str                 # "pair" or "wall"
    E_star: float
    G_star: float
    B_star: float
    R_star: float
    M_star: float
    friction: float
    k: float
    c: float
    kt: float
    kn_ij: float
    kt_ij: float
    gamman_ij: float
    gammat_ij: float

    def normal_force(self, overlap, overlap_rate, limit_force: bool = True):
        """Kuwabara-Kono normal force for overlap x >= 0 and approach rate dx/dt (arrays allowed)."""
        x = np.maximum(overlap, 0.0)
        f = self.k * x ** 1.5 + self.c * np.sqrt(x) * overlap_rate
        return np.maximum(f, 0.0) if limit_force else f

    def elastic_force(self, overlap):
        """The elastic part k x^1.5 only, as the paper computed forces from overlaps."""
        return self.k * np.maximum(overlap, 0.0) ** 1.5


def contact_law(kind: str, particle: Material, other: Material, radius: float,
                friction: float, formula: ModulusFormula, tangential_damping: bool = False) -> ContactLaw:
    """Build the law for a particle of `radius` against another equal particle or a wall.

    Walls in LIGGGHTS use the particle's full mass and R* = R (fix_wall_gran_base.h); two
    equal particles have M* = m/2 and R* = R/2. Tangential damping, when asked for, uses the
    same viscous ratio as the normal direction (gammat_ij = gamman_ij).
    """
    m = sphere_mass(radius, particle.density)
    if kind == "pair":
        R_star, M_star = radius / 2.0, m / 2.0
    elif kind == "wall":
        R_star, M_star = radius, m
    else:
        raise ValueError(f"contact kind must be 'pair' or 'wall', not {kind!r}")
    E_star = effective_modulus(particle, other, formula)
    B_star = effective_viscosity(particle, other, formula)
    G_star = effective_shear_modulus(particle, other)
    for name, value in (("E*", E_star), ("B*", B_star), ("G*", G_star)):
        if not math.isfinite(value):
            raise ValueError(f"{name} is infinite: two rigid bodies cannot be in contact")
    gamman_ij = 2.0 * B_star / M_star
    return ContactLaw(
        kind=kind, E_star=E_star, G_star=G_star, B_star=B_star, R_star=R_star, M_star=M_star,
        friction=friction,
        k=4.0 / 3.0 * E_star * math.sqrt(R_star), c=2.0 * B_star * math.sqrt(R_star),
        kt=8.0 * G_star * math.sqrt(R_star),
        kn_ij=4.0 / 3.0 * E_star, kt_ij=8.0 * G_star,
        gamman_ij=gamman_ij, gammat_ij=gamman_ij if tangential_damping else 0.0,
    )


# --------------------------------------------------------------------------- time scales

def rayleigh_time(radius: float, material: Material) -> float:
    """t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), as LIGGGHTS's check/timestep/gran."""
    nu = material.poisson_ratio
    return math.pi * radius * math.sqrt(material.density / material.shear_modulus) / (0.1631 * nu + 0.8766)


def hertz_contact_time(law: ContactLaw, impact_speed: float) -> float:
    """Exact duration of an undamped Hertz contact: 3.2180 (m*/k)^(2/5) v^(-1/5)."""
    return HERTZ_TIME_PREFACTOR * (law.M_star / law.k) ** 0.4 * impact_speed ** -0.2


def hertz_peak_overlap(law: ContactLaw, impact_speed: float) -> float:
    """Peak overlap of an undamped Hertz contact: (5 m* v^2 / (4 k))^(2/5)."""
    return (5.0 * law.M_star * impact_speed ** 2 / (4.0 * law.k)) ** 0.4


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


# --------------------------------------------------------------------------- single collision

@dataclass(frozen=True)
class CollisionResult:
    """Outcome of one head-on collision: restitution e = -v_out/v_in, time in contact (overlap > 0)
    and peak overlap."""

    impact_speed: float
    restitution: float
    contact_time: float
    peak_overlap: float


def integrate_collision(mass: float, force: Callable[[float, float], float], impact_speed: float,
                        time_scale: float, limit_force: bool = True,
                        rtol: float = 1e-12) -> CollisionResult:
    """High-accuracy head-on collision of an effective mass under a signed force(x, dx/dt).

    Integrates m x'' = -F(x, x') from x = 0, x' = v with an 8th-order Runge-Kutta (DOP853) at
    tolerance rtol, ending when the overlap returns to zero. With limit_force the force is
    clipped at zero: once it vanishes while the bodies separate they fly apart at constant
    speed (for Kuwabara-Kono k x + c x' keeps falling, so no force arises again); that instant
    fixes the restitution and the rest of the contact time is x/|x'|. Without it the pull at
    the end of a damped contact is integrated. time_scale estimates the contact time.
    """
    def rhs(_t, y):
        f = force(max(y[0], 0.0), y[1])
        return (y[1], -(max(f, 0.0) if limit_force else f) / mass)

    def overlap_gone(_t, y):
        return y[0]
    overlap_gone.terminal, overlap_gone.direction = True, -1

    def force_released(_t, y):
        # only a release while separating counts; approaching, the force is positive anyway
        return force(max(y[0], 0.0), y[1]) if y[1] < 0 else 1.0
    force_released.terminal, force_released.direction = True, -1

    def turning_point(_t, y):
        return y[1]
    turning_point.terminal, turning_point.direction = False, -1

    # the peak overlap is where the approach speed changes sign: an event gives it exactly
    events = (overlap_gone, turning_point) + ((force_released,) if limit_force else ())
    # Start a hair inside the contact so that x = 0 at t = 0 is not taken for the end.
    t0 = time_scale * 1e-9
    sol = solve_ivp(rhs, (t0, 50.0 * time_scale), (impact_speed * t0, impact_speed),
                    method="DOP853", rtol=rtol,
                    atol=(impact_speed * time_scale * 1e-14, impact_speed * 1e-14),
                    events=events)
    if sol.status != 1:
        raise RuntimeError("single-contact integration did not end within 50 contact-time estimates")
    peak = float(sol.y_events[1][0][0]) if sol.t_events[1].size else float(np.max(sol.y[0]))
    if limit_force and sol.t_events[2].size:
        x_rel, v_rel = sol.y_events[2][0]
        contact_time = float(sol.t_events[2][0]) + x_rel / -v_rel
        v_out = -v_rel
    else:
        contact_time = float(sol.t_events[0][0])
        v_out = -float(sol.y_events[0][0][1])
    return CollisionResult(impact_speed, float(v_out) / impact_speed, float(contact_time), peak)


def kuwabara_kono_collision(law: ContactLaw, impact_speed: float, limit_force: bool = True,
                            rtol: float = 1e-12) -> CollisionResult:
    """Head-on collision under the Kuwabara-Kono law of `law` (pair or wall)."""
    def force(x: float, v: float) -> float:
        return law.k * x ** 1.5 + law.c * math.sqrt(x) * v
    scale = hertz_contact_time(law, impact_speed)
    return integrate_collision(law.M_star, force, impact_speed, scale, limit_force, rtol)


def restitution_curve(law: ContactLaw, speeds, limit_force: bool = True) -> list[CollisionResult]:
    """Kuwabara-Kono collisions at each impact speed: restitution falls as speed rises."""
    return [kuwabara_kono_collision(law, float(v), limit_force) for v in speeds]


def equivalent_restitution(law: ContactLaw, impact_speed: float) -> float:
    """The restitution of Kuwabara-Kono at `impact_speed`: the target of `model hertz`."""
    return kuwabara_kono_collision(law, impact_speed, limit_force=True).restitution


# LIGGGHTS `model hertz` accepts 0.05 < e <= 1 (normal_model_hertz.h).
HERTZ_MODEL_MIN_RESTITUTION = 0.05


def liggghts_hertz_force(youngs_star: float, R_star: float, M_star: float,
                         restitution: float) -> Callable[[float, float], float]:
    """Signed normal force of LIGGGHTS `model hertz` (normal_model_hertz.h) for an input e:
    kn = 4/3 Y* sqrt(R* x), Sn = 2 Y* sqrt(R* x), gamman = -2 sqrt(5/6) beta sqrt(Sn M*),
    beta = ln e / sqrt(ln^2 e + pi^2); F = kn x + gamman x'. Y* is always the Hertz one."""
    log_e = math.log(restitution)
    beta = log_e / math.sqrt(log_e ** 2 + math.pi ** 2)

    def force(x: float, v: float) -> float:
        root = math.sqrt(R_star * x)
        return 4.0 / 3.0 * youngs_star * root * x - 2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(
            2.0 * youngs_star * root * M_star) * v
    return force


def hertz_model_collision(law: ContactLaw, youngs_star: float, restitution: float, impact_speed: float,
                          limit_force: bool = True) -> CollisionResult:
    """Head-on collision under LIGGGHTS `model hertz` with input restitution `restitution`."""
    force = liggghts_hertz_force(youngs_star, law.R_star, law.M_star, restitution)
    elastic = 4.0 / 3.0 * youngs_star * math.sqrt(law.R_star)
    scale = HERTZ_TIME_PREFACTOR * (law.M_star / elastic) ** 0.4 * impact_speed ** -0.2
    return integrate_collision(law.M_star, force, impact_speed, scale, limit_force)


def hertz_input_restitution(law: ContactLaw, youngs_star: float, target: float, impact_speed: float,
                            limit_force: bool = True) -> float:
    """The coefficientRestitution to give LIGGGHTS `model hertz` so that a collision at
    impact_speed rebounds with `target`. The Tsuji-type damping yields e only approximately for
    a Hertz spring (strongly damped: measured 0.29 for an input of 0.16), so the input is found
    by a root search on the integrated collision. Raises ValueError if no input in
    (0.05, 1] reaches the target."""
    from scipy.optimize import brentq

    def miss(e_in: float) -> float:
        return hertz_model_collision(law, youngs_star, e_in, impact_speed, limit_force).restitution - target
    lo, hi = HERTZ_MODEL_MIN_RESTITUTION * 1.0001, 1.0 - 1e-9
    if miss(lo) > 0.0:
        raise ValueError(f"model hertz cannot rebound as slowly as e = {target:.4g}: its smallest input "
                         f"e = {HERTZ_MODEL_MIN_RESTITUTION} already gives "
                         f"{miss(lo) + target:.4g}")
    return brentq(miss, lo, hi, xtol=1e-10, rtol=1e-10)


def free_fall_speed(height: float, initial_speed: float = 0.0, gravity: float = STANDARD_GRAVITY) -> float:
    """Speed after falling `height` from `initial_speed`."""
    return math.sqrt(initial_speed ** 2 + 2.0 * gravity * max(height, 0.0))


def static_overlap(law: ContactLaw, load: float) -> float:
    """Overlap that carries a static normal load: k x^(3/2) = load."""
    return (load / law.k) ** (2.0 / 3.0)
