"""Every smoke case runs in LIGGGHTS to a settled packing that stays in its container."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from contactnet import physics
from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.io import check_consistent, read_atoms, read_contacts
from contactnet.physics.parameters import derive
from contactnet.engines.run_folder import read_record
from contactnet.errors import RunError

pytestmark = pytest.mark.liggghts

ROOT = Path(__file__).resolve().parents[1]
SMOKE = sorted((ROOT / "cases/smoke").glob("*.toml"))


@pytest.mark.parametrize("path", SMOKE, ids=[p.stem for p in SMOKE])
def test_smoke_case_settles_in_its_container(tmp_path, path):
    case = load_case(path)
    params = derive(case)
    run = tmp_path / case.name
    record = run_case(case, run, engine="liggghts", progress=False)

    saved = read_record(run)
    assert saved.status == record.status == "settled"
    assert saved.engine == "liggghts" and saved.engine_version.startswith("LIGGGHTS-PUBLIC 3.8")
    assert saved.exit_code == 0 and saved.wall_time > 0 and 0 < saved.engine_time <= saved.wall_time
    assert saved.particles_requested == saved.particles_inserted == saved.particles_final == case.particles.count
    assert saved.steps > 0 and saved.simulated_time == pytest.approx(saved.steps * params.timestep)
    assert saved.parameters["timestep"] == params.timestep and saved.case_text == case.text
    # the fingerprint names the version LIGGGHTS printed (the same the binary gives when asked),
    # the deck it was given and the case, so the run is reusable for this case and no other engine
    from contactnet.case.fingerprint import case_hash
    from contactnet.engines.fingerprint import reuse_verdict
    from contactnet.engines.liggghts.deck_hash import deck_content_hash, expected_deck_hash
    from contactnet.engines.liggghts import liggghts_version
    assert saved.fingerprint["engine_version"] == saved.engine_version == liggghts_version()
    # the hash of the deck in the folder, and the one the same case renders to now
    written = [run / name for name in saved.extra["files"]]
    assert saved.fingerprint["deck_hash"] == deck_content_hash(written, run) == expected_deck_hash(case)
    assert saved.fingerprint["case_hash"] == case_hash(case)
    assert reuse_verdict(run, case, "liggghts", 1) == (True, [])
    assert reuse_verdict(run, case, "minidem", 1) == (False, ["engine liggghts → minidem"])

    atoms = read_atoms(run / "post/atoms_*.dump")
    assert atoms.timestep == saved.steps and atoms.n == case.particles.count
    speed = np.linalg.norm(atoms.velocities, axis=1)
    assert speed.max() < case.numerics.settle_max_speed
    assert speed.max() == pytest.approx(saved.max_speed, rel=1e-12)   # the deck's criterion saw the same state

    # inside the container: a sphere may press into a wall by at most the peak overlap of
    # the fastest impact (physics.hertz_peak_overlap of the wall law), a generous bound for a resting one
    tol = physics.hertz_peak_overlap(params.wall, params.impact_speed)
    x, y, z = atoms.positions.T
    r = atoms.radii
    half = params.geometry.half_width
    assert np.all(z - r >= -tol)
    if case.container.shape == "cylinder":
        assert np.all(np.hypot(x, y) + r <= half + tol)
    else:
        assert np.all(np.abs(x) + r <= half + tol) and np.all(np.abs(y) + r <= half + tol)
    # and nothing rests above the open top
    assert np.all(z + r <= params.geometry.height)

    contacts = read_contacts(run / "post/pairs_*.dump", keywords=saved.pair_keywords)
    check_consistent(atoms, contacts)
    # a resting bed of 300 frictional spheres carries a load: several hundred contacts, none deeper
    # than the static overlap under the whole bed's weight (the largest possible load on one contact)
    assert contacts.n > case.particles.count
    bed_weight = case.particles.count * case.particles.mass * case.gravity
    assert np.all(contacts.delta < physics.static_overlap(params.pair, bed_weight))



def _variant(name: str, variant: str):
    """A smoke case run for a few chunks (syntax, not settling) with one deck variant."""
    case = load_case(ROOT / f"cases/smoke/{name}.toml")
    # 0.1 t_R keeps every variant under its stability limit (tangential damping lowers it to 0.125 t_R)
    case = dataclasses.replace(case, numerics=dataclasses.replace(case.numerics, max_time=0.03,
                                                                  timestep_rayleigh_fraction=0.1))
    if variant == "frictionless_no_gravity":
        return dataclasses.replace(case, effects=frozenset({"walls"}))
    if variant == "rolling_and_tangential_damping":
        return dataclasses.replace(
            case, effects=case.effects | {"rolling_resistance", "tangential_damping"},
            particles=dataclasses.replace(case.particles, rolling_friction=0.05))
    if variant == "hertz_restitution":
        # with limitForce model hertz cannot rebound as slowly as rapeseed's KK (parameters.derive refuses it)
        return dataclasses.replace(case, contact=dataclasses.replace(case.contact, model="hertz_restitution",
                                                                     limit_force=False))
    assert variant == "limit_force_off"
    return dataclasses.replace(case, contact=dataclasses.replace(case.contact, limit_force=False))


VARIANTS = ["frictionless_no_gravity", "rolling_and_tangential_damping", "hertz_restitution", "limit_force_off"]


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("name", ["cuboid_in_volume", "cylinder_in_volume"])
def test_deck_variants_run_in_liggghts(tmp_path, name, variant):
    """Every block the templates can emit is accepted by this LIGGGHTS and runs its chunks
    (in-volume fills insert everything at once, so a short run is a complete one)."""
    case = _variant(name, variant)
    record = run_case(case, tmp_path / "run", engine="liggghts", progress=False)
    assert record.status in ("time_limit", "settled") and record.exit_code == 0
    assert record.particles_final == case.particles.count
    assert record.status == "settled" or record.steps >= 0.03 / derive(case).timestep


def test_a_centric_inlet_below_liggghts_default_volume_limit_runs(tmp_path):
    """The centric inlet of 1 mm spheres holds 4.7e-11 m³ of centres, below LIGGGHTS's default
    volume_limit of 1e-10 m³ (any centric fill of spheres under ~1.6 mm is): without a limit of
    its own the deck stopped at the first run with "Unable to calculate region volume". 0.05 s
    at 500/s (below the one-by-one limit of 509/s at 0.5 m/s) inserts its first spheres."""
    case = load_case(ROOT / "cases/smoke/cylinder_centric.toml").replace(
        {"particles.diameter": 0.001, "filling.rate": 500.0, "numerics.max_time": 0.05})
    assert derive(case).geometry.all_in_volume(case.particles.diameter / 2) < 1e-10
    with pytest.raises(RunError, match="inserted only") as err:
        run_case(case, tmp_path / "run", engine="liggghts", progress=False)
    # cut short by max_time, not by the region: the run stops at the first check past 0.05 s,
    # by which 500/s has placed one sphere per 2 ms (the first at t = 0)
    assert "Unable to calculate region volume" not in str(err.value)
    inserted = int(re.search(r"inserted only (\d+) of", str(err.value)).group(1))
    params = derive(case)
    ended = math.ceil(0.05 / (params.check_every_steps * params.timestep)) * params.check_every_steps * params.timestep
    assert 0.8 * 500 * 0.05 <= inserted <= 500 * ended + 1, (str(err.value), ended)
