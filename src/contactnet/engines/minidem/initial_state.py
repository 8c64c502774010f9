"""The mini DEM's start from an initial particle set: contactnet.engines.initial_set reads and
checks it (NaN, types, walls, overlaps beyond OVERLAP_LIMIT_FRACTION) the same way for both engines."""

from __future__ import annotations

from pathlib import Path

from contactnet.case import Case
from contactnet.engines.initial_set import OVERLAP_LIMIT_FRACTION, read_initial_state
from contactnet.engines.minidem.state import State
from contactnet.io.frames import AtomFrame
from contactnet.physics.parameters import Geometry

__all__ = ["OVERLAP_LIMIT_FRACTION", "initial_state"]


def initial_state(source: str | Path | AtomFrame, case: Case, geometry: Geometry) -> State:
    """A State from an initial particle set, checked by contactnet.engines.initial_set."""
    initial = read_initial_state(source, case, geometry)
    return State.spheres(initial.positions, initial.radii, case.particles.material.density,
                         v=initial.velocities, omega=initial.omegas, ids=initial.ids)
