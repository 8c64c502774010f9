"""The results of a paper reproduction as they cross modules: the options, one analysed run,
one case's runs, and the whole result. The reproduction fills them, the report and claims.json
read them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contactnet.case import Case
from contactnet.paper import claims as claims_mod

PAPER_PARTICLES = 3000            # the paper's assembly size (PHYSICS.md)
SETTLED = "settled"
ANALYSIS_DIR = "analysis"
MODULUS_VARIANT_SUFFIX = "_standard_modulus"
# The paper's figure of each case (cuboid dispersed has none: it completes the grid).
PAPER_FIGURE = {"cuboid_centric": "Fig. 4", "cuboid_in_volume": "Fig. 5", "cylinder_centric": "Fig. 6",
                "cylinder_in_volume": "Fig. 7", "cylinder_dispersed": "Fig. 8",
                "cuboid_dispersed": "(no figure in the paper)"}
CASE_ORDER = ("cuboid_centric", "cuboid_in_volume", "cuboid_dispersed",
              "cylinder_centric", "cylinder_in_volume", "cylinder_dispersed")


@dataclass
class PaperOptions:
    """What to reproduce and how: the case folder, seeds, engine, processes, reuse."""

    out_dir: Path
    cases_dir: Path = Path("cases/paper")
    seeds: int = 3
    np: int = 1
    engine: str = "auto"
    rerun: bool = False
    only: tuple[str, ...] = ()
    modulus_case: str | None = "cuboid_in_volume"
    modulus_seeds: int = 1
    progress: bool = True
    notes: tuple[str, ...] = ()     # free text for the report, e.g. why a case was not run
    jobs: int = 1                   # runs at once, each in its own process (np LIGGGHTS ranks each)


@dataclass
class SeedRun:
    """One analysed run: where it lives, its record, statistics and claim measures."""

    case_name: str
    seed_index: int
    seed: int
    run_dir: Path
    analysis_dir: Path
    status: str
    wall_time: float | None
    reused: bool
    summary: dict[str, Any]
    measures: claims_mod.RunMeasures | None
    figure: Path | None
    error: str = ""
    processes: int = 1     # mpirun -np of the run (timings at different np are not comparable)


@dataclass
class CaseResult:
    case: Case
    runs: list[SeedRun] = field(default_factory=list)

    @property
    def name(self) -> str:
        return self.case.name

    @property
    def scale(self) -> str:
        n = self.case.particles.count
        return "full-size" if n >= PAPER_PARTICLES else f"smoke-scale ({n} of {PAPER_PARTICLES} spheres)"

    def measures(self) -> list[claims_mod.RunMeasures]:
        return [r.measures for r in self.runs if r.measures is not None]


@dataclass
class PaperResult:
    options: PaperOptions
    cases: list[CaseResult]
    variant: CaseResult | None
    table: claims_mod.ClaimsTable
    wall_time: float
    machine: dict[str, Any]
    comparison_figure: Path | None
    not_run: list[str]
