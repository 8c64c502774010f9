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


@_jit
def _contact(nx, ny, nz, overlap, meff, reff, vrx, vry, vrz, sx, sy, sz,
             shear, k, kn_ij, kt_ij, gamman_ij, gammat_ij, mu, limit, tangential, damping, dt):
    """hertz/stiffness normal force and tangential history of one contact.

    (vrx, vry, vrz): relative velocity of the centres; (sx, sy, sz) = cri wi + crj wj.
    LIGGGHTS's Fn = kn_ij sqrt(R* x) x - gamman_ij M* sqrt(R* x) vn is Kuwabara-Kono with
    k = kn_ij sqrt(R*), c = gamman_ij M* sqrt(R*) and dx/dt = -vn.
    Returns (Fn, ftx, fty, ftz); shear[k] is updated in place."""
    vn = vrx * nx + vry * ny + vrz * nz
    root_r = math.sqrt(reff)
    fn = _kk_normal_force(kn_ij * root_r, gamman_ij * meff * root_r, overlap, -vn, limit)
    ftx = fty = ftz = 0.0
    if tangential:
        # vtr = vr - vn n + n x (cri wi + crj wj)
        tx = vrx - vn * nx + (ny * sz - nz * sy)
        ty = vry - vn * ny + (nz * sx - nx * sz)
        tz = vrz - vn * nz + (nx * sy - ny * sx)
        poly = math.sqrt(reff * overlap)
        gammat = gammat_ij * meff * poly if damping else 0.0
        ftx, fty, ftz, hx, hy, hz = _mindlin_history_force(shear[k, 0], shear[k, 1], shear[k, 2], tx, ty, tz,
                                                           nx, ny, nz, dt, kt_ij * poly, gammat, mu, fn)
        shear[k, 0], shear[k, 1], shear[k, 2] = hx, hy, hz
    return fn, ftx, fty, ftz


@_jit
def pair_forces(x, v, omega, radius, mass, pi, pj, shear, force, torque,
                kn_ij, kt_ij, gamman_ij, gammat_ij, mu, limit, tangential, damping, dt,
                touch, f_out, fn_out, overlap_out, classes):
    """Add the particle-particle contact forces and torques of every touching listed pair.

    classes (N,): each particle's class (0-based); kn_ij, kt_ij, gamman_ij, gammat_ij, mu: (K, K)
    per class pair. touch, f_out (P, 3), fn_out (P, 3), overlap_out (P,) record each pair for the pair dump."""
    for k in range(pi.shape[0]):
        i, j = pi[k], pj[k]
        a, b = classes[i], classes[j]
        dx = x[i, 0] - x[j, 0]
        dy = x[i, 1] - x[j, 1]
        dz = x[i, 2] - x[j, 2]
        rsq = dx * dx + dy * dy + dz * dz
        ri, rj = radius[i], radius[j]
        radsum = ri + rj
        if rsq >= radsum * radsum:
            touch[k] = False
            if tangential:
                shear[k, 0] = shear[k, 1] = shear[k, 2] = 0.0
            continue
        touch[k] = True
        r = math.sqrt(rsq)
        nx, ny, nz = dx / r, dy / r, dz / r
        overlap = radsum - r
        mi, mj = mass[i], mass[j]
        cri, crj = ri - 0.5 * overlap, rj - 0.5 * overlap
        sx = cri * omega[i, 0] + crj * omega[j, 0]
        sy = cri * omega[i, 1] + crj * omega[j, 1]
        sz = cri * omega[i, 2] + crj * omega[j, 2]
        fn, ftx, fty, ftz = _contact(nx, ny, nz, overlap, mi * mj / (mi + mj), ri * rj / (ri + rj),
                                     v[i, 0] - v[j, 0], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2], sx, sy, sz,
                                     shear, k, kn_ij[a, b], kt_ij[a, b], gamman_ij[a, b], gammat_ij[a, b], mu[a, b],
                                     limit, tangential, damping, dt)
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
        f_out[k, 0], f_out[k, 1], f_out[k, 2] = fx, fy, fz
        fn_out[k, 0], fn_out[k, 1], fn_out[k, 2] = fn * nx, fn * ny, fn * nz
        overlap_out[k] = overlap


@_jit
def wall_forces(x, v, omega, radius, mass, kinds, points, normals, radii, shear, force, torque,
                kn_ij, kt_ij, gamman_ij, gammat_ij, mu, limit, tangential, damping, dt, classes):
    """Add the particle-wall forces of planes (kind 0: point, inward normal) and z cylinders
    (kind 1: radius, axis x = y = 0, pushing away from the surface on either side).
    shear is (N, walls, 3); wall M* = m, R* = R; kn_ij ... mu are (K,), one per particle class."""
    for w in range(kinds.shape[0]):
        hist = shear[:, w, :]
        for i in range(x.shape[0]):
            if kinds[w] == 0:
                nx, ny, nz = normals[w, 0], normals[w, 1], normals[w, 2]
                dist = (x[i, 0] - points[w, 0]) * nx + (x[i, 1] - points[w, 1]) * ny + (x[i, 2] - points[w, 2]) * nz
            else:
                rho = math.sqrt(x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1])
                side = 1.0 if radii[w] - rho > 0.0 else (-1.0 if radii[w] - rho < 0.0 else 0.0)
                dist = abs(radii[w] - rho)
                if rho > 0.0:
                    nx, ny, nz = -side * x[i, 0] / rho, -side * x[i, 1] / rho, 0.0
                else:
                    nx = ny = nz = 0.0
            ri = radius[i]
            if not dist < ri:
                if tangential:
                    hist[i, 0] = hist[i, 1] = hist[i, 2] = 0.0
                continue
            overlap = ri - dist
            cri = ri - 0.5 * overlap
            a = classes[i]
            fn, ftx, fty, ftz = _contact(nx, ny, nz, overlap, mass[i], ri,
                                         v[i, 0], v[i, 1], v[i, 2],
                                         cri * omega[i, 0], cri * omega[i, 1], cri * omega[i, 2],
                                         hist, i, kn_ij[a], kt_ij[a], gamman_ij[a], gammat_ij[a], mu[a], limit,
                                         tangential, damping, dt)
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
