"""A mixture in both engines: the LIGGGHTS deck's per-class templates and (K+1)^2 matrices, the
mini DEM's per-class-pair forces, and the bidisperse smoke case (two sizes, two materials) whose
packing statistics agree between the engines within the noise of three seeds each."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.pipeline import analyze_run
from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.minidem.insertion import Inserter
from contactnet.engines.minidem.scene import build_force_field, scene_from_case
from contactnet.engines.minidem.neighbors import NeighborList
from contactnet.engines.minidem.state import State
from contactnet.io import read_atoms
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases" / "examples" / "bidisperse_smoke.toml"
# a deck prints 12 significant digits (deck._g)
DECK_DIGITS = 1e-11
# the two force computations of the mini DEM (numpy and numba) evaluate one formula
EXACT = 1e-12


def _matrix(deck: str, name: str) -> np.ndarray:
    m = re.search(rf"property/global {name} peratomtypepair (\d+) ([^\n]+)", deck)
    n = int(m.group(1))
    return np.array([float(v) for v in m.group(2).split()]).reshape(n, n)


def test_the_deck_has_a_template_per_class_and_every_pair_law(tmp_path):
    case = load_case(SMOKE)
    params = derive(case)
    deck = render_deck(case, params, tmp_path).text
    assert "create_box      3 domain" in deck
    for c in params.classes.classes:
        assert (f"fix             pts{c.atom_type} all particletemplate/sphere" in deck
                and f"atom_type {c.atom_type} density constant {c.material.density:.12g} radius constant "
                    f"{c.radius:.12g}" in deck)
    assert re.search(r"particledistribution/discrete/numberbased \d+ 2 pts1 0\.5 pts2 0\.5\n", deck)
    laws = params.laws
    for name, attr in (("kn", "kn_ij"), ("gamman", "gamman_ij"), ("kt", "kt_ij"), ("coefficientFriction", "friction")):
        m = _matrix(deck, name)
        np.testing.assert_allclose(m[:2, :2], laws.pair_array(attr), rtol=DECK_DIGITS)
        np.testing.assert_allclose(m[:2, 2], laws.wall_array(attr), rtol=DECK_DIGITS)
        np.testing.assert_allclose(m[2, :2], laws.wall_array(attr), rtol=DECK_DIGITS)
    # the damping of each pair is its own: 2 B*/M* differs between the three pairs
    g = _matrix(deck, "gamman")
    assert len({g[0, 0], g[0, 1], g[1, 1]}) == 3
    assert deck.count("primitive type 3 ") == 2
    assert re.search(r"youngsModulus peratomtype 8700000 12000000 8700000\n", deck)
    assert "type 2: large, d = 0.0024 m" in deck    # the classes are stated in the header


def _two_spheres(params, overlap: float, speed: float) -> State:
    """A small sphere (class 1) below a large one (class 2), overlapping, approaching at `speed`."""
    r1, r2 = (c.radius for c in params.classes.classes)
    rho = [c.material.density for c in params.classes.classes]
    x = np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.01 + r1 + r2 - overlap]])
    return State.spheres(x, np.array([r1, r2]), np.array(rho), v=[[0.0, 0.0, speed / 2], [0.0, 0.0, -speed / 2]],
                         types=[1, 2])


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_minidem_pair_force_is_the_law_of_its_class_pair(backend):
    case = load_case(SMOKE)
    params = derive(case)
    scene = dataclasses.replace(scene_from_case(case, params), gravity=None, walls=(), backend=backend)
    state = _two_spheres(params, overlap=4e-6, speed=0.2)
    neighbors = NeighborList(scene.skin)
    neighbors.update(state.x, state.radius, state.ids, force=True)
    build_force_field(scene, neighbors)(state, scene.dt)
    expected = float(params.laws.pair[0][1].normal_force(4e-6, 0.2))
    assert state.force[1, 2] == pytest.approx(expected, rel=EXACT)
    assert state.force[0, 2] == pytest.approx(-expected, rel=EXACT)
    # not the law of the small ones with each other, nor of the large ones
    assert expected != pytest.approx(float(params.laws.pair[0][0].normal_force(4e-6, 0.2)), rel=0.05)
    assert expected != pytest.approx(float(params.laws.pair[1][1].normal_force(4e-6, 0.2)), rel=0.05)


@pytest.mark.parametrize("backend", ["numpy", "compiled"])
def test_minidem_wall_force_is_the_law_of_each_class(backend):
    case = load_case(SMOKE)
    params = derive(case)
    scene = dataclasses.replace(scene_from_case(case, params), gravity=None, backend=backend)
    r1, r2 = (c.radius for c in params.classes.classes)
    overlap = 3e-6
    x = np.array([[0.0, 0.0, r2 - overlap], [0.004, 0.0, r1 - overlap]])   # large, then small on the floor
    state = State.spheres(x, np.array([r2, r1]), np.array([1200.0, 1050.0]), types=[2, 1])
    neighbors = NeighborList(scene.skin)
    neighbors.update(state.x, state.radius, state.ids, force=True)
    build_force_field(scene, neighbors)(state, scene.dt)
    assert state.force[0, 2] == pytest.approx(float(params.laws.wall[1].normal_force(overlap, 0.0)), rel=EXACT)
    assert state.force[1, 2] == pytest.approx(float(params.laws.wall[0].normal_force(overlap, 0.0)), rel=EXACT)


def test_minidem_inserts_the_classes_in_their_fractions():
    """One in-volume event of 300: each class within one particle of 300 x its fraction, with
    its radius, density and type."""
    case = load_case(SMOKE)
    params = derive(case)
    new = Inserter(case, params).due(0, State.empty())
    assert new.n == 300
    for c in params.classes.classes:
        mine = new.types == c.atom_type
        assert abs(int(mine.sum()) - 300 * c.number_fraction) < 1.0
        assert np.all(new.radius[mine] == c.radius)
        assert np.allclose(new.mass[mine], c.mass, rtol=EXACT)
    # no two overlap, each with its own radius
    d = np.linalg.norm(new.x[:, None] - new.x[None], axis=2) + np.eye(new.n)
    assert np.all(d >= (new.radius[:, None] + new.radius[None]) * (1 - 1e-12))


# Seeds for the engine comparison: the smoke case's and two more far apart (the deck needs primes
# apart by more than a prime gap; deck._seeds).
SEEDS = (15485863, 32452843, 49979687)
# Statistics compared, from summary.json.
STATISTICS = ("packing_fraction_core", "coordination_number")
# Two means of three seeds each differ by more than 3 standard errors of their difference
# (Welch) about once in 100 when they are the same (t with ~4 degrees of freedom).
NOISE_FACTOR = 3.0


def _statistics(tmp_path: Path, engine: str) -> dict[str, list[float]]:
    case = load_case(SMOKE)
    values: dict[str, list[float]] = {k: [] for k in STATISTICS + ("segregation", "Z_small_large")}
    for seed in SEEDS:
        run = tmp_path / f"{engine}_{seed}"
        record = run_case(case.with_changes(seed=seed), run, engine=engine, progress=False)
        assert record.status == "settled", (engine, seed)
        atoms = read_atoms(run / "post/atoms_*.dump")
        for c in derive(case).classes.classes:
            mine = atoms.columns["type"] == c.atom_type
            assert abs(int(mine.sum()) - case.particles.count * c.number_fraction) < 1.0
            np.testing.assert_allclose(atoms.radii[mine], c.radius, rtol=DECK_DIGITS)
        summary = analyze_run(run, figures=False, bootstrap=0, progress=lambda *_: None).summary
        assert summary["mixture"]["type_names"] == {"1": "small", "2": "large"}
        for k in STATISTICS:
            values[k].append(float(summary[k]))
        values["segregation"].append(summary["mixture"]["segregation"]["index"])
        values["Z_small_large"].append(summary["mixture"]["type_pairs"]["partial_coordination"]["1-2"])
    return values


@pytest.mark.slow
@pytest.mark.liggghts
def test_bidisperse_packings_agree_between_the_engines_within_the_seed_noise(tmp_path):
    liggghts, minidem = _statistics(tmp_path, "liggghts"), _statistics(tmp_path, "minidem")
    for k in STATISTICS + ("Z_small_large",):
        a, b = np.array(liggghts[k]), np.array(minidem[k])
        noise = math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
        assert noise > 0.0, k      # three seeds do differ
        assert abs(a.mean() - b.mean()) <= NOISE_FACTOR * noise, (k, a, b)


LOGNORMAL = """
name = "lognormal_smoke"
seed = 15485863
[particles]
count = 300
diameter = 0.002
material = "rapeseed"
[particles.size]
distribution = "lognormal"
median = 0.002
log_std = 0.15
[container]
shape = "cylinder"
diameter_in_diameters = 9.6
height_in_diameters = 14
[filling]
method = "in_volume"
fill_height_in_diameters = 13.5
[numerics]
max_time = 3
"""


@pytest.mark.liggghts
def test_liggghts_inserts_a_discretised_lognormal_class_by_class(tmp_path):
    """A continuous law in LIGGGHTS: one template per class; an in-volume fill gets each class
    within one particle of count x fraction (LIGGGHTS's whole shares plus the remainder), each with
    its class's radius and type; the deck states the discretisation error."""
    from contactnet.case import parse_case
    case = parse_case(LOGNORMAL, tmp_path / "lognormal.toml")
    params = derive(case)
    assert params.classes.count > 2
    record = run_case(case, tmp_path / "run", engine="liggghts", progress=False)
    assert record.status == "settled"
    deck = (tmp_path / "run" / "in.deck").read_text()
    assert f"# particles: {params.classes.count} size classes: relative error of mean d" in deck
    atoms = read_atoms(tmp_path / "run" / "post/atoms_*.dump")
    for c in params.classes.classes:
        mine = atoms.columns["type"] == c.atom_type
        assert abs(int(mine.sum()) - case.particles.count * c.number_fraction) < 1.0, c
        # the deck gives LIGGGHTS each radius to 12 digits
        np.testing.assert_allclose(atoms.radii[mine], c.radius, rtol=DECK_DIGITS)


def test_minidem_keeps_the_class_of_a_particle_that_found_no_room(monkeypatch):
    """A centric fill whose inlet has no room for the large spheres at every other event: each
    waits with its class for the next event instead of being redrawn (which would favour the
    small ones), so the counts keep the 50/50 fractions within binomial noise (4 sigma)."""
    from contactnet.case import parse_case
    from contactnet.engines.minidem import insertion
    # 200/s: the large spheres (2.4 mm) leave room one by one at 0.5 m/s up to 217/s
    text = SMOKE.read_text().replace('method = "in_volume"', 'method = "centric"\nrate = 200').replace(
        "fill_height_in_diameters = 13.5", "drop_height_in_diameters = 13").replace("count = 300", "count = 2000")
    case = parse_case(text.replace("height_in_diameters = 14", "height_in_diameters = 40")
                      .replace("drop_height_in_diameters = 13", "drop_height_in_diameters = 39"), SMOKE)
    params = derive(case)
    large = max(c.radius for c in params.classes.classes)
    real = insertion.place_without_overlap
    events = {"n": 0}

    def crowded(rng, region, radii, existing, existing_radius, attempts):
        events["n"] += 1
        room = np.flatnonzero(radii < large) if events["n"] % 2 else np.arange(len(radii))
        placed, x = real(rng, region, radii[room], np.zeros((0, 3)), np.zeros(0), attempts)
        return room[placed], x
    monkeypatch.setattr(insertion, "place_without_overlap", crowded)
    inserter = Inserter(case, params)
    types = []
    for event in range(4000):
        new = inserter.due(event * inserter.interval, State.empty())
        if new is not None:
            types += new.types.tolist()
    n = len(types)
    assert n == case.particles.count
    share = types.count(2) / n
    assert abs(share - 0.5) <= 4.0 * math.sqrt(0.25 / n), share
