"""Escapes and blow-ups are stopped within seconds, naming the particles (issue 12): particles
outside the box or through a wall, speeds past the physical bound of physics.runaway, energy
growing with no source. The guard's checks on hand-made states, the bound's number, and runs
in both engines that used to end "settled" or in a MemoryError.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

from contactnet.case import parse_case
from contactnet.engines import run_case
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.liggghts.log_scan import LogScan
from contactnet.engines.liggghts.runner import outcome_problem
from contactnet.engines.minidem.guard import RunawayGuard
from contactnet.engines.minidem.state import State
from contactnet.errors import RunError
from contactnet.physics.parameters import derive
from contactnet.physics.runaway import (ENERGY_GROWTH_TOLERANCE, RUNAWAY_SPEED_FACTOR, run_limits,
                                        stored_elastic_energy)

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases" / "smoke"
G = 9.81
D = 0.002
R = D / 2
RHO = 1050.0
ENGINES = [pytest.param("liggghts", marks=pytest.mark.liggghts), "minidem"]


def smoke(name: str, **replace: str):
    text = (SMOKE / f"{name}.toml").read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    return parse_case(text, SMOKE / f"{name}.toml")


def guard_for(case):
    params = derive(case, check_timestep=False)
    limits = run_limits(case, params)
    return RunawayGuard(limits.runaway, limits.energy, G, "test.toml"), limits.runaway, params


def test_speed_bound_is_three_free_fall_speeds_from_the_release_height():
    case = smoke("cylinder_dispersed")
    _, bounds, _ = guard_for(case)
    h = case.filling.drop_height_in_diameters * D
    v0 = case.filling.initial_speed
    assert bounds.speed == pytest.approx(3.0 * math.sqrt(v0 ** 2 + 2 * G * h), rel=1e-12)
    assert RUNAWAY_SPEED_FACTOR == 3.0


def test_deck_stops_on_the_same_speed_bound_and_on_lost_particles(tmp_path):
    case = smoke("cylinder_in_volume")
    params = derive(case)
    text = render_deck(case, params, tmp_path).text
    h = case.filling.fill_height_in_diameters * D
    bound = 3.0 * math.sqrt(2 * G * h)
    line = next(l for l in text.splitlines() if l.startswith("variable        runaway equal"))
    assert "|| v_atoms < v_inserted" in line
    assert float(line.split('"')[1].split()[2]) == pytest.approx(bound, rel=1e-11)    # printed with 12 digits
    assert 'if              "${runaway} == 1" then "jump SELF settle_runaway"' in text
    # the energy limit: 300 spheres released at rest from the fill height, each m g h, plus the tolerance
    m = math.pi / 6 * D ** 3 * RHO
    per = (1 + ENERGY_GROWTH_TOLERANCE) * m * G * h
    limit = next(l for l in text.splitlines() if l.startswith("variable        energy_limit equal"))
    assert float(limit.split('"')[1].split()[-1]) == pytest.approx(per, rel=1e-11)
    assert "v_energy > v_energy_limit" in line


def test_runner_reports_the_runaway_marker_naming_the_particle(tmp_path):
    scan = LogScan({})
    scan.feed("CONTACTNET_RUNAWAY step 686 atoms 300 inserted 300 vmax 7.25 fastest 142 bound 2.01 "
              "energy 1e-3 energy_limit 2e-3\n")
    err = outcome_problem(smoke("cylinder_in_volume"), scan, 0, 300, tmp_path / "in.deck", tmp_path / "log", tmp_path)
    assert isinstance(err, RunError)
    assert "particle id 142" in err.what and "7.25 m/s" in err.what and "2.01" in err.what and err.fix
    scan.feed("CONTACTNET_RUNAWAY step 686 atoms 76 inserted 300 vmax 1.5 fastest 3 bound 2.01 "
              "energy 1e-3 energy_limit 2e-3\n")
    err = outcome_problem(smoke("cylinder_in_volume"), scan, 0, 300, tmp_path / "in.deck", tmp_path / "log", tmp_path)
    assert "224 of 300 particles left the simulation box" in err.what
    scan.feed("CONTACTNET_RUNAWAY step 686 atoms 300 inserted 300 vmax 1.5 fastest 3 bound 2.01 "
              "energy 0.0031 energy_limit 0.002\n")
    err = outcome_problem(smoke("cylinder_in_volume"), scan, 0, 300, tmp_path / "in.deck", tmp_path / "log", tmp_path)
    assert "mechanical energy grew to 0.0031 J" in err.what and "at most 0.002 J" in err.what


def _resting(n: int, z: float = 5 * R) -> State:
    x = np.stack([np.linspace(-3 * R, 3 * R, n), np.zeros(n), np.full(n, z)], axis=1)
    return State.spheres(x, R, RHO)


def test_guard_names_particles_outside_the_box_through_walls_too_fast_or_nan():
    case = smoke("cuboid_centric")
    guard, bounds, params = guard_for(case)
    top = params.geometry.box[2][1]
    s = _resting(4)
    guard.check_motion(s)                      # nothing wrong: no error
    s.x[2, 2] = top + 0.1 * R                  # above the box (LIGGGHTS would lose it): id 3
    with pytest.raises(RunError, match=r"1 of 4 particles left the simulation box.*id\(s\) 3"):
        guard.check_motion(s)
    s = _resting(4)
    s.x[1, 0] = bounds.container_half_width + 0.5 * R   # centre past the side wall, inside the box: id 2
    with pytest.raises(RunError, match=r"passed through a container wall: id\(s\) 2"):
        guard.check_motion(s)
    s = _resting(4)
    s.v[3] = [0.0, 0.0, 1.01 * bounds.speed]            # just above the bound: id 4
    with pytest.raises(RunError, match=r"faster than the physical bound.*id\(s\) 4"):
        guard.check_motion(s)
    s.v[3] = [0.0, 0.0, 0.99 * bounds.speed]            # just below: fine
    guard.check_motion(s)
    s.v[0, 1] = np.nan
    with pytest.raises(RunError, match=r"particle\(s\) 1 is not a number"):
        guard.check_motion(s)


def test_guard_sees_mechanical_energy_grow_with_no_source():
    case = smoke("cuboid_centric")
    guard, bounds, _ = guard_for(case)
    s = _resting(5)
    guard.check_energy(s)
    # a filling's sphere brings at most m v0^2/2 + m g h (released at the drop height h with the
    # inlet speed v0); the limit allows ENERGY_GROWTH_TOLERANCE of that on top
    h, v0 = case.filling.drop_height_in_diameters * D, case.filling.initial_speed
    per_mass = (1 + ENERGY_GROWTH_TOLERANCE) * (0.5 * v0 ** 2 + G * h)
    # the speed at which spheres resting at z = 5 R hold just that much (below the speed bound)
    critical = math.sqrt(2 * (per_mass - G * 5 * R))
    assert critical < bounds.speed
    s.v[:, 0] = 0.99 * critical
    guard.check_motion(s)
    guard.check_energy(s)                      # within the budget: no error
    s.v[:, 0] = 1.01 * critical
    guard.check_motion(s)                      # not a speed runaway ...
    with pytest.raises(RunError, match=r"mechanical energy grew.*id\(s\) 1, 2, 3, 4, 5"):
        guard.check_energy(s)                  # ... but energy from nowhere


def test_stored_elastic_energy_of_an_overlap():
    case = smoke("cuboid_centric")
    params = derive(case)
    x = np.array([[0.0, 0.0, 5 * R], [2 * R - 1e-5, 0.0, 5 * R]])
    # 2/5 k x^(5/2), the integral of k x^(3/2), for the one overlapping pair
    assert stored_elastic_energy(x, np.full(2, R), params.pair) == pytest.approx(0.4 * params.pair.k * 1e-5 ** 2.5,
                                                                                rel=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_time_step_far_above_the_limit_is_stopped_within_seconds(engine, tmp_path):
    case = smoke("cylinder_in_volume", **{"timestep_rayleigh_fraction = 0.15":
                                          "timestep_rayleigh_fraction = 1.0\nallow_unstable_timestep = true"})
    started = time.perf_counter()
    with pytest.raises(RunError) as info:
        run_case(case, tmp_path / "run", engine=engine, progress=False, force=True, check_timestep=False)
    # it used to run for minutes into a MemoryError; 60 s leaves room for a loaded machine
    assert time.perf_counter() - started < 60
    what = info.value.what
    assert ("faster than the physical bound" in what and "id(s)" in what) or "left the simulation box" in what
    assert info.value.fix
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["status"] == "failed"


def test_fast_dispersed_fill_thrown_out_of_the_box_is_an_error_in_the_minidem(tmp_path):
    # 10 m/s into a 12 d container: LIGGGHTS loses spheres over the top; the mini DEM must not call it settled
    case = smoke("cylinder_dispersed", **{"drop_height_in_diameters = 11":
                                          "drop_height_in_diameters = 11\ninitial_speed = 10"})
    with pytest.raises(RunError, match=r"left the simulation box.*id\(s\) \d+"):
        run_case(case, tmp_path / "run", engine="minidem", progress=False, force=True)
