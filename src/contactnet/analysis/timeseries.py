"""Time series of a run or a dump series: the per-frame measures over chosen frames, as a table,
a figure and a ParaView series.

`analyze_series(paths, out_dir, frames="all"|"START:STOP:STEP")` analyses each chosen frame
with `pipeline.analyze_frames` (no figures, no bootstrap: a series wants the trend, and the
noise of one frame is what `analyze --frame STEP` gives) and writes into out_dir:

    timeseries.csv    a first line "# <provenance line>", then one row per frame (COLUMNS)
    timeseries.png/.pdf   Z, core packing fraction, equator excess, a_c and mean q6 against
                      time (or step when the time step is unknown), provenance footer
    particles.pvd, contacts.pvd   ParaView collections pointing to frames/<step>/particles.vtu
                      and frames/<step>/contacts.vtu, so ParaView plays the run

START and STOP are timesteps (both included, either may be left out); STEP takes every
STEP-th of the frames in that range (frames need not be evenly spaced in steps).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np
import pandas as pd
from tqdm import tqdm

from contactnet.analysis import export, plots, vtk_scene
from contactnet.analysis.folder import take_folder
from contactnet.analysis.outputs import container_file, measure_arrays
from contactnet.analysis.pipeline import (AnalysisResult, analyze_frames, default_pair_keywords, reject_folders,
                                          run_inputs)
from contactnet.analysis.projection import angles
from contactnet.analysis.provenance import Provenance
from contactnet.analysis.stats import equator_fraction
from contactnet.atomic import atomic_path
from contactnet.engines.run_folder import is_run_folder, read_record
from contactnet.errors import ContactnetError
from contactnet.io import ATOMS, CONTACTS, DumpSeries, sort_by_kind
from contactnet.io.series import list_timesteps

TIMESERIES_CSV = "timeseries.csv"
TIMESERIES_FIGURE = "timeseries"
FRAMES_DIR = "frames"
PARTICLES_PVD = "particles.pvd"
CONTACTS_PVD = "contacts.pvd"
# The bootstrap of each frame is skipped (bootstrap_noise returns zeros below 2 resamples):
# it is most of a frame's time and the table has no noise column.
SERIES_BOOTSTRAP = 0
# A narrow band at the equator, where the paper sees the ring of wall-ordered contacts.
EQUATOR_EXCESS_BAND_DEG = (88.0, 92.0)
COLUMNS = ("timestep", "time", "n_particles", "n_contacts", "coordination_number", "packing_fraction_core",
           "equator_excess", "a_c", "mean_q6", "fcc_fraction", "hcp_fraction", "mean_normal_force",
           "mechanical_coordination_number", "rattler_fraction", "voronoi_packing_fraction")
# (column, axis label) of the figure's panels, top to bottom
PLOTTED = (("coordination_number", "Z"), ("packing_fraction_core", "packing fraction (core)"),
           ("equator_excess", "equator excess 88–92°"), ("a_c", "fabric anisotropy a_c"),
           ("mean_q6", "mean q6"))


@dataclass
class SeriesResult:
    """The table of a time series (one row per frame, COLUMNS), the files written and notes."""

    table: pd.DataFrame
    files: dict[str, Path] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    provenance: Provenance | None = None


# --------------------------------------------------------------------------- choosing frames

def select_steps(spec: str, available: Sequence[int]) -> list[int]:
    """The timesteps of `available` that spec 'all' or 'START:STOP:STEP' chooses (START, STOP:
    timesteps, both included, either may be empty; STEP: every STEP-th frame in the range,
    default 1). A malformed spec, a STEP below 1 or a range without frame is an error that
    lists the available timesteps."""
    shown = f"available timesteps: {list_timesteps(available)}"
    fix = "give --frames all, or START:STOP:STEP with timesteps START <= STOP and STEP >= 1 (e.g. 0:20000:2)"
    text = str(spec).strip()
    parts = ["", "", ""] if text.lower() == "all" else text.split(":")
    if len(parts) not in (2, 3) or not all(p.strip().isdigit() or not p.strip() for p in parts):
        raise ContactnetError(f"--frames takes 'all' or START:STOP:STEP, not {spec!r}; {shown}", "--frames", fix)
    start, stop, stride = (int(p) if p.strip() else None for p in parts + [""] * (3 - len(parts)))
    if stride is not None and stride < 1:
        raise ContactnetError(f"--frames {spec!r}: STEP must be at least 1; {shown}", "--frames", fix)
    inside = [s for s in available if (start is None or s >= start) and (stop is None or s <= stop)]
    chosen = inside[::stride or 1]
    if not chosen:
        raise ContactnetError(f"--frames {spec!r} chooses no frame; {shown}", "--frames", fix)
    return chosen


# --------------------------------------------------------------------------- one row

def equator_excess(normals: np.ndarray, band_deg: tuple[float, float] = EQUATOR_EXCESS_BAND_DEG) -> float:
    """The density per steradian of normals in the θ band over the isotropic 1/4π, minus 1:
    0 for isotropic normals, > 0 for a ring at the equator; NaN without normals."""
    if len(normals) == 0:
        return float("nan")
    fraction = equator_fraction(angles(normals)[1], band_deg)
    lo, hi = np.radians(band_deg)
    # the band's share of the sphere: 2π (cos θ1 - cos θ2) / 4π
    share = 0.5 * (math.cos(lo) - math.cos(hi))
    return fraction / share - 1.0


def frame_row(result: AnalysisResult, time_step: float | None) -> dict[str, Any]:
    """The table row of one analysed frame (COLUMNS; NaN where a measure is undefined)."""
    nan = float("nan")
    step = result.atoms.timestep
    contacts = result.contacts
    measures = result.measures
    order = measures.order.to_json() if measures is not None else {}
    forces = contacts.normal_force if contacts.force_source != "none" and contacts.n else None
    return {
        "timestep": step,
        "time": step * time_step if time_step is not None else nan,
        "n_particles": result.atoms.n,
        "n_contacts": contacts.n,
        "coordination_number": result.coordination.mean,
        "packing_fraction_core": result.packing.core_fraction if result.packing is not None else nan,
        "equator_excess": equator_excess(contacts.normal),
        # no contact, no fabric (the measures report zeros then; the table says undefined)
        "a_c": measures.regions["whole"].anisotropy.contact.magnitude if measures is not None and contacts.n
        else nan,
        "mean_q6": order.get("mean_q6") if order.get("mean_q6") is not None else nan,
        "fcc_fraction": order["fractions"]["fcc"] if order else nan,
        "hcp_fraction": order["fractions"]["hcp"] if order else nan,
        "mean_normal_force": float(np.nanmean(forces)) if forces is not None else nan,
        "mechanical_coordination_number": result.coordination.mean_without_rattlers,
        "rattler_fraction": result.coordination.rattler_fraction,
        "voronoi_packing_fraction": (measures.voronoi.regions["whole"]["packing_fraction"]
                                     if measures is not None and measures.voronoi is not None else nan),
    }


# --------------------------------------------------------------------------- files

def write_table(path: Path, table: pd.DataFrame, provenance: Provenance) -> Path:
    """timeseries.csv: '# <provenance line>', then the table (NaN as an empty field)."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(f"# {provenance.line()}\n")
        table.to_csv(fh, index=False, float_format="%.17g")
    return Path(path)


def write_pvd(path: Path, files: Sequence[str], times: Sequence[float]) -> Path:
    """A ParaView collection: one DataSet per file (relative to the .pvd) at its time."""
    rows = "\n".join(f'    <DataSet timestep="{t!r}" group="" part="0" file={quoteattr(f)}/>'
                     for f, t in zip(files, times))
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n")
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


def series_figure(table: pd.DataFrame, stem: Path, footer: str) -> list[Path]:
    """Z, packing fraction, equator excess, a_c and q6 against time (or step), one panel each."""
    import matplotlib.pyplot as plt

    timed = table["time"].notna().all()
    x = table["time"] if timed else table["timestep"]
    fig, axes = plt.subplots(len(PLOTTED), 1, figsize=(8, 2.0 * len(PLOTTED) + 1), sharex=True)
    for ax, (column, label) in zip(axes, PLOTTED):
        ax.plot(x, table[column], marker="o", ms=3, lw=1.2)
        ax.set_ylabel(label, fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]" if timed else "timestep")
    fig.suptitle(f"time series: {len(table)} frames", fontsize=11)
    fig.tight_layout(rect=(0, 0.02, 1, 1))   # room for the footer line
    plots.add_footer(fig, footer)
    return plots.save_figure(fig, stem)


# --------------------------------------------------------------------------- the series

def _quiet(message: str) -> None:
    """Per-frame messages are dropped: the progress bar stands for them."""


def _clear_frames(frames_dir: Path) -> None:
    """Remove the per-frame ParaView files a previous series wrote (frames/<step>/{particles,contacts}.vtu)
    and the step folders they leave empty; anything else in frames/ is the user's and stays."""
    if not frames_dir.is_dir():
        return
    for step_dir in frames_dir.iterdir():
        if step_dir.is_dir() and step_dir.name.isdigit():
            for name in (export.PARTICLES_VTU, export.CONTACTS_VTU):
                (step_dir / name).unlink(missing_ok=True)
            if not any(step_dir.iterdir()):
                step_dir.rmdir()


def analyze_series(paths: Sequence[str | Path], out_dir: str | Path, *, frames: str = "all",
                   contacts_from: str = "auto", pair_keywords: Sequence[str] | None = None,
                   radius: float | None = None, skip_incomplete: bool = False, force_from: str = "auto",
                   bins_deg: float = 2.0, seed: int = 1, figures: bool = True, show_progress: bool = True,
                   **kw: Any) -> SeriesResult:
    """Analyse the frames `frames` chooses (select_steps) of a run folder or of dump files and
    write the table, figure and ParaView series (module docstring) into out_dir. Further
    keywords go to analyze_frames (material, law, container, relative_tolerance, modulus_formula)."""
    out_dir = Path(out_dir)
    paths = list(paths)
    time_step = None
    notes = [f"time series: per-frame figures off and no bootstrap noise (bootstrap {SERIES_BOOTSTRAP}); "
             "`analyze --frame STEP` gives one frame's figures and noise"]
    for ignored in ("bootstrap", "progress", "out_dir"):
        kw.pop(ignored, None)
    if len(paths) == 1 and is_run_folder(Path(paths[0])):
        run_dir = Path(paths[0])
        paths, kw = run_inputs(run_dir, pair_keywords=pair_keywords, **kw)
        pair_keywords = kw.pop("pair_keywords")
        time_step = (read_record(run_dir).parameters or {}).get("timestep")
    reject_folders(paths)
    if time_step is None:
        notes.append("no time step known (no run.json): the table's time is empty, the figure is against step")
    dumps = sort_by_kind(paths)
    if not dumps.atoms:
        raise ContactnetError("no atom dump among the inputs", ", ".join(map(str, paths)),
                              "give a dump custom file (id x y z radius ...) as well")
    pair_files = [] if contacts_from == "positions" else dumps.contacts
    atom_series = DumpSeries(dumps.atoms, ATOMS, radius=radius, skip_incomplete=skip_incomplete,
                             detected=dumps.formats)
    pair_series = None
    available = list(atom_series.timesteps)
    if pair_files:
        keywords = list(pair_keywords) if pair_keywords else default_pair_keywords(pair_files)
        pair_series = DumpSeries(pair_files, CONTACTS, keywords=keywords, skip_incomplete=skip_incomplete,
                                 detected=dumps.formats)
        with_pairs = set(pair_series.timesteps)
        missing = [s for s in available if s not in with_pairs]
        available = [s for s in available if s in with_pairs]
        if missing:
            notes.append(f"atom frames without a pair frame left out: {list_timesteps(missing)}")
    steps = select_steps(frames, available)
    # the folder is the series' now: the previous analysis set (single frame or series) goes whole
    take_folder(out_dir, [TIMESERIES_CSV, PARTICLES_PVD, CONTACTS_PVD, vtk_scene.CONTAINER_VTU]
                + ([f"{TIMESERIES_FIGURE}.{ext}" for ext in plots.FIGURE_FORMATS] if figures else []))
    _clear_frames(out_dir / FRAMES_DIR)
    inputs = {"atoms": [str(p) for p in dumps.atoms], "pairs": [str(p) for p in pair_files]}
    kw["notes"] = list(kw.get("notes") or [])
    rows, provenance = [], None
    frame_files: list[tuple[str, str]] = []
    for step in tqdm(steps, desc="frames", unit="frame", file=sys.stderr, disable=not show_progress,
                     dynamic_ncols=True):
        atoms = atom_series.frame_at(step)
        pairs = pair_series.frame_at(step) if pair_series is not None else None
        result = analyze_frames(atoms, pairs, None, contacts_from=contacts_from, force_from=force_from,
                                bins_deg=bins_deg, bootstrap=SERIES_BOOTSTRAP, seed=seed, figures=False,
                                inputs=inputs, progress=_quiet, **kw)
        provenance = provenance or result.provenance
        rows.append(frame_row(result, time_step))
        folder = out_dir / FRAMES_DIR / str(step)
        folder.mkdir(parents=True, exist_ok=True)
        particle_arrays, contact_arrays = measure_arrays(result)
        written = export.write_paraview(folder, result.atoms, result.contacts, result.coordination.per_particle,
                                        particle_arrays, contact_arrays)
        frame_files.append(tuple(p.relative_to(out_dir).as_posix() for p in written))
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    times = [float(t) for t in (table["time"] if time_step is not None else table["timestep"])]
    files = {"timeseries": write_table(out_dir / TIMESERIES_CSV, table, provenance),
             "particles_pvd": write_pvd(out_dir / PARTICLES_PVD, [f[0] for f in frame_files], times),
             "contacts_pvd": write_pvd(out_dir / CONTACTS_PVD, [f[1] for f in frame_files], times)}
    surface = container_file(result, out_dir)       # the container does not move: one file for the series
    if surface is not None:
        files["container_vtu"] = surface
    if figures:
        png, pdf = series_figure(table, out_dir / TIMESERIES_FIGURE, provenance.line())
        files.update({"timeseries_png": png, "timeseries_pdf": pdf})
    return SeriesResult(table, files, notes, provenance)
