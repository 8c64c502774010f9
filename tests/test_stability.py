"""Hard cases that must stay numerically stable, in BOTH engines.

Every case checks: no NaN, no lost particles, energy bounded (it never grows in these
dissipative systems beyond a stated tolerance), and a clear error where the input is beyond
the limit. Scenes are a few explicitly placed particles run through the runner
(contactnet.engines.run_case with an initial particle file); everything is generated in tmp_path.

Tolerances used throughout:
- PRINT_RTOL: dumps print %g, 6 significant digits, so a kinetic energy read back carries a
  relative error of about 2 x 5e-6 per velocity component; 1e-4 bounds it with margin.
- Energy "does not grow": E(t) <= E(0) (1 + ENERGY_RTOL). Velocity Verlet's energy error in a
  Hertz contact at dt <= 0.15 t_R is below 1e-3 of the impact energy (test_stability measures
  |e^2 - 1| of an undamped collision below that), so ENERGY_RTOL = 1e-3 is the integrator's
  bound; any instability grows energy by orders of magnitude.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from contactnet import physics
from contactnet.case import parse_case
from contactnet.cli import main as cli_main
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive
from contactnet.study.grid import damping_for_restitution, scale_stiffness
from contactnet.study.scenes import (ExplicitParticles, atom_frames, explicit_case, head_on, kinetic_energy, pair_gap,
                                     run_explicit)

PRINT_RTOL = 1e-4
ENERGY_RTOL = 1e-3
# Relative tolerance on restitution against the exact KK collision (see test_pair_impact_at_10_m_s)
RESTITUTION_RTOL = 0.20
D = 0.002
R = D / 2.0
RHO = 1050.0


def _minidem_available() -> bool:
    try:
        from contactnet.engines import minidem  # noqa: F401
        return hasattr(minidem, "run")
    except ImportError:
        return False


ENGINES = [
    pytest.param("liggghts", marks=pytest.mark.liggghts),
    pytest.param("minidem", marks=pytest.mark.skipif(not _minidem_available(), reason="mini DEM not available")),
]


def base_case(width_in_diameters: float = 6.0, height_in_diameters: float = 10.0, shape: str = "cuboid",
              effects: str = '"walls", "friction"', dt_fraction: float = 0.15, count: int = 2,
              extra: str = ""):
    """A small rapeseed case (the paper's material and formulas) as parsed TOML."""
    width_key = "side_in_diameters" if shape == "cuboid" else "diameter_in_diameters"
    text = f"""
name = "stability"
seed = 15485863
[particles]
count = {count}
diameter = {D}
material = "rapeseed"
friction = 0.3
[container]
shape = "{shape}"
{width_key} = {width_in_diameters}
height_in_diameters = {height_in_diameters}
[filling]
method = "in_volume"
fill_height_in_diameters = {height_in_diameters - 0.5}
[contact]
model = "kuwabara_kono"
effective_modulus = "paper"
[numerics]
timestep_rayleigh_fraction = {dt_fraction}
max_time = 2
{extra}
[effects]
enabled = [{effects}]
"""
    return parse_case(text, "stability.toml")


def run_scene(case, particles: ExplicitParticles, tmp_path: Path, engine: str, duration: float, frames: int = 200,
              effects=None):
    """Run explicit particles for `duration` with about `frames` frames; return (case, frames)."""
    dt = derive(case, check_timestep=False).timestep
    every = max(dt, duration / frames)
    c = explicit_case(case, len(particles.positions), effects=effects, duration=duration, frame_every=every)
    run_explicit(c, particles, tmp_path / "run", engine)
    return c, atom_frames(tmp_path / "run")


def assert_sane(frames, n: int, case) -> None:
    """No NaN anywhere, every particle present in every frame, and inside the container box."""
    geo = derive(case, check_timestep=False).geometry
    box = np.array(geo.box)
    assert frames, "the run wrote no frames"
    for f in frames:
        assert f.n == n, f"step {f.timestep}: {f.n} of {n} particles"
        assert np.isfinite(f.positions).all() and np.isfinite(f.velocities).all(), f"NaN at step {f.timestep}"
        assert (f.positions >= box[:, 0]).all() and (f.positions <= box[:, 1]).all(), \
            f"a particle left the box at step {f.timestep}"


def total_energy(frame, case) -> float:
    """Kinetic energy plus gravitational potential m g z (when gravity acts)."""
    ke = kinetic_energy(frame, case.particles.material.density)
    if case.has("gravity"):
        m = 4.0 / 3.0 * math.pi * frame.radii ** 3 * case.particles.material.density
        ke += float(np.sum(m * case.gravity * frame.positions[:, 2]))
    return ke


def assert_energy_bounded(frames, case, reference: float | None = None) -> None:
    """E(t) <= E(0) (1 + ENERGY_RTOL) in every frame (see the module docstring)."""
    e0 = total_energy(frames[0], case) if reference is None else reference
    scale = abs(e0) if e0 != 0 else 1.0
    for f in frames[1:]:
        e = total_energy(f, case)
        assert e <= e0 + (ENERGY_RTOL + PRINT_RTOL) * scale, \
            f"energy grew from {e0:.6g} J to {e:.6g} J at step {f.timestep}"


def contact_force_along_normal(frame) -> float:
    """Force on particle 0 projected on the unit vector from 0 to 1: <= 0 means repulsion."""
    n = frame.positions[1] - frame.positions[0]
    n /= np.linalg.norm(n)
    f0 = np.array([frame.columns[k][0] for k in ("fx", "fy", "fz")])
    return float(np.dot(f0, n))


def centre(case) -> tuple[float, float, float]:
    return (0.0, 0.0, derive(case, check_timestep=False).geometry.height / 2.0)


# --------------------------------------------------------------------------- 10 m/s impacts

@pytest.mark.parametrize("engine", ENGINES)
def test_pair_impact_at_10_m_s(engine, tmp_path):
    case = base_case(effects="", dt_fraction=0.1)
    p = derive(case)
    # the time step must be inside the limit at 10 m/s for this to be a fair stability test
    assert p.timestep < physics.timestep_limit([p.pair], case.particles.material, R, 10.0).limit
    exact = physics.kuwabara_kono_collision(p.pair, 10.0)
    start = head_on(R, 10.0, 0.05 * R, centre(case))
    c, frames = run_scene(case, start, tmp_path, engine, 0.05 * R / 10.0 + 3.0 * exact.contact_time, effects=())
    assert_sane(frames, 2, c)
    assert_energy_bounded(frames, c)
    last = frames[-1]
    assert pair_gap(last) > 0, "the spheres did not separate"
    v_rel = float(np.dot(last.velocities[1] - last.velocities[0], [1.0, 0.0, 0.0]))
    # restitution near the exact KK value. Both engines' error in e is first order in dt (the
    # damping uses the half-step velocity): measured 4 % at 0.1 t_R and 0.67 m/s, 12.5 % at
    # 10 m/s (shorter contact) with LIGGGHTS; 20 % bounds it while catching any blow-up
    assert v_rel / 10.0 == pytest.approx(exact.restitution, rel=RESTITUTION_RTOL)


@pytest.mark.parametrize("engine", ENGINES)
def test_wall_impact_at_10_m_s(engine, tmp_path):
    case = base_case(effects='"walls"', dt_fraction=0.1)
    p = derive(case)
    assert p.timestep < physics.timestep_limit([p.pair, p.wall], case.particles.material, R, 10.0).limit
    exact = physics.kuwabara_kono_collision(p.wall, 10.0)
    z0 = R + 0.05 * R
    start = ExplicitParticles(np.array([[0.0, 0.0, z0]]), np.array([[0.0, 0.0, -10.0]]), R)
    c, frames = run_scene(case, start, tmp_path, engine, 0.05 * R / 10.0 + 3.0 * exact.contact_time,
                          effects=("walls",))
    assert_sane(frames, 1, c)
    assert_energy_bounded(frames, c)
    last = frames[-1]
    assert last.positions[0, 2] > R, "the sphere is still in the floor"
    # the first-order error of the pair impact (see there)
    assert last.velocities[0, 2] / 10.0 == pytest.approx(exact.restitution, rel=RESTITUTION_RTOL)


# --------------------------------------------------------------------------- the largest allowed step

def _case_file(tmp_path: Path, dt: float) -> Path:
    """The pile case with an explicit time step, as a file for the CLI."""
    text = base_case().text.replace("timestep_rayleigh_fraction = 0.15", f"timestep = {dt!r}")
    path = tmp_path / "limit.toml"
    path.write_text(text.replace('"walls", "friction"', '"gravity", "walls", "friction"'))
    return path


def _loose_grid(n_side: int, layers: int, spacing: float, z0: float) -> np.ndarray:
    xs = (np.arange(n_side) - (n_side - 1) / 2.0) * spacing
    return np.array([(x, y, z0 + k * spacing) for k in range(layers) for x in xs for y in xs])


@pytest.mark.parametrize("engine", ENGINES)
def test_largest_allowed_timestep_is_stable(engine, tmp_path):
    probe = parse_case(_case_file(tmp_path, 1e-6).read_text(), "limit.toml")
    limit = derive(probe).timestep_limit.limit
    case = parse_case(_case_file(tmp_path, limit).read_text(), "limit.toml")
    derive(case)    # exactly at the limit: allowed
    rng = np.random.default_rng(5)
    pos = _loose_grid(3, 3, 1.2 * D, 2.0 * D) + rng.uniform(-0.05, 0.05, (27, 3)) * D
    start = ExplicitParticles(pos, np.zeros_like(pos), R)
    c, frames = run_scene(case, start, tmp_path, engine, 0.1, frames=50)
    assert_sane(frames, 27, c)
    assert_energy_bounded(frames, c)
    assert frames[-1].positions[:, 2].min() > 0.9 * R, "a sphere sank through the floor"


def test_one_step_above_the_limit_is_refused_by_check(tmp_path, capsys):
    probe = parse_case(_case_file(tmp_path, 1e-6).read_text(), "limit.toml")
    lim = derive(probe).timestep_limit
    path = _case_file(tmp_path, lim.limit * (1.0 + 1e-6))
    assert cli_main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "stability limit" in err and f"{lim.limit:.4g}" in err
    assert "velocity Verlet" in err          # the reason, not just the number
    assert "numerics.timestep" in err        # where: the key to change


# --------------------------------------------------------------------------- overdamped contact

def overdamped_case(dt_fraction: float):
    """Rapeseed with B x 100 (e ~ 1e-4 at 0.67 m/s, contact time ~12 ms, 50x the elastic one)."""
    base = base_case(effects="", dt_fraction=dt_fraction)
    p = base.particles
    return base.with_changes(particles=replace(p, material=replace(p.material,
                                                                   bulk_viscosity=100 * p.material.bulk_viscosity)))


def damping_rate_limit(case, v: float) -> float:
    """The largest step an explicit integrator takes through the damping term: the relative
    deceleration rate is gamma = gamman_ij sqrt(R* x) (LIGGGHTS hertz/stiffness), largest at the
    peak overlap, and an explicit update of dv/dt = -gamma v is stable only for gamma dt < 2."""
    law = derive(case, check_timestep=False).pair
    x_max = physics.kuwabara_kono_collision(law, v).peak_overlap
    return 2.0 / (law.gamman_ij * math.sqrt(law.R_star * x_max))


@pytest.mark.parametrize("engine", ENGINES)
def test_overdamped_contact_separates_without_attraction(engine, tmp_path):
    v = 0.67                                     # the smoke cases' typical impact speed
    # 0.02 t_R keeps gamma dt ~ 1 at the peak overlap, inside the damping limit gamma dt < 2
    # (see test_damping_limit_of_the_step_is_refused_by_the_checker)
    case = overdamped_case(0.02)
    assert derive(case).timestep < 0.6 * damping_rate_limit(case, v)
    exact = physics.kuwabara_kono_collision(derive(case).pair, v)
    start = head_on(R, v, 0.05 * R, centre(case))
    c, frames = run_scene(case, start, tmp_path, engine, 0.05 * R / v + 1.5 * exact.contact_time,
                          frames=300, effects=())
    assert_sane(frames, 2, c)
    assert_energy_bounded(frames, c)
    peak = max(-pair_gap(f) for f in frames)
    for f in frames:
        # limitForce: the force on 0 points away from 1 or vanishes, never towards it.
        # Tolerance: %g of a force of up to k x^1.5 ~ 1e-2 N: 1e-7 N
        assert contact_force_along_normal(f) <= 1e-7, f"attraction at step {f.timestep}"
    last = frames[-1]
    v_rel = float(np.dot(last.velocities[1] - last.velocities[0], [1.0, 0.0, 0.0]))
    assert v_rel >= 0.0, "the spheres still approach or are pulled together: sticking"
    # after 1.5 exact contact times the overlap is gone or nearly (the exact release overlap
    # is tiny): below 1 % of the peak overlap
    assert -pair_gap(last) < 0.01 * peak


def test_damping_limit_of_the_step_is_refused_by_the_checker():
    """B x 100 at 0.15 t_R: gamma dt ~ 7 at the peak overlap, so the explicit damping update is
    unstable (LIGGGHTS loses both particles and stops with 'Atom types must start from 1 for
    granular simulations'); the checker should refuse this step with the damping limit."""
    case = overdamped_case(0.15)
    assert derive(case, check_timestep=False).timestep > damping_rate_limit(case, 0.67)
    with pytest.raises(ContactnetError, match="stability limit"):
        derive(case)


# --------------------------------------------------------------------------- a settled pile held for 1 s

PILE_COUNT = 15
PILE_SETTLE_SPEED = 2e-4     # m/s: far below the case default, so the pile is at rest, not slowing


@pytest.fixture(scope="module")
def settled_pile(tmp_path_factory):
    """A function engine -> (case, last atoms dump) of a 15-sphere pile that engine filled
    in-volume in a 3 d box and ran until every sphere moved slower than PILE_SETTLE_SPEED."""
    from contactnet.engines import run_case
    cache: dict[str, tuple] = {}
    case = base_case(width_in_diameters=3.0, height_in_diameters=8.0, effects='"gravity", "walls", "friction"',
                     count=PILE_COUNT, extra=f"settle_max_speed = {PILE_SETTLE_SPEED}")

    def pile(engine: str):
        if engine not in cache:
            d = tmp_path_factory.mktemp(f"pile_{engine}")
            rec = run_case(case, d / "run", engine=engine, force=True, progress=False)
            assert rec.status == "settled", f"{engine}: the pile did not settle ({rec.message})"
            dumps = sorted((d / "run" / "post").glob("atoms_*.dump"), key=lambda q: int(q.stem.split("_")[-1]))
            cache[engine] = (case, dumps[-1])
        return cache[engine]
    return pile


@pytest.mark.parametrize("engine", ENGINES)
def test_settled_pile_held_one_second(engine, settled_pile, tmp_path):
    from contactnet.engines import run_case
    case, last_dump = settled_pile(engine)
    held = explicit_case(case, PILE_COUNT, duration=1.0, frame_every=0.1)
    run_case(held, tmp_path / "run", engine=engine, np=1, initial=last_dump, force=True, progress=False)
    frames = atom_frames(tmp_path / "run")
    assert_sane(frames, PILE_COUNT, held)
    m = 4.0 / 3.0 * math.pi * R ** 3 * RHO
    ke = [kinetic_energy(f, RHO) for f in frames]
    # Does not grow: never above its start plus the kinetic energy of every sphere moving at the
    # settling threshold (measured: it falls, from 2e-14 J to ~5e-15 J; an instability grows
    # by decades within a few steps)
    assert max(ke[1:]) <= ke[0] + PILE_COUNT * 0.5 * m * PILE_SETTLE_SPEED ** 2
    creep = np.abs(frames[-1].positions - frames[0].positions).max()
    # creep below a quarter of the distance a sphere moving steadily at the settling threshold
    # would cover in 1 s (0.025 d); measured 0.0015 d (mini DEM) and 0.012 d (LIGGGHTS, 40 spheres)
    assert creep < 0.25 * PILE_SETTLE_SPEED * 1.0, f"the pile crept {creep / D:.3g} d in 1 s"


# --------------------------------------------------------------------------- initial overlaps

def _overlapping_pair(case, overlap):
    c0 = np.array(centre(case))
    pos = np.stack([c0 - [R - overlap / 2, 0, 0], c0 + [R - overlap / 2, 0, 0]])
    return ExplicitParticles(pos, np.zeros_like(pos), R)


@pytest.mark.parametrize("engine", ENGINES)
def test_initial_overlap_of_ten_percent_is_refused_alike(engine, tmp_path):
    # both engines check an initial set with engines.initial_set: an overlap beyond
    # OVERLAP_LIMIT_FRACTION (5 %) is refused clearly, naming the particles and the limit
    case = base_case(effects='"walls", "friction"')
    with pytest.raises(ContactnetError) as info:
        run_scene(case, _overlapping_pair(case, 0.1 * R), tmp_path, engine, 1e-3)
    assert "overlap" in info.value.what and "1, 2" in info.value.what and "5%" in info.value.what
    assert info.value.fix


@pytest.mark.liggghts
def test_initial_overlap_below_the_limit_is_separated_by_liggghts(tmp_path):
    engine = "liggghts"
    case = base_case(effects='"walls", "friction"')
    overlap = 0.04 * R          # accepted: below OVERLAP_LIMIT_FRACTION (5 %)
    start = _overlapping_pair(case, overlap)
    law = derive(case).pair
    # LIGGGHTS separates them: the stored elastic energy 2/5 k x^(5/2) is the most they can take
    stored = 0.4 * law.k * overlap ** 2.5
    c, frames = run_scene(case, start, tmp_path, engine, 2e-3, effects=("walls", "friction"))
    assert_sane(frames, 2, c)
    assert_energy_bounded(frames[1:], c, reference=stored)
    assert pair_gap(frames[-1]) > 0, "the spheres did not separate"
    v_max = math.sqrt(2 * stored / law.M_star)    # every bit of stored energy into relative motion
    rel = max(float(np.linalg.norm(f.velocities[1] - f.velocities[0])) for f in frames)
    assert rel <= v_max * (1 + PRINT_RTOL)


# --------------------------------------------------------------------------- pole and symmetric stack

@pytest.mark.parametrize("engine", ENGINES)
def test_sphere_exactly_above_another(engine, tmp_path):
    case = base_case(effects='"gravity", "walls", "friction"')
    static = physics.static_overlap(derive(case).wall, 2 * 4.0 / 3.0 * math.pi * R ** 3 * RHO * 9.81)
    pos = np.array([[0.0, 0.0, R - static], [0.0, 0.0, 3 * R + 0.02 * R]])
    start = ExplicitParticles(pos, np.zeros_like(pos), R)
    c, frames = run_scene(case, start, tmp_path, engine, 0.05, frames=50)
    assert_sane(frames, 2, c)
    assert_energy_bounded(frames, c)
    # the pole is an unstable equilibrium, but nothing breaks the symmetry: no lateral drift
    # beyond the dumps' printing resolution (6 digits of a 1e-3..1e-2 m coordinate: 1e-8 m)
    assert np.abs(frames[-1].positions[:, :2]).max() < 1e-8
    assert frames[-1].positions[1, 2] > frames[-1].positions[0, 2] + 1.9 * R


@pytest.mark.parametrize("engine", ENGINES)
def test_symmetric_stack_stays_symmetric(engine, tmp_path):
    # a 2 d square box holds four spheres in a square on the floor, each touching two walls and
    # two neighbours, so the base cannot splay (on an open floor it does: mu = 0.3 is too little)
    case = base_case(width_in_diameters=2.0, effects='"gravity", "walls", "friction"')
    # four spheres in a square on the floor (touching neighbours) and one on top in the hollow
    h = R * math.sqrt(2.0)           # the top centre sits at R + h above the square's centres
    base = [(sx * R, sy * R, R) for sx in (-1, 1) for sy in (-1, 1)]
    pos = np.array(base + [(0.0, 0.0, R + h + 0.01 * R)])
    start = ExplicitParticles(pos, np.zeros_like(pos), R)
    c, frames = run_scene(case, start, tmp_path, engine, 0.05, frames=50)
    assert_sane(frames, 5, c)
    assert_energy_bounded(frames, c)
    last = frames[-1].positions
    # the top stays on the axis (printing resolution 1e-8 m) and the base stays mirror-symmetric
    assert np.abs(last[4, :2]).max() < 1e-8
    radial = np.hypot(last[:4, 0], last[:4, 1])
    assert radial.max() - radial.min() < 1e-8
    assert last[4, 2] > last[:4, 2].max() + R     # still on top


# --------------------------------------------------------------------------- a 1.5 d wide container

@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("count", [1, 2])
def test_narrow_container_zero_gravity(engine, count, tmp_path):
    case = base_case(width_in_diameters=1.5, height_in_diameters=4.0, effects='"walls", "friction"')
    z = derive(case).geometry.height / 2.0
    if count == 1:
        pos = np.array([[0.0, 0.0, z]])
        vel = np.array([[0.3, 0.2, 0.1]])
    else:
        pos = np.array([[0.0, 0.0, z - 1.1 * R], [0.0, 0.0, z + 1.1 * R]])
        vel = np.array([[0.3, 0.0, 0.2], [-0.2, 0.3, -0.2]])
    start = ExplicitParticles(pos, vel, R)
    c, frames = run_scene(case, start, tmp_path, engine, 0.05, frames=100, effects=("walls", "friction"))
    assert_sane(frames, count, c)
    assert_energy_bounded(frames, c)
    half = derive(case).geometry.half_width
    for f in frames:
        # inside the walls, up to the deepest wall overlap seen at these speeds (< 5 % R)
        assert np.abs(f.positions[:, :2]).max() <= half - R + 0.05 * R


# --------------------------------------------------------------------------- very soft, very stiff

@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("stiffness", [0.01, 100.0])
def test_very_soft_and_very_stiff_at_their_own_safe_steps(engine, stiffness, tmp_path, request):
    base = base_case(effects="", dt_fraction=0.15)
    v = 0.67
    case = scale_stiffness(base, stiffness, damping_for_restitution(base, stiffness, v))
    p = derive(case)      # refuses the step if it were above this material's own limit
    assert p.timestep == pytest.approx(0.15 * p.rayleigh_time)
    exact = physics.kuwabara_kono_collision(p.pair, v)
    start = head_on(R, v, 0.05 * R, centre(case))
    c, frames = run_scene(case, start, tmp_path, engine, 0.05 * R / v + 3.0 * exact.contact_time, effects=())
    assert_sane(frames, 2, c)
    assert_energy_bounded(frames, c)
    last = frames[-1]
    assert pair_gap(last) > 0
    v_rel = float(np.dot(last.velocities[1] - last.velocities[0], [1.0, 0.0, 0.0]))
    # the rescaled damping keeps e; the engines' first-order error at 0.15 t_R: ~6 % (study probe)
    assert v_rel / v == pytest.approx(exact.restitution, rel=RESTITUTION_RTOL)
