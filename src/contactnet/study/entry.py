"""A whole study as one call, `contactnet.study(case, {"timestep": [0.05, 0.2]}, out)`: the grid,
the runs (resumed where a folder has them), the tables and the figure, as `contactnet study`
makes them. The command and the Python API both go through study_case."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from contactnet.case import Case
from contactnet.engines.executors import Executor
from contactnet.study.grid import build_axes
from contactnet.study.report import write_outputs
from contactnet.study.results import TaskResult
from contactnet.study.runner import default_jobs, failed_tasks, run_study


@dataclass
class StudyOutcome:
    """What a study measured: every task's result, the files written (study.csv, study.md,
    pareto.png, ...; name -> path) and the failed tasks as 'kind label: status: message'."""

    results: list[TaskResult]
    files: dict[str, Path]
    failed: list[str] = field(default_factory=list)

    def table(self):
        """study.csv as a pandas DataFrame: one row per point, cost and error columns."""
        import pandas as pd

        return pd.read_csv(self.files["csv"])


def vary_specs(vary: Mapping[str, Sequence[Any]] | Sequence[str]) -> list[str]:
    """--vary strings ('timestep=0.05,0.2') from a mapping of parameter to values, or as given."""
    if isinstance(vary, Mapping):
        return [f"{name}={','.join(str(v) for v in values)}" for name, values in vary.items()]
    return list(vary)


def study_case(case: Case, vary: Mapping[str, Sequence[Any]] | Sequence[str], out: str | Path, *,
               engine: str = "auto", jobs: int | None = None, progress: bool = False,
               no_rerun: bool = False, executor: "Executor | None" = None) -> StudyOutcome:
    """Run (or resume) the study of `case` over the grid `vary` in the folder `out` and write its
    tables and figure. vary maps a parameter (timestep, stiffness, seed, ...: see
    study.grid.PARAMETER_HELP) to its values; engine 'auto' takes LIGGGHTS when installed;
    executor: where the points run (engines.executors; None: a local process pool)."""
    from contactnet.engines.fingerprint import resolve_engine

    axes = build_axes(vary_specs(vary))
    engine = resolve_engine(engine)     # a point's fingerprint names the engine that ran it
    out = Path(out)
    results = run_study(case, axes, out, engine=engine, jobs=jobs or default_jobs(engine),
                        progress=progress, no_rerun=no_rerun, executor=executor)
    return StudyOutcome(results, write_outputs(results, axes, out), failed_tasks(results))
