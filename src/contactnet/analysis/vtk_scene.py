"""What ParaView needs beside the particles and contact lines: the contact force as vectors
(normal and tangential parts) and the container as a surface.

Forces are those on particle j of a contact (i, j), with n the unit normal from i to j: the
normal part is |F_n| n (a repulsion pushes j away from i), the tangential part is what the
solver's total force has beyond it. pair/gran/local's `force` acts on i, so j feels its
opposite. Contacts found from positions carry no solver force: their tangential part is zero.
"""

from __future__ import annotations

import math

import numpy as np

from contactnet.analysis.stats import ContainerGeometry
from contactnet.io.vtu_writer import Grid, write_vtu

CONTAINER_VTU = "container.vtu"
# facets around a cylinder's wall: the polygon's area is within 0.3 % of the circle's
CYLINDER_SEGMENTS = 64


def normal_force_vectors(normal: np.ndarray, normal_force: np.ndarray) -> np.ndarray:
    """(M, 3) |F_n| n on particle j; a contact without a force (NaN) gets zero."""
    return np.nan_to_num(np.asarray(normal_force, float), nan=0.0)[:, None] * np.asarray(normal, float)


def tangential_force_vectors(normal: np.ndarray, force_on_i: np.ndarray | None) -> np.ndarray:
    """(M, 3) the part of the force on j perpendicular to n, from the solver's force on i (M, 3);
    zeros when the solver gave none."""
    normal = np.asarray(normal, float)
    if force_on_i is None:
        return np.zeros_like(normal)
    on_j = -np.asarray(force_on_i, float)
    return on_j - np.sum(on_j * normal, axis=1)[:, None] * normal


def container_surface(container: ContainerGeometry, height: float) -> Grid:
    """The container's floor and walls, open at the top, as triangles from floor_z to floor_z + height."""
    cx, cy = container.centre_xy
    z0, z1 = container.floor_z, container.floor_z + height
    if container.shape == "cylinder":
        angle = np.linspace(0.0, 2.0 * math.pi, CYLINDER_SEGMENTS, endpoint=False)
        ring = np.stack([cx + container.half_widths[0] * np.cos(angle),
                         cy + container.half_widths[0] * np.sin(angle)], axis=1)
    else:
        hx, hy = container.half_widths
        ring = np.array([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy], [cx - hx, cy + hy]])
    k = len(ring)
    bottom = np.column_stack([ring, np.full(k, z0)])
    top = np.column_stack([ring, np.full(k, z1)])
    centre = np.array([[cx, cy, z0]])
    points = np.vstack([bottom, top, centre])      # bottom ring 0..k-1, top ring k..2k-1, floor centre 2k
    nxt = (np.arange(k) + 1) % k
    here = np.arange(k)
    walls = np.vstack([np.stack([here, nxt, k + nxt], axis=1), np.stack([here, k + nxt, k + here], axis=1)])
    floor = np.stack([np.full(k, 2 * k), nxt, here], axis=1)
    triangles = np.vstack([walls, floor]).astype(np.int64)
    part = np.concatenate([np.ones(len(walls), np.int64), np.zeros(len(floor), np.int64)])
    return Grid(points, "triangle", triangles, cell_data={"wall": part})


def write_container(path, container: ContainerGeometry, height: float):
    """container.vtu: the container_surface, written atomically; returns its path."""
    write_vtu(path, container_surface(container, height))
    return path
