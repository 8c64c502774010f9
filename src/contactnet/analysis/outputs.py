"""The files and figures of one analysed frame, written by tasks spread over the cores.

An analysis writes its exports (maps.npz, contacts.csv.gz, the VTU files, the wall files) and
draws up to five figures, each as PNG and PDF. These are independent of one another, and the
figures are most of a small analysis's time (matplotlib's drawing is Python: one core each).
So the tasks are split into as many groups as the process may use cores, balanced by their
expected seconds (TASK_SECONDS), and each group runs in a process of its own
(engines.pool.run_calls: forked, so the results of the analysis are not copied; stopped as one
on Ctrl-C; an error comes back as itself). A group that draws imports matplotlib itself, so
the imports run side by side too. On one core every task runs here, one after the other.
The files are the same either way (each is written under a temporary name and renamed), and
so is the order of `files`, which summary.json lists.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from contactnet.analysis import export, vtk_scene
from contactnet.analysis.folder import take_folder, write_manifest
from contactnet.analysis.mixture import MIXTURE_MAPS_FILE, write_mixture_maps
from contactnet.analysis.result import AnalysisResult
from contactnet.analysis.walls import WALL_CONTACTS_VTU, WALL_MAP_FILE, write_wall_files
from contactnet.parallel import balanced_groups, thread_count

# Expected seconds of each task, (fixed, per particle), to balance the groups (not a limit: a
# wrong guess only costs balance). Measured in one process on lattice frames (outputs._figure
# and the exports timed alone, min of 2) at 2744 and 300 763 particles: network 0.47 / 2.1 s
# (its 3D scatter of every sphere), measures 0.60 / 1.22 s, density 0.42 / 0.47 s (load 1-2);
# at 300 763 on an idle machine the tables (maps.npz, contacts.csv.gz) 0.65 s and the ParaView
# files 0.80 s. The mixture and wall figures are taken as the density figure. A group that
# draws also imports matplotlib (0.20-0.25 s).
TASK_SECONDS = {"tables": (0.0, 2.2e-6), "paraview": (0.0, 2.7e-6), "network": (0.45, 5.5e-6),
                "measures": (0.59, 2.1e-6), "density": (0.42, 1.7e-7), "mixture": (0.42, 1.7e-7),
                "walls": (0.42, 1.7e-7)}
# below this many expected seconds in all, the tasks run here: a worker's fork and the pool's
# import (~0.03 s) would cost more than they save (an analysis of 2744 spheres without figures:
# ~0.01 s of exports)
PARALLEL_FROM_SECONDS = 0.3
MATPLOTLIB_IMPORT_SECONDS = 0.22
# the file keys of each figure, in the order save_figure returns its files (export.FIGURE_FORMATS)
FIGURE_STEMS = {"network": "network", "density": "density", "measures": "measures", "mixture": "mixture",
                "walls": "wall_loads"}


def container_file(result: AnalysisResult, out_dir: Path) -> Path | None:
    """container.vtu in out_dir: the container's walls up to its height (the run's case), else
    up to the bed's top; None without a container or particles."""
    container, atoms = result.container, result.atoms
    if container is None or atoms.n == 0:
        return None
    height = container.height or float(np.max(atoms.positions[:, 2] + atoms.radii)) - container.floor_z
    return vtk_scene.write_container(Path(out_dir) / vtk_scene.CONTAINER_VTU, container, height)


def measure_arrays(result: AnalysisResult) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per-particle and per-contact ParaView arrays: the contact force vectors (on particle j,
    normal and tangential parts) and the network measures."""
    contacts = result.contacts
    vectors = {"normal_force_vector": vtk_scene.normal_force_vectors(contacts.normal, contacts.normal_force),
               "tangential_force_vector": (result.tangential_force if result.tangential_force is not None
                                           else np.zeros((contacts.n, 3)))}
    m = result.measures
    if m is None:
        return {}, vectors
    kinds = {"none": -1, "disordered": 0, "fcc": 1, "hcp": 2}
    particle = {"q4": np.nan_to_num(m.order.q4), "q6": np.nan_to_num(m.order.q6),
                "w6": np.nan_to_num(m.order.w6), "neighbours": m.order.neighbours,
                "order_kind": np.array([kinds[k] for k in m.order.kind], dtype=np.int64)}
    if m.voronoi is not None:
        particle["voronoi_fraction"] = m.voronoi.packing.local_fraction
        particle["voronoi_volume"] = m.voronoi.packing.cell_volume
    contact = {**vectors, "strong": m.regions["whole"].networks.strong.astype(np.int64),
               "bulk": m.bulk_contacts.astype(np.int64)}
    return particle, contact


def figure_kinds(result: AnalysisResult) -> list[str]:
    """The figures of this analysis, in the order their files are listed."""
    return (["network", "density"] + (["measures"] if result.measures is not None else [])
            + (["mixture"] if result.mixture is not None else []) + (["walls"] if result.walls is not None else []))


def _tables(result: AnalysisResult, out_dir: Path, phi: np.ndarray, theta: np.ndarray) -> dict[str, Path]:
    """maps.npz, contacts.csv.gz and, for a mixture, mixture_maps.npz."""
    made_by = result.provenance
    files = {
        "maps": export.write_maps(out_dir / export.MAPS_FILE, result.map, made_by),
        "contacts": export.write_contacts_csv(out_dir / export.CONTACTS_FILE, result.contacts, phi, theta, made_by),
    }
    if result.mixture is not None:
        files["mixture_maps"] = write_mixture_maps(out_dir / MIXTURE_MAPS_FILE, result.mixture)
    return files


def _paraview(result: AnalysisResult, out_dir: Path) -> dict[str, Path]:
    """The VTU files: particles, contacts, wall contacts (and their map) and the container."""
    particle_arrays, contact_arrays = measure_arrays(result)
    files = dict(zip(("particles_vtu", "contacts_vtu"), export.write_paraview(
        out_dir, result.atoms, result.contacts, result.coordination.per_particle, particle_arrays, contact_arrays)))
    if result.walls is not None:
        files.update(write_wall_files(out_dir, result.walls))
    surface = container_file(result, out_dir)
    if surface is not None:
        files["container_vtu"] = surface
    return files


def _figure(kind: str, result: AnalysisResult, stem: Path) -> dict[str, Path]:
    # matplotlib (~0.2 s of imports) only in a process that draws
    from contactnet.analysis import plots
    atoms, footer = result.atoms, (result.provenance.line() if result.provenance is not None else None)
    title = (f"step {atoms.timestep}: {atoms.n} particles, {result.contacts.n} contacts "
             f"({result.contacts.source}), Z = {result.coordination.mean:.2f}")
    if kind == "network":
        paths = plots.network_figure(result.map, atoms.positions, atoms.radii, title, stem, footer)
    elif kind == "density":
        paths = plots.density_figure(result.map, result.theta_profile.density, result.noise.theta_profile_std,
                                     title, stem, footer)
    elif kind == "measures":
        from contactnet.analysis.measure_plots import measures_figure
        paths = measures_figure(result.measures, result.contacts.normal_force, stem.parent, footer or "", stem.name)
    elif kind == "mixture":
        from contactnet.analysis.mixture import mixture_figure
        paths = list(mixture_figure(result.mixture, stem, footer or ""))
    else:
        from contactnet.analysis.wall_plots import wall_figure
        paths = wall_figure(result.walls, title, stem, footer)
    return {f"{kind}_{p.suffix[1:]}": p for p in paths}


def _free_cores() -> int:
    """The cores this analysis may spread its files over: one inside a worker of a pool
    (engines.pool: `study` or `paper --jobs N`), whose siblings have the other cores, and which
    as a daemonic process may not start processes of its own; else the cores it may use."""
    import multiprocessing
    return 1 if multiprocessing.current_process().daemon else thread_count()


def _run_group(tasks: list[tuple[str, Callable[..., dict[str, Path]], tuple]]) -> dict[str, dict[str, Path]]:
    """In one process: every task of a group, each one's files under its name."""
    return {name: fn(*args) for name, fn, args in tasks}


def write_outputs(result: AnalysisResult, out_dir: Path, phi: np.ndarray, theta: np.ndarray,
                  figures: bool = True, cores: int | None = None) -> dict[str, Path]:
    """Every export and figure of one analysis into out_dir (created if needed), on up to
    `cores` processes (default: the cores this process may use). The folder is the analysis's
    own: the previous analysis's set is removed first (analysis.folder)."""
    from contactnet.engines.pool import run_calls      # process machinery only where files are written
    step = result.atoms.timestep
    kinds = figure_kinds(result) if figures else []
    stems = {kind: out_dir / f"{FIGURE_STEMS[kind]}_{step}" for kind in kinds}
    planned = [export.MAPS_FILE, export.CONTACTS_FILE, export.PARTICLES_VTU, export.CONTACTS_VTU,
               vtk_scene.CONTAINER_VTU, export.SUMMARY_FILE] + [f"{stem.name}.{ext}" for stem in stems.values()
                                                                for ext in export.FIGURE_FORMATS]
    if result.mixture is not None:
        planned.append(MIXTURE_MAPS_FILE)
    if result.walls is not None:
        planned += [WALL_CONTACTS_VTU, WALL_MAP_FILE]
    take_folder(out_dir, planned)
    tasks = [("tables", _tables, (result, out_dir, phi, theta)), ("paraview", _paraview, (result, out_dir))] + [
        (kind, _figure, (kind, result, stems[kind])) for kind in kinds]
    seconds = [fixed + per_particle * result.atoms.n
               for fixed, per_particle in (TASK_SECONDS[name] for name, _, _ in tasks)]
    draws = [False, False] + [True] * len(kinds)
    cores = cores or (_free_cores() if sum(seconds) >= PARALLEL_FROM_SECONDS else 1)
    groups = balanced_groups(seconds, cores, setup=MATPLOTLIB_IMPORT_SECONDS, needs_setup=draws)
    calls = [([tasks[k] for k in group],) for group in groups]
    labels = [f"{out_dir}: " + " + ".join(tasks[k][0] for k in group) for group in groups]
    done: dict[str, dict[str, Path]] = {}
    for written in run_calls(_run_group, calls, labels, len(calls), in_process=len(calls) == 1,
                             what="writing the analysis files", where=str(out_dir),
                             fix="analyse again: the folder's files are each complete or absent",
                             died_fix="analyse again; if the machine ran out of memory (the OOM killer), free some "
                                      "or analyse with --no-figures (the figures are drawn in processes of their own)"):
        done.update(written)
    files = {key: path for name, _, _ in tasks for key, path in done[name].items()}
    result.summary["output_files"] = {k: v.name for k, v in files.items()}
    files["summary"] = export.write_summary(out_dir / export.SUMMARY_FILE, result.summary)
    # the set as written (the planned one names the same files; this keeps the manifest exact)
    write_manifest(out_dir, [p.name for p in files.values()])
    return files


__all__ = ["TASK_SECONDS", "container_file", "figure_kinds", "measure_arrays", "write_outputs"]
