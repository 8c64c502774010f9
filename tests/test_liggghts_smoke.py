"""Every smoke case runs in LIGGGHTS to a settled packing that stays in its container."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from contactnet import physics
from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.io import check_consistent, read_atoms, read_contacts
from contactnet.parameters import derive
from contactnet.runrecord import read_record

pytestmark = pytest.mark.liggghts
if shutil.which("liggghts") is None:
    pytest.skip("LIGGGHTS is not installed (apt-get install -y liggghts)", allow_module_level=True)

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
