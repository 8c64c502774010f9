"""The particle-wall side of an analysis: wall contacts read for the analysed frame, counted per
particle (for the coordination), their own (φ, θ) map, the wall loads with the Janssen fit,
a figure of each and the contacts for ParaView.

Only LIGGGHTS runs with mesh walls (container.walls = "mesh", or a user's mesh) have wall
contacts; for any other input `unavailable` says why, and summary.json carries that reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from contactnet.analysis.projection import angles, binning
from contactnet.analysis.wall_loads import WallLoads, wall_loads
from contactnet.atomic import atomic_path
from contactnet.case.container_mesh import read_mesh, volume_below
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame
from contactnet.io.vtu_writer import Grid, write_vtu
from contactnet.io.wall_contacts import WallContactFrame, read_wall_contacts

WALL_CONTACTS_VTU = "wall_contacts.vtu"
WALL_MAP_FILE = "wall_map.npz"
NEEDS_MESH_WALLS = ("wall contacts and wall loads need mesh walls: run the case with LIGGGHTS and "
                    "container.walls = \"mesh\" (compute wall/gran/local reports mesh walls only)")
# Wall loads are resolved in bands of this many diameters and this many angular sectors: two
# diameters hold about one layer of wall contacts per band (a wall contact per ~1 d² of wall).
BAND_IN_DIAMETERS = 2.0
SECTORS = 4
# Wall contacts are a few hundred where particle pairs are thousands: their map uses 5° cells
# (648 of them, 1/5 of the pair map's 2° grid resolution in each angle) so that cells hold counts.
WALL_MAP_BINS_DEG = 5.0


@dataclass(frozen=True)
class WallInputs:
    """Where a run's wall contacts and container mesh are, and what the loads need of the case:
    particle density [kg/m³], gravity [m/s²] and the shaft's hydraulic radius A/P [m]."""

    pattern: str
    keywords: tuple[str, ...]
    mesh: Path
    density: float
    gravity: float
    hydraulic_radius: float
    # the deck's meshes are one after the other in `mesh`: triangle t of mesh k is its
    # mesh_offsets[k] + t (one mesh, the container: offset 0)
    mesh_offsets: tuple[int, ...] = (0,)


def in_container_mesh(contacts: WallContactFrame, offsets: tuple[int, ...]) -> WallContactFrame:
    """The contacts with their triangle ids counted in the container mesh, whose triangles are
    those of the deck's meshes in their wall/gran order (`offsets`: where each begins)."""
    if contacts.n == 0:
        return contacts
    if int(contacts.mesh_id.max()) >= len(offsets) or int(contacts.mesh_id.min()) < 0:
        raise ContactnetError(f"the wall contacts name mesh {int(contacts.mesh_id.max())}, the run's deck has "
                              f"{len(offsets)} mesh(es)", str(contacts.source or "wall contacts"),
                              "analyse the wall contacts of the run folder they were written in")
    shifted = contacts.triangle_id + np.asarray(offsets, dtype=np.int64)[contacts.mesh_id]
    return replace(contacts, triangle_id=shifted)


@dataclass(frozen=True)
class WallAnalysis:
    contacts: WallContactFrame
    per_particle: np.ndarray        # (N,) wall contacts of each particle of the atom frame
    loads: WallLoads
    map_counts: np.ndarray          # (n_theta, n_phi) wall-contact normals (particle to wall), not symmetrised
    map_edges: tuple[np.ndarray, np.ndarray]   # theta_edges, phi_edges [rad]

    def summary(self) -> dict:
        return {"available": True, "n_wall_contacts": self.contacts.n,
                "particles_touching_walls": int(np.count_nonzero(self.per_particle)),
                "normal_definition": "unit vector from the particle centre to the contact point (into the wall)",
                "loads": self.loads.summary()}


def hydraulic_radius(shape: str, half_width: float) -> float:
    """A/P of the container's cross-section: R/2 for a cylinder, h/2 for a square of half side h;
    a user's mesh: that of its enclosing cylinder (its shaft, for a silo)."""
    return half_width / 2.0


def analyze_walls(atoms: AtomFrame, inputs: WallInputs, bins_deg: float = WALL_MAP_BINS_DEG) -> WallAnalysis:
    """Everything the module doc lists for the frame `atoms` (wall contacts of its timestep)."""
    contacts = in_container_mesh(read_wall_contacts(inputs.pattern, keywords=inputs.keywords, frame=atoms.timestep),
                                 inputs.mesh_offsets)
    index = {int(i): k for k, i in enumerate(atoms.ids)}
    try:
        rows = np.array([index[int(p)] for p in contacts.particle_id], dtype=np.int64)
    except KeyError as exc:
        raise ContactnetError(f"wall contacts name particle {exc.args[0]}, which the atom frame lacks",
                              str(contacts.source), "use atom and wall-contact dumps of the same run") from None
    per_particle = np.bincount(rows, minlength=atoms.n) if atoms.n else np.zeros(0, np.int64)
    mass = 4.0 / 3.0 * math.pi * np.asarray(atoms.radii) ** 3 * inputs.density
    surface = float(np.max(atoms.positions[:, 2] + atoms.radii)) if atoms.n else 0.0
    mesh = read_mesh(inputs.mesh)
    d = 2.0 * float(np.mean(atoms.radii)) if atoms.n else 1.0
    bed_volume = volume_below(mesh, surface)
    loads = wall_loads(contacts, mesh, weight=float(mass.sum()) * inputs.gravity, surface=surface,
                       band_height=BAND_IN_DIAMETERS * d, sectors=SECTORS,
                       bulk_density=float(mass.sum()) / bed_volume if bed_volume > 0 else None,
                       gravity=inputs.gravity, hydraulic_radius=inputs.hydraulic_radius)
    grid = binning(bins_deg)
    phi, theta = angles(contacts.normals()) if contacts.n else (np.zeros(0), np.zeros(0))
    counts, _, _ = np.histogram2d(theta, phi, bins=[grid.theta_edges, grid.phi_edges])
    return WallAnalysis(contacts, per_particle, loads, counts.astype(np.int64), (grid.theta_edges, grid.phi_edges))


def write_wall_files(out_dir: Path, walls: WallAnalysis) -> dict[str, Path]:
    """wall_contacts.vtu (ParaView: contact points with force, normal, normal force and particle id)
    and wall_map.npz (the wall-contact normal counts and their edges)."""
    c = walls.contacts
    normal = c.normals()
    normal_force = -np.einsum("ij,ij->i", c.force, normal)      # the wall pushes the particle away
    grid = Grid(np.asarray(c.contact_point, float), "vertex", np.arange(c.n, dtype=np.int64)[:, None],
                point_data={"force": np.asarray(c.force, float), "normal": normal,
                            "normal_force": normal_force, "particle_id": c.particle_id.astype(np.int64),
                            "triangle_id": c.triangle_id.astype(np.int64)})
    vtu = write_vtu(out_dir / WALL_CONTACTS_VTU, grid)
    npz = out_dir / WALL_MAP_FILE
    with atomic_path(npz) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, counts=walls.map_counts, theta_edges=walls.map_edges[0], phi_edges=walls.map_edges[1])
    return {"wall_contacts_vtu": vtu, "wall_map": npz}
