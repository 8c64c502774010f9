"""The mini DEM's trajectory against a naive O(N^2) reference written here, step by step in
plain Python: the code path the engine had before its speed work (every pair in id order,
every wall per particle, the same expressions in the same order), kept only in this test.

The compiled engine must reproduce it to the last bit: the speed work (per-pair constants
computed at rebuild, the wall loop turned inside out, the compiled cell list) changed neither
an operation nor the order in which forces are added, and IEEE arithmetic without fastmath is
the same in numba, numpy and Python.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet import physics
from contactnet.case.materials import RAPESEED
from contactnet.physics.contact_law import kk_normal_force, mindlin_history_force
from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.insertion import Region, place_without_overlap
from contactnet.engines.minidem.neighbors import brute_force_pairs, numpy_cell_list_pairs
from contactnet.engines.minidem.scene import Scene
from contactnet.engines.minidem.simulation import Simulation
from contactnet.engines.minidem.state import State
from contactnet.engines.minidem.walls import CylinderWall, floor

R = 0.001
RHO = RAPESEED.density
PAIR = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper", tangential_damping=True)
WALL = physics.contact_law("wall", RAPESEED, RAPESEED, R, 0.3, "paper", tangential_damping=True)
CYLINDER = 2.97 * R     # the outer ring of pile() presses into it by 0.01 R
DT = 2e-6
G = 9.81


def contact(law, n, overlap, m_eff, r_eff, vr, s, h, dt):
    """One contact as the old kernels._contact computed it (same expressions, same order)."""
    nx, ny, nz = n
    vrx, vry, vrz = vr
    sx, sy, sz = s
    vn = vrx * nx + vry * ny + vrz * nz
    root_r = math.sqrt(r_eff)
    fn = float(kk_normal_force(law.kn_ij * root_r, law.gamman_ij * m_eff * root_r, overlap, -vn, True))
    tx = vrx - vn * nx + (ny * sz - nz * sy)
    ty = vry - vn * ny + (nz * sx - nx * sz)
    tz = vrz - vn * nz + (nx * sy - ny * sx)
    poly = math.sqrt(r_eff * overlap)
    gammat = law.gammat_ij * m_eff * poly
    out = mindlin_history_force(h[0], h[1], h[2], tx, ty, tz, nx, ny, nz, dt, law.kt_ij * poly, gammat,
                                law.friction, fn)
    return fn, [float(a) for a in out[:3]], [float(a) for a in out[3:]]


def reference_forces(st: State, pair_history: dict, wall_history: dict) -> tuple[np.ndarray, np.ndarray]:
    """Forces and torques of every pair (all N^2/2, in id order), then the floor and the
    cylinder per particle, then gravity."""
    x, v, w, rad, m = st.x, st.v, st.omega, st.radius, st.mass
    force, torque = np.zeros_like(x), np.zeros_like(x)
    order = np.argsort(st.ids)
    for a, i in enumerate(order):
        for j in order[a + 1:]:
            key = (int(st.ids[i]), int(st.ids[j]))
            dx, dy, dz = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
            rsq = dx * dx + dy * dy + dz * dz
            ri, rj = rad[i], rad[j]
            radsum = ri + rj
            if rsq >= radsum * radsum:
                pair_history.pop(key, None)
                continue
            r = math.sqrt(rsq)
            n = (dx / r, dy / r, dz / r)
            overlap = radsum - r
            cri, crj = ri - 0.5 * overlap, rj - 0.5 * overlap
            s = [cri * w[i, k] + crj * w[j, k] for k in range(3)]
            fn, ft, pair_history[key] = contact(PAIR, n, overlap, m[i] * m[j] / (m[i] + m[j]), ri * rj / (ri + rj),
                                                [v[i, k] - v[j, k] for k in range(3)], s,
                                                pair_history.get(key, [0.0, 0.0, 0.0]), DT)
            f = [fn * n[k] + ft[k] for k in range(3)]
            t = [n[1] * ft[2] - n[2] * ft[1], n[2] * ft[0] - n[0] * ft[2], n[0] * ft[1] - n[1] * ft[0]]
            for k in range(3):
                force[i, k] += f[k]
                force[j, k] -= f[k]
                torque[i, k] -= cri * t[k]
                torque[j, k] -= crj * t[k]
    for wall in ("floor", "cylinder"):
        for i in range(st.n):
            if wall == "floor":
                n, dist = (0.0, 0.0, 1.0), (x[i, 0] - 0.0) * 0.0 + (x[i, 1] - 0.0) * 0.0 + (x[i, 2] - 0.0) * 1.0
            else:
                rho = math.sqrt(x[i, 0] * x[i, 0] + x[i, 1] * x[i, 1])
                side = 1.0 if CYLINDER - rho > 0.0 else (-1.0 if CYLINDER - rho < 0.0 else 0.0)
                dist = abs(CYLINDER - rho)
                n = (-side * x[i, 0] / rho, -side * x[i, 1] / rho, 0.0)
            key = (wall, int(st.ids[i]))
            ri = rad[i]
            if not dist < ri:
                wall_history.pop(key, None)
                continue
            overlap = ri - dist
            cri = ri - 0.5 * overlap
            fn, ft, wall_history[key] = contact(WALL, n, overlap, m[i], ri, list(v[i]), [cri * w[i, k] for k in range(3)],
                                                wall_history.get(key, [0.0, 0.0, 0.0]), DT)
            for k in range(3):
                force[i, k] += fn * n[k] + ft[k]
            torque[i, 0] -= cri * (n[1] * ft[2] - n[2] * ft[1])
            torque[i, 1] -= cri * (n[2] * ft[0] - n[0] * ft[2])
            torque[i, 2] -= cri * (n[0] * ft[1] - n[1] * ft[0])
    force[:, 2] -= m * G
    return force, torque


def reference_run(st: State, steps: int) -> State:
    """Velocity Verlet as nve/sphere, with the forces above."""
    pair_history: dict = {}
    wall_history: dict = {}
    st.force, st.torque = reference_forces(st, pair_history, wall_history)
    half = 0.5 * DT
    for _ in range(steps):
        for _kick in range(2):
            for i in range(st.n):
                a, b = half / st.mass[i], half / st.inertia[i]
                for k in range(3):
                    st.v[i, k] += a * st.force[i, k]
                    st.omega[i, k] += b * st.torque[i, k]
            if _kick == 0:
                st.x += DT * st.v
                st.force, st.torque = reference_forces(st, pair_history, wall_history)
    return st


def pile(n: int, seed: int) -> State:
    """n spheres of slightly different radii packed into the cylinder above the floor, pressed
    together and against the walls, with random velocities and spins: sticking and sliding
    contacts, wall contacts and neighbour-list rebuilds within a few hundred steps. Ids are
    shuffled so that id order and index order differ."""
    rng = np.random.default_rng(seed)
    # hexagonal layers of 7 (centre and ring 1.98 R apart, 1 % overlaps) stacked 1.98 R apart
    per_layer = [(0.0, 0.0)] + [(1.98 * R * math.cos(a), 1.98 * R * math.sin(a))
                                for a in np.linspace(0, 2 * math.pi, 7)[:-1]]
    x = np.array([(px, py, R * (0.99 + 1.98 * layer)) for layer in range(math.ceil(n / 7))
                  for px, py in per_layer])[:n]
    x += rng.normal(0, 0.01 * R, x.shape)
    radius = R * rng.uniform(0.97, 1.03, n)
    return State.spheres(x, radius, RHO, v=rng.normal(0, 0.1, (n, 3)), omega=rng.normal(0, 100, (n, 3)),
                         ids=rng.permutation(np.arange(1, n + 1)) * 3)


STEPS = 250


@pytest.fixture(scope="module")
def reference() -> State:
    return reference_run(pile(24, seed=11), STEPS)


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("path", ["step by step", "compiled stretches"])
def test_compiled_engine_reproduces_the_naive_reference_to_the_last_bit(reference, path):
    sc = Scene(dt=DT, pair_law=PAIR, wall_law=WALL, density=RHO, skin=0.2 * R, gravity=G,
               walls=(floor(), CylinderWall("side", CYLINDER)), friction=True, tangential_damping=True)
    sim = Simulation(sc, pile(24, seed=11))
    if path == "step by step":
        sim.run(STEPS)
    else:
        sim.advance(100)           # two calls: a stretch ends and the next one starts mid-run
        sim.advance(STEPS - 100)
    assert sim.state.step == STEPS and sim.state.time == pytest.approx(STEPS * DT, rel=1e-12)
    assert sim.neighbors.builds > 2                    # the list was rebuilt along the way
    assert sim.pair_term.last.i.size > 10              # and contacts were exercised
    assert np.count_nonzero(sim.forces.terms[1].shear) > 0   # wall contacts with history
    for name in ("x", "v", "omega", "force", "torque"):
        assert np.array_equal(getattr(sim.state, name), getattr(reference, name)), name


@pytest.mark.parametrize("seed", range(3))
def test_numpy_cell_list_finds_the_same_pairs_as_brute_force(seed):
    """The fallback where numba is missing (the compiled one is tested in test_minidem.py)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 300))
    x = rng.uniform(0, 0.02, (n, 3)) * rng.uniform(0.2, 1.0, 3)
    radius = rng.uniform(0.5, 1.5, n) * R
    skin = float(rng.uniform(0.0, 0.5)) * R
    assert set(zip(*numpy_cell_list_pairs(x, radius, skin))) == set(zip(*brute_force_pairs(x, radius, skin)))


def test_in_volume_placement_does_not_keep_the_candidate_samples():
    """Each placed sphere once kept a view into its whole sample of `attempts` candidates alive
    (24 bytes x attempts per sphere: 1.4 GB for 30k spheres at 2000 attempts)."""
    import tracemalloc
    count, attempts = 500, 2000
    region = Region("cylinder", 0.05, (0.0, 0.05), R)      # 0.4 % by volume: the first try fits
    tracemalloc.start()
    try:
        _, placed = place_without_overlap(np.random.default_rng(3), region, np.full(count, R), np.zeros((0, 3)),
                                          np.zeros(0), attempts)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(placed) == count
    # the kept views would hold count x attempts x 24 B = 24 MB; what is needed is one sample
    # (48 kB), the placed centres and the grid (well under 1 MB): 8 MB separates the two widely
    assert peak < 8e6


@pytest.mark.parametrize("method", ["centric", "dispersed"])
def test_time_loop_in_stretches_takes_the_steps_of_the_one_by_one_loop(tmp_path, method):
    """The engine's time loop advances in compiled stretches between events (insertions, frames,
    checks); the loop it replaced took every step in Python, asking the inserter at each. Both
    must leave the same particles, to the last bit, with insertions under way."""
    from contactnet.case import parse_case
    from contactnet.physics.parameters import derive
    from contactnet.engines.minidem import simulate
    from contactnet.engines.minidem.insertion import Inserter
    from contactnet.engines.minidem.scene import scene_from_case
    case = parse_case(f"""
name = "stretches"
seed = 5
[particles]
count = 30
diameter = 0.002
[container]
shape = "cylinder"
diameter_in_diameters = 6
height_in_diameters = 8
[filling]
method = "{method}"
rate = {3000 if method == "dispersed" else 250}
initial_speed = 0.5
[numerics]
timestep_rayleigh_fraction = 0.15
max_time = 0.02
check_interval = 0.003
[effects]
enabled = ["gravity", "walls", "friction"]
[output]
every = 0.007
""")
    params = derive(case)
    result = simulate(case, params, tmp_path, scene_from_case(case, params), State.empty(), Inserter(case, params),
                      case.particles.count, progress=False)
    # the old loop, one Python step each
    sim = Simulation(scene_from_case(case, params), State.empty())
    inserter = Inserter(case, params)
    sim.state.append(inserter.due(0, sim.state))
    sim.set_up()
    while sim.state.step < params.max_steps:
        sim.step(inserter.due(sim.state.step, sim.state) if sim.state.step else None)
    got, want = result.sim.state, sim.state
    assert got.step == want.step == params.max_steps and got.n == want.n > 1   # insertions happened
    for name in ("ids", "x", "v", "omega"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("friction", [False, True])
def test_compiled_stretches_without_walls_or_gravity_match_the_steps(friction):
    """The scenes the reference above does not cover: no walls, no gravity, with and without
    friction; advance and run must still take the same steps to the last bit."""
    def moved(stretches: bool) -> State:
        st = pile(14, seed=2)
        sc = Scene(dt=DT, pair_law=PAIR, wall_law=WALL, density=RHO, skin=0.2 * R, friction=friction)
        sim = Simulation(sc, st)
        sim.set_up()
        assert sim.pair_term.last.i.size > 10       # the pile starts pressed together
        sim.advance(150) if stretches else sim.run(150)
        assert sim.neighbors.builds > 1
        return st
    a, b = moved(True), moved(False)
    assert np.any(a.x != pile(14, seed=2).x)
    for name in ("x", "v", "omega"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # without friction no torque is ever computed: the spins are those the pile started with
    assert np.array_equal(a.omega, pile(14, seed=2).omega) != friction
