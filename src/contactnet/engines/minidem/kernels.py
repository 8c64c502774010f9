"""Compiled (numba) loops of the contact terms: one pass over the pairs (or particles x walls)
per step, for speed. The force law itself is not written here: it is the Python function of
contactnet.physics.contact_law, compiled by numba, which forces.py's numpy code calls too.

numba is optional: `AVAILABLE` says whether it imported, and forces.py falls back to its numpy
code when it did not. The `tangential` and `damping` flags are compile-time-like switches: with
tangential False the tangential branch is never entered, as the numpy terms never call
TangentialHistory for a frictionless case.
"""

from __future__ import annotations

import math

import numpy as np

from contactnet.physics.contact_law import kk_normal_force, mindlin_history_force

try:
    import numba
    AVAILABLE = True
except ImportError:     # pragma: no cover - exercised where numba is not installed
    numba = None
    AVAILABLE = False


def _jit(fn):
    return numba.njit(cache=True, fastmath=False)(fn) if AVAILABLE else fn


# The contact law of contactnet.physics, compiled as it is written there.
_kk_normal_force = _jit(kk_normal_force)
_mindlin_history_force = _jit(mindlin_history_force)


def contact_constants(r_eff: np.ndarray, m_eff: np.ndarray, kn_ij: float, gamman_ij: float,
                      gammat_ij: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-contact factors that depend only on R* and M*: (kn_ij sqrt(R*), gamman_ij M* sqrt(R*),
    gammat_ij M*). They are constant while a pair stays listed (radii and masses never change), so
    the loops take them precomputed instead of spending two divisions and a square root on every
    contact of every step. The operations and their order are those the loops used to evaluate
    (IEEE arithmetic is correctly rounded elementwise, in numpy as in numba), so the forces are
    the same to the last bit."""
    root_r = np.sqrt(r_eff)
    return kn_ij * root_r, gamman_ij * m_eff * root_r, gammat_ij * m_eff


def pair_constants(radius: np.ndarray, mass: np.ndarray, pi: np.ndarray, pj: np.ndarray, kn_ij, gamman_ij,
                   gammat_ij) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(R*, k, c, gammat_ij M*) of every listed pair: R* = ri rj/(ri + rj), M* = mi mj/(mi + mj);
    kn_ij, gamman_ij, gammat_ij are one value, or one per pair (its two classes' law)."""
    ri, rj, mi, mj = radius[pi], radius[pj], mass[pi], mass[pj]
    r_eff = ri * rj / (ri + rj)
    return (r_eff, *contact_constants(r_eff, mi * mj / (mi + mj), kn_ij, gamman_ij, gammat_ij))


@_jit
def _contact(nx, ny, nz, overlap, reff, kn, cn, gtm, vrx, vry, vrz, sx, sy, sz,
             shear, k, kt_ij, mu, limit, tangential, damping, dt):
    """hertz/stiffness normal force and tangential history of one contact.

    (vrx, vry, vrz): relative velocity of the centres; (sx, sy, sz) = cri wi + crj wj.
    LIGGGHTS's Fn = kn_ij sqrt(R* x) x - gamman_ij M* sqrt(R* x) vn is Kuwabara-Kono with
    k = kn = kn_ij sqrt(R*), c = cn = gamman_ij M* sqrt(R*) and dx/dt = -vn; gtm = gammat_ij M*
    (contact_constants). Returns (Fn, ftx, fty, ftz); shear[k] is updated in place."""
    vn = vrx * nx + vry * ny + vrz * nz
    fn = _kk_normal_force(kn, cn, overlap, -vn, limit)
    ftx = fty = ftz = 0.0
    if tangential:
        # vtr = vr - vn n + n x (cri wi + crj wj)
        tx = vrx - vn * nx + (ny * sz - nz * sy)
        ty = vry - vn * ny + (nz * sx - nx * sz)
        tz = vrz - vn * nz + (nx * sy - ny * sx)
        poly = math.sqrt(reff * overlap)
        gammat = gtm * poly if damping else 0.0
        ftx, fty, ftz, hx, hy, hz = _mindlin_history_force(shear[k, 0], shear[k, 1], shear[k, 2], tx, ty, tz,
                                                           nx, ny, nz, dt, kt_ij * poly, gammat, mu, fn)
        shear[k, 0], shear[k, 1], shear[k, 2] = hx, hy, hz
    return fn, ftx, fty, ftz


def pair_forces(x, v, omega, radius, mass, pi, pj, shear, force, torque,
                kn_ij, kt_ij, gamman_ij, gammat_ij, mu, limit, tangential, damping, dt,
                touch, f_out, fn_out, overlap_out, classes, constants=None):
    """Add the particle-particle contact forces and torques of every touching listed pair.

    classes (N,): each particle's class (0-based); kn_ij, kt_ij, gamman_ij, gammat_ij, mu: (K, K)
    per class pair. touch, f_out (P, 3), fn_out (P, 3), overlap_out (P,) record each pair for the
    pair dump. `constants`: class_pair_constants of these pairs, when the caller keeps them
    between rebuilds (computed here otherwise)."""
    if constants is None:
        constants = class_pair_constants(radius, mass, pi, pj, classes, kn_ij, kt_ij, gamman_ij, gammat_ij, mu)
    r_eff, kn, cn, gtm, kt, mu_pair = constants
    _pair_loop(x, v, omega, radius, pi, pj, r_eff, kn, cn, gtm, kt, mu_pair, shear, force, torque, limit,
               tangential, damping, dt, touch, f_out, fn_out, overlap_out, True)


def class_pair_constants(radius, mass, pi, pj, classes, kn_ij, kt_ij, gamman_ij, gammat_ij, mu) -> tuple:
    """pair_constants of every listed pair from the (K, K) laws of its two classes, and the pair's
    kt_ij and friction: (R*, k, c, gammat_ij M*, kt_ij, mu), one value per pair."""
    a, b = classes[pi], classes[pj]
    return (*pair_constants(radius, mass, pi, pj, kn_ij[a, b], gamman_ij[a, b], gammat_ij[a, b]),
            kt_ij[a, b], mu[a, b])


def class_wall_constants(radius, mass, classes, kn_ij, kt_ij, gamman_ij, gammat_ij, mu) -> tuple:
    """Per particle, against the walls (R* = R, M* = m), from the (K,) wall laws of the classes:
    (k, c, gammat_ij M*, kt_ij, mu)."""
    return (*contact_constants(radius, mass, kn_ij[classes], gamman_ij[classes], gammat_ij[classes]),
            kt_ij[classes], mu[classes])


@_jit
def _pair_loop(x, v, omega, radius, pi, pj, r_eff, kn, cn, gtm, kt, mu, shear, force, torque, limit,
               tangential, damping, dt, touch, f_out, fn_out, overlap_out, record):
    """The loop of pair_forces; with `record` False the per-pair records are left alone (a
    compiled stretch writes them at its last step only)."""
    for k in range(pi.shape[0]):
        i, j = pi[k], pj[k]
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        dz = x[i, 2] - x[j, 2]
        rsq = dx * dx + dy * dy + dz * dz
        ri, rj = radius[i], radius[j]
        radsum = ri + rj
        if rsq >= radsum * radsum:
            if record:
                touch[k] = False
            if tangential:
                shear[k, 0] = shear[k, 1] = shear[k, 2] = 0.0
            continue
        r = math.sqrt(rsq)
        nx, ny, nz = dx / r, dy / r, dz / r
        overlap = radsum - r
        cri, crj = ri - 0.5 * overlap, rj - 0.5 * overlap
        sx = cri * omega[i, 0] + crj * omega[j, 0]
        sy = cri * omega[i, 1] + crj * omega[j, 1]
        sz = cri * omega[i, 2] + crj * omega[j, 2]
        fn, ftx, fty, ftz = _contact(nx, ny, nz, overlap, r_eff[k], kn[k], cn[k], gtm[k],
                                     v[i, 0] - v[j, 0], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2], sx, sy, sz,
                                     shear, k, kt[k], mu[k], limit, tangential, damping, dt)
        fx, fy, fz = fn * nx + ftx, fn * ny + fty, fn * nz + ftz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        force[j, 0] -= fx
        force[j, 1] -= fy
        force[j, 2] -= fz
        if tangential:
            tx = ny * ftz - nz * fty
            ty = nz * ftx - nx * ftz
            tz = nx * fty - ny * ftx
            torque[i, 0] -= cri * tx
            torque[i, 1] -= cri * ty
            torque[i, 2] -= cri * tz
            torque[j, 0] -= crj * tx
            torque[j, 1] -= crj * ty
            torque[j, 2] -= crj * tz
        if record:
            touch[k] = True
            f_out[k, 0], f_out[k, 1], f_out[k, 2] = fx, fy, fz
            fn_out[k, 0], fn_out[k, 1], fn_out[k, 2] = fn * nx, fn * ny, fn * nz
            overlap_out[k] = overlap


@_jit
def wall_forces(x, v, omega, radius, kinds, points, normals, radii, kn, cn, gtm, kt, mu, shear, force, torque,
                limit, tangential, damping, dt):
    """Add the particle-wall forces of planes (kind 0: point, inward normal) and z cylinders
    (kind 1: radius, axis x = y = 0, pushing away from the surface on either side).
    shear is (N, walls, 3); wall M* = m, R* = R, so (kn, cn, gtm) are per particle
    (contact_constants of radius and mass), as kt and mu (class_wall_constants). One pass over the particles, the walls inside:
    each particle's wall forces are still added in wall order."""
    for i in range(x.shape[0]):
        ri = radius[i]
        for w in range(kinds.shape[0]):
            if kinds[w] == 0:
                nx, ny, nz = normals[w, 0], normals[w, 1], normals[w, 2]
                dist = (x[i, 0] - points[w, 0]) * nx + (x[i, 1] - points[w, 1]) * ny + (x[i, 2] - points[w, 2]) * nz
            else:
                rho_sq = x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1]
                inner = radii[w] - ri
                # well inside (by 1e-9 relative, far beyond round-off): no contact, no square root
                if inner > 0.0 and rho_sq < inner * inner * (1.0 - 1e-9):
                    if tangential:
                        shear[i, w, 0] = shear[i, w, 1] = shear[i, w, 2] = 0.0
                    continue
                rho = math.sqrt(rho_sq)
                side = 1.0 if radii[w] - rho > 0.0 else (-1.0 if radii[w] - rho < 0.0 else 0.0)
                dist = abs(radii[w] - rho)
                if rho > 0.0:
                    nx, ny, nz = -side * x[i, 0] / rho, -side * x[i, 1] / rho, 0.0
                else:
                    nx = ny = nz = 0.0
            if not dist < ri:
                if tangential:
                    shear[i, w, 0] = shear[i, w, 1] = shear[i, w, 2] = 0.0
                continue
            hist = shear[i]
            overlap = ri - dist
            cri = ri - 0.5 * overlap
            fn, ftx, fty, ftz = _contact(nx, ny, nz, overlap, ri, kn[i], cn[i], gtm[i],
                                         v[i, 0], v[i, 1], v[i, 2],
                                         cri * omega[i, 0], cri * omega[i, 1], cri * omega[i, 2],
                                         hist, w, kt[i], mu[i], limit, tangential, damping, dt)
            force[i, 0] += fn * nx + ftx
            force[i, 1] += fn * ny + fty
            force[i, 2] += fn * nz + ftz
            if tangential:
                torque[i, 0] -= cri * (ny * ftz - nz * fty)
                torque[i, 1] -= cri * (nz * ftx - nx * ftz)
                torque[i, 2] -= cri * (nx * fty - ny * ftx)


def wall_arrays(walls) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(kinds, points, normals, radii) of PlaneWall/CylinderWall objects for wall_forces."""
    n = len(walls)
    kinds, points, normals, radii = np.zeros(n, np.int64), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
    for w, wall in enumerate(walls):
        if hasattr(wall, "normal"):
            points[w], normals[w] = wall.point, wall.normal
        else:
            kinds[w], radii[w] = 1, wall.radius
    return kinds, points, normals, radii


@_jit
def half_kick(v, omega, force, torque, mass, inertia, half_dt):
    """v += dt/2 F/m, omega += dt/2 T/I in one pass (the expression of integrator.half_kick)."""
    for i in range(v.shape[0]):
        a = half_dt / mass[i]
        b = half_dt / inertia[i]
        for k in range(3):
            v[i, k] += a * force[i, k]
            omega[i, k] += b * torque[i, k]


@_jit
def drift(x, v, dt):
    for i in range(x.shape[0]):
        for k in range(3):
            x[i, k] += dt * v[i, k]


@_jit
def max_displacement_sq(x, x0):
    """The largest squared distance of a particle from its position at the last build."""
    most = 0.0
    for i in range(x.shape[0]):
        d = (x[i, 0] - x0[i, 0]) ** 2 + (x[i, 1] - x0[i, 1]) ** 2 + (x[i, 2] - x0[i, 2]) ** 2
        if d > most:
            most = d
    return most


@_jit
def cell_list_pairs(x, radius, skin):
    """All index pairs (i, j), i < j, with |xi - xj| < ri + rj + skin, from a cell list in
    O(N) time and memory: cubic cells at least as large as the largest cut-off, particles
    counting-sorted by cell, each compared with the occupants of its (up to) 27 surrounding
    cells. Returns (i, j) int64 arrays in no particular order (the neighbour list sorts them
    by key)."""
    n = x.shape[0]
    cell = 2.0 * radius.max() + skin
    lo = np.empty(3)
    dims = np.empty(3, np.int64)
    for a in range(3):
        lo[a] = x[:, a].min()
        dims[a] = int(math.floor((x[:, a].max() - lo[a]) / cell)) + 1
    coord = np.empty((n, 3), np.int64)
    start = np.zeros(dims[0] * dims[1] * dims[2] + 1, np.int64)
    flat = np.empty(n, np.int64)
    for i in range(n):
        for a in range(3):
            coord[i, a] = min(int(math.floor((x[i, a] - lo[a]) / cell)), dims[a] - 1)
        flat[i] = (coord[i, 0] * dims[1] + coord[i, 1]) * dims[2] + coord[i, 2]
        start[flat[i] + 1] += 1
    for c in range(1, start.shape[0]):
        start[c] += start[c - 1]
    filled = start[:-1].copy()
    members = np.empty(n, np.int64)
    for i in range(n):
        members[filled[flat[i]]] = i
        filled[flat[i]] += 1
    capacity = max(16, 8 * n)
    out_i = np.empty(capacity, np.int64)
    out_j = np.empty(capacity, np.int64)
    m = 0
    for i in range(n):
        for cx in range(max(coord[i, 0] - 1, 0), min(coord[i, 0] + 2, dims[0])):
            for cy in range(max(coord[i, 1] - 1, 0), min(coord[i, 1] + 2, dims[1])):
                for cz in range(max(coord[i, 2] - 1, 0), min(coord[i, 2] + 2, dims[2])):
                    c = (cx * dims[1] + cy) * dims[2] + cz
                    for q in range(start[c], start[c + 1]):
                        j = members[q]
                        if j <= i:
                            continue
                        dx = x[i, 0] - x[j, 0]
                        dy = x[i, 1] - x[j, 1]
                        dz = x[i, 2] - x[j, 2]
                        reach = radius[i] + radius[j] + skin
                        if dx * dx + dy * dy + dz * dz < reach * reach:
                            if m == capacity:
                                capacity *= 2
                                grown_i = np.empty(capacity, np.int64)
                                grown_j = np.empty(capacity, np.int64)
                                grown_i[:m] = out_i[:m]
                                grown_j[:m] = out_j[:m]
                                out_i, out_j = grown_i, grown_j
                            out_i[m] = i
                            out_j[m] = j
                            m += 1
    return out_i[:m].copy(), out_j[:m].copy()


@_jit
def advance(steps, x, v, omega, force, torque, radius, mass, inertia, x_at_build, rebuild_sq, dt, time,
            pi, pj, r_eff, kn, cn, gtm, kt, mu, shear, touch, f_out, fn_out, overlap_out,
            walls_on, kinds, points, normals, radii, w_kn, w_cn, w_gtm, w_kt, w_mu, w_shear,
            limit, tangential, damping, gravity_on, g):
    """Up to `steps` whole velocity-Verlet steps in one compiled call, exactly as
    Simulation.step takes them without insertion: half kick, drift, the pair, wall and gravity
    forces in that order, half kick, time += dt. Stops early when a particle has moved more than
    half the skin since the last build (squared distance above rebuild_sq): that step has had
    its half kick and drift, and the caller rebuilds the list and finishes it. The per-pair
    records (for the pair dump) are written at the last step only.
    Returns (whole steps taken, whether a rebuild is due, the time after them)."""
    half_dt = 0.5 * dt
    for s in range(steps):
        half_kick(v, omega, force, torque, mass, inertia, half_dt)
        drift(x, v, dt)
        if max_displacement_sq(x, x_at_build) > rebuild_sq:
            return s, True, time
        force[:, :] = 0.0
        torque[:, :] = 0.0
        _pair_loop(x, v, omega, radius, pi, pj, r_eff, kn, cn, gtm, kt, mu, shear, force, torque, limit,
                   tangential, damping, dt, touch, f_out, fn_out, overlap_out, s == steps - 1)
        if walls_on:
            wall_forces(x, v, omega, radius, kinds, points, normals, radii, w_kn, w_cn, w_gtm, w_kt, w_mu, w_shear,
                        force, torque, limit, tangential, damping, dt)
        if gravity_on:
            for i in range(x.shape[0]):
                force[i, 2] -= mass[i] * g
        half_kick(v, omega, force, torque, mass, inertia, half_dt)
        time += dt
    return steps, False, time


@_jit
def cell_order(x, cell):
    """The particles in cell order: a permutation of 0..N-1 that lists the occupants of cubic
    cells of side `cell` one cell after the other, the cells row by row with the axis of the
    most cells slowest (so that the cells next to a cell are as few places away as they can be).
    A counting sort, O(N); within a cell the particles keep their order."""
    n = x.shape[0]
    lo = np.empty(3)
    dims = np.empty(3, np.int64)
    for a in range(3):
        lo[a] = x[:, a].min()
        dims[a] = int(math.floor((x[:, a].max() - lo[a]) / cell)) + 1
    slow = np.argsort(-dims, kind="mergesort")   # axes from the most cells to the fewest
    a0, a1, a2 = slow[0], slow[1], slow[2]
    flat = np.empty(n, np.int64)
    start = np.zeros(dims[0] * dims[1] * dims[2] + 1, np.int64)
    for i in range(n):
        c0 = min(int(math.floor((x[i, a0] - lo[a0]) / cell)), dims[a0] - 1)
        c1 = min(int(math.floor((x[i, a1] - lo[a1]) / cell)), dims[a1] - 1)
        c2 = min(int(math.floor((x[i, a2] - lo[a2]) / cell)), dims[a2] - 1)
        flat[i] = (c0 * dims[a1] + c1) * dims[a2] + c2
        start[flat[i] + 1] += 1
    for c in range(1, start.shape[0]):
        start[c] += start[c - 1]
    order = np.empty(n, np.int64)
    for i in range(n):
        order[start[flat[i]]] = i
        start[flat[i]] += 1
    return order
