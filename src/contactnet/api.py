"""The Python API, for notebooks and scripts: load a case, change it, run it, analyse the dumps,
study what accuracy costs.

    import contactnet
    case = contactnet.load_case("smoke/cylinder_in_volume")      # a file, or a shipped case
    case = case.replace({"particles.count": 200}, seed=7)       # validated like a case file
    run = contactnet.run(case, "runs/mine", engine="minidem")
    analysis = contactnet.analyze(run)                           # or a run folder, or dump files
    analysis.maps.probability, analysis.contacts, analysis.draw_maps()

`contactnet` itself loads this module only when one of its names is first used, so that
importing the package (and `contactnet --help`) stays fast.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from contactnet.analysis.export import contacts_table
from contactnet.analysis.pipeline import AnalysisResult
from contactnet.analysis.pipeline import analyze as analyze_paths
from contactnet.analysis.projection import ContactMap, angles
from contactnet.case import Case
from contactnet.case import load_case as load_case_file
from contactnet.case.shipped import find_shipped
from contactnet.engines import run_case
from contactnet.engines.run_folder import RunRecord
from contactnet.errors import ContactnetError
from contactnet.study.entry import StudyOutcome, study_case

__all__ = ["Analysis", "Case", "ContactnetError", "Run", "StudyOutcome", "analyze", "load_case", "run", "study"]


def load_case(path_or_name: str | Path) -> Case:
    """Read and validate a case file; a name that is no file but a shipped case
    ('smoke/cylinder_in_volume', see `contactnet cases list`) loads the shipped one.
    Raises ContactnetError naming the file, line and key of a problem."""
    path = Path(path_or_name)
    if not path.exists() and path.suffix != ".toml":
        try:
            (shipped,) = find_shipped(str(path_or_name))
        except (ContactnetError, ValueError):
            pass            # neither: the file's own error (not found) says what to do
        else:
            return load_case_file(shipped.path)
    return load_case_file(path)


@dataclass
class Run:
    """A finished run: its folder and its record (run.json: status, steps, wall time, engine...)."""

    folder: Path
    record: RunRecord

    @property
    def settled(self) -> bool:
        """Whether the packing settled before numerics.max_time."""
        return self.record.status == "settled"


def run(case: Case | str | Path, out: str | Path, *, engine: str = "auto", np: int = 1, force: bool = False,
        progress: bool = False, initial: Any = None) -> Run:
    """Run a case (a Case, a case file or a shipped name) to a settled packing in the folder out.

    engine: 'auto' (LIGGGHTS when installed, else the mini DEM), 'liggghts' or 'minidem';
    np > 1 runs LIGGGHTS under mpirun; force writes over an earlier run in out. A run that hit
    max_time is returned (run.settled is False); failures raise ContactnetError.
    """
    case = case if isinstance(case, Case) else load_case(case)
    record = run_case(case, out, engine=engine, np=np, force=force, progress=progress, initial=initial)
    return Run(Path(out), record)


@dataclass
class Analysis:
    """One analysed frame: the maps, tables (pandas) and figures of the contact network.

    maps: the (φ, θ) ContactMap (counts, probability P, density per steradian, force_map,
    binning); summary: the numbers of summary.json; files: what was written (name -> path);
    result: the whole analysis.pipeline.AnalysisResult (fabric, coordination, noise, measures).
    """

    result: AnalysisResult
    out: Path | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def maps(self) -> ContactMap:
        return self.result.map

    @property
    def summary(self) -> dict[str, Any]:
        return self.result.summary

    @property
    def contacts(self) -> pd.DataFrame:
        """One row per contact: id_i, id_j, the normal nx ny nz, phi, theta [rad], overlap [m], normal_force [N]."""
        phi, theta = angles(self.result.contacts.normal)
        return contacts_table(self.result.contacts, phi, theta)

    @property
    def particles(self) -> pd.DataFrame:
        """One row per particle: id, x y z [m], radius [m], coordination (contacts with particles)."""
        atoms = self.result.atoms
        return pd.DataFrame({"id": atoms.ids, "x": atoms.positions[:, 0], "y": atoms.positions[:, 1],
                             "z": atoms.positions[:, 2], "radius": atoms.radii,
                             "coordination": self.result.coordination.per_particle})

    @property
    def theta_profile(self) -> pd.DataFrame:
        """One row per θ band: its edges [deg], the fraction of normals, the density per
        steradian and the bootstrap std of that density."""
        profile = self.result.theta_profile
        edges = np.degrees(profile.theta_edges)
        return pd.DataFrame({"theta_lo_deg": edges[:-1], "theta_hi_deg": edges[1:],
                             "probability": profile.probability, "density": profile.density,
                             "density_std": self.result.noise.theta_profile_std})

    @property
    def figures(self) -> dict[str, Path]:
        """The PNG figures written (network: the paper's four panels; density; measures)."""
        return {name.removesuffix("_png"): path for name, path in self.files.items() if name.endswith("_png")}

    def draw_maps(self, title: str | None = None):
        """The paper's four panels as a matplotlib Figure (shown by a notebook, saved with fig.savefig)."""
        from contactnet.analysis.plots import network_panels

        r = self.result
        title = title or (f"step {r.atoms.timestep}: {r.atoms.n} particles, {r.contacts.n} contacts, "
                          f"Z = {r.coordination.mean:.2f}")
        return network_panels(r.map, r.atoms.positions, r.atoms.radii, title)


def analyze(source: Run | str | Path | Sequence[str | Path], out: str | Path | None = None, *,
            bins: float = 2.0, frame: str | int = "last", figures: bool = True, bootstrap: int = 200,
            **options: Any) -> Analysis:
    """Analyse a run (a Run, a run folder) or dump files and glob patterns.

    out: the output folder (default: the run folder's analysis/; None for files writes nothing);
    bins: the cell size in degrees (dividing 180); frame: 'last' or a timestep. Further options
    are those of `contactnet analyze` (contacts_from, pair_keywords, radius, force_from, ...).
    """
    from contactnet.engines.run_folder import ANALYSIS_DIR, is_run_folder

    if isinstance(source, Run):
        source = source.folder
    paths = [source] if isinstance(source, (str, Path)) else list(source)
    if out is None and len(paths) == 1 and is_run_folder(Path(paths[0])):
        out = Path(paths[0]) / ANALYSIS_DIR
    result = analyze_paths([str(p) for p in paths], out, frame=frame, bins_deg=bins, bootstrap=bootstrap,
                           figures=figures, progress=lambda _message: None, **options)
    return Analysis(result, Path(out) if out is not None else None, dict(result.files))


def study(case: Case | str | Path, vary, out: str | Path, *, engine: str = "auto", jobs: int | None = None,
          progress: bool = False, no_rerun: bool = False) -> StudyOutcome:
    """What accuracy costs: run `case` over the grid `vary` ({"timestep": [0.05, 0.2], "seed":
    [1, 2]}) in the folder out (resumed when it holds earlier points); the outcome holds every
    point's result, the tables (outcome.table()) and the figure (outcome.files["figure"])."""
    case = case if isinstance(case, Case) else load_case(case)
    return study_case(case, vary, out, engine=engine, jobs=jobs, progress=progress, no_rerun=no_rerun)
