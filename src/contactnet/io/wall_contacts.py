"""Particle-wall contacts of `compute wall/gran/local` (LIGGGHTS, mesh walls only).

The compute shares pair/gran/local's keywords and column order, but fills them differently
(compute_pair_gran_local.cpp, add_wall_1/add_wall_2; checked with the Debian binary): `pos` is
the contact point then the particle centre, `id` is the mesh id, the triangle id and the
particle id, `force` and `force_normal` act on the particle. So the file reads as a contact
dump (text or .gz, through the format registry) and is renamed here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet.errors import ContactnetError
from contactnet.io.frames import WALLS, ContactFrame
from contactnet.io.paths import PathsLike
from contactnet.io.series import DumpSeries


@dataclass
class WallContactFrame:
    """One snapshot of particle-wall contacts (M of them).

    particle_id, triangle_id, mesh_id: (M,) int64. contact_point, particle_position, force: (M, 3)
    [m, m, N], force the wall exerts on the particle. delta: (M,) overlap [m] or None.
    """

    timestep: int
    particle_id: np.ndarray
    triangle_id: np.ndarray
    mesh_id: np.ndarray
    contact_point: np.ndarray
    particle_position: np.ndarray
    force: np.ndarray
    delta: np.ndarray | None = None
    source: Path | None = None

    @property
    def n(self) -> int:
        return int(self.particle_id.shape[0])

    def normals(self) -> np.ndarray:
        """(M, 3) unit vectors from each particle's centre to its contact point (into the wall)."""
        branch = self.contact_point - self.particle_position
        return branch / np.maximum(np.linalg.norm(branch, axis=1, keepdims=True), 1e-300)


def wall_contacts_from(frame: ContactFrame) -> WallContactFrame:
    """Rename a contact frame read from a wall/gran/local dump (needs the pos, id and force keywords)."""
    ids = frame.columns.get("id")
    if frame.pos_i is None or frame.pos_j is None or ids is None or frame.force is None:
        raise ContactnetError("a wall-contact dump needs the keywords pos, id and force of compute wall/gran/local",
                              str(frame.source or "wall contacts"),
                              "define the compute as `compute ID all wall/gran/local pos id force ...`")
    ids = np.asarray(ids, dtype=np.int64).reshape(-1, 3)
    return WallContactFrame(frame.timestep, ids[:, 2], ids[:, 1], ids[:, 0], frame.pos_i, frame.pos_j,
                            frame.force, frame.delta, frame.source)


def read_wall_contacts(paths: PathsLike, *, keywords: Sequence[str] | str, frame: int | str = "last",
                       skip_incomplete: bool = False, format: str | None = "dump-walls") -> WallContactFrame:
    """Read one WallContactFrame (frame='last' or a timestep) from wall/gran/local dumps, text or .gz.
    format: 'dump-walls' (the default: the compute may have any name), or None to detect it
    (io.formats tells it from a pair dump by contactnet's compute name)."""
    series = DumpSeries(paths, WALLS, keywords=keywords, skip_incomplete=skip_incomplete, format=format)
    return wall_contacts_from(series.select(frame))
