"""The built-in mini DEM: an engine independent of LIGGGHTS that shares only the equations.

It reads the same Case, takes its numbers from contactnet.physics.parameters/physics, and writes the
same run folder as the LIGGGHTS engine (run.json, scene.json, a log, LIGGGHTS-format dumps),
so the analysis cannot tell the two apart. Entry point: `run(case, params, out_dir)`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet import __version__
from contactnet.case import Case
from contactnet.io.frames import AtomFrame
from contactnet.physics.parameters import CaseParameters, output_every_steps
from contactnet.physics.runaway import run_limits
from contactnet.physics.settle import SettleCriterion
from contactnet.engines.base import Engine, Outcome, RunContext
from contactnet.engines.interrupt import check_interrupt
from contactnet.engines.lifecycle import execute_run
from contactnet.engines.progress import RunProgress, estimated_steps
from contactnet.engines.run_folder import ATOM_COLUMNS, PAIR_KEYWORDS, PAIRS_PATTERN, RunRecord, write_json_atomic
from contactnet.engines.minidem.guard import RunawayGuard
from contactnet.engines.minidem.initial_state import OVERLAP_LIMIT_FRACTION, initial_state
from contactnet.engines.minidem.insertion import Inserter
from contactnet.engines.minidem.output import LOG_NAME, RunLog, write_frame
from contactnet.engines.minidem.scene import Scene, refuse_unsupported, scene_from_case
from contactnet.engines.minidem.simulation import Simulation
from contactnet.engines.minidem.state import State

__all__ = ["run", "MiniDemEngine", "simulate", "Scene", "Simulation", "State", "scene_from_case", "refuse_unsupported",
           "OVERLAP_LIMIT_FRACTION", "SCENE_JSON"]

SCENE_JSON = "scene.json"


def _ke_per_particle(state: State) -> float:
    """Mean translational kinetic energy per particle [J], as LIGGGHTS's ke/atoms."""
    if state.n == 0:
        return 0.0
    return float(np.mean(0.5 * state.mass * np.einsum("ij,ij->i", state.v, state.v)))


def settle_and_guard(case: Case, params: CaseParameters, initial: State | None) -> tuple[SettleCriterion, RunawayGuard]:
    """The settle criterion and the runaway guard of a run, from the filling or the initial set."""
    limits = (run_limits(case, params) if initial is None else
              run_limits(case, params, initial.x, initial.v, initial.radius, initial.omega))
    g = case.gravity if case.has("gravity") else 0.0
    return limits.settle, RunawayGuard(limits.runaway, limits.energy, g, str(case.source or case.name))


class MiniDemEngine(Engine):
    """The mini DEM as an Engine: refuse what it does not implement, write scene.json, run the
    time loop (simulate), and read the final state into the record."""

    name = "minidem"
    log_name = LOG_NAME

    def check(self, case: Case, params: CaseParameters, np: int) -> None:
        refuse_unsupported(case)

    def describe(self, run: RunContext) -> None:
        initial, record = run.initial, run.record
        record.engine_version = __version__
        record.command = (["contactnet.engines.minidem.run", str(run.case.source or run.case.name)]
                          + (["--initial", str(initial)] if initial is not None and not isinstance(initial, AtomFrame)
                             else []))
        record.pairs_pattern = PAIRS_PATTERN if "pairs" in run.case.output.dumps else None
        record.pair_keywords, record.atom_columns = list(PAIR_KEYWORDS), list(ATOM_COLUMNS)
        record.extra.update(scene=SCENE_JSON, initial=None if initial is None else str(initial)
                            if not isinstance(initial, AtomFrame) else "<AtomFrame>")

    def write_input(self, run: RunContext) -> None:
        case, params = run.case, run.params
        scene = scene_from_case(case, params)
        state = State.empty()
        inserter: Inserter | None = None
        if run.initial is not None:
            state = initial_state(run.initial, case, params.geometry)
        else:
            inserter = Inserter(case, params)
        run.record.particles_requested = state.n if inserter is None else case.particles.count
        write_json_atomic(run.folder / SCENE_JSON, scene.describe())
        run.work = SceneRun(scene, state, inserter)

    def execute(self, run: RunContext) -> None:
        work: SceneRun = run.work
        work.result = simulate(run.case, run.params, run.folder, work.scene, work.initial_state, work.inserter,
                               run.record.particles_requested or 0, run.progress)

    def read_results(self, run: RunContext) -> Outcome:
        result: SimulationResult = run.work.result
        s, case, inserter = result.sim.state, run.case, run.work.inserter
        record = run.record
        record.exit_code, record.engine_time, record.steps = 0, result.engine_time, s.step
        record.simulated_time, record.particles_inserted, record.particles_final = s.time, s.n, s.n
        record.max_speed, record.kinetic_energy = s.max_speed(), result.kinetic_energy
        record.extra.update(neighbor_builds=result.sim.neighbors.builds,
                            insertion_shortfall=0 if inserter is None else inserter.requested - inserter.inserted)
        if result.status == "settled":
            return Outcome("settled", f"settled after {s.time:.4g} s")
        return Outcome("time_limit", f"max_time {case.numerics.max_time} s reached before settling")


@dataclass
class SimulationResult:
    """The end of the time loop: how it ended, the simulation, its final KE per particle, its seconds."""

    status: str
    sim: Simulation
    kinetic_energy: float
    engine_time: float


@dataclass
class SceneRun:
    """A mini DEM run between its steps: the scene, the starting particles (or the inserter
    that will bring them) and, once the loop has ended, its result."""

    scene: Scene
    initial_state: State
    inserter: Inserter | None
    result: SimulationResult | None = None


def simulate(case: Case, params: CaseParameters, out: Path, scene: Scene, state: State,
             inserter: Inserter | None, requested: int, progress: bool = True) -> SimulationResult:
    """The mini DEM's time loop: insert, step, write frames every output.every seconds of
    simulated time (and always at the end), check the settling criterion, log and show progress."""
    # an initial set (no inserter) brings its own speeds and overlaps into the runaway bounds
    criterion, guard = settle_and_guard(case, params, state if inserter is None else None)
    insertion_end = 0.0 if inserter is None else params.insertion_steps * params.timestep
    with RunLog(out / LOG_NAME) as log:
        log.header([f"# contactnet mini DEM {__version__}: case {case.name}, seed {case.seed}",
                    f"# dt = {scene.dt:.6g} s, terms: {', '.join(scene.term_names())}, "
                    f"tangential: {'history' if scene.friction else 'off'}",
                    f"# max_steps = {params.max_steps}, check every {params.check_every_steps} steps"]
                   + [f"# {line}" for line in criterion.explain(insertion_end)]
                   + [f"# runaway: stopped above {guard.bounds.speed:.4g} m/s ({guard.bounds.reason()})"])
        return _time_loop(case, params, out, scene, state, inserter, requested, progress, log, criterion, guard)


def _time_loop(case: Case, params: CaseParameters, out: Path, scene: Scene, state: State,
               inserter: Inserter | None, requested: int, progress: bool, log: RunLog,
               criterion: SettleCriterion, guard: RunawayGuard) -> SimulationResult:
    dumps = case.output.dumps
    box = np.array(params.geometry.box, dtype=float)
    monitor = criterion.monitor()
    sim = Simulation(scene, state, guard)
    every = output_every_steps(case, params)
    check = params.check_every_steps
    started = time.perf_counter()
    set_up_seconds = 0.0
    status, ke = "time_limit", 0.0
    last_written = -1
    bar = RunProgress(estimated_steps(case, params), requested, f"minidem {case.name}",
                      enabled=progress)
    try:
        if inserter is not None:
            first = inserter.due(0, sim.state)
            if first is not None:
                sim.state.append(first)
        set_up_began = time.perf_counter()
        sim.set_up()
        check_interrupt()          # a signal during the first (compiling) step may have been swallowed
        if every is not None:      # like LIGGGHTS, whose dump writes the set-up state at step 0
            write_frame(out, sim.state, sim.pair_term.last, box, dumps)
            last_written = 0
        set_up_seconds = time.perf_counter() - set_up_began
        while sim.state.step < params.max_steps:
            step = sim.state.step
            if inserter is not None and inserter.is_due(step) and step:
                # step 0's insertion event was placed before the set-up above
                sim.step(inserter.due(step, sim.state))
            else:
                # compiled stretches up to the next step at which anything happens
                sim.advance(_next_event(step, params.max_steps, (every, check, inserter_interval(inserter))) - step)
            s = sim.state
            if every is not None and s.step % every == 0:
                write_frame(out, s, sim.pair_term.last, box, dumps)
                last_written = s.step
            if s.step % check == 0:
                check_interrupt()
                all_in = inserter is None or inserter.done
                ke = _ke_per_particle(s)
                guard.check_energy(s)
                # an in-volume fill that placed fewer than asked for is all in (LIGGGHTS's runner refuses it)
                settled = monitor.observe(criterion.particles if all_in else s.n, s.max_speed(), ke)
                contacts = 0 if sim.pair_term.last is None else int(sim.pair_term.last.i.size)
                log.row(s, contacts, ke, sim.neighbors.builds)
                bar.update(s.step, s.n)
                if settled:
                    status = "settled"
                    break
    finally:
        bar.close()
    # counted like LIGGGHTS's Loop time: the insertion and the steps are in it, the set-up (the first
    # forces, where numba compiles, and the step-0 frame) and the final frame (LIGGGHTS writes it
    # in a `run 0` of its own) are not
    engine_time = time.perf_counter() - started - set_up_seconds
    s = sim.state
    if s.step != last_written:
        write_frame(out, s, sim.pair_term.last, box, dumps)
    ke = _ke_per_particle(s)
    log.line(f"# {status} at step {s.step} (t = {s.time:.6g} s), {s.n} particles, "
             f"{engine_time:.3f} s, {s.n * s.step / max(engine_time, 1e-9):.4g} atom-steps/s")
    return SimulationResult(status, sim, ke, engine_time)


def inserter_interval(inserter: Inserter | None) -> int | None:
    """Steps between insertion events while the inserter still has particles to bring."""
    return None if inserter is None or inserter.done else inserter.interval


def _next_event(step: int, last: int, periods: tuple[int | None, ...]) -> int:
    """The first step after `step` that is a multiple of one of the periods (None: no such
    event), or `last` if that comes first."""
    return min([last] + [(step // p + 1) * p for p in periods if p])


def run(case: Case, params: CaseParameters, out_dir: str | Path,
        initial: str | Path | AtomFrame | None = None, progress: bool = True, force: bool = False) -> RunRecord:
    """Run a case to a settled packing (or max_time) and leave a run folder in `out_dir`,
    through the shared life cycle (engines.lifecycle).

    Features the engine does not implement are refused before anything runs. With `initial`
    (an atoms dump path or an AtomFrame) those particles replace the filling, after checks
    for NaN, spheres outside the container and overlaps beyond OVERLAP_LIMIT_FRACTION.
    Frames are written every output.every seconds of simulated time and always at the end.
    """
    return execute_run(MiniDemEngine(), case, params, out_dir, initial=initial, force=force, progress=progress)
