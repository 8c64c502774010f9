"""The mini DEM's spatial sort (Scene.sort_from): at a neighbour-list rebuild the particles are
put in cell order, and everything kept per particle or per pair must follow them: positions,
velocities, spins, forces, classes, ids, the wall history (per particle), the pair list and the
tangential history of each pair (found again by its two ids). The frames keep the order in
which the particles came in and list the pairs by id.

Where each particle has at most one pair contact, every force is the same sum in the same order
with or without the sort, so the two runs must agree to the last bit; in a pile the forces on a
particle are summed in another order and the runs differ by round-off only.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from contactnet.case import load_case
from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.neighbors import spatial_order
from contactnet.engines.minidem.output import atom_frame, contact_frame
from contactnet.engines.minidem.scene import scene_from_case
from contactnet.engines.minidem.simulation import Simulation
from contactnet.engines.minidem.state import State
from contactnet.engines.minidem.walls import CylinderWall, floor
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
# two classes (sizes and materials), friction with the walls and between the particles
BIDISPERSE = ROOT / "cases" / "examples" / "bidisperse_smoke.toml"
STEPS = 240
# the cylinder around _pile: its outer ring (1.98 r + r out) presses into it by 0.01 r
PILE_CYLINDER = 2.97


def _cell_keys(x: np.ndarray, cell: float) -> np.ndarray:
    """Each particle's cell, numbered row by row with the axis of the most cells slowest (the
    order spatial_order promises), computed here independently."""
    c = np.floor((x - x.min(axis=0)) / cell).astype(np.int64)
    dims = c.max(axis=0) + 1
    a0, a1, a2 = sorted(range(3), key=lambda a: -dims[a])
    return (c[:, a0] * dims[a1] + c[:, a1]) * dims[a2] + c[:, a2]


@pytest.mark.parametrize("seed", range(3))
def test_spatial_order_is_a_permutation_into_cell_order(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(50, 2000))
    x = rng.uniform(0, 0.03, (n, 3)) * rng.uniform(0.2, 1.0, 3)     # a different slow axis per seed
    cell = float(rng.uniform(0.001, 0.004))
    keys = _cell_keys(x, cell)
    orders = {"compiled": spatial_order(x, cell)}
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    orders["numpy"] = spatial_order(x, cell)
    for name, order in orders.items():
        assert np.array_equal(np.sort(order), np.arange(n)), name
        assert np.all(np.diff(keys[order]) >= 0), name
        # inside a cell the particles keep their order (a stable sort): the same permutation in both
        assert np.array_equal(order, np.lexsort((np.arange(n), keys))), name


def _stacks(params) -> State:
    """Three stacks of two touching spheres, a small one (class 1) on the floor and a large one
    (class 2) leaning on top of it, each pressed in by about its weight's overlap (0.7 um), the
    top one spinning fast (its contact slides at ~0.1 m/s and friction holds it at mu Fn) and
    drifting sideways slowly. The stacks stand 8 mm apart, so that no particle has a second
    pair contact, in the reverse of cell order (x goes down along the list), ids in no order."""
    r1, r2 = (c.radius for c in params.classes.classes)
    rho = [c.material.density for c in params.classes.classes]
    x, v, omega = [], [], []
    for k, cx in enumerate((0.008, 0.0, -0.008)):
        reach, bottom = r1 + r2 - 0.7e-6, r1 - 0.75e-6
        x += [[cx, 0.0, bottom], [cx + reach * math.sin(0.05), 0.0, bottom + reach * math.cos(0.05)]]
        v += [[0.0, 0.0, 0.0], [0.002 + 0.001 * k, 0.001, 0.0]]
        omega += [[0.0, 0.0, 0.0], [30.0, -50.0 * (k + 1), 10.0]]
    return State.spheres(x, np.array([r1, r2] * 3), np.array(rho * 3), v=v, omega=omega,
                         ids=[5, 2, 6, 1, 4, 3], types=[1, 2] * 3)


def _stack_run(sort_from, stretches: bool = False, backend: str = "compiled"):
    """The stacks stepped one by one (or in compiled stretches), with a skin of 1e-4 of a
    diameter (0.16 um) so that the list is rebuilt (and sorted) every few steps; per step the tangential
    force of every pair contact by id pair, and the steps at which the list was rebuilt."""
    case = load_case(BIDISPERSE)
    params = derive(case)
    sc = dataclasses.replace(scene_from_case(case, params), walls=(floor(),), skin=1e-4 * case.particles.diameter,
                             sort_from=sort_from, backend=backend)
    sim = Simulation(sc, _stacks(params))
    if stretches:
        sim.advance(STEPS // 2)
        sim.advance(STEPS - STEPS // 2)
        return sim, None, None
    tangential, rebuilt = [], []
    sim.set_up()
    for step in range(STEPS):
        builds = sim.neighbors.builds
        sim.step()
        rebuilt.append(sim.neighbors.builds > builds)
        c = contact_frame(sim.state, sim.pair_term.last)
        tangential.append({(int(a), int(b)): f - fn for a, b, f, fn in zip(c.id_i, c.id_j, c.force, c.force_normal)})
    return sim, tangential, np.array(rebuilt)


def _in_arrival_order(s: State, name: str) -> np.ndarray:
    o = s.arrival_order()
    a = getattr(s, name)
    return a if o is None else a[o]


def _shuffle_at_every_rebuild(monkeypatch) -> None:
    """Make every sort a fresh random permutation: the stacks barely move, so the cell order is
    found once (at the set-up, before any history) and kept; shuffled, every rebuild moves
    every particle and its histories somewhere else."""
    import contactnet.engines.minidem.simulation as simulation
    rng = np.random.default_rng(11)
    monkeypatch.setattr(simulation, "spatial_order", lambda x, cell: rng.permutation(x.shape[0]))


@pytest.mark.parametrize("sort, backend", [("cell order", "compiled"), ("shuffled", "compiled"), ("shuffled", "numpy")])
def test_a_sliding_contact_keeps_its_tangential_force_across_every_sort(sort, backend, monkeypatch):
    if sort == "shuffled":
        _shuffle_at_every_rebuild(monkeypatch)
    sorted_sim, sorted_ft, rebuilt = _stack_run(0, backend=backend)
    plain_sim, plain_ft, plain_rebuilt = _stack_run(None, backend=backend)
    s = sorted_sim.state
    # the sort did move the particles (the stacks were listed against cell order)
    assert not np.array_equal(s.origin, np.arange(s.n))
    assert plain_sim.state.arrival_order() is None
    assert np.array_equal(rebuilt, plain_rebuilt) and rebuilt.sum() >= 20
    # the three sliding contacts were there at every step, with a tangential force that had grown
    # over many steps (its history), and the same to the last bit with and without the sort
    pairs = {(2, 5), (1, 6), (3, 4)}
    for step, (a, b) in enumerate(zip(sorted_ft, plain_ft)):
        assert set(a) == set(b) == pairs, step
        for key in pairs:
            assert np.array_equal(a[key], b[key]), (step, key)
    # a history worth carrying: at every sort the steadily sliding contacts held a tangential
    # force near mu Fn (~2e-5 N, the top spheres' weight 7.5e-5 N times 0.3), which a lost or
    # misplaced history would have reset to a fresh spring's kt |vt| dt and so broken the
    # identity above
    for key in ((1, 6), (3, 4)):
        at_sorts = np.array([np.linalg.norm(f[key]) for f, r in zip(sorted_ft, rebuilt) if r])
        assert at_sorts.min() > 1e-5, key
    for name in ("ids", "types", "x", "v", "omega", "force", "torque", "radius", "mass"):
        assert np.array_equal(_in_arrival_order(s, name), getattr(plain_sim.state, name)), name
    # the wall history went with its particles (the bottom spheres roll on the floor)
    walls_sorted, walls_plain = sorted_sim.forces.terms[1].shear, plain_sim.forces.terms[1].shear
    assert np.count_nonzero(walls_plain) > 0
    assert np.array_equal(walls_sorted[s.arrival_order()], walls_plain)


@pytest.mark.parametrize("sort", ["cell order", "shuffled"])
def test_compiled_stretches_with_sorts_take_the_same_steps(sort, monkeypatch):
    if sort == "shuffled":
        _shuffle_at_every_rebuild(monkeypatch)
    a, _, _ = _stack_run(0, stretches=True)
    b, _, _ = _stack_run(None, stretches=True)
    assert not np.array_equal(a.state.origin, np.arange(a.state.n)) and a.neighbors.builds >= 20
    for name in ("ids", "x", "v", "omega", "force", "torque"):
        assert np.array_equal(_in_arrival_order(a.state, name), getattr(b.state, name)), name


def test_frames_of_a_sorted_run_list_particles_and_pairs_as_before():
    sorted_sim, _, _ = _stack_run(0)
    plain_sim, _, _ = _stack_run(None)
    box = np.zeros((3, 2))
    a, b = atom_frame(sorted_sim.state, box), atom_frame(plain_sim.state, box)
    assert list(a.ids) == [5, 2, 6, 1, 4, 3] == list(b.ids)
    for name in ("positions", "radii", "velocities"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in b.columns:
        assert np.array_equal(a.columns[name], b.columns[name]), name
    ca, cb = contact_frame(sorted_sim.state, sorted_sim.pair_term.last), contact_frame(plain_sim.state,
                                                                                        plain_sim.pair_term.last)
    assert list(zip(ca.id_i, ca.id_j)) == [(1, 6), (2, 5), (3, 4)] == list(zip(cb.id_i, cb.id_j))
    for name in ("pos_i", "pos_j", "force", "force_normal", "delta"):
        assert np.array_equal(getattr(ca, name), getattr(cb, name)), name


def _pile(n: int, seed: int, ids: np.ndarray, params) -> State:
    """n spheres stacked in layers of seven (one in the middle, six around it 1.98 r out) inside
    the cylinder of PILE_CYLINDER, pressed into each other and into the wall, moving and
    spinning: most have several pair contacts. The radii are near the small class's (1.00 +-
    0.01), so that the layers fit; the classes, drawn at random, still pick the laws."""
    rng = np.random.default_rng(seed)
    r = params.classes.classes[0].radius
    ring = [(0.0, 0.0)] + [(1.98 * r * math.cos(a), 1.98 * r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 7)[:-1]]
    x = np.array([(px, py, r * (0.99 + 1.98 * layer)) for layer in range(math.ceil(n / 7)) for px, py in ring])[:n]
    x += rng.normal(0, 0.01 * r, x.shape)
    types = rng.integers(1, 3, n)
    rho = np.array([c.material.density for c in params.classes.classes])[types - 1]
    return State.spheres(x, r * rng.uniform(0.99, 1.01, n), rho, v=rng.normal(0, 0.05, (n, 3)),
                         omega=rng.normal(0, 50, (n, 3)), ids=ids, types=types)


def test_a_sorted_pile_differs_from_the_unsorted_one_by_round_off_only():
    """Here the forces on a particle are summed in another order. The size of a round-off-only
    difference is measured on the unsorted engine itself: the same pile with its ids relabelled
    walks its pairs (listed by id) in another order, which changes nothing but the order of the
    sums. The sorted run must be as close to the unsorted one as that, within a factor 10: two
    relabellings moved the spheres by 1.0e-17 and 1.7e-17 m (spins by 6.5e-11 and 5.8e-11 rad/s
    of 246), the sort by 1.3e-17 m (4.8e-11 rad/s), all round-off grown by the same dynamics over
    300 steps; a real error (a lost history, a force on the wrong particle) is orders beyond."""
    case = load_case(BIDISPERSE)
    params = derive(case)
    r = params.classes.classes[0].radius
    sc = dataclasses.replace(scene_from_case(case, params), walls=(floor(), CylinderWall("side", PILE_CYLINDER * r)),
                             skin=0.05 * case.particles.diameter)
    n = 60
    ids = np.random.default_rng(7).permutation(n) + 1
    runs = {}
    for name, sort_from, labels in (("plain", None, ids), ("relabelled", None, ids[::-1].copy()), ("sorted", 0, ids)):
        sim = Simulation(dataclasses.replace(sc, sort_from=sort_from), _pile(n, 3, labels, params))
        sim.advance(300)
        assert sim.neighbors.builds > 3 and sim.pair_term.last.i.size > n   # several contacts a particle
        runs[name] = sim.state
    assert not np.array_equal(runs["sorted"].origin, np.arange(n))
    for name in ("x", "v", "omega"):
        plain = runs["plain"]
        scale = np.abs(getattr(plain, name)).max()
        round_off = np.abs(getattr(runs["relabelled"], name) - getattr(plain, name)).max()
        # the floor: a few ulps of the largest value, in case both orders happened to round alike
        bound = 10 * max(round_off, 8 * np.finfo(float).eps * scale)
        diff = np.abs(_in_arrival_order(runs["sorted"], name) - getattr(plain, name)).max()
        assert diff <= bound, (name, diff, round_off)


def test_particles_inserted_into_a_sorted_run_come_after_the_others():
    """An insertion between sorts: the new particles (ids 8 and 7, falling freely above the
    stacks) join the sort at the rebuild it forces, get their wall history rows, and the frames
    list them after the six that came first, as an unsorted run does."""
    case = load_case(BIDISPERSE)
    params = derive(case)
    r2 = params.classes.classes[1].radius
    runs = {}
    for sort_from in (0, None):
        sc = dataclasses.replace(scene_from_case(case, params), walls=(floor(),), skin=1e-4 * case.particles.diameter,
                                 sort_from=sort_from)
        sim = Simulation(sc, _stacks(params))
        sim.run(100)
        new = State.spheres([[0.004, 0.003, 0.01], [-0.004, -0.003, 0.012]], r2, params.classes.classes[1].material.density,
                            v=[[0.0, 0.0, -0.5], [0.0, 0.0, -0.5]], ids=[8, 7], types=[2, 2])
        sim.step(new)
        sim.run(100)
        runs[sort_from] = sim
    a, b = runs[0], runs[None]
    assert not np.array_equal(a.state.origin, np.arange(8))
    assert list(atom_frame(a.state, np.zeros((3, 2))).ids) == [5, 2, 6, 1, 4, 3, 8, 7]
    for name in ("ids", "types", "x", "v", "omega", "force", "torque"):
        assert np.array_equal(_in_arrival_order(a.state, name), getattr(b.state, name)), name
    walls_a, walls_b = a.forces.terms[1].shear, b.forces.terms[1].shear
    assert walls_a.shape == (8, 1, 3) and np.array_equal(walls_a[a.state.arrival_order()], walls_b)
