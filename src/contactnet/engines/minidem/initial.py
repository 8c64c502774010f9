"""An initial particle set from a LIGGGHTS-format atoms dump, checked before it is used:
no NaN, every sphere inside the container, no overlap deeper than OVERLAP_LIMIT_FRACTION of
the smaller radius. Offending particles are named by id."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import ContactnetError
from ...io.frames import AtomFrame
from ...parameters import Geometry
from .neighbors import cell_list_pairs
from .state import State
from .walls import inside_container

# A settled Kuwabara-Kono packing overlaps by ~1e-3 R (static_overlap under a few weights);
# 5 % of the smaller radius is far beyond any real contact and would launch the pair apart.
OVERLAP_LIMIT_FRACTION = 0.05
_SHOWN_IDS = 20


def _ids_text(ids: np.ndarray) -> str:
    ids = np.unique(ids)
    shown = ", ".join(str(int(i)) for i in ids[:_SHOWN_IDS])
    return shown + (f" ... ({ids.size} in all)" if ids.size > _SHOWN_IDS else "")


def read_initial(source: str | Path | AtomFrame) -> AtomFrame:
    """The last frame of an atoms dump (or an AtomFrame given directly)."""
    if isinstance(source, AtomFrame):
        return source
    from ...io import read_atoms   # the shared reader; imported late so the engine loads without it
    return read_atoms([Path(source)], frame="last")


def initial_state(source: str | Path | AtomFrame, density: float, geometry: Geometry | None,
                  walls: bool) -> State:
    """A checked State from an initial particle file: refuses NaN, spheres outside the container
    (when the case has walls) and overlaps beyond OVERLAP_LIMIT_FRACTION of the smaller radius."""
    frame = read_initial(source)
    where = str(frame.source) if frame.source else \
        ("<initial particles>" if isinstance(source, AtomFrame) else str(source))
    cols = frame.columns
    v = frame.velocities if frame.velocities is not None else np.zeros_like(frame.positions)
    omega = (np.stack([cols["omegax"], cols["omegay"], cols["omegaz"]], axis=1)
             if all(k in cols for k in ("omegax", "omegay", "omegaz")) else np.zeros_like(frame.positions))
    bad = ~(np.isfinite(frame.positions).all(1) & np.isfinite(v).all(1) & np.isfinite(omega).all(1)
            & np.isfinite(frame.radii) & (frame.radii > 0))
    if bad.any():
        raise ContactnetError(f"the initial particle file has NaN/infinite values or non-positive radii for "
                              f"particle id(s) {_ids_text(frame.ids[bad])}", where,
                              "fix or remove those particles in the initial file")
    if np.unique(frame.ids).size != frame.n:
        raise ContactnetError("the initial particle file repeats particle ids", where, "give every particle a unique id")
    if walls and geometry is not None:
        outside = ~inside_container(frame.positions, frame.radii, geometry,
                                    tolerance=OVERLAP_LIMIT_FRACTION * float(frame.radii.min()))
        if outside.any():
            raise ContactnetError(f"particle id(s) {_ids_text(frame.ids[outside])} of the initial particle file lie "
                                  f"outside the container ({geometry.shape}, half-width {geometry.half_width:g} m, "
                                  "floor at z = 0)", where,
                                  "move them inside, or give a case whose container holds them")
    i, j = cell_list_pairs(frame.positions, frame.radii, 0.0)
    if i.size:
        depth = frame.radii[i] + frame.radii[j] - np.linalg.norm(frame.positions[i] - frame.positions[j], axis=1)
        deep = depth > OVERLAP_LIMIT_FRACTION * np.minimum(frame.radii[i], frame.radii[j])
        if deep.any():
            raise ContactnetError(
                f"particles of the initial file overlap by more than {OVERLAP_LIMIT_FRACTION:.0%} of the smaller "
                f"radius: id(s) {_ids_text(np.concatenate([frame.ids[i[deep]], frame.ids[j[deep]]]))}", where,
                "separate them (or generate the set with an in_volume insertion, which never overlaps)")
    types = cols.get("type")
    return State.spheres(frame.positions, frame.radii, density, v=v, omega=omega, ids=frame.ids,
                         types=None if types is None else types.astype(np.int64))
