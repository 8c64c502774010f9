"""Files an analysis leaves in its output folder, each written to a temporary name and renamed.

    maps.npz          counts, P, density, force_map: each (n_theta, n_phi) indexed
                      [θ-row, φ-column], θ = 0 in row 0; theta_edges, phi_edges [rad];
                      provenance: a 0-d string array holding the Provenance as JSON
    summary.json      the statistics (keys in analysis.SUMMARY_KEYS), "provenance" among them
    contacts.csv.gz   a first line "# <provenance line>" (read with pandas' comment="#", numpy's
                      loadtxt skips it by default), then one row per contact: id_i, id_j, nx,
                      ny, nz, phi, theta, overlap, normal_force
    particles.vtu     ParaView: particles as points (vertex cells), point data radius, velocity,
                      coordination
    contacts.vtu      ParaView: one line cell per contact between the two centres, cell data
                      force (normal force magnitude) and overlap
    analysis_files.json  the manifest of the set above (analysis.folder): a new analysis into
                      the folder removes the files it lists before writing its own
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from contactnet.atomic import atomic_path
from contactnet.analysis.contacts import ContactSet
from contactnet.io.frames import AtomFrame
from contactnet.analysis.projection import ContactMap
from contactnet.analysis.provenance import Provenance
from contactnet.engines.run_folder import write_json_atomic
from contactnet.io.csv_text import write_csv_gz
from contactnet.io.vtu_writer import Grid, write_vtu

MAPS_FILE = "maps.npz"
SUMMARY_FILE = "summary.json"
CONTACTS_FILE = "contacts.csv.gz"
PARTICLES_VTU = "particles.vtu"
CONTACTS_VTU = "contacts.vtu"
FIGURE_FORMATS = ("png", "pdf")     # every figure of an analysis is written in each of these (analysis.plots)
CONTACT_COLUMNS = ("id_i", "id_j", "nx", "ny", "nz", "phi", "theta", "overlap", "normal_force")



def write_maps(path: Path, cmap: ContactMap, provenance: Provenance | None = None) -> Path:
    """maps.npz with counts, P, density, force_map, the cell edges (radians) and, when given,
    the provenance as a JSON string (a 0-d unicode array: np.load needs no pickle for it)."""
    extra = {"provenance": np.array(json.dumps(provenance.to_json()))} if provenance is not None else {}
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, counts=cmap.counts, P=cmap.probability, density=cmap.density,
                 force_map=cmap.force_map, theta_edges=cmap.binning.theta_edges,
                 phi_edges=cmap.binning.phi_edges, **extra)
    return Path(path)


def read_provenance(maps_path: Path) -> Provenance | None:
    """The provenance stored in a maps.npz, or None for one written without it."""
    with np.load(maps_path) as data:
        if "provenance" not in data.files:
            return None
        return Provenance.from_json(json.loads(str(data["provenance"])))


def json_ready(value: Any) -> Any:
    """Numbers, arrays and paths as plain JSON; NaN and inf become null (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, np.generic):
        return json_ready(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    return value


def write_summary(path: Path, summary: dict) -> Path:
    write_json_atomic(Path(path), json_ready(summary))
    return Path(path)


def contacts_table(contacts: ContactSet, phi: np.ndarray, theta: np.ndarray) -> "pd.DataFrame":
    """One row per contact: ids, the normal from i to j, its φ and θ [rad], overlap [m] and
    normal force [N], in CONTACT_COLUMNS order (the table of contacts.csv.gz)."""
    import pandas as pd     # here, not at the top: an analysis without the Python API never needs it

    return pd.DataFrame({
        "id_i": contacts.id_i, "id_j": contacts.id_j,
        "nx": contacts.normal[:, 0], "ny": contacts.normal[:, 1], "nz": contacts.normal[:, 2],
        "phi": phi, "theta": theta, "overlap": contacts.overlap, "normal_force": contacts.normal_force,
    }, columns=list(CONTACT_COLUMNS))


def write_contacts_csv(path: Path, contacts: ContactSet, phi: np.ndarray, theta: np.ndarray,
                       provenance: Provenance | None = None) -> Path:
    """contacts.csv.gz, one row per contact (φ, θ of n, the normal from i to j), after a
    '# ' provenance line when one is given. Every value reads back to the identical float64
    (io.csv_text: 17 significant digits, NaN as an empty field), gzip level 1 on both cores."""
    columns = [np.asarray(contacts.id_i, np.int64), np.asarray(contacts.id_j, np.int64),
               *np.asarray(contacts.normal, np.float64).T, phi, theta, contacts.overlap, contacts.normal_force]
    header = (f"# {provenance.line()}\n" if provenance is not None else "") + ",".join(CONTACT_COLUMNS) + "\n"
    with atomic_path(path) as tmp:
        write_csv_gz(tmp, header, columns)
    return Path(path)


def write_paraview(out_dir: Path, atoms: AtomFrame, contacts: ContactSet, coordination: np.ndarray,
                   particle_arrays: dict[str, np.ndarray] | None = None,
                   contact_arrays: dict[str, np.ndarray] | None = None) -> tuple[Path, Path]:
    """particles.vtu (points with radius, velocity, coordination and `particle_arrays`) and
    contacts.vtu (lines with force, overlap and `contact_arrays`)."""
    out_dir = Path(out_dir)
    n = atoms.n
    velocity = atoms.velocities if atoms.velocities is not None else np.zeros((n, 3))
    particles = Grid(np.asarray(atoms.positions, dtype=np.float64), "vertex", np.arange(n, dtype=np.int64)[:, None],
                     point_data={"radius": np.asarray(atoms.radii, float), "velocity": np.asarray(velocity, float),
                                 "coordination": np.asarray(coordination, dtype=np.int64),
                                 "id": np.asarray(atoms.ids, dtype=np.int64), **(particle_arrays or {})})
    lines = np.stack([contacts.index_i, contacts.index_j], axis=1).astype(np.int64)
    force = np.nan_to_num(contacts.normal_force, nan=0.0)
    network = Grid(np.asarray(atoms.positions, dtype=np.float64), "line", lines,
                   cell_data={"force": force, "overlap": np.asarray(contacts.overlap, float),
                              **(contact_arrays or {})})
    written = [write_vtu(out_dir / name, grid) for name, grid in ((PARTICLES_VTU, particles), (CONTACTS_VTU, network))]
    return written[0], written[1]
