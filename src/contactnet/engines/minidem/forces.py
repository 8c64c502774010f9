"""Force terms of the mini DEM, composed per case (jax-md style): each effect is one small term
that adds its forces and torques, and a case gets exactly the terms of the effects it lists.

The contact law is LIGGGHTS `hertz/stiffness` with `tangential history`: the functions
kk_normal_force and mindlin_history_force of `contactnet.physics.contact_law` (the numba
kernels compile the same functions), with the ContactLaw numbers (kn_ij, kt_ij, gamman_ij,
gammat_ij, friction):
    kn = kn_ij sqrt(R* d), gamman = gamman_ij M* sqrt(R* d), Fn = kn d - gamman vn
    (vn < 0 while approaching; Fn >= 0 with limitForce)
    shear += vtr dt, projected on the tangent plane; Ft = -kt shear, kt = kt_ij sqrt(R* d);
    |Ft| > mu |Fn|: Ft scaled to mu |Fn| and shear = -Ft/kt; else Ft -= gammat vtr.
Torques are -cr (n x Ft) with cr = R - d/2 (LIGGGHTS surface_model_default.h).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from contactnet.physics.class_laws import ClassLaws
from contactnet.physics.contact_law import kk_normal_force, mindlin_history_force
from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.neighbors import NeighborList, PairList
from contactnet.engines.minidem.state import State
from contactnet.engines.minidem.walls import Wall


@dataclass
class Contacts:
    """Touching contacts of one kind. i: (C,) particle index; j: (C,) partner index or None for
    walls; n: (C, 3) unit normal from the partner to i; overlap, m_eff, r_eff, vn, cri: (C,);
    crj: (C,) or None; vtr: (C, 3) relative tangential velocity at the contact point."""

    i: np.ndarray
    j: np.ndarray | None
    n: np.ndarray
    overlap: np.ndarray
    m_eff: np.ndarray
    r_eff: np.ndarray
    vn: np.ndarray
    vtr: np.ndarray
    cri: np.ndarray
    crj: np.ndarray | None


@dataclass(frozen=True)
class LawTable:
    """The LIGGGHTS numbers of the contact law per particle class: (K, K) arrays over class
    pairs, or (K,) over classes against the walls; `at` picks those of each contact."""

    kn_ij: np.ndarray
    kt_ij: np.ndarray
    gamman_ij: np.ndarray
    gammat_ij: np.ndarray
    friction: np.ndarray

    @classmethod
    def pairs(cls, laws: ClassLaws) -> "LawTable":
        return cls(*(laws.pair_array(f.name) for f in fields(cls)))

    @classmethod
    def walls(cls, laws: ClassLaws) -> "LawTable":
        return cls(*(laws.wall_array(f.name) for f in fields(cls)))

    def at(self, *classes: np.ndarray) -> "LawTable":
        """The numbers of contacts between the given (0-based) classes (one index array for walls)."""
        return LawTable(*(getattr(self, f.name)[classes] for f in fields(self)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # np.cross is several times slower than this on (C, 3) arrays
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
                     a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


def _tangential_kinematics(vr: np.ndarray, n: np.ndarray, spin_arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normal relative speed and relative tangential velocity of the contact points:
    vn = vr.n, vtr = vr - vn n + n x (cri wi + crj wj) (spin_arm is the bracket)."""
    vn = _rowdot(vr, n)
    return vn, vr - vn[:, None] * n + _cross(n, spin_arm)


def normal_force(law, c: Contacts, limit_force: bool) -> np.ndarray:
    """Kuwabara-Kono normal force of each contact as LIGGGHTS hertz/stiffness computes it:
    k = kn_ij sqrt(R*), c = gamman_ij M* sqrt(R*) per contact (M*, R* of each pair), dx/dt = -vn.
    `law` is a ContactLaw or the LawTable.at of the contacts (one value per contact)."""
    root_r = np.sqrt(c.r_eff)
    return kk_normal_force(law.kn_ij * root_r, law.gamman_ij * c.m_eff * root_r, c.overlap, -c.vn, limit_force)


class TangentialHistory:
    """The spring-slider of LIGGGHTS `tangential history` with optional tangential damping."""

    def __init__(self, damping: bool):
        self.damping = damping

    def apply(self, law, c: Contacts, fn: np.ndarray, shear: np.ndarray, dt: float) -> np.ndarray:
        """Update the shear history (C, 3) in place and return the tangential force on i (C, 3);
        `law` holds the contacts' numbers (a ContactLaw or a LawTable.at)."""
        poly = np.sqrt(c.r_eff * c.overlap)
        gammat = law.gammat_ij * c.m_eff * poly if self.damping else 0.0
        ftx, fty, ftz, hx, hy, hz = mindlin_history_force(
            shear[:, 0], shear[:, 1], shear[:, 2], c.vtr[:, 0], c.vtr[:, 1], c.vtr[:, 2],
            c.n[:, 0], c.n[:, 1], c.n[:, 2], dt, law.kt_ij * poly, gammat, law.friction, fn)
        shear[:, 0], shear[:, 1], shear[:, 2] = hx, hy, hz
        return np.stack([ftx, fty, ftz], axis=1)


class Term(Protocol):
    name: str

    def __call__(self, state: State, dt: float) -> None: ...


class GravityTerm:
    """Weight m g along -z."""

    name = "gravity"

    def __init__(self, g: float):
        self.g = float(g)

    def __call__(self, state: State, dt: float) -> None:
        state.force[:, 2] -= state.mass * self.g


def _scatter(n: int, idx: np.ndarray, values: np.ndarray, out: np.ndarray) -> None:
    """out[idx] += values for repeated idx (bincount per component is faster than add.at)."""
    for k in range(3):
        out[:, k] += np.bincount(idx, weights=values[:, k], minlength=n)


@dataclass
class PairSnapshot:
    """The last computed particle-particle contacts, for the pair dump."""

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    force_normal: np.ndarray
    overlap: np.ndarray


class PairContactTerm:
    """Particle-particle contacts from the neighbour list: normal force always, the tangential
    spring-slider only if the case has friction (tangential=None skips it entirely)."""

    name = "pair_contact"

    def __init__(self, law: LawTable, limit_force: bool, neighbors: NeighborList,
                 tangential: TangentialHistory | None, compiled: bool = False):
        self.law, self.limit_force, self.neighbors, self.tangential = law, limit_force, neighbors, tangential
        self.compiled = compiled and kernels.AVAILABLE
        self._last: PairSnapshot | None = None
        self._raw: tuple | None = None
        # the pair list the constants and buffers below belong to (a rebuild makes a new one)
        self._buffers_of: object | None = None
        self._constants: tuple | None = None
        self._buffers: tuple = ()

    @property
    def last(self) -> PairSnapshot | None:
        """The contacts of the last force computation (built on demand from the compiled loop's
        per-pair record, so that steps without output pay nothing for it)."""
        if self._raw is not None:
            i, j, touch, f, fn, overlap = self._raw
            self._last = PairSnapshot(i[touch], j[touch], f[touch], fn[touch], overlap[touch])
            self._raw = None
        return self._last

    def compiled_arrays(self, state: State) -> tuple[PairList, tuple, tuple]:
        """The pair list, its pair constants and its per-pair records (touch, force, normal
        force, overlap) for the compiled loop; the last two are made again after a rebuild only."""
        p, law = self.neighbors.pairs, self.law
        if self._buffers_of is not p:
            self._buffers_of = p
            self._constants = kernels.class_pair_constants(state.radius, state.mass, p.i, p.j, state.types - 1,
                                                           law.kn_ij, law.kt_ij, law.gamman_ij, law.gammat_ij,
                                                           law.friction)
            self._buffers = (np.zeros(p.n, np.bool_), np.empty((p.n, 3)), np.empty((p.n, 3)), np.empty(p.n))
        return p, self._constants, self._buffers

    def switches(self) -> tuple[bool, bool]:
        """(tangential, damping): the compile-time-like flags of the compiled loop."""
        tangential = self.tangential is not None
        return tangential, tangential and self.tangential.damping

    def recorded(self, p: PairList, buffers: tuple) -> None:
        """Mark the compiled loop's per-pair records as those of the last force computation."""
        self._raw = (p.i, p.j, *buffers)

    def _compiled_call(self, state: State, dt: float) -> None:
        p, constants, buffers = self.compiled_arrays(state)
        law = self.law
        tangential, damping = self.switches()
        kernels.pair_forces(state.x, state.v, state.omega, state.radius, state.mass, p.i, p.j, p.shear,
                            state.force, state.torque, law.kn_ij, law.kt_ij, law.gamman_ij, law.gammat_ij,
                            law.friction, self.limit_force, tangential, damping, dt, *buffers, state.types - 1,
                            constants)
        self.recorded(p, buffers)

    def contacts(self, state: State) -> tuple[Contacts, np.ndarray]:
        """Touching pairs of the neighbour list and their rows in it."""
        p = self.neighbors.pairs
        d = state.x[p.i] - state.x[p.j]
        rsq = _rowdot(d, d)
        radsum = state.radius[p.i] + state.radius[p.j]
        rows = np.flatnonzero(rsq < radsum * radsum)
        i, j = p.i[rows], p.j[rows]
        r = np.sqrt(rsq[rows])
        n = d[rows] / r[:, None]
        overlap = radsum[rows] - r
        ri, rj, mi, mj = state.radius[i], state.radius[j], state.mass[i], state.mass[j]
        cri, crj = ri - 0.5 * overlap, rj - 0.5 * overlap
        vn, vtr = _tangential_kinematics(state.v[i] - state.v[j], n,
                                         cri[:, None] * state.omega[i] + crj[:, None] * state.omega[j])
        return Contacts(i, j, n, overlap, mi * mj / (mi + mj), ri * rj / (ri + rj), vn, vtr, cri, crj), rows

    def __call__(self, state: State, dt: float) -> None:
        if self.compiled:
            return self._compiled_call(state, dt)
        c, rows = self.contacts(state)
        p = self.neighbors.pairs
        law = self.law.at(state.types[c.i] - 1, state.types[c.j] - 1)
        fn = normal_force(law, c, self.limit_force)
        f_normal = fn[:, None] * c.n
        f = f_normal
        if self.tangential is not None:
            # contacts that ended lose their history (LIGGGHTS surfacesClose)
            touching = np.zeros(p.n, bool)
            touching[rows] = True
            p.shear[~touching] = 0.0
            shear = p.shear[rows]
            ft = self.tangential.apply(law, c, fn, shear, dt)
            p.shear[rows] = shear
            f = f_normal + ft
            t = _cross(c.n, ft)
            _scatter(state.n, c.i, -c.cri[:, None] * t, state.torque)
            _scatter(state.n, c.j, -c.crj[:, None] * t, state.torque)
        _scatter(state.n, np.concatenate([c.i, c.j]), np.concatenate([f, -f]), state.force)
        self._last, self._raw = PairSnapshot(c.i, c.j, f, f_normal, c.overlap), None


class WallContactTerm:
    """Particle-wall contacts with wall M* = m and R* = R, each wall with its own history."""

    name = "wall_contact"

    def __init__(self, law: LawTable, limit_force: bool, walls: list[Wall], tangential: TangentialHistory | None,
                 compiled: bool = False):
        self.law, self.limit_force, self.walls, self.tangential = law, limit_force, walls, tangential
        self.shear = np.zeros((0, len(walls), 3))
        self.compiled = compiled and kernels.AVAILABLE
        self._wall_arrays = kernels.wall_arrays(walls)
        self._constants_of: np.ndarray | None = None
        self._constants: tuple = ()

    def permute(self, order: np.ndarray) -> None:
        """The particles moved (State.permute): each one's wall history goes with it (particles
        inserted since the last force computation come with none)."""
        self._fit_history(order.shape[0])
        self.shear = self.shear[order]

    def _fit_history(self, n: int) -> None:
        if self.shear.shape[0] != n:     # particles were inserted
            grown = np.zeros((n, len(self.walls), 3))
            grown[: self.shear.shape[0]] = self.shear
            self.shear = grown

    def compiled_arrays(self, state: State) -> tuple:
        """(kinds, points, normals, radii, kn, cn, gtm, kt, mu) of the compiled loop: the walls and the
        per-particle constants (wall R* = R and M* = m, made again only when an insertion has
        made new arrays); the history is grown to the particles first."""
        self._fit_history(state.n)
        if self._constants_of is not state.mass:
            law = self.law
            self._constants_of = state.mass
            self._constants = kernels.class_wall_constants(state.radius, state.mass, state.types - 1, law.kn_ij,
                                                           law.kt_ij, law.gamman_ij, law.gammat_ij, law.friction)
        return (*self._wall_arrays, *self._constants)

    def __call__(self, state: State, dt: float) -> None:
        self._fit_history(state.n)
        if self.compiled:
            law, tangential = self.law, self.tangential is not None
            kernels.wall_forces(state.x, state.v, state.omega, state.radius, *self.compiled_arrays(state),
                                self.shear, state.force, state.torque, self.limit_force,
                                tangential, tangential and self.tangential.damping, dt)
            return
        for w, wall in enumerate(self.walls):
            dist, normal = wall.gap(state.x)
            touching = dist < state.radius
            if self.tangential is not None:
                self.shear[~touching, w] = 0.0
            i = np.flatnonzero(touching)
            if i.size == 0:
                continue
            n = np.ascontiguousarray(normal[i])
            overlap = state.radius[i] - dist[i]
            cri = state.radius[i] - 0.5 * overlap
            vn, vtr = _tangential_kinematics(state.v[i], n, cri[:, None] * state.omega[i])
            c = Contacts(i, None, n, overlap, state.mass[i], state.radius[i], vn, vtr, cri, None)
            law = self.law.at(state.types[i] - 1)
            fn = normal_force(law, c, self.limit_force)
            f = fn[:, None] * n
            if self.tangential is not None:
                shear = self.shear[i, w]
                ft = self.tangential.apply(law, c, fn, shear, dt)
                self.shear[i, w] = shear
                f = f + ft
                # each particle touches a given wall once: plain fancy-index assignment is safe
                state.torque[i] -= cri[:, None] * _cross(n, ft)
            state.force[i] += f


class ForceField:
    """The step's force computation: zero forces and torques, then every term in order."""

    def __init__(self, terms: list[Term]):
        self.terms = list(terms)

    @property
    def names(self) -> list[str]:
        return [t.name for t in self.terms]

    def __call__(self, state: State, dt: float) -> None:
        state.force[:] = 0.0
        state.torque[:] = 0.0
        for term in self.terms:
            term(state, dt)

    def permute(self, order: np.ndarray) -> None:
        """Tell the terms that keep something per particle that the particles moved (State.permute).
        The pair term's last contacts name the old places until the forces are computed again,
        which Simulation does right after every rebuild."""
        for term in self.terms:
            if hasattr(term, "permute"):
                term.permute(order)
