"""Reproduce the paper: run its six cases with several seeds, analyse them, judge its claims.

Layout of the output folder:
    runs/<case>/seed<k>/            one run folder per case and seed (never committed)
    runs/<case>/seed<k>/analysis/   the analysis of that run (maps.npz, summary.json, figures)
    figures/<case>.png              the four-panel figure (paper Figs 4-8) of the first seed
    figures/comparison.png          six P maps on one colour scale and their θ profiles
    claims.json                     the claims table, machine-readable
    report.html                     parameters, figures, statistics and the claims table

A run whose run.json says "settled" is reused unless `rerun`; its analysis is reused when its
maps.npz and summary.json exist. Seed k of a case is case.seed + 1000 k, so seed 0 is the
case's own run.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from contactnet.paper import claims as claims_mod
from contactnet.case import Case, load_case
from contactnet.errors import ContactnetError
from contactnet.analysis.projection import ContactMap
from contactnet.engines.run_folder import is_run_folder, read_record, write_json_atomic

from contactnet.paper.results import (ANALYSIS_DIR, CASE_ORDER, MODULUS_VARIANT_SUFFIX,
                                      SETTLED, CaseResult, PaperOptions, PaperResult, SeedRun)


# --------------------------------------------------------------------------- machine

def machine_info() -> dict[str, Any]:
    """nproc, CPU model, memory and platform of this machine (for the report's timings)."""
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem_gb = round(int(line.split()[1]) / 1024 ** 2, 1)
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu_model": model or platform.processor(), "memory_gb": mem_gb,
            "platform": platform.platform(), "python": sys.version.split()[0]}


# --------------------------------------------------------------------------- cases

def load_cases(cases_dir: Path, only: tuple[str, ...] = ()) -> list[Case]:
    """The case files of a folder, in the paper's order (cuboid first), optionally a subset."""
    cases_dir = Path(cases_dir)
    files = sorted(cases_dir.glob("*.toml"))
    if not files:
        raise ContactnetError(f"no case files (*.toml) in {cases_dir}", str(cases_dir),
                              "give --cases a folder such as cases/paper or cases/smoke")
    cases = [load_case(f) for f in files]
    if only:
        unknown = set(only) - {c.name for c in cases}
        if unknown:
            raise ContactnetError(f"unknown case(s) {', '.join(sorted(unknown))}", str(cases_dir),
                                  f"choose from {', '.join(c.name for c in cases)}")
        cases = [c for c in cases if c.name in only]
    rank = {name: i for i, name in enumerate(CASE_ORDER)}
    return sorted(cases, key=lambda c: (rank.get(c.name, len(rank)), c.name))


# Seed k is case.seed + k·SEED_STRIDE, not case.seed + k: the deck maps a seed to the next three
# primes at or above it (LIGGGHTS wants prime seeds), so neighbouring integers share primes and
# give identical runs. Prime gaps near 1e7 are below 300, so 1000 apart never share one.
SEED_STRIDE = 1000


def seeded(case: Case, k: int) -> Case:
    """Seed k of a case: case.seed + 1000 k (seed 0 is the case's own)."""
    return replace(case, seed=case.seed + SEED_STRIDE * k)


def with_standard_modulus(case: Case) -> Case:
    """The same case with Hertz's effective modulus ('standard') instead of the printed one."""
    return replace(case, name=case.name + MODULUS_VARIANT_SUFFIX,
                   contact=replace(case.contact, effective_modulus="standard"))


# --------------------------------------------------------------------------- one seed

def _settled(run_dir: Path, case: Case) -> bool:
    """A run folder that can be reused: settled, and run with this very case and seed."""
    if not is_run_folder(run_dir):
        return False
    try:
        record = read_record(run_dir)
    except ContactnetError:
        return False
    return record.status == SETTLED and record.seed == case.seed and record.case_name == case.name


def _log(options: PaperOptions, text: str) -> None:
    if options.progress:
        print(f"[paper] {text}", file=sys.stderr, flush=True)


def _figure_of(analysis_dir: Path) -> Path | None:
    """The analysis's four-panel figure (network*.png), or its first PNG."""
    for pattern in ("network*.png", "*.png"):
        found = sorted(analysis_dir.glob(pattern))
        if found:
            return found[0]
    return None


def load_map(analysis_dir: Path) -> ContactMap:
    """The ContactMap of an analysis folder, from its maps.npz (export's file contract)."""
    from contactnet.analysis.export import MAPS_FILE
    path = Path(analysis_dir) / MAPS_FILE
    try:
        with np.load(path) as data:
            return claims_mod.map_from_arrays(data["counts"], data["force_map"])
    except (OSError, KeyError, ValueError) as exc:
        raise ContactnetError(f"cannot read the maps of an analysis: {exc}", str(path),
                              "rerun the case with --rerun") from None


def _load_summary(analysis_dir: Path) -> dict[str, Any]:
    from contactnet.analysis.export import SUMMARY_FILE
    try:
        return json.loads((Path(analysis_dir) / SUMMARY_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return {}


def run_seed(case: Case, k: int, case_dir: Path, options: PaperOptions,
             run_case: Callable[..., Any], analyze_run: Callable[..., Any]) -> SeedRun:
    """Run (or reuse) and analyse seed k of a case; a failure is recorded, not raised."""
    from contactnet.analysis.export import MAPS_FILE, SUMMARY_FILE
    seeded_case = seeded(case, k)
    run_dir = case_dir / f"seed{k}"
    analysis_dir = run_dir / ANALYSIS_DIR
    reused = _settled(run_dir, seeded_case) and not options.rerun
    try:
        if not reused:
            _log(options, f"{case.name} seed{k} (seed {seeded_case.seed}): running")
            # parallel runs would draw their progress bars over each other: log lines only
            run_case(seeded_case, run_dir, engine=options.engine, np=options.np, force=True,
                     progress=options.progress and options.jobs <= 1)
        record = read_record(run_dir)
        if record.status != SETTLED:
            raise ContactnetError(f"run ended '{record.status}', not settled: {record.message}", str(run_dir),
                                  "raise numerics.max_time of the case, or look at log.liggghts")
        fresh = (analysis_dir / MAPS_FILE).is_file() and (analysis_dir / SUMMARY_FILE).is_file()
        if not (reused and fresh):
            _log(options, f"{case.name} seed{k}: analysing")
            analyze_run(run_dir, analysis_dir)
        cmap = load_map(analysis_dir)
        measures = claims_mod.measure_map(cmap, seed=seeded_case.seed)
        return SeedRun(case.name, k, seeded_case.seed, run_dir, analysis_dir, record.status,
                       record.wall_time, reused, _load_summary(analysis_dir), measures,
                       _figure_of(analysis_dir), processes=record.processes)
    except Exception as exc:    # noqa: BLE001 - one failed seed must not lose an hour of others
        # A ContactnetError is the user's to fix; anything else is a bug, recorded with its type
        # so the report and the exit status (1) show it rather than hiding it.
        what = exc.what if isinstance(exc, ContactnetError) else f"internal error {type(exc).__name__}: {exc}"
        _log(options, f"{case.name} seed{k}: FAILED: {what}")
        try:
            status = read_record(run_dir).status if is_run_folder(run_dir) else "failed"
        except ContactnetError:
            status = "failed"
        return SeedRun(case.name, k, seeded_case.seed, run_dir, analysis_dir, status, None, reused,
                       {}, None, None, error=what)


def run_all_seeds(groups: list[tuple[Case, int]], runs_dir: Path, options: PaperOptions,
                  run_case: Callable[..., Any], analyze_run: Callable[..., Any]) -> list[CaseResult]:
    """Every seed of every (case, number of seeds), one after another or `options.jobs` at once.

    Runs are independent, so N serial runs side by side keep N cores busy with no MPI traffic
    and none of the idle rank that LIGGGHTS' split of the tall box in z leaves while the bed is
    low. The pool runs whole seeds (run and analysis) in separate processes, because
    matplotlib, which draws each analysis' figures, is not thread-safe.
    """
    tasks = [(case, k) for case, seeds in groups for k in range(seeds)]
    done: dict[tuple[str, int], SeedRun] = {}
    if options.jobs <= 1 or len(tasks) <= 1:
        for case, k in tasks:
            done[case.name, k] = run_seed(case, k, runs_dir / case.name, options, run_case, analyze_run)
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed
        # a centric fill drops one sphere at a time and takes ~10x longer than the others:
        # started first, it does not leave one core working alone at the end
        order = sorted(tasks, key=lambda t: t[0].filling.method != "centric")
        with ProcessPoolExecutor(max_workers=options.jobs) as pool:
            futures = {pool.submit(run_seed, case, k, runs_dir / case.name, options, run_case, analyze_run):
                       (case.name, k) for case, k in order}
            for future in as_completed(futures):
                done[futures[future]] = future.result()
    return [CaseResult(case, [done[case.name, k] for k in range(seeds)]) for case, seeds in groups]


# --------------------------------------------------------------------------- the whole

def _default_backends() -> tuple[Callable[..., Any], Callable[..., Any]]:
    """The runner and the analysis, imported late: they are separate modules of the package."""
    try:
        from contactnet.engines import run_case
        from contactnet.analysis.pipeline import analyze_run
    except ImportError as exc:
        raise ContactnetError(f"the runner or the analysis is not available: {exc}", "contactnet.engines",
                              "update the checkout: contactnet paper needs engines.run_case and "
                              "analysis.analyze_run") from None
    return run_case, analyze_run


def reproduce(options: PaperOptions, *, run_case: Callable[..., Any] | None = None,
              analyze_run: Callable[..., Any] | None = None) -> PaperResult:
    """Run, analyse and judge every case; write figures, claims.json and report.html.

    `run_case` and `analyze_run` default to contactnet.engines.run_case and
    contactnet.analysis.pipeline.analyze_run (they are parameters so that a test can substitute them).
    """
    from contactnet.paper import report
    if run_case is None or analyze_run is None:
        default_run, default_analyze = _default_backends()
        run_case = run_case or default_run
        analyze_run = analyze_run or default_analyze
    if options.seeds < 1:
        raise ContactnetError(f"--seeds {options.seeds} must be at least 1", "--seeds", "give --seeds 1 or more")
    start = time.perf_counter()
    out = Path(options.out_dir)
    runs_dir = out / "runs"
    cases = load_cases(options.cases_dir, options.only)
    left_out = [c.name for c in load_cases(options.cases_dir) if c.name not in {k.name for k in cases}]
    groups = [(c, options.seeds) for c in cases]
    not_run: list[str] = [f"{name}: left out by --only" for name in left_out]
    base = next((c for c in cases if c.name == options.modulus_case), None)
    with_variant = bool(options.modulus_case and base is not None and options.modulus_seeds > 0)
    if with_variant:
        groups.append((with_standard_modulus(base), options.modulus_seeds))
    elif options.modulus_case:
        not_run.append(f"modulus variant of {options.modulus_case}: that case is not in this reproduction")
    results = run_all_seeds(groups, runs_dir, options, run_case, analyze_run)
    variant = results.pop() if with_variant else None

    per_case = {r.name: r.measures() for r in results}
    for r in results:
        for s in r.runs:
            if s.error:
                not_run.append(f"{r.name} seed{s.seed_index}: {s.error}")
    modulus = (base.name, variant.measures()) if variant is not None and base is not None else None
    table = claims_mod.claims_table(per_case, modulus)

    figures_dir = out / "figures"
    figures_dir.mkdir(parents=True, exist_ok=True)
    for r in results:
        first = next((s for s in r.runs if s.figure is not None), None)
        target = figures_dir / f"{r.name}.png"
        if first is not None:
            report.shrink_png(first.figure, target)
        elif target.exists():
            target.unlink()     # a figure left by an earlier invocation would not be this run's
    maps = {r.name: [load_map(s.analysis_dir) for s in r.runs if s.measures is not None] for r in results}
    maps = {name: runs for name, runs in maps.items() if runs}
    comparison = report.comparison_figure(maps, figures_dir / "comparison.png") if maps else None

    result = PaperResult(options, results, variant, table, time.perf_counter() - start,
                         machine_info(), comparison, not_run)
    write_json_atomic(out / "claims.json", claims_json(result))
    report.write_report(result, out / "report.html")
    _log(options, f"done in {result.wall_time:.0f} s: {out / 'report.html'}")
    return result


def claims_json(result: PaperResult) -> dict[str, Any]:
    """claims.json: the claims table plus the runs, seeds, scales, machine and wall time.

    "cases" is the list of case names (the table's columns); "runs" holds per case its scale,
    particles and, per seed, status, wall time and the measured values.
    """
    from contactnet.paper import report
    def case_entry(r: CaseResult) -> dict[str, Any]:
        return {"name": r.name, "scale": r.scale, "particles": r.case.particles.count,
                "source": str(r.case.source) if r.case.source else None,
                "effective_modulus": r.case.contact.effective_modulus,
                "runs": [{"seed_index": s.seed_index, "seed": s.seed, "status": s.status,
                          "wall_time": s.wall_time, "processes": s.processes, "reused": s.reused,
                          "error": s.error,
                          "run_dir": str(s.run_dir),
                          "measures": s.measures.values if s.measures else None,
                          "bootstrap_sigma": s.measures.sigmas if s.measures else None,
                          "ring_p_value": s.measures.ring_p_value if s.measures else None,
                          "n_contacts": s.measures.n_contacts if s.measures else None}
                         for s in r.runs]}

    o = result.options
    return {"command": {"cases_dir": str(o.cases_dir), "seeds": o.seeds, "np": o.np, "jobs": o.jobs,
                        "engine": o.engine,
                        "rerun": o.rerun, "only": list(o.only), "modulus_case": o.modulus_case,
                        "modulus_seeds": o.modulus_seeds},
            "wall_time_s": result.wall_time, "run_wall_time_s": report.run_wall_time(result),
            "machine": result.machine,
            "runs": [case_entry(r) for r in result.cases],
            "modulus_variant": case_entry(result.variant) if result.variant else None,
            "not_run": result.not_run, "notes": list(o.notes), **result.table.to_dict()}
