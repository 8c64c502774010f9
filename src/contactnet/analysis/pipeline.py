"""Orchestration of one analysis: dumps -> frames -> contacts -> maps, statistics, figures, files.

`analyze(paths, out_dir)` takes dump files or glob patterns (atom and pair dumps may be mixed:
io tells from its content what each file holds) or a run folder;
`analyze_run(run_dir)` reads the run's record for the dump patterns, pair keywords, material
and container; `analyze_frames(atoms, pairs, out_dir)` does the work on frames already read.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from contactnet.analysis import vtk_scene
from contactnet.analysis.contacts import DEFAULT_RELATIVE_TOLERANCE, ContactSet, build_contacts, print_precision_tolerance
from contactnet.analysis.outputs import write_outputs
from contactnet.analysis.result import AnalysisResult
from contactnet.analysis.voronoi_choice import VORONOI_AUTO_LIMIT, voronoi_choice
from contactnet.errors import ContactnetError
from contactnet.io import (ATOMS, CONTACTS, DumpSeries, Format, check_consistent, names_compute_columns,
                           sort_by_kind)
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.io.series import frame_choice
from contactnet.case.materials import RAPESEED, Material
from contactnet.physics import ContactLaw, contact_law
from contactnet.physics.class_laws import ClassLaws
from contactnet.analysis.measures import NetworkMeasures, network_measures
from contactnet.analysis.mixture import mixture_measures
from contactnet.analysis.projection import angles, binning, cells, project
from contactnet.analysis.provenance import Provenance, of_dumps, of_run
from contactnet.analysis.walls import NEEDS_MESH_WALLS, WallInputs, analyze_walls, hydraulic_radius
from contactnet.engines.run_folder import PAIR_KEYWORDS, is_run_folder, read_record
from contactnet.analysis.stats import (ContainerGeometry, ContactOwners, RATTLER_MIN_CONTACTS, bootstrap_noise,
                                      coordination, equator_fraction, fabric, packing_profile, theta_profile)

Progress = Callable[[str], None]
SUMMARY_KEYS = ("n_particles", "n_contacts", "coordination_number", "coordination_number_without_rattlers",
                "packing_fraction_core", "packing_profile", "fabric_tensor", "fabric_eigenvalues",
                "fabric_anisotropy", "equator_fraction", "theta_profile", "noise", "timestep", "source",
                "input_files", "provenance")
# Forces from overlaps need a material; plain dumps (no run folder) are assumed to be the paper's.
DEFAULT_MATERIAL = RAPESEED
# The effective modulus of plain dumps is the one a case gets when it names none (Hertz's
# 'standard'; the case reader's default, which a test holds this to), so the same dumps give
# the same forces whether analysed as files or as a run folder.
DEFAULT_MODULUS_FORMULA = "standard"


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)




# --------------------------------------------------------------------------- input files

def default_pair_keywords(pair_files: list[Path]) -> list[str] | None:
    """Keywords for pair dumps when none are given: LIGGGHTS's c_ID[k] columns need them (the
    runner's PAIR_KEYWORDS are assumed); dumps that name their columns, and VTK, need none."""
    return list(PAIR_KEYWORDS) if names_compute_columns(pair_files[0]) else None


def read_frames(atom_files: list[Path], pair_files: list[Path], *, frame: str | int = "last",
                pair_keywords: Sequence[str] | None = None, radius: float | None = None,
                skip_incomplete: bool = False, progress: Progress = _stderr,
                detected: Mapping[Path, Format] | None = None) -> tuple[AtomFrame, ContactFrame | None, list[str]]:
    """The atom frame and the pair frame of the same timestep, with notes on what was chosen.

    frame='last' takes the last frame of each; if those timesteps differ, the latest timestep
    both have is taken and a note says so (no common one is an error). An integer frame is a
    timestep both must have. Timesteps come from the series (file names or frame headers):
    no frame is parsed to learn them. detected: the files' formats, if io sorted them already.
    """
    if not atom_files:
        raise ContactnetError("no atom dump among the inputs", ", ".join(map(str, pair_files)) or "<none>",
                              "give a dump custom file (id x y z radius ...) as well")
    notes: list[str] = []
    atom_series = DumpSeries(atom_files, ATOMS, radius=radius, skip_incomplete=skip_incomplete, detected=detected)
    progress(f"reading atoms from {len(atom_files)} file(s), frame {frame}")
    atoms = atom_series.select(frame)
    progress(f"  atoms: step {atoms.timestep}, {atoms.n} particles")
    if not pair_files:
        return atoms, None, notes
    keywords = list(pair_keywords) if pair_keywords else default_pair_keywords(pair_files)
    pair_series = DumpSeries(pair_files, CONTACTS, keywords=keywords, skip_incomplete=skip_incomplete,
                             detected=detected)
    progress(f"reading contacts from {len(pair_files)} file(s), frame {frame}")
    pairs = pair_series.select(frame)
    progress(f"  contacts: step {pairs.timestep}, {pairs.n} pairs")
    if pairs.timestep == atoms.timestep:
        check_consistent(atoms, pairs)
        return atoms, pairs, notes
    where = f"atoms {atom_files[0]}…, pairs {pair_files[0]}…"
    if frame_choice(frame) != "last":
        raise ContactnetError(f"atom frame is step {atoms.timestep} but pair frame is step {pairs.timestep}",
                              where, "give dumps of the same run and timestep")
    progress("  last frames differ; looking for the latest common timestep")
    atom_steps, pair_steps = set(atom_series.timesteps), set(pair_series.timesteps)
    common = sorted(atom_steps & pair_steps)
    if not common:
        raise ContactnetError(
            f"the atom dumps (steps {min(atom_steps)}-{max(atom_steps)}) and pair dumps "
            f"(steps {min(pair_steps)}-{max(pair_steps)}) share no timestep", where,
            "give atom and pair dumps written at the same timesteps")
    step = common[-1]
    notes.append(f"last frames differ (atoms step {atoms.timestep}, pairs step {pairs.timestep}); "
                 f"analysed the latest common step {step}")
    progress("  " + notes[-1])
    atoms, pairs = atom_series.frame_at(step), pair_series.frame_at(step)
    check_consistent(atoms, pairs)
    return atoms, pairs, notes


# --------------------------------------------------------------------------- the analysis

def _law_for(atoms: AtomFrame, material: Material | None, modulus_formula: str) -> ContactLaw:
    radius = float(np.mean(atoms.radii))
    m = material or DEFAULT_MATERIAL
    # friction does not enter the elastic normal force k δ^1.5
    return contact_law("pair", m, m, radius, 0.0, modulus_formula)


def _summary(atoms, contacts, cmap, coord, packing, fab, profile, eq, noise, notes, inputs,
             bins_deg) -> dict[str, Any]:
    packing_block = None
    if packing is not None:
        packing_block = {
            "z_edges": packing.z_edges, "fraction": packing.fraction, "core_z": packing.core_z,
            "core_half_widths": packing.core_half_widths, "container_shape": packing.container.shape,
            "container_half_widths": packing.container.half_widths,
            "container_from": packing.container.assumed, "core_top_from": packing.core_top_from,
            "definition": "solid fraction more than 2 d from every wall and the floor, core top 2 d "
                          "below the free surface (the median of the highest particle tops of "
                          "1 d columns over the core; 2 d below the highest particle top when the bed "
                          "is too shallow, see core_top_from); exact sphere-slab caps in z, centres laterally",
        }
    return {
        "n_particles": atoms.n,
        "n_contacts": contacts.n,
        "coordination_number": coord.mean,
        "coordination_number_without_rattlers": coord.mean_without_rattlers,
        "n_rattlers": coord.n_rattlers,
        "rattler_threshold": coord.rattler_threshold,
        "rattler_fraction": coord.rattler_fraction,
        "mechanical_coordination_number": coord.mean_without_rattlers,
        "rattler_definition": (f"fewer than {coord.rattler_threshold} "
                               + ("contacts (particle and wall)" if coord.wall_contacts_counted
                                  else "particle-particle contacts") + ", removed iteratively"),
        "wall_contacts_counted": coord.wall_contacts_counted,
        "coordination_by_type": coord.by_type.to_json() if coord.by_type is not None else None,
        "packing_fraction_core": packing.core_fraction if packing is not None else None,
        "packing_profile": packing_block,
        "fabric_tensor": fab.tensor,
        "fabric_eigenvalues": fab.eigenvalues,
        "fabric_anisotropy": fab.anisotropy,
        "fabric_deviator_norm": fab.deviator_norm,
        "fabric_definition": "F = <n n>; a_ij = 15/2 (F - I/3)_ij; anisotropy = sqrt(3/2 a_ij a_ij)",
        "equator_fraction": eq,
        "equator_band_deg": [80.0, 100.0],
        "theta_profile": {"theta_edges": profile.theta_edges, "P": profile.probability,
                          "density": profile.density, "density_std": noise.theta_profile_std},
        "noise": {"method": noise.method, "resamples": noise.resamples, "seed": noise.seed,
                  "P_std_mean": noise.probability_std, "density_std_mean": noise.density_std,
                  "P_mean": 1.0 / cmap.counts.size},
        "bins_deg": bins_deg,
        "timestep": atoms.timestep,
        "source": contacts.source,
        "force_source": contacts.force_source,
        "contact_tolerance_m": contacts.tolerance,
        "input_files": inputs,
        "notes": notes,
    }


def _provenance_of(provenance: Provenance | None, inputs: dict[str, list[str]] | None) -> Provenance:
    """The given provenance, or that of plain dumps named by the inputs (engine unknown)."""
    if provenance is not None:
        return provenance
    files = [p for kind in ("atoms", "pairs") for p in (inputs or {}).get(kind, [])]
    return of_dumps(files or ["frames in memory"])


def analyze_frames(atoms: AtomFrame, pairs: ContactFrame | None, out_dir: str | Path | None, *,
                   contacts_from: str = "auto", force_from: str = "auto", material: Material | None = None,
                   modulus_formula: str = DEFAULT_MODULUS_FORMULA, law: "ContactLaw | ClassLaws | None" = None,
                   container: ContainerGeometry | None = None,
                   relative_tolerance: float | str = DEFAULT_RELATIVE_TOLERANCE, bins_deg: float = 2.0,
                   bootstrap: int = 200, seed: int = 1, figures: bool = True,
                   inputs: dict[str, list[str]] | None = None, notes: list[str] | None = None,
                   progress: Progress = _stderr, provenance: Provenance | None = None,
                   type_names: dict[int, str] | None = None,
                   rattler_threshold: int = RATTLER_MIN_CONTACTS,
                   wall_contacts: np.ndarray | None = None,
                   walls: WallInputs | str | None = None, voronoi: str = "auto") -> AnalysisResult:
    """Contacts, maps, statistics, and (when out_dir is given) files and figures of one frame.
    type_names: the case's particle type of each dump type, for the mixture analysis.

    rattler_threshold: a particle with fewer contacts is a rattler (stats.coordination);
    wall_contacts: (N,) particle-wall contacts per atom of the frame, counted in Z when given.

    walls: where the run's particle-wall contacts are (analysis.walls), or why it has none.

    relative_tolerance is the geometric contact tolerance relative to the mean diameter, or
    'print' for the bound of %g-printed positions (contacts.print_precision_tolerance).

    voronoi: 'on', 'off', or 'auto' (on up to VORONOI_AUTO_LIMIT particles): the Voronoi packing
    fraction among the network measures; summary.json's "voronoi_choice" says what was done.
    """
    notes = list(notes or [])
    with_voronoi, voronoi_skipped = voronoi_choice(voronoi, atoms.n)
    if voronoi_skipped:
        notes.append(voronoi_skipped)
    if pairs is not None:
        check_consistent(atoms, pairs)
    if law is None and atoms.n:     # a frame without particles has no radius for a law (and no contact)
        if material is None:
            notes.append(f"forces from overlaps (if used) assume {DEFAULT_MATERIAL.name}, "
                         f"'{modulus_formula}' effective modulus")
        law = _law_for(atoms, material, modulus_formula)
    if atoms.n == 0:
        notes.append(f"the frame (timestep {atoms.timestep}) has no particles: nothing to map")
    if relative_tolerance == "print":
        # positions printed with %g's 6 significant digits (LIGGGHTS's default dump format)
        relative_tolerance = print_precision_tolerance(atoms.positions, 2.0 * float(np.mean(atoms.radii))) \
            if atoms.n else 0.0
        notes.append(f"contact tolerance for %g-printed positions: {relative_tolerance:.3g} d")
    contacts = build_contacts(atoms, pairs, contacts_from=contacts_from, force_from=force_from, law=law,
                              relative_tolerance=relative_tolerance)
    progress(f"contacts: {contacts.n} from {contacts.source}, forces from {contacts.force_source}")
    if contacts.force_source == "overlap" and not isinstance(law, ClassLaws) \
            and len(np.unique(atoms.columns.get("type", [1]))) > 1:
        notes.append("forces from overlaps take one E* for every type pair (scaled by each pair's R*); "
                     "a pair dump's forces carry each pair's own law")
    try:
        grid = binning(bins_deg)
    except ValueError as exc:
        raise ContactnetError(str(exc), "--bins", "give a bin size that divides 180, e.g. 2, 3, 5, 10") from None
    phi, theta = angles(contacts.normal)
    grid_cells = cells(contacts.normal, grid, (phi, theta))
    # no force at all (geometric contacts without a law): the force map stays all zero
    forces = contacts.normal_force if contacts.force_source != "none" else None
    cmap = project(contacts.normal, forces, grid_cells=grid_cells)
    wall_analysis = None
    if isinstance(walls, WallInputs) and atoms.n:
        progress(f"reading wall contacts from {walls.pattern}")
        wall_analysis = analyze_walls(atoms, walls)
    if wall_analysis is not None:
        wall_contacts = wall_analysis.per_particle
    types = atoms.columns.get("type")
    coord = coordination(contacts, atoms.n, rattler_threshold=rattler_threshold, extra_contacts=wall_contacts,
                         types=types)
    if types is None:
        notes.append("no type column in the atom dump: no partial coordination by type")
    if contacts.n == 0:
        notes.append(f"no particle-particle contacts among the {atoms.n} particles: the maps are all zero and "
                     "the fabric, its anisotropy and the equator fraction are undefined (null in summary.json)")
    try:
        if container is None:
            container = ContainerGeometry.from_bounding_box(atoms)
            notes.append(f"container geometry assumed: {container.assumed}")
        packing = packing_profile(atoms, container)
    except ContactnetError as exc:
        packing = None
        notes.append(f"no packing fraction: {exc.what}")
    fab = fabric(contacts.normal)
    profile = theta_profile(cmap.probability, grid)
    eq = equator_fraction(theta)
    progress(f"bootstrap: {bootstrap} resamples")
    # resample whole particles where the contacts know their particles (always, with an atom frame)
    owners = (ContactOwners(contacts.index_i, contacts.index_j, atoms.n)
              if contacts.n and np.all(contacts.index_i >= 0) else None)
    noise = bootstrap_noise(grid_cells, bootstrap, seed, owners)
    measures = frame_measures(atoms, pairs, contacts, container, bootstrap, seed, voronoi=with_voronoi)
    if measures is not None and measures.voronoi_missing:
        notes.append(measures.voronoi_missing)
        progress(f"note: {measures.voronoi_missing}")
    summary = _summary(atoms, contacts, cmap, coord, packing, fab, profile, eq, noise, notes,
                       inputs or {}, bins_deg)
    made_by = _provenance_of(provenance, inputs)
    summary["provenance"] = made_by.to_json()
    if measures is not None:
        summary["network_measures"] = measures.to_json()
    mixture = mixture_measures(atoms, contacts, forces, bins_deg, type_names)
    if mixture is not None:
        summary["mixture"] = mixture.to_json()
    summary["walls"] = (wall_analysis.summary() if wall_analysis is not None else
                        {"available": False, "why": walls if isinstance(walls, str) else NEEDS_MESH_WALLS})
    summary["coordination_wall_contacts"] = coord.wall_contacts
    summary["voronoi_choice"] = {"option": voronoi, "computed": measures is not None and measures.voronoi is not None,
                                 "auto_limit_particles": VORONOI_AUTO_LIMIT, "skipped_because": voronoi_skipped}
    solver_force = pairs.force if contacts.source == "pairs" and pairs is not None else None
    result = AnalysisResult(atoms, contacts, cmap, coord, packing, fab, profile, eq, noise, summary, notes=notes,
                            provenance=made_by, measures=measures, mixture=mixture, walls=wall_analysis,
                            container=container,
                            tangential_force=vtk_scene.tangential_force_vectors(contacts.normal, solver_force))
    if out_dir is not None:
        result.files = write_outputs(result, Path(out_dir), phi, theta, figures)
    return result


def frame_measures(atoms: AtomFrame, pairs: ContactFrame | None, contacts: ContactSet,
                   container: ContainerGeometry | None, resamples: int = 0, seed: int = 1,
                   voronoi: bool = True) -> NetworkMeasures | None:
    """The network measures of one frame (analysis.measures), with the solver's force vectors
    where the pair dump has them, and their standard errors from `resamples` particle
    bootstrap resamples (none below 2); the Voronoi packing unless voronoi is False. None
    without particles or container."""
    if atoms.n == 0 or container is None:
        return None
    positions = np.asarray(atoms.positions, dtype=float)
    i, j = contacts.index_i, contacts.index_j
    branch = positions[j] - positions[i]
    force_on_j = None
    if contacts.source == "pairs" and pairs is not None and pairs.force is not None:
        # pair/gran/local's `force` acts on particle i; j feels its opposite
        force_on_j = -np.asarray(pairs.force, dtype=float)
    normal_force = contacts.normal_force if contacts.force_source != "none" else np.zeros(contacts.n)
    return network_measures(positions=positions, normals=contacts.normal, branch=branch,
                            midpoints=0.5 * (positions[i] + positions[j]), force_on_j=force_on_j,
                            normal_force=normal_force, container=container,
                            bed_top=float(np.max(positions[:, 2] + atoms.radii)),
                            diameter=2.0 * float(np.mean(atoms.radii)),
                            radii=np.asarray(atoms.radii, float) if voronoi else None,
                            index_i=i, index_j=j, resamples=resamples, seed=seed)


def reject_folders(paths: Sequence[str | Path]) -> None:
    """An error for a folder among dump paths (a run folder is analysed alone, by its run.json)."""
    for p in paths:
        if Path(p).is_dir():
            raise ContactnetError(f"{p} is a folder without run.json", str(p),
                                  "give the dump files (or a pattern such as 'post/*.dump'), "
                                  "or a run folder alone")


def analyze(paths: Sequence[str | Path], out_dir: str | Path | None, *, frame: str | int = "last",
            contacts_from: str = "auto", pair_keywords: Sequence[str] | None = None,
            radius: float | None = None, skip_incomplete: bool = False, force_from: str = "auto",
            material: Material | None = None, bins_deg: float = 2.0, bootstrap: int = 200, seed: int = 1,
            **kw: Any) -> AnalysisResult:
    """Analyse dump files, patterns or a single run folder (see the module docstring).

    Further keywords go to analyze_frames (law, container, relative_tolerance, figures, progress,
    modulus_formula). A run folder among several paths is an error: analyse it alone.
    """
    paths = list(paths)
    if len(paths) == 1 and is_run_folder(Path(paths[0])):
        return analyze_run(paths[0], out_dir, frame=frame, contacts_from=contacts_from,
                           pair_keywords=pair_keywords, radius=radius, skip_incomplete=skip_incomplete,
                           force_from=force_from, material=material, bins_deg=bins_deg,
                           bootstrap=bootstrap, seed=seed, **kw)
    reject_folders(paths)
    progress = kw.get("progress", _stderr)
    dumps = sort_by_kind(paths)
    pair_files_used = [] if contacts_from == "positions" else dumps.contacts
    atoms, pairs, notes = read_frames(dumps.atoms, pair_files_used, frame=frame, pair_keywords=pair_keywords,
                                      radius=radius, skip_incomplete=skip_incomplete, progress=progress,
                                      detected=dumps.formats)
    inputs = {"atoms": [str(p) for p in dumps.atoms], "pairs": [str(p) for p in pair_files_used]}
    if dumps.walls:
        kw.setdefault("walls", f"{len(dumps.walls)} wall-contact dump(s) given without their run folder: the wall "
                               "loads need the run's container.stl and case (analyse the run folder)")
    kw["notes"] = list(kw.get("notes") or []) + notes
    return analyze_frames(atoms, pairs, out_dir, contacts_from=contacts_from, force_from=force_from,
                          material=material, bins_deg=bins_deg, bootstrap=bootstrap, seed=seed,
                          inputs=inputs, **kw)


def analyze_run(run_dir: str | Path, out_dir: str | Path | None = None, **kw: Any) -> AnalysisResult:
    """Analyse a run folder: dump patterns, pair keywords, material, contact law and container
    come from its run.json (and the case text it records); out_dir defaults to run_dir/analysis."""
    run_dir = Path(run_dir)
    paths, kw = run_inputs(run_dir, **kw)
    kw.pop("out_dir", None)
    out = Path(out_dir) if out_dir is not None else run_dir / "analysis"
    return analyze(paths, out, **kw)


def run_inputs(run_dir: str | Path, **kw: Any) -> tuple[list[str], dict[str, Any]]:
    """The dump paths of a run folder and the analysis keywords its run.json implies (pair
    keywords, material, contact law, container, provenance), keywords already given kept."""
    from contactnet.case import parse_case, particle_classes
    from contactnet.physics.class_laws import class_laws
    from contactnet.physics.parameters import contact_laws, geometry

    run_dir = Path(run_dir)
    record = read_record(run_dir)
    notes: list[str] = []
    paths = [str(run_dir / record.atoms_pattern)]
    if record.pairs_pattern and any(run_dir.glob(record.pairs_pattern)):
        paths.append(str(run_dir / record.pairs_pattern))
    if not kw.get("pair_keywords"):
        kw["pair_keywords"] = record.pair_keywords
    try:
        case = parse_case(record.case_text, record.case_file or str(run_dir / "run.json"))
    except ContactnetError as exc:
        case = None
        notes.append(f"case text of the run could not be read ({exc.what}); material and container assumed")
    if case is not None:
        if kw.get("material") is None and kw.get("law") is None:
            # the law the run itself used (its radius, and its modulus formula unless one is asked for)
            if kw.get("modulus_formula") is not None:
                case = replace(case, contact=replace(case.contact, effective_modulus=kw["modulus_formula"]))
            kw["material"] = case.particles.material
            kw["law"] = contact_laws(case)[0]
            if case.mixture is not None:
                # each pair of classes its own law: forces from overlaps take E*_ab and R*_ab
                kw["law"] = class_laws(case, particle_classes(case))
                kw.setdefault("type_names", particle_classes(case).species_of_type())
        if kw.get("container") is None:
            geo = (record.parameters or {}).get("geometry") or {}
            shape = geo.get("shape") or geometry(case).shape
            half = geo.get("half_width") or geometry(case).half_width
            height = geo.get("height") or geometry(case).height
            # a settlement step ends with the floor lowered below z = 0
            floor = -case.settlement.drop(case.particles.diameter) if case.settlement is not None else 0.0
            kw["container"] = ContainerGeometry.from_geometry(shape, float(half), height=float(height), floor=floor)
        kw.setdefault("walls", _wall_inputs(run_dir, record, case))
    kw["notes"] = list(kw.get("notes") or []) + notes
    kw.setdefault("provenance", of_run(run_dir, record))
    return paths, kw


def _wall_inputs(run_dir: Path, record: Any, case: Any) -> WallInputs | str:
    """The wall contacts of a run (LIGGGHTS with mesh walls), or why it has none."""
    from contactnet.engines.liggghts.meshes import CONTAINER_MESH_NAME
    from contactnet.physics.parameters import geometry

    pattern = record.extra.get("walls_pattern")
    if not pattern:
        return NEEDS_MESH_WALLS
    if not any(run_dir.glob(pattern)) or not (run_dir / CONTAINER_MESH_NAME).is_file():
        return f"the run names wall contacts ({pattern}) and {CONTAINER_MESH_NAME}, but they are not in {run_dir}"
    geo = geometry(case)
    # runs before settlement steps had one mesh (no record of their triangles)
    counts = record.extra.get("wall_mesh_triangles") or [0]
    offsets = tuple(int(o) for o in np.cumsum([0] + list(counts[:-1])))
    return WallInputs(str(run_dir / pattern), tuple(record.extra.get("wall_keywords") or PAIR_KEYWORDS),
                      run_dir / CONTAINER_MESH_NAME, case.particles.material.density,
                      case.gravity if case.has("gravity") else 0.0, hydraulic_radius(geo.shape, geo.half_width),
                      offsets)
