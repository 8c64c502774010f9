"""Decks made by the project's templates give, in LIGGGHTS, the normal forces physics.py says.

Two particles (or one above the floor) start from a dump with a known overlap and approach
speed, in zero gravity; the frame LIGGGHTS writes at step 0 (output.every = one step) holds
the forces at exactly that state.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.io import AtomFrame, read_atoms, read_contacts, write_atom_dump
from contactnet.physics.parameters import derive
from contactnet.engines.run_folder import PAIR_KEYWORDS, read_record

pytestmark = pytest.mark.liggghts

ROOT = Path(__file__).resolve().parents[1]
# Positions and forces are written with %.16g and the deck's parameters with 12 digits: 1e-6
# relative (the brief's tolerance) leaves five orders of magnitude of room.
FORCE_RTOL = 1e-6


def _case(*effects: str):
    """The smoke cylinder with only `effects`, a one-step frame interval and a short run."""
    case = load_case(ROOT / "cases/smoke/cylinder_in_volume.toml")
    params = derive(case)
    dt = params.timestep
    numerics = dataclasses.replace(case.numerics, check_interval=5 * dt, max_time=10 * dt)
    output = dataclasses.replace(case.output, every=dt)
    return dataclasses.replace(case, effects=frozenset(effects), numerics=numerics, output=output)


def _initial(path: Path, positions, velocities, radius: float) -> Path:
    n = len(positions)
    frame = AtomFrame(timestep=0, ids=np.arange(1, n + 1), positions=np.array(positions, float),
                      radii=np.full(n, radius), velocities=np.array(velocities, float),
                      columns={"type": np.ones(n, dtype=int)})
    write_atom_dump(path, frame, columns=("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"))
    return path


@pytest.mark.parametrize("overlap, speed", [(5e-6, 0.0), (5e-6, 0.5), (20e-6, 1.0)])
def test_pair_normal_force_equals_physics(tmp_path, overlap, speed):
    case = _case()                                       # no gravity, no walls, no friction
    params = derive(case)
    r = case.particles.radius
    z1 = 0.01
    z2 = z1 + 2 * r - overlap
    start = _initial(tmp_path / "start.dump", [(0, 0, z1), (0, 0, z2)],
                     [(0, 0, speed / 2), (0, 0, -speed / 2)], r)
    record = run_case(case, tmp_path / "run", engine="liggghts", initial=start, progress=False)
    assert record.particles_final == 2
    run = tmp_path / "run"
    pairs = read_contacts(run / "post/pairs_0.dump", keywords=PAIR_KEYWORDS)
    atoms = read_atoms(run / "post/atoms_0.dump")
    assert pairs.n == 1
    expected = float(params.pair.normal_force(pairs.delta[0], speed, case.contact.limit_force))
    assert pairs.delta[0] == pytest.approx(overlap, rel=1e-9)     # 2r - (z2 - z1) loses ~1e-13 to rounding
    assert np.linalg.norm(pairs.force_normal[0]) == pytest.approx(expected, rel=FORCE_RTOL)
    # the lower particle (id 1) is pushed down, the upper one up: Newton's third law
    fz = dict(zip(atoms.ids.tolist(), atoms.columns["fz"].tolist()))
    assert fz[1] == pytest.approx(-expected, rel=FORCE_RTOL) and fz[2] == pytest.approx(expected, rel=FORCE_RTOL)


@pytest.mark.parametrize("overlap, speed", [(5e-6, 0.0), (10e-6, 0.8)])
def test_floor_normal_force_equals_physics(tmp_path, overlap, speed):
    case = _case("walls")                                # the floor and side of the cylinder, no gravity
    params = derive(case)
    r = case.particles.radius
    start = _initial(tmp_path / "start.dump", [(0, 0, r - overlap)], [(0, 0, -speed)], r)
    run_case(case, tmp_path / "run", engine="liggghts", initial=start, progress=False)
    atoms = read_atoms(tmp_path / "run/post/atoms_0.dump")
    # walls use M* = m and R* = r (LIGGGHTS.md): the wall law, not the pair law
    expected = float(params.wall.normal_force(overlap, speed, case.contact.limit_force))
    assert atoms.columns["fz"][0] == pytest.approx(expected, rel=FORCE_RTOL)
    assert expected != pytest.approx(float(params.pair.normal_force(overlap, speed)), rel=0.1)


def test_initial_state_is_reproduced_exactly(tmp_path):
    """The deck creates exactly the particles of the initial dump, velocities and spins included."""
    case = _case()
    r = case.particles.radius
    rng = np.random.default_rng(7)
    pos = np.column_stack([np.linspace(-0.006, 0.006, 5), np.zeros(5), np.full(5, 0.01)])
    vel = rng.normal(0, 0.1, (5, 3))
    omega = rng.normal(0, 10, (5, 3))
    frame = AtomFrame(timestep=0, ids=np.array([3, 10, 11, 1000001, 5]), positions=pos, radii=np.full(5, r),
                      velocities=vel, columns={"type": np.ones(5, dtype=int), "omegax": omega[:, 0],
                                               "omegay": omega[:, 1], "omegaz": omega[:, 2]})
    write_atom_dump(tmp_path / "start.dump", frame,
                    columns=("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius"))
    record = run_case(case, tmp_path / "run", engine="liggghts", initial=tmp_path / "start.dump", progress=False)
    assert read_record(tmp_path / "run").particles_requested == 5 == record.particles_final
    got = read_atoms(tmp_path / "run/post/atoms_0.dump")
    order = np.argsort(got.ids)
    want = np.argsort(frame.ids)
    assert got.ids[order].tolist() == frame.ids[want].tolist()       # ids >= 1e6 survive unchanged
    # written with %.17g, read back from %.16g: 1e-15 relative
    assert np.allclose(got.positions[order], pos[want], rtol=1e-15, atol=0)
    assert np.allclose(got.velocities[order], vel[want], rtol=1e-15, atol=0)
    assert np.allclose(got.columns["omegax"][order], omega[want, 0], rtol=1e-15, atol=0)
