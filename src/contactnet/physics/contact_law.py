"""The contact law, written once: Kuwabara-Kono parameters of a pair or wall contact and
their LIGGGHTS `hertz/stiffness` mapping (docs/physics.md):

    F = k x^(3/2) + c x^(1/2) v,   k = 4/3 E* sqrt(R*),   c = 2 B* sqrt(R*)

LIGGGHTS computes F = kn_ij sqrt(R* x) x + gamman_ij M* sqrt(R* x) v, so kn_ij = 4/3 E* and
gamman_ij = 2 B* / M*. The deck mapping, both mini DEM paths, the study and the analysis take
their numbers from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from contactnet.case.materials import Material
from contactnet.physics.bodies import sphere_mass

ModulusFormula = Literal["paper", "standard"]


MODULUS_FORMULAS: tuple[str, ...] = ("paper", "standard")


# The elastic Hertz collision's duration (the damped one is integrated, kuwabara_kono_collision).
# t = 2 (x_max/v) int_0^1 du/sqrt(1-u^(5/2)) = 3.21807 (m*/k)^(2/5) v^(-1/5) (quadrature)
HERTZ_TIME_PREFACTOR = 3.2180654597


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


# A spring force below this counts as none, so that the slip ratio mu|Fn|/|Ft| stays finite:
# far below the force of any real contact (~1e-12 N for micrometre grains).
_NO_FORCE = 1e-300


def kk_normal_force(k, c, overlap, overlap_rate, limit_force):
    """Kuwabara-Kono normal force F = k x^(3/2) + c x^(1/2) dx/dt, written once.

    k [N m^-3/2], c [N s m^-3/2], overlap x [m] (a negative one counts as 0), overlap_rate
    dx/dt [m/s] (> 0 while the bodies approach); with limit_force the force is clipped at 0
    (LIGGGHTS limitForce: no attraction at the end of a damped contact). Only numpy ufuncs and
    arithmetic, so the same function takes floats or arrays, and numba compiles it unchanged
    (engines/minidem/kernels.py).
    """
    x = np.maximum(overlap, 0.0)
    force = (k * x + c * overlap_rate) * np.sqrt(x)
    if limit_force:
        force = np.maximum(force, 0.0)
    return force


def mindlin_history_force(hx, hy, hz, tx, ty, tz, nx, ny, nz, dt, kt, gammat, friction, normal_force):
    """One step of the tangential spring-slider of LIGGGHTS `tangential history`, written once.

    The shear history h [m] grows by the relative tangential velocity t [m/s] times dt and is
    turned into the tangent plane of the unit normal n; Ft = -kt h (kt [N/m] = kt_ij sqrt(R* x)).
    Coulomb: when |Ft| exceeds friction |Fn| it is scaled back to that and h = -Ft/kt (the
    spring slips); only a sticking contact adds the tangential damping -gammat t (gammat
    [N s/m], 0 without tangential damping). Returns (Ftx, Fty, Ftz, hx, hy, hz), floats or
    arrays alike: only ufuncs and arithmetic, so numba compiles the same function.
    """
    hx, hy, hz = hx + tx * dt, hy + ty * dt, hz + tz * dt
    along = hx * nx + hy * ny + hz * nz
    hx, hy, hz = hx - along * nx, hy - along * ny, hz - along * nz
    spring = kt * np.sqrt(hx * hx + hy * hy + hz * hz)
    coulomb = friction * np.abs(normal_force)
    # 1 while sticking (coulomb/spring >= 1), the slip factor while sliding
    ratio = np.minimum(1.0, coulomb / np.maximum(spring, _NO_FORCE))
    damping = gammat * (spring <= coulomb)
    hx, hy, hz = ratio * hx, ratio * hy, ratio * hz
    return (-kt * hx - damping * tx, -kt * hy - damping * ty, -kt * hz - damping * tz, hx, hy, hz)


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
        return kk_normal_force(self.k, self.c, overlap, overlap_rate, limit_force)

    def elastic_force(self, overlap):
        """The elastic part k x^1.5 only, as the paper computed forces from overlaps."""
        return kk_normal_force(self.k, 0.0, overlap, 0.0, False)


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
    return _law(kind, particle, other, R_star, M_star, friction, formula, tangential_damping)


def pair_contact_law(material_i: Material, radius_i: float, material_j: Material, radius_j: float,
                     friction: float, formula: ModulusFormula, tangential_damping: bool = False) -> ContactLaw:
    """The law of two particles of any materials and sizes: R* = Ri Rj/(Ri + Rj),
    M* = mi mj/(mi + mj) (pair_gran_base.h), E*, B*, G* of the two materials. Two equal
    particles get exactly contact_law("pair", ...)."""
    if material_i == material_j and radius_i == radius_j:
        return contact_law("pair", material_i, material_j, radius_i, friction, formula, tangential_damping)
    m_i, m_j = sphere_mass(radius_i, material_i.density), sphere_mass(radius_j, material_j.density)
    return _law("pair", material_i, material_j, radius_i * radius_j / (radius_i + radius_j),
                m_i * m_j / (m_i + m_j), friction, formula, tangential_damping)


def _law(kind: str, mi: Material, mj: Material, R_star: float, M_star: float, friction: float,
         formula: ModulusFormula, tangential_damping: bool) -> ContactLaw:
    E_star = effective_modulus(mi, mj, formula)
    B_star = effective_viscosity(mi, mj, formula)
    G_star = effective_shear_modulus(mi, mj)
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


def hertz_contact_time(law: ContactLaw, impact_speed: float) -> float:
    """Exact duration of an undamped Hertz contact: 3.2180 (m*/k)^(2/5) v^(-1/5)."""
    return HERTZ_TIME_PREFACTOR * (law.M_star / law.k) ** 0.4 * impact_speed ** -0.2


def hertz_peak_overlap(law: ContactLaw, impact_speed: float) -> float:
    """Peak overlap of an undamped Hertz contact: (5 m* v^2 / (4 k))^(2/5)."""
    return (5.0 * law.M_star * impact_speed ** 2 / (4.0 * law.k)) ** 0.4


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


def static_overlap(law: ContactLaw, load: float) -> float:
    """Overlap that carries a static normal load: k x^(3/2) = load."""
    return (load / law.k) ** (2.0 / 3.0)
