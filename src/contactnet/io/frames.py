"""Typed frames that every dump reader produces and the analysis consumes.

Readers for text, gz and VTK dumps all yield these, so the analysis never needs to know
which engine or format wrote a dump.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# What a dump holds: particles (dump custom, custom/vtk) or contacts (dump local of compute
# pair/gran/local, local/gran/vtk).
ATOMS, CONTACTS = "atoms", "contacts"
# particle-wall contacts (dump local of compute wall/gran/local): read like contacts, kept apart
# so that they never mix with the particle pairs (io.wall_contacts)
WALLS = "walls"


@dataclass
class AtomFrame:
    """One snapshot of the particles.

    ids: (N,) int64, unique. positions: (N, 3) float64 [m]. radii: (N,) float64 [m].
    velocities: (N, 3) or None. box: (3, 2) lo/hi per axis or None.
    columns: every other per-atom column by its dump name, each (N,).
    """

    timestep: int
    ids: np.ndarray
    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray | None = None
    box: np.ndarray | None = None
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    source: Path | None = None

    @property
    def n(self) -> int:
        return int(self.ids.shape[0])


@dataclass
class ContactFrame:
    """One snapshot of particle-particle contacts from a pair/gran/local dump.

    id_i, id_j: (M,) int64. pos_i, pos_j: (M, 3) or None. force: (M, 3) total force on i, or
    None. force_normal: (M, 3) or None. delta: (M,) overlap [m] or None.
    columns: every quantity read, by keyword-derived name (e.g. 'force_tangential').
    """

    timestep: int
    id_i: np.ndarray
    id_j: np.ndarray
    pos_i: np.ndarray | None = None
    pos_j: np.ndarray | None = None
    force: np.ndarray | None = None
    force_normal: np.ndarray | None = None
    delta: np.ndarray | None = None
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    source: Path | None = None

    @property
    def n(self) -> int:
        return int(self.id_i.shape[0])


@dataclass(frozen=True)
class PendingFrame:
    """A frame found in a file but not parsed yet: its timestep, and how to parse it.

    load parses what the scan already holds (the rows of a text frame); reload reads the frame
    from its file again, so an index of frames keeps their places, not their bytes.
    """

    timestep: int
    load: Callable[[], AtomFrame | ContactFrame]
    reload: Callable[[], AtomFrame | ContactFrame]
