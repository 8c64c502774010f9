"""The fill settings the paper leaves open, swept: which verdicts of the claims table change with
them (issue 18).

The paper gives no centric drop rate or height, no dispersed stream rate or width and no
in-volume fill height. A sweep file (TOML, e.g. studies/paper_fill_settings.toml) names the
cases, the seeds and, per setting, the factors on each case's own value:

    cases = "cases/paper"         # relative to the sweep file
    seeds = 3
    [[vary]]
    filling = "dispersed"         # the cases of this filling method get the change
    parameter = "rate"            # a field of [filling]
    factors = [0.25, 1.0, 10.0]   # times each case's own value; 1 is the baseline

A [[vary]] may also scale `numerics.timestep_rayleigh_fraction` (with `filling = "all"`, the
default for it, or one method) and give its own `seeds` (the 0.05 t_R check needs one per case).
Settings are varied one at a time around the baseline (every case as its file says): a point
reruns only the cases of its filling method and takes the others from the baseline, and each
point's claims table is judged like the reproduction's. Output: sweep.json (every point's table)
and sweep.md (per claim and case, the verdict at each point; "changes" where any differs), in
the output folder and, when the file names one, in its `report` folder (committed beside the
ledger: the run folders under the output folder are not).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

from contactnet.atomic import write_text_atomic
from contactnet.case import Case
from contactnet.case.model import FILLING_METHODS
from contactnet.engines.run_folder import write_json_atomic
from contactnet.errors import ContactnetError
from contactnet.paper import claims as claims_mod
from contactnet.paper import sweep_shifts
from contactnet.paper.results import CaseResult, PaperOptions
from contactnet.physics.parameters import derive, fill_end_time

# The [filling] fields a sweep may scale, and the largest value each may take (None: the
# container height, which a drop or fill height cannot exceed).
SWEEPABLE = {"rate": float("inf"), "drop_height_in_diameters": None, "stream_fraction": 1.0,
             "fill_height_in_diameters": None}
# Outside [filling]: the production time step (issue 18: does any verdict depend on it?). A
# point of it applies to every case, or to one filling method's when `filling` is given.
OTHER_SWEEPABLE = {"numerics.timestep_rayleigh_fraction": float("inf")}
ALL_CASES = "all"
BASELINE = "baseline"


@dataclass(frozen=True)
class Vary:
    """One swept setting: the filling method it applies to, the field, the factors."""

    filling: str                 # a filling method, or "all"
    parameter: str               # a [filling] field, or a dotted key of OTHER_SWEEPABLE
    factors: tuple[float, ...]
    why: str = ""
    seeds: int | None = None     # seeds of its points (default: the sweep's)
    max_time: float | None = None    # numerics.max_time of its points' cases (a slower fill needs longer)

    @property
    def key(self) -> str:
        """The case file's dotted key."""
        return self.parameter if "." in self.parameter else f"filling.{self.parameter}"


@dataclass(frozen=True)
class Sweep:
    """A sweep file, read: where its cases are, seeds per point, the settings varied."""

    source: Path
    cases_dir: Path
    seeds: int
    only: tuple[str, ...]
    vary: tuple[Vary, ...]
    ledger: Path | None = None      # where analysed runs are kept between sittings (paper.ledger)
    report: Path | None = None      # a second folder for sweep.md and sweep.json (committed)


def _error(path: Path, key: str, what: str, fix: str) -> ContactnetError:
    return ContactnetError(what, f"{path}: {key}", fix)


def load_sweep(path: Path) -> Sweep:
    """Read and check a sweep file (see the module doc); errors name the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ContactnetError(f"cannot read the sweep file: {exc.strerror}", str(path), "give an existing file") from None
    except tomllib.TOMLDecodeError as exc:
        raise _error(path, "syntax", f"not valid TOML: {exc}", "fix the file's syntax") from None
    cases = data.get("cases")
    if not isinstance(cases, str):
        raise _error(path, "cases", "missing or not a folder name", 'give cases = "cases/paper"')
    seeds = data.get("seeds", 3)
    if not isinstance(seeds, int) or seeds < 1:
        raise _error(path, "seeds", f"{seeds!r} is not a positive integer", "give seeds = 3")
    only = data.get("only", [])
    if not isinstance(only, list) or not all(isinstance(x, str) for x in only):
        raise _error(path, "only", "not a list of case names", 'give only = ["cylinder_dispersed"] or leave it out')
    vary = []
    for i, item in enumerate(data.get("vary", [])):
        key = f"vary[{i}]"
        parameter, factors = item.get("parameter"), item.get("factors")
        filling = item.get("filling", ALL_CASES if parameter in OTHER_SWEEPABLE else None)
        if filling not in FILLING_METHODS and not (filling == ALL_CASES and parameter in OTHER_SWEEPABLE):
            raise _error(path, f"{key}.filling", f"unknown filling method {filling!r}",
                         f"choose one of {', '.join(FILLING_METHODS)}"
                         + (f" (or '{ALL_CASES}' for {', '.join(OTHER_SWEEPABLE)})" if OTHER_SWEEPABLE else ""))
        if parameter not in SWEEPABLE and parameter not in OTHER_SWEEPABLE:
            raise _error(path, f"{key}.parameter", f"{parameter!r} cannot be swept",
                         f"choose one of {', '.join([*SWEEPABLE, *OTHER_SWEEPABLE])}")
        point_seeds = item.get("seeds")
        if point_seeds is not None and (not isinstance(point_seeds, int) or isinstance(point_seeds, bool)
                                        or point_seeds < 1):
            raise _error(path, f"{key}.seeds", f"{point_seeds!r} is not a positive integer",
                         "give seeds = 1, or leave it out for the sweep's seeds")
        if (not isinstance(factors, list) or not factors
                or not all(isinstance(f, (int, float)) and not isinstance(f, bool) and f > 0 for f in factors)):
            raise _error(path, f"{key}.factors", f"{factors!r} is not a list of positive numbers",
                         "give factors = [0.5, 1.0, 2.0]")
        max_time = item.get("max_time")
        if max_time is not None and (not isinstance(max_time, (int, float)) or isinstance(max_time, bool)
                                     or not max_time > 0):
            raise _error(path, f"{key}.max_time", f"{max_time!r} is not a positive number of seconds",
                         "give max_time = 60.0, or leave it out for each case's own numerics.max_time")
        vary.append(Vary(filling, parameter, tuple(float(f) for f in factors), str(item.get("why", "")),
                         point_seeds, None if max_time is None else float(max_time)))
    if not vary:
        raise _error(path, "vary", "no [[vary]] table: nothing to sweep", "add a [[vary]] table (see the module doc)")
    ledger = data.get("ledger")
    if ledger is not None and not isinstance(ledger, str):
        raise _error(path, "ledger", f"{ledger!r} is not a folder name", 'give ledger = "../results/fill_sweep/ledger"')
    report = data.get("report")
    if report is not None and not isinstance(report, str):
        raise _error(path, "report", f"{report!r} is not a folder name", 'give report = "../results/fill_sweep"')
    return Sweep(path, (path.parent / cases).resolve(), seeds, tuple(only), tuple(vary),
                 (path.parent / ledger).resolve() if ledger else None,
                 (path.parent / report).resolve() if report else None)


def point_label(vary: Vary, factor: float) -> str:
    """'dispersed rate x10': the point that scales one setting of one filling method."""
    return f"{vary.filling} {vary.parameter} x{factor:g}"


def changed_case(case: Case, vary: Vary, factor: float) -> Case:
    """The case with the swept key scaled by the factor; an impossible value (a drop above the
    container, a stream wider than the cross-section) is refused with the key to fix. The case
    text is edited too (Case.replace), so the text each run records is the case it ran."""
    section, field_name = vary.key.split(".", 1)
    current = getattr(getattr(case, section), field_name)
    if current is None:
        raise ContactnetError(f"{case.name} gives no {vary.key} to scale", f"{case.name}: {vary.key}",
                              f"give {vary.key} in the case file")
    # the product as a person writes it (12 significant digits): 0.15 x 1/3 is 0.05, not
    # 0.049999999999999996, so a point's case is the case a file giving that value would be, and
    # its runs carry that case's fingerprint (a reproduction made at 0.05 t_R can reuse them)
    value = float(f"{current * factor:.12g}")
    limit = {**SWEEPABLE, **OTHER_SWEEPABLE}[vary.parameter]
    limit = case.container.height_in_diameters if limit is None else limit
    if value > limit:
        raise ContactnetError(f"{point_label(vary, factor)} gives {case.name} {vary.parameter} = {value:g}, "
                              f"above its largest possible value {limit:g}", f"{case.name}: {vary.key}",
                              "give a smaller factor in the sweep file")
    changed = case.replace({vary.key: value, **({"numerics.max_time": vary.max_time} if vary.max_time else {})})
    try:
        # what the engines would refuse (a centric rate the inlet cannot deliver one by one, a
        # step past the stability limit) is refused here, before any run of the sweep
        derive(changed)
    except ContactnetError as exc:
        raise ContactnetError(f"{point_label(vary, factor)} gives {case.name} a case the engines refuse: {exc.what}",
                              f"{case.name}: {vary.key}", f"give another factor in the sweep file ({exc.fix})") from None
    # a point is judged on settled runs: a fill still inserting at max_time cannot settle
    filled = fill_end_time(changed)
    if filled >= changed.numerics.max_time:
        raise ContactnetError(
            f"{point_label(vary, factor)} gives {case.name} a fill that ends {filled:.3g} s after the start "
            f"(the last of {changed.particles.count} spheres inserted and fallen), past numerics.max_time = "
            f"{changed.numerics.max_time:g} s: its runs would stop before settling",
            f"{case.name}: numerics.max_time",
            f"give the [[vary]] table max_time = {5 * math.ceil(1.5 * filled / 5):g} (seconds; its points only)")
    return changed


def sweep_points(sweep: Sweep, cases: list[Case]) -> list[tuple[str, list[Case]]]:
    """(label, the cases that point reruns) per point; the baseline reruns every case."""
    points = [(BASELINE, list(cases))]
    for vary in sweep.vary:
        targets = [c for c in cases if vary.filling in (ALL_CASES, c.filling.method)]
        for factor in vary.factors:
            if factor != 1.0 and targets:
                points.append((point_label(vary, factor), [changed_case(c, vary, factor) for c in targets]))
    return points


def point_seeds(sweep: Sweep) -> dict[str, int]:
    """Seeds of each point: its [[vary]]'s `seeds`, else the sweep's."""
    return {point_label(v, f): v.seeds or sweep.seeds for v in sweep.vary for f in v.factors if f != 1.0}


@dataclass
class SweepResult:
    """Every point's claims table and the verdict rows that compare them."""

    sweep: Sweep
    tables: dict[str, claims_mod.ClaimsTable]
    rows: list[dict[str, Any]]
    failed: list[str]
    pending: dict[str, str] = field(default_factory=dict)    # point -> "k of n runs" (not judged yet)
    references: dict[str, str] = field(default_factory=dict)  # point -> the table it is compared with
    shifts: dict[str, list[sweep_shifts.Shift]] = field(default_factory=dict)  # point -> its measures against the baseline


def baseline_label(seeds: int, sweep_seeds: int) -> str:
    """The table a point of `seeds` seeds is compared with: the baseline, or for a point of fewer
    seeds the baseline judged on the same first seeds (a verdict that needs three seeds to be
    decided must not count as changed by a setting because the point has one)."""
    return BASELINE if seeds >= sweep_seeds else f"{BASELINE}, {seeds} seed{'s' if seeds > 1 else ''}"


def verdict_rows(tables: dict[str, claims_mod.ClaimsTable],
                 references: dict[str, str] | None = None) -> list[dict[str, Any]]:
    """Per claim and case (and the claim's overall verdict): the verdict at every point, and
    whether any point's differs from that of its reference table (references[point], default
    the baseline; the reference tables themselves are compared with nothing)."""
    references = references or {}
    compared_with = {label: references.get(label, BASELINE) for label in tables}
    reference_tables = {BASELINE, *references.values()}
    base = tables[BASELINE]
    rows = []
    for claim in base.claims:
        for case in [*claim.cells, "overall"]:
            verdicts = {}
            for label, table in tables.items():
                other = next((c for c in table.claims if c.key == claim.key), None)
                if other is None:
                    continue
                verdicts[label] = other.verdict if case == "overall" else (
                    other.cells[case].verdict if case in other.cells else None)
            changes = any(v is not None and label not in reference_tables and v != verdicts.get(compared_with[label])
                          for label, v in verdicts.items())
            rows.append({"claim": claim.key, "case": case, "verdicts": verdicts, "changes": changes})
    return rows


def markdown(result: SweepResult) -> str:
    """sweep.md: which verdicts change with the fill settings."""
    labels = list(result.tables)
    head = "| claim | case | " + " | ".join(labels) + " | changes |"
    lines = [head, "|" + "---|" * (len(labels) + 3)]
    for row in result.rows:
        cells = [row["verdicts"].get(label) or "–" for label in labels]
        lines.append(f"| {row['claim']} | {row['case']} | " + " | ".join(cells)
                     + f" | {'**changes**' if row['changes'] else ''} |")
    settings = "\n".join(f"- {v.filling} {v.parameter}: factors {', '.join(f'{f:g}' for f in v.factors)}"
                         + (f", {v.seeds} seed(s) per point" if v.seeds else "")
                         + (f", numerics.max_time {v.max_time:g} s" if v.max_time else "")
                         + (f" ({v.why})" if v.why else "") for v in result.sweep.vary)
    changed = sorted({f"{r['claim']} ({r['case']})" for r in result.rows if r["changes"]})
    fewer = {point: ref for point, ref in result.references.items() if ref != BASELINE}
    if fewer:
        settings += ("\n\nA point of fewer seeds is compared with the baseline judged on the same first seeds ("
                     + "; ".join(f"{point}: {ref}" for point, ref in fewer.items())
                     + "), so that a verdict is not counted as changed because fewer seeds cannot decide it.")
    pending = "".join(f"\n- {label}: {done}" for label, done in result.pending.items())
    pending = (f"\n\nPoints not judged yet (their runs are not all done; rerun the same command to go on):{pending}"
               if pending else "")
    # the cases folder as the sweep file names it (relative to it): a committed sweep.md names no machine's path
    cases = Path(os.path.relpath(result.sweep.cases_dir, result.sweep.source.resolve().parent)).as_posix()
    return (f"# Fill-settings sweep: {result.sweep.source.name}\n\nCases {cases} (from the sweep file), "
            f"{result.sweep.seeds} seed(s) per point; one setting varied at a time around the baseline "
            f"(each case as its file says):\n{settings}\n\n" + "\n".join(lines)
            + "\n\nVerdicts that change with a fill setting: " + (", ".join(changed) or "none") + pending + "\n"
            + ("\n" + sweep_shifts.markdown(result.shifts, full=list(fewer)) if result.shifts else ""))


def _available(case: Case, k: int, runs_dir: Path, options: PaperOptions, engine: str) -> bool:
    """Is seed k of the case done already: a reusable run folder, or an entry in the ledger
    (the same two questions, in the same order, as reproduce.run_seed asks)?"""
    from contactnet.paper.reproduce import ledger_entry, reuse_of, seeded
    if reuse_of(runs_dir / case.name / f"seed{k}", seeded(case, k), options, engine).reusable:
        return True
    return ledger_entry(case, k, options, engine)[0] is not None


def _within_budget(cases: list[Case], seeds: int, runs_dir: Path, options: PaperOptions, engine: str,
                   budget: int | None) -> tuple[list[tuple[Case, int]], int | None]:
    """(case, seeds to take) for one point and the budget left: with a budget of new runs, each
    case takes its seeds 0, 1, ... as long as the new runs among them fit (done ones are free)."""
    if budget is None:
        return [(c, seeds) for c in cases], None
    groups = []
    for case in cases:
        take = 0
        while take < seeds:
            cost = 0 if _available(case, take, runs_dir, options, engine) else 1
            if cost > budget:
                break
            budget -= cost
            take += 1
        groups.append((case, take))
    return groups, budget


def run_sweep(sweep: Sweep, out_dir: Path, options: PaperOptions, *, run_case: Callable[..., Any] | None = None,
              analyze_run: Callable[..., Any] | None = None) -> SweepResult:
    """Run every point (reusing finished runs), judge each point's claims, write sweep.json and
    sweep.md in out_dir. `options` gives the engine, np, jobs and reuse flags of the runs."""
    from contactnet.paper.reproduce import _default_backends, load_cases, require_engine, resolve_engine, run_all_seeds
    engine = resolve_engine(options)
    if run_case is None:
        require_engine(engine)
    if run_case is None or analyze_run is None:
        default_run, default_analyze = _default_backends()
        run_case, analyze_run = run_case or default_run, analyze_run or default_analyze
    out = Path(out_dir)
    ledger_dir = options.ledger_dir or sweep.ledger
    options = replace(options, ledger_dir=ledger_dir, ledger_read=ledger_dir is not None)
    cases = load_cases(sweep.cases_dir, sweep.only)
    kinds = {c.name: claims_mod.CaseKind.of(c) for c in cases}
    baseline: dict[str, CaseResult] = {}
    tables: dict[str, claims_mod.ClaimsTable] = {}
    failed: list[str] = []
    pending: dict[str, str] = {}
    references: dict[str, str] = {}
    shifts: dict[str, list[sweep_shifts.Shift]] = {}
    budget = options.max_new_runs
    seeds_of = point_seeds(sweep)
    for label, point_cases in sweep_points(sweep, cases):
        runs_dir = out / "points" / label.replace(" ", "_") / "runs"
        seeds = seeds_of.get(label, sweep.seeds)
        groups, budget = _within_budget(point_cases, seeds, runs_dir, options, engine, budget)
        done = sum(n for _, n in groups)
        if done < seeds * len(point_cases):
            pending[label] = f"{done} of {seeds * len(point_cases)} runs"
        results = run_all_seeds([g for g in groups if g[1] > 0], runs_dir, options, run_case, analyze_run, engine)
        failed += [f"{label}: {r.name} seed{s.seed_index}: {s.error}" for r in results for s in r.runs if s.error]
        if label in pending:
            continue    # judged once every seed of every case is in: a table from fewer seeds would mislead
        if label == BASELINE:
            baseline = {r.name: r for r in results}
        elif BASELINE in pending:
            # this point is complete (else it is pending above), but it is judged against the baseline
            pending[label] = f"all {seeds * len(point_cases)} runs in, waiting for the baseline"
            continue
        reference = baseline_label(seeds, sweep.seeds)
        if label != BASELINE:
            references[label] = reference
        # cases a point does not rerun come from the baseline, on as many seeds as the point has
        on_seeds = {name: replace(r, runs=r.runs[:seeds]) for name, r in baseline.items()}
        if reference not in tables and label != BASELINE:
            # the baseline on the point's own (first) seeds, for a point of fewer seeds
            tables[reference] = claims_mod.claims_table({n: r.measures() for n, r in on_seeds.items()}, kinds)
        if label != BASELINE:
            shifts[label] = sweep_shifts.measure_shifts({r.name: r.measures() for r in results},
                                                        {n: r.measures() for n, r in baseline.items()},
                                                        cell_deg=options.bins_deg)
        merged = {**on_seeds, **{r.name: r for r in results}}
        per_case = {name: r.measures() for name, r in merged.items()}
        tables[label] = claims_mod.claims_table(per_case, kinds)
    result = SweepResult(sweep, tables, verdict_rows(tables, references) if BASELINE in tables else [], failed,
                         pending, references, shifts)
    record = {"sweep": sweep.source.name, "cases": sweep.cases_dir.name, "seeds": sweep.seeds, "rows": result.rows,
              "failed": failed, "pending": pending, "tables": {k: t.to_json() for k, t in tables.items()},
              "shifts": {k: [s.to_json() for s in v] for k, v in shifts.items()}}
    for folder in dict.fromkeys([out, *([sweep.report] if sweep.report else [])]):
        folder.mkdir(parents=True, exist_ok=True)
        # the ledger as seen from the folder: a committed report names no machine's paths
        ledger = os.path.relpath(ledger_dir, folder.resolve()) if ledger_dir else None
        write_json_atomic(folder / "sweep.json", {**record, "ledger": ledger})
        write_text_atomic(folder / "sweep.md", markdown(result))
    return result

