"""Reproduce the paper: run its six cases with several seeds, analyse them, judge its claims.

Layout of the output folder:
    runs/<case>/seed<k>/            one run folder per case and seed (never committed)
    runs/<case>/seed<k>/analysis/   the analysis of that run (maps.npz, summary.json, figures)
    figures/<case>.png              the four-panel figure (paper Figs 4-8) of the first seed
    figures/comparison.png          six P maps on one colour scale and their θ profiles
    claims.json                     the claims table, machine-readable
    report.html                     parameters, figures, statistics and the claims table

A run is reused only when the fingerprint its run.json records (case hash, engine, np; see
analysis.provenance.reuse_verdict) matches the seed's case, and it ended in a run outcome
(settled; a time limit or a run error is kept as that run's failure). Otherwise it is redone
with one line saying why (`particles.friction 0.3 → 0.9`), or the reproduction is refused
with `no_rerun`. A set-up failure (SetupError: no LIGGGHTS, a full disk) is never kept, so the
next invocation retries it. Its analysis is reused when its maps.npz and summary.json exist.
Seed k of a case is case.seed + 1000 k, so seed 0 is the case's own run.

The output folder defaults to runs/paper (not committed). A folder holding a report made from
other cases or fingerprints is written over only with `force`.
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from contactnet.paper import claims as claims_mod
from contactnet.paper.ledger import Ledger
from contactnet.analysis import provenance
from contactnet.case import Case, load_case
from contactnet.case.fingerprint import case_hash
from contactnet.errors import ContactnetError, RunError, SetupError
from contactnet.analysis.projection import ContactMap
from contactnet.case.shipped import HOW_TO_SEE
from contactnet.engines import select_engine
from contactnet.engines.executors import Calls, Executor, LocalExecutor
from contactnet.engines.pool import RESUME
from contactnet.engines.progress_board import ProgressBoard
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
                              f"give --cases a folder of case files or a shipped set (paper, smoke); {HOW_TO_SEE}")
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
# where the running seeds write their progress (inside -o; each file goes when its run ends)
PROGRESS_DIR = ".progress"


def seeded(case: Case, k: int) -> Case:
    """Seed k of a case: case.seed + 1000 k (seed 0 is the case's own)."""
    return replace(case, seed=case.seed + SEED_STRIDE * k)


def with_standard_modulus(case: Case) -> Case:
    """The same case with Hertz's effective modulus ('standard') instead of the printed one."""
    return replace(case, name=case.name + MODULUS_VARIANT_SUFFIX,
                   contact=replace(case.contact, effective_modulus="standard"))


# --------------------------------------------------------------------------- one seed

# where an executor other than the local pool keeps what it submitted (Slurm job ids, logs)
EXECUTOR_DIR = "slurm"
# A reproduction keeps every run outcome; only a settled one is measured.
KEPT_OUTCOMES = provenance.RUN_OUTCOMES


def reuse_of(run_dir: Path, case: Case, options: PaperOptions, engine: str) -> provenance.ReuseVerdict:
    """May the run folder stand for this seed's case? (one place: the lead may swap the
    verdict for the engines' fingerprint API)."""
    if options.rerun:
        return provenance.ReuseVerdict(False, ["--rerun"])
    return provenance.reuse_verdict(run_dir, case, engine, options.np, KEPT_OUTCOMES)


def _log(options: PaperOptions, text: str, always: bool = False) -> None:
    """A progress line on stderr; `always` lines (failures, redone runs) show under --quiet too."""
    if options.progress or always:
        # one write per line: the workers of a pool share stderr, print's separate newline
        # would let their lines run into each other
        sys.stderr.write(f"[paper] {text}\n")
        sys.stderr.flush()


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


def _cell_size(analysis_dir: Path) -> float | None:
    """The cell size in degrees of an analysis' maps (None when unreadable): a reused analysis
    must have been made at the --bins asked for."""
    from contactnet.analysis.export import MAPS_FILE
    try:
        with np.load(Path(analysis_dir) / MAPS_FILE) as data:
            return 180.0 / data["counts"].shape[0]
    except (OSError, KeyError, ValueError, IndexError):
        return None


def _load_summary(analysis_dir: Path) -> dict[str, Any]:
    from contactnet.analysis.export import SUMMARY_FILE
    try:
        return json.loads((Path(analysis_dir) / SUMMARY_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return {}


def add_particle_measures(measures: claims_mod.RunMeasures, analysis_dir: Path, summary: dict[str, Any]) -> None:
    """The measures a map cannot give, added to a run's: the ring test with the particle-resampling
    null (from contacts.csv.gz: which particles share a contact) and the fraction of crystal-like
    particles by bond order (from summary.json's network measures). Missing inputs add nothing:
    the claims table then says the measure awaits a reproduction."""
    from contactnet.analysis.export import CONTACTS_FILE
    from contactnet.paper.ring_null import load_contacts, robust_ring_test
    contacts = Path(analysis_dir) / CONTACTS_FILE
    if contacts.is_file():
        ring = robust_ring_test(*load_contacts(contacts))
        measures.values.update({"ring_robust_dominant": float(ring.dominant), "ring_robust_p": ring.p_value,
                                "ring_robust_z": ring.z})
        measures.sigmas.update({"ring_robust_dominant": 0.0, "ring_robust_p": 0.0, "ring_robust_z": 0.0})
    order = (summary.get("network_measures") or {}).get("bond_order") or {}
    fractions = order.get("fractions")
    if fractions:
        crystal = float(fractions.get("fcc", 0.0)) + float(fractions.get("hcp", 0.0))
        n = max(int(summary.get("n_particles") or 0), 1)
        measures.values["crystal_fraction"] = crystal
        # binomial σ over particles: a floor only (neighbouring particles are correlated); with
        # several seeds their spread decides (verdicts.summarise takes the larger)
        measures.sigmas["crystal_fraction"] = math.sqrt(crystal * (1.0 - crystal) / n)


def _run(seeded_case: Case, run_dir: Path, options: PaperOptions, engine: str,
         run_case: Callable[..., Any], progress: Path | bool = False) -> None:
    """Run one seed and stamp its fingerprint with the outcome; a run error is stamped too
    (an outcome of the case), a set-up failure is not (it is retried next time). progress: the
    file the run writes its progress to (the ProgressBoard of run_all_seeds draws it)."""
    try:
        run_case(seeded_case, run_dir, engine=engine, np=options.np, force=True, progress=progress)
    except SetupError:
        raise
    except RunError:
        if is_run_folder(run_dir):
            provenance.stamp_fingerprint(run_dir, seeded_case, engine, options.np, "run_error")
        raise
    record = read_record(run_dir)
    outcome = record.status if record.status in ("settled", "time_limit") else "run_error"
    provenance.stamp_fingerprint(run_dir, seeded_case, engine, options.np, outcome)


def ledger_entry(case: Case, k: int, options: PaperOptions, engine: str) -> tuple[SeedRun | None, str]:
    """Seed k of the case as the ledger holds it, where the options read a ledger (the sweep),
    or None and why not ("": no entry, or no ledger to read)."""
    if options.ledger_dir is None or not options.ledger_read or options.rerun:
        return None, ""
    return Ledger(options.ledger_dir).find(seeded(case, k), engine, options.np, case.name, k)


def run_seed(case: Case, k: int, case_dir: Path, options: PaperOptions,
             run_case: Callable[..., Any], analyze_run: Callable[..., Any], engine: str = "",
             progress: Path | bool = False) -> SeedRun:
    """Run (or reuse) and analyse seed k of a case; a failure is recorded, not raised."""
    from contactnet.analysis.export import MAPS_FILE, SUMMARY_FILE
    engine = engine or options.engine
    seeded_case = seeded(case, k)
    run_dir = case_dir / f"seed{k}"
    analysis_dir = run_dir / ANALYSIS_DIR
    verdict = reuse_of(run_dir, seeded_case, options, engine)
    reused = verdict.reusable
    redone = "" if reused or verdict.reasons == ["no run yet"] else verdict.why
    ledger = Ledger(options.ledger_dir) if options.ledger_dir is not None else None
    if not reused:
        kept, why_not = ledger_entry(case, k, options, engine)
        if kept is not None:
            _log(options, f"{case.name} seed{k}: from the ledger ({ledger.path_of(seeded_case, engine, options.np).name})")
            return kept
        if why_not:
            _log(options, f"{case.name} seed{k}: {why_not}", always=True)
    try:
        if not reused:
            why = f" (earlier run not reused: {redone})" if redone else ""
            _log(options, f"{case.name} seed{k} (seed {seeded_case.seed}): running{why}", always=bool(redone))
            _run(seeded_case, run_dir, options, engine, run_case, progress)
        record = read_record(run_dir)
        if record.status != SETTLED or verdict.outcome == "run_error":
            kept = " (kept from an earlier invocation; --rerun retries it)" if reused else ""
            raise RunError(f"run ended '{record.status}', not settled: {record.message}{kept}", str(run_dir),
                           "raise numerics.max_time of the case, or look at log.liggghts")
        fresh = (analysis_dir / MAPS_FILE).is_file() and (analysis_dir / SUMMARY_FILE).is_file() \
            and _cell_size(analysis_dir) == options.bins_deg
        if not (reused and fresh):
            _log(options, f"{case.name} seed{k}: analysing")
            analyze_run(run_dir, analysis_dir, bins_deg=options.bins_deg)
        cmap = load_map(analysis_dir)
        measures = claims_mod.measure_map(cmap, seed=seeded_case.seed)
        summary = _load_summary(analysis_dir)
        add_particle_measures(measures, analysis_dir, summary)
        done = SeedRun(case.name, k, seeded_case.seed, run_dir, analysis_dir, record.status,
                       record.wall_time, reused, summary, measures,
                       _figure_of(analysis_dir), processes=record.processes,
                       provenance=provenance.of_run(run_dir, record), redone_because=redone)
        if ledger is not None:
            ledger.record(done, seeded_case, engine, options.np)
        return done
    except Exception as exc:    # noqa: BLE001 - one failed seed must not lose an hour of others
        # A ContactnetError is the user's to fix; anything else is a bug, recorded with its type
        # so the report and the exit status show it rather than hiding it.
        what = exc.what if isinstance(exc, ContactnetError) else f"internal error {type(exc).__name__}: {exc}"
        setup = isinstance(exc, SetupError)
        if setup:
            what = f"set-up failure (retried next time): {what}"
        _log(options, f"{case.name} seed{k}: FAILED: {what}", always=True)
        try:
            status = read_record(run_dir).status if is_run_folder(run_dir) else "failed"
        except ContactnetError:
            status = "failed"
        return SeedRun(case.name, k, seeded_case.seed, run_dir, analysis_dir, status, None, reused,
                       {}, None, None, error=what, setup_failure=setup, redone_because=redone)


def run_all_seeds(groups: list[tuple[Case, int]], runs_dir: Path, options: PaperOptions,
                  run_case: Callable[..., Any], analyze_run: Callable[..., Any],
                  engine: str = "", executor: Executor | None = None) -> list[CaseResult]:
    """Every seed of every (case, number of seeds), one after another or `options.jobs` at once,
    or through `executor` (a Slurm job array).

    Runs are independent, so N serial runs side by side keep N cores busy with no MPI traffic
    and none of the idle rank that LIGGGHTS' split of the tall box in z leaves while the bed is
    low. The pool runs whole seeds (run and analysis) in separate processes, because
    matplotlib, which draws each analysis' figures, is not thread-safe. Another executor gets
    only the seeds whose runs cannot be reused; the others are read here, in this process.
    """
    executor = executor or LocalExecutor()
    engine = engine or options.engine
    tasks = [(case, k) for case, seeds in groups for k in range(seeds)]
    serial = options.jobs <= 1 or len(tasks) <= 1
    # a centric fill drops one sphere at a time and takes ~10x longer than the others:
    # started first in a pool, it does not leave one core working alone at the end
    order = tasks if serial else sorted(tasks, key=lambda t: t[0].filling.method != "centric")
    remote = [t for t in order if executor.name == "local"
              or not reuse_of(runs_dir / t[0].name / f"seed{t[1]}", seeded(*t), options, engine).reusable]
    here = [t for t in order if t not in remote]
    done: dict[tuple[str, int], SeedRun] = {}
    # every running seed's bar and the overall one, drawn in this process from the runs' progress
    # files (in the run folders, which a cluster's nodes share with this one)
    with ProgressBoard(runs_dir.parent / PROGRESS_DIR, len(order), "paper runs", enabled=options.progress) as board:
        # Ctrl-C, SIGTERM or SIGHUP stop every seed at once; the finished ones are reused next time
        for part, runner, in_process in ((here, LocalExecutor(), True), (remote, executor, serial)):
            if not part:
                continue
            labels = [f"{case.name} seed{k}" for case, k in part]
            calls = Calls(run_seed, [(case, k, runs_dir / case.name, options, run_case, analyze_run, engine,
                                      board.status_path(label.replace(" ", "_")) if options.progress else False)
                                     for (case, k), label in zip(part, labels)],
                          labels,
                          [f"{case.name} seed{k} {case_hash(seeded(case, k))} {engine} np{options.np}"
                           for case, k in part],
                          what="paper reproduction", where=str(runs_dir), fix=RESUME,
                          state_dir=runs_dir.parent / EXECUTOR_DIR)
            runs = runner.run(calls, jobs=options.jobs, in_process=in_process, on_result=board.finished)
            done.update({(case.name, k): run for (case, k), run in zip(part, runs)})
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


def resolve_engine(options: PaperOptions) -> str:
    """The engine of every run of the reproduction; a mini DEM stand-in for a missing LIGGGHTS
    is said loudly (the report's header says it too)."""
    engine = select_engine(options.engine)
    if engine == "minidem":
        why = "LIGGGHTS is not installed, so " if options.engine == "auto" else ""
        print(f"[paper] WARNING: {why}this reproduction runs on the built-in mini DEM, not LIGGGHTS; "
              "the report says so in its header", file=sys.stderr, flush=True)
    return engine


def require_engine(engine: str) -> None:
    """Refuse before anything runs when the chosen engine cannot start (LIGGGHTS asked for and
    not installed): a set-up failure of the whole reproduction, not one per run."""
    if engine != "liggghts":
        return
    from contactnet.engines.liggghts import require_liggghts
    try:
        require_liggghts()
    except SetupError:
        raise
    except ContactnetError as exc:
        raise SetupError(exc.what, exc.where, exc.fix) from None


def report_cases(groups: list[tuple[Case, int]]) -> dict[str, str]:
    """name -> case hash of every case (and variant) a report is made from."""
    return {case.name: case_hash(case) for case, _ in groups}


def check_report_folder(out: Path, cases: dict[str, str], engine: str, force: bool) -> None:
    """Refuse to write over a report made from other cases or fingerprints unless `force`.

    The earlier report's claims.json names its cases and their hashes ("report_cases") and its
    engine ("provenance"."engine"); a report without them (an older one, or a folder holding
    only report.html) counts as other.
    """
    claims_path, html = out / "claims.json", out / "report.html"
    if force or not (claims_path.exists() or html.exists()):
        return
    try:
        data = json.loads(claims_path.read_text(encoding="utf-8"))
        earlier, earlier_engine = data.get("report_cases"), (data.get("provenance") or {}).get("engine")
    except (OSError, json.JSONDecodeError, AttributeError):
        earlier, earlier_engine = None, None
    if earlier == cases and earlier_engine == engine:
        return
    if not isinstance(earlier, dict):
        what = f"{out} holds a report whose cases and fingerprints are not recorded"
    else:
        changed = sorted(n for n in set(earlier) | set(cases) if earlier.get(n) != cases.get(n))
        if earlier_engine != engine:
            changed.append(f"engine {earlier_engine} → {engine}")
        what = f"{out} holds a report made from other cases or fingerprints ({', '.join(changed)})"
    raise ContactnetError(what, str(claims_path if claims_path.exists() else html),
                          "give another -o folder, or pass --force to replace that report")


def refuse_stale_runs(groups: list[tuple[Case, int]], runs_dir: Path, options: PaperOptions, engine: str) -> None:
    """With no_rerun, refuse before running anything when an existing run would be redone."""
    stale = []
    for case, seeds in groups:
        for k in range(seeds):
            verdict = reuse_of(runs_dir / case.name / f"seed{k}", seeded(case, k), options, engine)
            if not verdict.reusable and verdict.reasons != ["no run yet"]:
                stale.append(f"{case.name} seed{k}: {verdict.why}")
    if stale:
        raise ContactnetError("--no-rerun: these runs do not match their cases and would be redone:\n  "
                              + "\n  ".join(stale), str(runs_dir),
                              "drop --no-rerun to redo them, or restore the cases they were run with")


def reproduce(options: PaperOptions, *, run_case: Callable[..., Any] | None = None,
              analyze_run: Callable[..., Any] | None = None, executor: Executor | None = None) -> PaperResult:
    """Run, analyse and judge every case; write figures, claims.json and report.html.

    `run_case` and `analyze_run` default to contactnet.engines.run_case and
    contactnet.analysis.pipeline.analyze_run (they are parameters so that a test can substitute them).
    The runs go to `executor` (default: the local pool of options.jobs workers).
    """
    from contactnet.paper import report
    uses_engine = run_case is None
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
    made_from = report_cases(groups)
    engine = resolve_engine(options)
    if uses_engine:
        require_engine(engine)
    check_report_folder(out, made_from, engine, options.force)
    if options.no_rerun:
        refuse_stale_runs(groups, runs_dir, options, engine)
    results = run_all_seeds(groups, runs_dir, options, run_case, analyze_run, engine, executor)
    variant = results.pop() if with_variant else None

    per_case = {r.name: r.measures() for r in results}
    for r in results:
        for s in r.runs:
            if s.error:
                not_run.append(f"{r.name} seed{s.seed_index}: {s.error}")
    modulus = (base.name, variant.measures()) if variant is not None and base is not None else None
    table = claims_mod.claims_table(per_case, {r.name: r.kind for r in results}, modulus)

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
    footer = provenance_line(engine, made_from)
    comparison = report.comparison_figure(maps, figures_dir / "comparison.png", footer) if maps else None

    result = PaperResult(options, results, variant, table, time.perf_counter() - start,
                         machine_info(), comparison, not_run, engine)
    write_json_atomic(out / "claims.json", claims_json(result))
    report.write_report(result, out / "report.html")
    _log(options, f"done in {result.wall_time:.0f} s: {out / 'report.html'}")
    return result


def provenance_line(engine: str, cases: dict[str, str]) -> str:
    """The footer of the reproduction's own figures: engine, contactnet version, case hashes."""
    from contactnet import __version__
    hashes = ", ".join(f"{name} {digest}" for name, digest in cases.items())
    return f"contactnet {__version__}: engine {engine}; cases (hash) {hashes}"


def claims_json(result: PaperResult) -> dict[str, Any]:
    """claims.json: the claims table plus the runs, seeds, scales, machine and wall time.

    "cases" is the list of case names (the table's columns); "runs" holds per case its scale,
    particles, kind, hash and, per seed, status, wall time, provenance and the measured values;
    "report_cases" (name -> case hash) is what a later invocation compares before writing over
    this report; "provenance" names the engine and the contactnet version.
    """
    from contactnet import __version__
    from contactnet.paper import report
    from contactnet.paper.sentences import sentences_json

    o = result.options
    groups = list(result.cases) + ([result.variant] if result.variant else [])
    engines = sorted({s.provenance.engine_text for g in groups for s in g.runs if s.provenance})
    return {"command": {"cases_dir": str(o.cases_dir), "seeds": o.seeds, "np": o.np, "jobs": o.jobs,
                        "engine": o.engine,
                        "rerun": o.rerun, "no_rerun": o.no_rerun, "force": o.force,
                        "only": list(o.only), "modulus_case": o.modulus_case,
                        "modulus_seeds": o.modulus_seeds},
            "provenance": {"engine": result.engine, "engines_of_runs": engines,
                           "contactnet_version": __version__},
            "report_cases": {g.name: case_hash(g.case) for g in groups},
            "wall_time_s": result.wall_time, "run_wall_time_s": report.run_wall_time(result),
            "machine": result.machine,
            "runs": [r.to_json() for r in result.cases],
            "modulus_variant": result.variant.to_json() if result.variant else None,
            "not_run": result.not_run, "failed": result.failed, "notes": list(o.notes),
            "paper_sentences": sentences_json(), **result.table.to_dict()}
