"""The particles a user gives instead of a filling (`contactnet run --initial FILE`), read once
and checked the same way for both engines.

The last frame of a LIGGGHTS `dump custom` file (or an AtomFrame) becomes an InitialState:
ids, positions, velocities, spins and radii. Columns are found by name; a file without radius
takes the case's particle radius, one without velocities or omega starts at rest. Refused,
naming the offending particle ids: NaN or infinite values, non-positive radii, repeated ids,
particle types other than 1 (type 2 is the walls in a contactnet deck), when the case has
walls, spheres outside the container by more than WALL_TOLERANCE_FRACTION of their radius, and
pairs overlapping by more than OVERLAP_LIMIT_FRACTION of the smaller radius. The last matters
to both engines: the mini DEM would launch such a pair apart with an energy it was not written
to handle, and LIGGGHTS accepts a 50 % overlap and crashes (segmentation fault) on coincident
spheres. One check here serves both.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet.case import Case, key_location
from contactnet.case.classes import mixture_key
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame
from contactnet.physics.parameters import Geometry

# A settled packing presses into a wall by ~1e-3 R; 5 % of the smallest radius is far beyond
# any real contact, so a sphere further out than that was not inside the container.
WALL_TOLERANCE_FRACTION = 0.05
# A settled Kuwabara-Kono packing overlaps by ~1e-3 R (static_overlap under a few weights);
# 5 % of the smaller radius is far beyond any real contact and would launch the pair apart.
OVERLAP_LIMIT_FRACTION = 0.05
_SHOWN_IDS = 20


@dataclass(frozen=True)
class InitialState:
    """Particles given by the user instead of a filling: ids, positions, velocities, spins, radii."""

    source: str
    ids: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    omegas: np.ndarray
    radii: np.ndarray

    @property
    def count(self) -> int:
        return int(self.ids.shape[0])


def ids_text(ids: np.ndarray) -> str:
    """Particle ids for a message: the first 20, then how many in all."""
    ids = np.unique(ids)
    shown = ", ".join(str(int(i)) for i in ids[:_SHOWN_IDS])
    return shown + (f" ... ({ids.size} in all)" if ids.size > _SHOWN_IDS else "")


def inside_container(x: np.ndarray, radius: np.ndarray, geometry: Geometry, tolerance: float = 0.0) -> np.ndarray:
    """Mask of spheres lying inside the container (above the floor, within the side walls),
    allowing an overlap of `tolerance` [m] with each wall."""
    ok = x[:, 2] - radius >= -tolerance
    if geometry.shape in ("cylinder", "mesh"):   # a mesh: its enclosing cylinder
        ok &= np.hypot(x[:, 0], x[:, 1]) + radius <= geometry.half_width + tolerance
    else:
        ok &= np.all(np.abs(x[:, :2]) + radius[:, None] <= geometry.half_width + tolerance, axis=1)
    return ok


def overlapping_pairs(positions: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index pairs (i, j), i < j, of spheres that overlap, and the depth of each overlap [m]
    (candidates from a cKDTree within twice the largest radius: never O(N^2))."""
    if positions.shape[0] < 2:
        empty = np.zeros(0, np.int64)
        return empty, empty, np.zeros(0)
    from scipy.spatial import cKDTree  # here: scipy.spatial costs ~0.3-1 s to import, and few commands read initial sets

    pairs = cKDTree(positions).query_pairs(2.0 * float(radii.max()), output_type="ndarray").astype(np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    depth = radii[i] + radii[j] - np.linalg.norm(positions[i] - positions[j], axis=1)
    touching = depth > 0.0
    return i[touching], j[touching], depth[touching]


def check_overlaps(initial: InitialState) -> None:
    """Refuse pairs overlapping by more than OVERLAP_LIMIT_FRACTION of the smaller radius, by id."""
    r = initial.radii
    i, j, depth = overlapping_pairs(initial.positions, r)
    deep = depth > OVERLAP_LIMIT_FRACTION * np.minimum(r[i], r[j])
    if deep.any():
        raise ContactnetError(
            f"particles of the initial file overlap by more than {OVERLAP_LIMIT_FRACTION:.0%} of the smaller "
            f"radius: id(s) {ids_text(np.concatenate([initial.ids[i[deep]], initial.ids[j[deep]]]))} "
            f"(deepest {float(np.max(depth[deep] / np.minimum(r[i], r[j])[deep])):.0%})", initial.source,
            "separate them (or generate the set with an in_volume insertion, which never overlaps)")


def _frame(source: str | Path | AtomFrame, case: Case) -> tuple[AtomFrame, str]:
    if isinstance(source, AtomFrame):
        return source, str(source.source) if source.source else "<initial particles>"
    from contactnet.io import read_atoms   # imported late: reading dumps is not needed to load a case
    return read_atoms([Path(source)], frame="last", radius=case.particles.radius), str(source)


def read_initial_state(source: str | Path | AtomFrame, case: Case, geometry: Geometry) -> InitialState:
    """The checked initial particle set of a case (see the module docstring for the checks)."""
    if case.mixture is not None:
        raise ContactnetError("an initial particle set cannot start a case with a size distribution or several "
                              "particle types (its particles would need a class each)",
                              key_location(case, mixture_key(case)),
                              "run the case from its filling (leave out --initial), or use a case of one type and size")
    frame, where = _frame(source, case)
    n = frame.n
    cols = frame.columns
    positions = np.asarray(frame.positions, float)
    radii = np.asarray(frame.radii, float)
    velocities = np.zeros((n, 3)) if frame.velocities is None else np.asarray(frame.velocities, float)
    if all(k in cols for k in ("omegax", "omegay", "omegaz")):
        omegas = np.column_stack([cols[k] for k in ("omegax", "omegay", "omegaz")]).astype(float)
    else:
        omegas = np.zeros((n, 3))
    bad = ~(np.isfinite(positions).all(1) & np.isfinite(velocities).all(1) & np.isfinite(omegas).all(1)
            & np.isfinite(radii) & (radii > 0))
    if bad.any():
        raise ContactnetError(f"the initial particle file has NaN/infinite values or non-positive radii for "
                              f"particle id(s) {ids_text(frame.ids[bad])}", where,
                              "fix or remove those particles in the initial file")
    if np.unique(frame.ids).size != n:
        raise ContactnetError("the initial particle file repeats particle ids", where, "give every particle a unique id")
    types = cols.get("type")
    if types is not None and np.any(np.asarray(types) != 1):
        raise ContactnetError(f"the initial particle file has particle types "
                              f"{sorted(set(np.asarray(types).astype(int).tolist()))}; "
                              "contactnet decks have particles of type 1 only", where,
                              "set the type column to 1 (type 2 is reserved for walls)")
    if case.has("walls") and n:
        outside = ~inside_container(positions, radii, geometry, tolerance=WALL_TOLERANCE_FRACTION * float(radii.min()))
        if outside.any():
            raise ContactnetError(f"particle id(s) {ids_text(frame.ids[outside])} of the initial particle file lie "
                                  f"outside the container ({geometry.shape}, half-width {geometry.half_width:g} m, "
                                  "floor at z = 0)", where,
                                  "move them inside, or give a case whose container holds them")
    initial = InitialState(where, np.asarray(frame.ids), positions, velocities, omegas, radii)
    check_overlaps(initial)
    return initial
