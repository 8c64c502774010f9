"""The same initial particle set settling in a small cylinder in LIGGGHTS and in the mini DEM:
trajectories agree to round-off until the first collisions, then diverge; the final packings
agree statistically (packing fraction, coordination, P(theta) in 10-degree bands)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from contactnet.case import parse_case
from contactnet.analysis.contacts import contacts_from_pairs
from contactnet.engines import run_case
from contactnet.engines.minidem.insertion import Inserter
from contactnet.engines.minidem.output import atom_frame
from contactnet.engines.minidem.state import State
from contactnet.io import iter_atom_frames, read_atoms, read_contacts, write_atom_dump
from contactnet.physics.parameters import derive
from contactnet.engines.run_folder import PAIR_KEYWORDS
from contactnet.analysis.stats import coordination

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

CASE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cylinder_in_volume.toml"
INITIAL_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius"]
NOISE_SEEDS = (2, 3)          # with seed 1: three LIGGGHTS packings for the seed-to-seed noise


def smoke_case():
    # frames every 5 ms to follow the trajectories; everything else is the smoke case (300 spheres)
    text = CASE.read_text().replace('dumps = ["atoms", "pairs"]', 'dumps = ["atoms", "pairs"]\nevery = 0.005')
    return parse_case(text, CASE)


def write_initial(case, seed: int, path: Path) -> Path:
    """An in-volume insertion of the case with `seed`, written once as the initial file."""
    c = case.with_changes(seed=seed)
    params = derive(c)
    state = State.empty()
    state.append(Inserter(c, params).due(0, state))
    write_atom_dump(path, atom_frame(state, np.array(params.geometry.box)), columns=INITIAL_COLUMNS)
    return path


def _cap_below(u: np.ndarray, r: np.ndarray) -> np.ndarray:
    u = np.clip(u, -r, r)
    return math.pi * (r + u) ** 2 * (2 * r - u) / 3


def packing_measures(run: Path, half_width: float, diameter: float):
    """Packing fraction below 3 d (the bed is ~4.5 d high: the free surface is left out; too
    small a bed for stats.packing_profile's 2 d core margins), mean coordination 2M/N of the
    solver's contacts, and P(theta) of normals n and -n in 18 bands of 10 degrees."""
    atoms = read_atoms(sorted((run / "post").glob("atoms_*.dump")), frame="last")
    pairs = read_contacts(sorted((run / "post").glob("pairs_*.dump")), keywords=list(PAIR_KEYWORDS), frame="last")
    contacts = contacts_from_pairs(pairs, atoms)
    h = 3.0 * diameter
    fraction = _cap_below(h - atoms.positions[:, 2], atoms.radii).sum() / (math.pi * half_width ** 2 * h)
    n = np.concatenate([contacts.normal, -contacts.normal])
    theta = np.degrees(np.arccos(np.clip(n[:, 2], -1.0, 1.0)))
    profile = np.histogram(theta, bins=np.arange(0.0, 181.0, 10.0))[0] / theta.size
    return fraction, coordination(contacts, atoms.n).mean, profile


def test_same_initial_set_settles_alike_in_both_engines(tmp_path):
    case = smoke_case()
    params = derive(case)
    d = case.particles.diameter
    runs = {}
    initial = write_initial(case, 1, tmp_path / "initial_1.dump")
    for engine in ("liggghts", "minidem"):
        rec = run_case(case, tmp_path / engine, engine=engine, initial=initial, progress=False)
        assert rec.status == "settled" and rec.particles_final == case.particles.count
        runs[engine] = tmp_path / engine

    # Trajectories: same state, same equations, same Verlet scheme: until the first
    # particle-particle collisions (~20 ms) they agree to round-off (measured 2e-11 d). Each
    # collision then multiplies a difference by ~d/overlap, so round-off and summation-order
    # differences grow chaotically (measured 1e-4 d at 25 ms, 2 % at 50 ms, > 1 d by 120 ms):
    # from there only the statistics of the packing can agree.
    frames = [{f.timestep: f for f in iter_atom_frames(sorted((runs[e] / "post").glob("atoms_*.dump")))}
              for e in ("liggghts", "minidem")]
    early = [s for s in sorted(set(frames[0]) & set(frames[1])) if 0 < s * params.timestep <= 0.02]
    assert len(early) >= 3
    for step in early:
        a, b = frames[0][step], frames[1][step]
        ia, ib = np.argsort(a.ids), np.argsort(b.ids)
        assert np.abs(a.positions[ia] - b.positions[ib]).max() < 1e-9 * d   # 17-digit dumps

    lig = packing_measures(runs["liggghts"], params.geometry.half_width, d)
    mini = packing_measures(runs["minidem"], params.geometry.half_width, d)
    # the tolerances: packing fraction within 1 %, mean coordination within 3 %
    assert mini[0] == pytest.approx(lig[0], rel=0.01)
    assert mini[1] == pytest.approx(lig[1], rel=0.03)

    # P(theta): the engines' difference (RMS over the 18 bands) within twice the seed-to-seed
    # noise, measured here as the RMS band difference between LIGGGHTS packings of other seeds
    profiles = [lig[2]]
    for seed in NOISE_SEEDS:
        start = write_initial(case, seed, tmp_path / f"initial_{seed}.dump")
        run_case(case, tmp_path / f"liggghts_{seed}", engine="liggghts", initial=start, progress=False)
        profiles.append(packing_measures(tmp_path / f"liggghts_{seed}", params.geometry.half_width, d)[2])
    rms = lambda p, q: float(np.sqrt(np.mean((p - q) ** 2)))  # noqa: E731
    noise = np.mean([rms(profiles[a], profiles[b]) for a in range(3) for b in range(a + 1, 3)])
    assert noise > 0
    assert rms(mini[2], lig[2]) <= 2.0 * noise
