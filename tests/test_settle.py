"""The settle criterion defined once (physics.settle): its numbers derived here from the free
fall and the contact time, the deck rendering it, the mini DEM evaluating it, and runs in both
engines that cannot settle before the particles have fallen and come to rest (issue 12: with
check_interval = 0.001 both engines used to report "settled" after about 100 steps).

Engine runs are small (at most the 300-sphere smoke case) and take seconds.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contactnet import physics
from contactnet.case import load_case, parse_case
from contactnet.commands.check import report
from contactnet.engines import run_case
from contactnet.engines.liggghts.deck import render_deck
from contactnet.io import read_atoms
from contactnet.physics.parameters import derive
from contactnet.physics.settle import QUIET_CONTACT_TIMES, settle_criterion

ROOT = Path(__file__).resolve().parents[1]
SMOKE_IN_VOLUME = ROOT / "cases" / "smoke" / "cylinder_in_volume.toml"
G = 9.81
ENGINES = [pytest.param("liggghts", marks=pytest.mark.liggghts), "minidem"]


def fast_checks(path: Path = SMOKE_IN_VOLUME, interval: float = 0.001):
    """A smoke case checked every `interval` seconds (the issue's 0.001)."""
    text = path.read_text().replace("max_time =", f"check_interval = {interval}\nmax_time =")
    return parse_case(text, path)


def small_case(method: str, count: int, extra_numerics: str = "", shape: str = "cuboid") -> object:
    """A few dozen rapeseed spheres in a narrow container: settles in a few seconds of wall time."""
    width_key = "side_in_diameters" if shape == "cuboid" else "diameter_in_diameters"
    return parse_case(f"""
name = "small_{method}"
seed = 15485863
[particles]
count = {count}
diameter = 0.002
material = "rapeseed"
friction = 0.3
[container]
shape = "{shape}"
{width_key} = 5
height_in_diameters = 8
[filling]
method = "{method}"
drop_height_in_diameters = 7
[contact]
effective_modulus = "paper"
[numerics]
timestep_rayleigh_fraction = 0.15
max_time = 3
{extra_numerics}
[effects]
enabled = ["gravity", "walls", "friction"]
[output]
dumps = ["atoms"]
""", f"small_{method}.toml")


def test_criterion_numbers_from_the_free_fall_and_the_contact_time():
    case = fast_checks()
    params = derive(case)
    crit = settle_criterion(case, params)
    interval = params.check_every_steps * params.timestep
    h = case.filling.fill_height_in_diameters * case.particles.diameter
    fall = math.sqrt(2 * h / G)                       # released at rest
    assert crit.fall_time == pytest.approx(fall, rel=1e-12)
    # the first and last all-in checks at least the fall time apart
    assert crit.checks_after_insertion == 1 + math.ceil(fall / interval)
    contact = physics.kuwabara_kono_collision(params.pair, case.numerics.settle_max_speed).contact_time
    window = max(2 * case.numerics.settle_max_speed / G, QUIET_CONTACT_TIMES * contact)
    # the contact time is integrated to 1e-8 by the criterion, 1e-12 here
    assert crit.quiet_window == pytest.approx(window, rel=1e-6)
    assert crit.quiet_checks_needed == 1 + math.ceil(window / interval)
    # no settling before the spheres released at rest have had the time to reach the floor
    assert crit.earliest_time >= fall


def test_monitor_needs_the_fall_time_and_consecutive_quiet_checks():
    case = fast_checks()
    params = derive(case)
    crit = settle_criterion(case, params)
    n, v_s = crit.particles, crit.max_speed
    monitor = crit.monitor()
    # quiet from the first check: settled exactly at the check that completes the fall time
    results = [monitor.observe(n, 0.5 * v_s, 0.0) for _ in range(crit.checks_after_insertion)]
    assert results == [False] * (crit.checks_after_insertion - 1) + [True]
    # a single loud check restarts the quiet count: quiet_checks_needed more checks before settled
    assert not monitor.observe(n, 2 * v_s, 0.0)
    again = [monitor.observe(n, 0.5 * v_s, 0.0) for _ in range(crit.quiet_checks_needed)]
    assert again == [False] * (crit.quiet_checks_needed - 1) + [True]
    # exactly at the threshold is not quiet (the condition is strict, as in the deck)
    assert not crit.is_quiet(n, v_s, 0.0) and not crit.is_quiet(n - 1, 0.0, 0.0)


def test_kinetic_energy_term_is_part_of_the_criterion():
    case = small_case("in_volume", 20, "settle_kinetic_energy = 1e-12")
    crit = settle_criterion(case, derive(case))
    assert crit.is_quiet(20, 0.0, 0.9e-12) and not crit.is_quiet(20, 0.0, 1.1e-12)


def test_deck_renders_the_criterion_with_its_numbers(tmp_path):
    case = fast_checks()
    params = derive(case)
    text = render_deck(case, params, tmp_path).text
    interval = params.check_every_steps * params.timestep
    h = case.filling.fill_height_in_diameters * case.particles.diameter
    after = 1 + math.ceil(math.sqrt(2 * h / G) / interval)
    crit = settle_criterion(case, params)
    assert f'variable        settled equal "v_checks_all_in >= {after} && v_quiet_checks >= ' \
           f'{crit.quiet_checks_needed}"' in text
    assert 'variable        quiet equal "v_inserted >= 300 && v_vmax < 0.01"' in text
    # the counters are updated after every run chunk, as the mini DEM's monitor does
    assert "variable        checks_all_in equal ${all_in}*(${checks_all_in}+1)" in text
    assert "variable        quiet_checks equal ${quiet}*(${quiet_checks}+1)" in text
    ke_case = small_case("in_volume", 20, "settle_kinetic_energy = 1e-12")
    assert "&& v_ke_per_particle < 1e-12" in render_deck(ke_case, derive(ke_case), tmp_path / "ke").text


def test_check_says_why_the_criterion_cannot_pass_early():
    case = fast_checks()
    params = derive(case)
    out = report(case, params)
    fall_ms = math.sqrt(2 * case.filling.fill_height_in_diameters * case.particles.diameter / G) * 1e3
    assert f"takes {fall_ms:.4g} ms" in out and "free fall from the release height" in out
    assert "no run can settle before t =" in out and "quiet checks in a row" in out


def _final_atoms(run_dir: Path):
    frames = sorted((run_dir / "post").glob("atoms_*.dump"), key=lambda p: int(p.stem.split("_")[1]))
    return read_atoms(frames[-1])


@pytest.mark.parametrize("engine", ENGINES)
def test_frequent_checks_do_not_settle_a_falling_packing(engine, tmp_path):
    case = fast_checks()
    rec = run_case(case, tmp_path / "run", engine=engine, progress=False, force=True)
    assert rec.status == "settled"
    h = case.filling.fill_height_in_diameters * case.particles.diameter
    # not before the top sphere, released at rest, can have reached the floor
    assert rec.simulated_time >= math.sqrt(2 * h / G)
    frame = _final_atoms(tmp_path / "run")
    speed = np.linalg.norm(frame.velocities, axis=1)
    assert frame.n == 300 and speed.max() < case.numerics.settle_max_speed
    # at rest on the floor, not in flight: every sphere in the bottom part of the container
    assert frame.positions[:, 2].max() < 0.5 * case.container.height_in_diameters * case.particles.diameter


@pytest.mark.parametrize("engine", ENGINES)
def test_kinetic_energy_criterion_in_both_engines(engine, tmp_path):
    # the speed threshold alone (1 m/s) would pass as soon as the fall time is over; the KE
    # threshold (mean speed ~ sqrt(2e-12 J / 4.4e-6 kg) ~ 0.7 mm/s) holds the run until the bed rests
    case = small_case("in_volume", 40, "settle_max_speed = 1.0\nsettle_kinetic_energy = 1e-12\ncheck_interval = 0.005")
    rec = run_case(case, tmp_path / "run", engine=engine, progress=False, force=True)
    assert rec.status == "settled"
    frame = _final_atoms(tmp_path / "run")
    mass = physics.sphere_mass(frame.radii, case.particles.material.density)
    ke = 0.5 * mass * np.einsum("ij,ij->i", frame.velocities, frame.velocities)
    # dumps print 6 digits here (LIGGGHTS %g): the mean KE carries ~1e-5 relative error
    assert ke.mean() < 1e-12 * (1 + 1e-4)
    speed_only = small_case("in_volume", 40, "settle_max_speed = 1.0\ncheck_interval = 0.005")
    early = run_case(speed_only, tmp_path / "speed_only", engine=engine, progress=False, force=True)
    assert early.status == "settled" and early.steps < rec.steps


@pytest.mark.parametrize("method", ["centric", "dispersed"])
def test_minidem_fill_runs_to_a_settled_end(method, tmp_path):
    count = 40
    case = small_case(method, count)
    rec = run_case(case, tmp_path / "run", engine="minidem", progress=False, force=True)
    assert rec.status == "settled" and rec.particles_final == count
    # the last sphere goes in at count/rate and then needs its fall from the drop height
    h = case.filling.drop_height_in_diameters * case.particles.diameter
    v0 = case.filling.initial_speed
    fall = (math.sqrt(v0 ** 2 + 2 * G * h) - v0) / G          # h = v0 t + g t^2 / 2
    assert rec.simulated_time >= (count - 1) / case.filling.rate + fall
    frame = _final_atoms(tmp_path / "run")
    assert frame.n == count
    assert np.linalg.norm(frame.velocities, axis=1).max() < case.numerics.settle_max_speed
    half = case.container.width_in_diameters * case.particles.diameter / 2
    r = case.particles.radius
    # inside the walls up to the contact overlap (far below 1 % of R at rest)
    assert np.abs(frame.positions[:, :2]).max() <= half - 0.99 * r
    assert frame.positions[:, 2].min() >= 0.99 * r
    # a bed, not spheres hanging in the inlet: below half the container
    assert frame.positions[:, 2].max() < 0.5 * case.container.height_in_diameters * case.particles.diameter
