"""The mini DEM's run-folder output: atoms and pairs dumps in LIGGGHTS formats (through the
shared writers of contactnet.io), and a plain-text log."""

from __future__ import annotations

from pathlib import Path
from typing import TextIO

import numpy as np

from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.engines.run_folder import ATOM_COLUMNS, PAIR_KEYWORDS, POST_DIR
from contactnet.engines.minidem.forces import PairSnapshot
from contactnet.engines.minidem.state import State

LOG_NAME = "log.minidem"


def atom_frame(state: State, box: np.ndarray) -> AtomFrame:
    """The particles as an AtomFrame with every column of runrecord.ATOM_COLUMNS, listed in the
    order they came in (a spatial sort of the state does not reorder the frames)."""
    o = state.arrival_order()
    pick = (lambda a: a.copy()) if o is None else (lambda a: a[o])
    f, w = pick(state.force), pick(state.omega)
    columns = {"type": pick(state.types), "fx": f[:, 0], "fy": f[:, 1], "fz": f[:, 2],
               "omegax": w[:, 0], "omegay": w[:, 1], "omegaz": w[:, 2]}
    return AtomFrame(timestep=state.step, ids=pick(state.ids), positions=pick(state.x), radii=pick(state.radius),
                     velocities=pick(state.v), box=box, columns={k: np.array(v) for k, v in columns.items()})


def contact_frame(state: State, pairs: PairSnapshot | None) -> ContactFrame:
    """The touching particle pairs as a ContactFrame (pos, id, force on i, its normal part, overlap),
    in the order of their ids (id_i, then id_j), whatever order the pair list walks them in."""
    if pairs is None:
        empty3 = np.zeros((0, 3))
        return ContactFrame(state.step, np.zeros(0, np.int64), np.zeros(0, np.int64), empty3, empty3,
                            empty3, empty3, np.zeros(0))
    id_i, id_j = state.ids[pairs.i], state.ids[pairs.j]
    o = np.lexsort((id_j, id_i))
    i, j = pairs.i[o], pairs.j[o]
    return ContactFrame(timestep=state.step, id_i=id_i[o], id_j=id_j[o], pos_i=state.x[i], pos_j=state.x[j],
                        force=pairs.force[o], force_normal=pairs.force_normal[o], delta=pairs.overlap[o])


def write_frame(run_dir: Path, state: State, pairs: PairSnapshot | None, box: np.ndarray,
                dumps: tuple[str, ...]) -> None:
    """Write post/atoms_<step>.dump and/or post/pairs_<step>.dump for the current step."""
    from contactnet.io import write_atom_dump, write_contact_dump
    post = Path(run_dir) / POST_DIR
    post.mkdir(parents=True, exist_ok=True)
    if "atoms" in dumps:
        write_atom_dump(post / f"atoms_{state.step}.dump", atom_frame(state, box), columns=list(ATOM_COLUMNS))
    if "pairs" in dumps:
        write_contact_dump(post / f"pairs_{state.step}.dump", contact_frame(state, pairs), keywords=list(PAIR_KEYWORDS))


class RunLog:
    """A thermo-like log: a header, then one line per settling check."""

    COLUMNS = ("step", "time", "particles", "contacts", "max_speed", "ke_per_particle", "neighbor_builds")

    def __init__(self, path: Path):
        self.path = Path(path)
        self._file: TextIO = self.path.open("w", encoding="utf-8")

    def header(self, lines: list[str]) -> None:
        for line in lines:
            self._file.write(line.rstrip() + "\n")
        self._file.write(" ".join(self.COLUMNS) + "\n")
        self._file.flush()

    def row(self, state: State, contacts: int, ke: float, builds: int) -> None:
        self._file.write(f"{state.step} {state.time:.9g} {state.n} {contacts} "
                         f"{state.max_speed():.6g} {ke:.6g} {builds}\n")
        self._file.flush()

    def line(self, text: str) -> None:
        self._file.write(text.rstrip() + "\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
