"""Fast unit tests of the mini DEM (no LIGGGHTS): conservation laws, the neighbour list, the
contact history, the single collision against physics.kuwabara_kono_collision, only the
effects a case lists, and refusals."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from contactnet import physics
from contactnet.case import parse_case
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame
from contactnet.case.materials import RAPESEED
from contactnet.physics.parameters import derive
from contactnet.engines.minidem import forces as forces_module
from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.initial_state import OVERLAP_LIMIT_FRACTION, initial_state
from contactnet.engines.minidem.neighbors import NeighborList, brute_force_pairs, cell_list_pairs
from contactnet.engines.minidem.scene import Scene, refuse_unsupported, scene_from_case
from contactnet.engines.minidem.simulation import Simulation
from contactnet.engines.minidem.state import State
from contactnet.engines.minidem.walls import floor

R = 0.001                     # the paper's rapeseed: d = 2 mm
RHO = RAPESEED.density
PAIR = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
WALL = physics.contact_law("wall", RAPESEED, RAPESEED, R, 0.3, "paper")


def scene(dt: float, **kw) -> Scene:
    return Scene(dt=dt, pair_law=kw.pop("pair_law", PAIR), wall_law=kw.pop("wall_law", WALL),
                 density=RHO, skin=0.5 * R, **kw)


def small_case(**over: str) -> str:
    """A 40-sphere in-volume cylinder case; `over` replaces whole lines by key."""
    lines = {
        "effects": 'enabled = ["gravity", "walls", "friction"]',
        "model": 'model = "kuwabara_kono"',
        "vtk": "vtk = false",
        "count": "count = 40",
    }
    lines.update(over)
    return f"""
name = "tiny"
seed = 7
[particles]
{lines['count']}
diameter = 0.002
[container]
shape = "cylinder"
diameter_in_diameters = 6
height_in_diameters = 8
[filling]
method = "in_volume"
fill_height_in_diameters = 7.5
[contact]
{lines['model']}
effective_modulus = "paper"
[numerics]
timestep_rayleigh_fraction = 0.15
max_time = 0.5
[effects]
{lines['effects']}
[output]
{lines['vtk']}
"""


# --------------------------------------------------------------------------- single collisions

def head_on(kind: str, v: float, dt: float, law_pair=PAIR, law_wall=WALL):
    """Restitution, contact time and peak overlap of a head-on collision at relative speed v."""
    if kind == "pair":
        st = State.spheres([[-R, 0, 0], [R, 0, 0]], R, RHO, v=[[v / 2, 0, 0], [-v / 2, 0, 0]])
        sim = Simulation(scene(dt, pair_law=law_pair, wall_law=law_wall), st)
        overlap = lambda: 2 * R - np.linalg.norm(st.x[0] - st.x[1])  # noqa: E731
        speed = lambda: st.v[1, 0] - st.v[0, 0]                      # noqa: E731
    else:
        st = State.spheres([[0, 0, R]], R, RHO, v=[[0, 0, -v]])
        sim = Simulation(scene(dt, pair_law=law_pair, wall_law=law_wall, walls=(floor(),)), st)
        overlap = lambda: R - st.x[0, 2]                             # noqa: E731
        speed = lambda: st.v[0, 2]                                   # noqa: E731
    peak, steps = 0.0, 0
    while True:
        sim.step()
        ov = overlap()
        peak = max(peak, ov)
        if ov > 0:
            steps += 1
        elif steps:
            break
    return speed() / v, steps * dt, peak, st, sim


@pytest.mark.parametrize("kind", ["pair", "wall"])
@pytest.mark.parametrize("v", [0.01, 1.0, 5.0])
def test_head_on_collision_matches_the_reference_integrator(kind, v):
    law = PAIR if kind == "pair" else WALL
    ref = physics.kuwabara_kono_collision(law, v)
    dt = ref.contact_time / 1000.0
    e, tc, peak, *_ = head_on(kind, v, dt)
    # 0.5 %: the agreement the issue asks for; at dt = t_c/1000 the half-step velocity used in
    # the damping term gives errors of ~0.3 % at 5 m/s (measured 0.24 % for e), t_c is resolved to dt
    assert e == pytest.approx(ref.restitution, rel=5e-3)
    assert tc == pytest.approx(ref.contact_time, rel=5e-3)
    assert peak == pytest.approx(ref.peak_overlap, rel=5e-3)


def test_undamped_collision_conserves_energy_and_matches_hertz():
    law = dataclasses.replace(PAIR, gamman_ij=0.0, c=0.0)
    v = 1.0
    t_h = physics.hertz_contact_time(law, v)
    e, tc, peak, st, _ = head_on("pair", v, t_h / 2000.0, law_pair=law)
    # velocity Verlet is symplectic: the energy error after the contact is O(dt^2) ~ 1e-6
    assert st.kinetic_energy().sum() == pytest.approx(0.25 * st.mass[0] * v * v, rel=1e-5)
    assert e == pytest.approx(1.0, abs=1e-5)
    # exact Hertz time and peak overlap (PHYSICS.md); resolved to one step = 5e-4 t_H
    assert tc == pytest.approx(t_h, rel=1e-3)
    assert peak == pytest.approx(physics.hertz_peak_overlap(law, v), rel=1e-4)


# --------------------------------------------------------------------------- conservation

def cluster(n: int, seed: int) -> State:
    """n spheres on a jittered cubic lattice with spacing below 2R (all touching their
    neighbours) and random velocities and spins."""
    rng = np.random.default_rng(seed)
    side = math.ceil(n ** (1 / 3))
    grid = np.array([(a, b, c) for a in range(side) for b in range(side) for c in range(side)][:n], float)
    x = grid * 1.98 * R + rng.normal(0, 0.002 * R, (n, 3))
    return State.spheres(x, R, RHO, v=rng.normal(0, 0.05, (n, 3)), omega=rng.normal(0, 50, (n, 3)))


def test_momentum_is_conserved_and_contact_torques_balance():
    st = cluster(27, seed=3)
    sim = Simulation(scene(2e-6, friction=True, tangential_damping=True), st)
    p0 = (st.mass[:, None] * st.v).sum(0)
    most_contacts = 0
    for _ in range(300):
        sim.step()
        most_contacts = max(most_contacts, sim.pair_term.last.i.size)
        # total torque about the origin: contact forces act at one point for equal radii
        total = (np.cross(st.x, st.force) + st.torque).sum(0)
        scale = np.abs(st.force).sum() * R + 1e-30
        assert np.all(np.abs(total) <= 1e-9 * scale)   # round-off of sums over ~100 contacts
    p1 = (st.mass[:, None] * st.v).sum(0)
    # Newton's third law holds pair by pair, so only round-off remains (~1e-16 per step)
    assert np.all(np.abs(p1 - p0) <= 1e-12 * np.abs(st.mass[:, None] * st.v).sum())
    assert most_contacts > 20    # the test did exercise contacts (54 lattice bonds at the start)


# --------------------------------------------------------------------------- neighbours, history

@pytest.mark.parametrize("seed", range(5))
def test_cell_list_finds_the_same_pairs_as_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    x = rng.uniform(0, 0.02, (n, 3)) * rng.uniform(0.2, 1.0, 3)
    radius = rng.uniform(0.5, 1.5, n) * R
    skin = float(rng.uniform(0.0, 0.5)) * R
    a = set(zip(*cell_list_pairs(x, radius, skin)))
    b = set(zip(*brute_force_pairs(x, radius, skin)))
    assert a == b
    assert all(i < j for i, j in a)


def test_history_survives_rebuilds_exactly():
    def trajectory(force_rebuilds: bool) -> np.ndarray:
        st = cluster(8, seed=5)
        sim = Simulation(scene(2e-6, friction=True), st)
        for k in range(400):
            sim.step()
            if force_rebuilds and k % 7 == 0:
                # a rebuild with a shuffled particle order of the candidate list must change nothing
                sim.neighbors.update(st.x, st.radius, st.ids, force=True)
        return np.concatenate([st.x, st.v, st.omega])

    plain, rebuilt = trajectory(False), trajectory(True)
    assert np.array_equal(plain, rebuilt)


def test_history_is_carried_by_pair_key():
    x = np.array([[0, 0, 0], [1.9 * R, 0, 0], [0, 1.9 * R, 0]])
    ids = np.array([10, 4, 7])
    nl = NeighborList(0.5 * R)
    nl.update(x, np.full(3, R), ids, force=True)
    nl.pairs.shear[:] = np.arange(nl.pairs.n * 3, dtype=float).reshape(-1, 3)
    before = {(int(ids[i]), int(ids[j])): s.copy() for i, j, s in zip(nl.pairs.i, nl.pairs.j, nl.pairs.shear)}
    nl.update(x, np.full(3, R), ids, force=True)
    after = {(int(ids[i]), int(ids[j])): s for i, j, s in zip(nl.pairs.i, nl.pairs.j, nl.pairs.shear)}
    assert before.keys() == after.keys() and all(np.array_equal(before[k], after[k]) for k in before)
    assert all(a < b for a, b in before)   # lower id first: the shear sign is well defined


def test_neighbor_list_rebuilds_only_after_half_a_skin():
    nl = NeighborList(0.4 * R)
    x = np.array([[0.0, 0, 0], [3 * R, 0, 0]])
    nl.update(x, np.full(2, R), np.array([1, 2]))
    x[0, 0] += 0.19 * R
    assert not nl.update(x, np.full(2, R), np.array([1, 2]))
    x[0, 0] += 0.02 * R
    assert nl.update(x, np.full(2, R), np.array([1, 2]))


# --------------------------------------------------------------------------- only listed effects

def test_frictionless_case_never_calls_the_tangential_code(monkeypatch):
    calls = {"tangential": 0, "gravity": 0}
    real = forces_module.TangentialHistory.apply

    def counting(self, *a, **k):
        calls["tangential"] += 1
        return real(self, *a, **k)
    monkeypatch.setattr(forces_module.TangentialHistory, "apply", counting)
    case = parse_case(small_case(effects='enabled = ["gravity", "walls"]'))
    # the numpy terms: the tangential model is an object whose method the probe counts
    sc = dataclasses.replace(scene_from_case(case, derive(case)), backend="numpy")
    st = cluster(27, seed=1)
    st.x[:, 2] += R
    sim = Simulation(sc, st)
    sim.run(50)
    assert sim.pair_term.last.i.size > 0 and calls["tangential"] == 0
    assert sim.forces.names == ["pair_contact", "wall_contact", "gravity"]
    # and with friction the same counter moves: the probe does see the tangential code
    case_f = parse_case(small_case())
    sim_f = Simulation(dataclasses.replace(scene_from_case(case_f, derive(case_f)), backend="numpy"), cluster(27, seed=1))
    sim_f.run(5)
    assert calls["tangential"] > 0


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")
def test_compiled_loops_skip_the_tangential_branch_without_friction(monkeypatch):
    flags = []
    real = kernels.pair_forces

    def recording(*args):
        flags.append(args[16])        # the `tangential` switch of the compiled pair loop
        return real(*args)
    monkeypatch.setattr(kernels, "pair_forces", recording)
    for effects, expected in (('enabled = ["gravity", "walls"]', False), ('enabled = ["gravity", "walls", "friction"]', True)):
        case = parse_case(small_case(effects=effects))
        sim = Simulation(scene_from_case(case, derive(case)), cluster(27, seed=1))
        sim.run(20)
        # a spinning cluster without friction keeps its spins exactly: no torque was computed
        assert set(flags) == {expected} and (np.all(sim.state.torque == 0.0) != expected)
        flags.clear()


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")
def test_compiled_and_numpy_terms_give_the_same_motion():
    def run(backend: str) -> np.ndarray:
        st = cluster(27, seed=4)
        st.x[:, 2] += 0.999 * R        # the bottom layer presses into the floor
        sc = scene(2e-6, friction=True, tangential_damping=True, gravity=9.81, walls=(floor(),), backend=backend)
        sim = Simulation(sc, st)
        sim.run(300)
        return np.concatenate([st.x, st.v, st.omega])
    a, b = run("numpy"), run("compiled")
    scale = np.abs(a).max(axis=0)
    # same expressions, different summation order of the contact forces: round-off only
    assert np.all(np.abs(a - b) <= 1e-9 * scale)


def test_case_without_gravity_adds_nothing_for_it():
    case = parse_case(small_case(effects='enabled = ["walls", "friction"]'))
    sim = Simulation(scene_from_case(case, derive(case)), State.spheres([[0, 0, 0.005]], R, RHO))
    sim.run(100)
    assert "gravity" not in sim.forces.names
    # a lone sphere at rest away from the walls feels no force at all, and stays put
    assert np.all(sim.state.force == 0.0) and np.all(sim.state.v == 0.0)


# --------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("override, named", [
    ({"effects": 'enabled = ["gravity", "walls", "friction", "rolling_resistance"]'}, "rolling_resistance"),
    ({"model": 'model = "hertz_restitution"'}, "hertz_restitution"),
    ({"vtk": "vtk = true"}, "VTK"),
])
def test_unimplemented_features_are_refused_by_name(override, named):
    text = small_case(**override)
    if "rolling" in named:
        text = text.replace("diameter = 0.002", "diameter = 0.002\nrolling_friction = 0.05")
    case = parse_case(text)
    with pytest.raises(ContactnetError) as err:
        refuse_unsupported(case)
    assert named in err.value.what and err.value.fix


def initial_frame(x, radius=R, v=None) -> AtomFrame:
    x = np.asarray(x, float)
    n = len(x)
    return AtomFrame(0, np.arange(1, n + 1) * 10, x, np.full(n, radius),
                     velocities=np.zeros((n, 3)) if v is None else np.asarray(v, float))


def test_initial_file_refusals_name_the_particles():
    case = parse_case(small_case())
    geo = derive(case).geometry
    ok = [[0, 0, R], [2.5 * R, 0, R]]
    assert initial_state(initial_frame(ok), case, geo).n == 2
    # overlap 6 % of R > the 5 % limit
    deep = [[0, 0, R], [1.94 * R, 0, R], [0, 3 * R, R]]
    with pytest.raises(ContactnetError, match=r"id\(s\) 10, 20") as err:
        initial_state(initial_frame(deep), case, geo)
    assert f"{OVERLAP_LIMIT_FRACTION:.0%}" in err.value.what
    shallow = [[0, 0, R], [1.96 * R, 0, R]]     # 4 %: accepted
    assert initial_state(initial_frame(shallow), case, geo).n == 2
    with pytest.raises(ContactnetError, match=r"id\(s\) 20 .*outside"):
        initial_state(initial_frame([[0, 0, R], [geo.half_width, 0, R]]), case, geo)
    with pytest.raises(ContactnetError, match=r"NaN.*id\(s\) 30"):
        initial_state(initial_frame(ok + [[0, 5 * R, R]], v=[[0, 0, 0], [0, 0, 0], [np.nan, 0, 0]]), case, geo)


# --------------------------------------------------------------------------- run folder, insertion

def test_run_writes_a_run_folder_the_readers_take(tmp_path):
    from contactnet.engines.minidem import run
    from contactnet.io import read_atoms, read_contacts
    from contactnet.engines.run_folder import PAIR_KEYWORDS, read_record

    text = small_case().replace("vtk = false", "vtk = false\nevery = 0.05")
    case = parse_case(text)
    params = derive(case)
    rec = run(case, params, tmp_path, progress=False)
    assert rec.engine == "minidem" and rec.status == "settled" and rec.particles_final == 40
    assert read_record(tmp_path).steps == rec.steps
    assert (tmp_path / "scene.json").is_file() and (tmp_path / rec.extra["log"]).is_file()
    atoms_files = sorted((tmp_path / "post").glob("atoms_*.dump"))
    every = round(0.05 / params.timestep)
    steps = sorted(int(p.stem.split("_")[1]) for p in atoms_files)
    # step 0, every output.every, and the final frame
    assert steps[0] == 0 and steps[-1] == rec.steps and all(s % every == 0 for s in steps[:-1])
    final = read_atoms(atoms_files, frame="last")
    pairs = read_contacts(sorted((tmp_path / "post").glob("pairs_*.dump")), keywords=list(PAIR_KEYWORDS), frame="last")
    assert final.n == 40 and final.timestep == rec.steps
    # settled: everything rests on the floor inside the container, below the settling speed
    assert np.all(final.positions[:, 2] > 0.99 * R) and rec.max_speed < case.numerics.settle_max_speed
    # the pair dump holds only touching pairs, with their overlaps, each once
    assert pairs.n > 20 and np.all(pairs.delta > 0) and np.all(pairs.id_i != pairs.id_j)
    weight = 40 * final.radii[0] ** 3 * 4 / 3 * math.pi * RHO * case.gravity
    # at rest the net force on each sphere vanishes: the floor carries the weight (sum fz ~ 0)
    assert abs(final.columns["fz"].sum()) < 0.05 * weight


@pytest.mark.parametrize("method", ["centric", "dispersed"])
def test_rate_insertion_follows_the_filling(method):
    from contactnet.engines.minidem.insertion import Inserter
    # one by one on the axis, 2 mm spheres at 0.5 m/s leave room for at most 259/s (centric_rate_limit)
    rate = 500 if method == "dispersed" else 250
    text = small_case().replace('method = "in_volume"\nfill_height_in_diameters = 7.5',
                                f'method = "{method}"\nrate = {rate}\ninitial_speed = 0.5')
    case = parse_case(text)
    params = derive(case)
    ins = Inserter(case, params)
    st = State.empty()
    steps = int(0.04 / params.timestep)
    for step in range(steps):
        new = ins.due(step, st)
        if new is not None:
            st.append(new)
            st.x[-new.n:, 2] -= 0.02      # move them away, as falling would
    # the rate for 0.04 s, to within one insertion event
    assert abs(st.n - rate * 0.04) <= max(1, ins.per_event)
    assert np.all(st.v[:, 2] == -0.5) and len(set(st.ids)) == st.n
    geo = params.geometry
    rho = np.hypot(st.x[:, 0], st.x[:, 1])
    assert np.all(rho <= geo.insertion_half_width - R + 1e-12)
    if method == "centric":
        assert ins.per_event == 1.0 and np.all(rho <= 0.1 * 2 * R + 1e-12)   # on the axis (0.6 d inlet, all_in)
