"""The results of a paper reproduction as they cross modules: the options, one analysed run,
one case's runs, and the whole result. The reproduction fills them, the report and claims.json
read them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from contactnet.analysis.provenance import Provenance
from contactnet.case import Case
from contactnet.case.fingerprint import case_hash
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

    out_dir: Path = Path("runs/paper")   # not committed (runs/ is gitignored)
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
    no_rerun: bool = False          # refuse, rather than redo, runs whose fingerprint differs
    force: bool = False             # write over a report made from other cases or fingerprints
    bins_deg: float = 2.0           # cell size of each run's maps: the paper's 2°; the claims' windows need it
    ledger_dir: Path | None = None  # paper.ledger: every analysed run is recorded there
    ledger_read: bool = False       # ... and a seed found there is not run again (the sweep; no figures)
    max_new_runs: int | None = None  # the sweep runs at most this many runs it finds neither in folders nor ledger


@dataclass
class SeedRun:
    """One analysed run: where it lives, its record, statistics and claim measures.

    `setup_failure` marks a run that could not start or keep its files (SetupError): it is
    retried next time, never kept. `provenance` names the engine, case and hash that made it.
    """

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
    setup_failure: bool = False
    provenance: Provenance | None = None
    redone_because: str = ""       # why an earlier run in this folder was not reused

    def to_json(self) -> dict[str, Any]:
        """The run's entry in claims.json (the summary and the figure stay in its folder)."""
        m = self.measures
        return {"seed_index": self.seed_index, "seed": self.seed, "status": self.status,
                "wall_time": self.wall_time, "processes": self.processes, "reused": self.reused,
                "error": self.error, "setup_failure": self.setup_failure, "redone_because": self.redone_because,
                "run_dir": str(self.run_dir), "analysis_dir": str(self.analysis_dir),
                "figure": str(self.figure) if self.figure else None,
                "provenance": self.provenance.to_json() if self.provenance else None,
                "measures": m.values if m else None, "bootstrap_sigma": m.sigmas if m else None,
                "ring_p_value": m.ring_p_value if m else None, "n_contacts": m.n_contacts if m else None,
                "run_measures": m.to_json() if m else None}

    @classmethod
    def from_json(cls, data: dict[str, Any], case_name: str) -> "SeedRun":
        m = data.get("run_measures")
        prov = data.get("provenance")
        return cls(case_name, int(data["seed_index"]), int(data["seed"]), Path(data["run_dir"]),
                   Path(data["analysis_dir"]), data["status"], data.get("wall_time"), bool(data["reused"]), {},
                   claims_mod.RunMeasures.from_json(m) if m else None,
                   Path(data["figure"]) if data.get("figure") else None, data.get("error", ""),
                   int(data.get("processes", 1)), bool(data.get("setup_failure", False)),
                   Provenance.from_json(prov) if prov else None, data.get("redone_because", ""))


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

    @property
    def kind(self) -> claims_mod.CaseKind:
        """What the case is (container shape, filling method): routes its verdicts."""
        return claims_mod.CaseKind.of(self.case)

    def to_json(self) -> dict[str, Any]:
        """The case's entry in claims.json: scale, particles, kind, hash and its runs."""
        c = self.case
        return {"name": self.name, "scale": self.scale, "particles": c.particles.count,
                "source": str(c.source) if c.source else None, "effective_modulus": c.contact.effective_modulus,
                "container": c.container.shape, "filling": c.filling.method, "case_hash": case_hash(c),
                "runs": [s.to_json() for s in self.runs]}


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
    engine: str = "unknown"         # the engine every run was asked for ("liggghts" | "minidem")

    @property
    def failed(self) -> list[str]:
        """'case seedK: error' of every run that failed (the variant's included)."""
        groups = list(self.cases) + ([self.variant] if self.variant is not None else [])
        return [f"{g.name} seed{s.seed_index}: {s.error}" for g in groups for s in g.runs if s.error]
