"""The mini DEM's start from an initial particle set (contactnet.engines.initial_set reads and checks it for
both engines). The mini DEM refuses in addition an overlap deeper than OVERLAP_LIMIT_FRACTION of
the smaller radius, which LIGGGHTS resolves (tests/test_stability.py) and the mini DEM would
launch apart with an energy it was not written to handle. Offending particles are named by id."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from contactnet.case import Case
from contactnet.errors import ContactnetError
from contactnet.engines.initial_set import InitialState, ids_text, read_initial_state
from contactnet.io.frames import AtomFrame
from contactnet.physics.parameters import Geometry
from contactnet.engines.minidem.neighbors import cell_list_pairs
from contactnet.engines.minidem.state import State

# A settled Kuwabara-Kono packing overlaps by ~1e-3 R (static_overlap under a few weights);
# 5 % of the smaller radius is far beyond any real contact and would launch the pair apart.
OVERLAP_LIMIT_FRACTION = 0.05


def check_overlaps(initial: InitialState) -> None:
    i, j = cell_list_pairs(initial.positions, initial.radii, 0.0)
    if not i.size:
        return
    r, x = initial.radii, initial.positions
    depth = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
    deep = depth > OVERLAP_LIMIT_FRACTION * np.minimum(r[i], r[j])
    if deep.any():
        raise ContactnetError(
            f"particles of the initial file overlap by more than {OVERLAP_LIMIT_FRACTION:.0%} of the smaller "
            f"radius: id(s) {ids_text(np.concatenate([initial.ids[i[deep]], initial.ids[j[deep]]]))}", initial.source,
            "separate them (or generate the set with an in_volume insertion, which never overlaps)")


def initial_state(source: str | Path | AtomFrame, case: Case, geometry: Geometry) -> State:
    """A State from an initial particle set, checked by contactnet.engines.initial_set and check_overlaps."""
    initial = read_initial_state(source, case, geometry)
    check_overlaps(initial)
    return State.spheres(initial.positions, initial.radii, case.particles.material.density,
                         v=initial.velocities, omega=initial.omegas, ids=initial.ids)
