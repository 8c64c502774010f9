"""Regression tests of the mini DEM against LIGGGHTS 3.8.0 (and physics.kuwabara_kono_collision):
head-on and oblique collisions, static Hertz balance, settling of one particle set.

Each LIGGGHTS run here is a tiny deck rendered in the test from the same ContactLaw numbers the
engines use (kn_ij, kt_ij, gamman_ij, gammat_ij, friction), reading the initial particles from a
data file and printing positions, velocities and spins every N steps with 15 significant digits
(fix print), which the per-step contact time and peak overlap need.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from contactnet import physics
from contactnet.case.materials import RAPESEED
from contactnet.physics import ContactLaw
from contactnet.engines.minidem.scene import Scene
from contactnet.engines.minidem.simulation import Simulation
from contactnet.engines.minidem.state import State
from contactnet.engines.minidem.walls import CylinderWall, PlaneWall, floor


R = 0.001
RHO = RAPESEED.density
PAIR = physics.contact_law("pair", RAPESEED, RAPESEED, R, 0.3, "paper")
WALL = physics.contact_law("wall", RAPESEED, RAPESEED, R, 0.3, "paper")
G = 9.81


def _matrix(pair: float, wall: float) -> str:
    # type 1 = particles, type 2 = walls: (1,1) pair, (1,2) = (2,1) wall, (2,2) unused
    return f"2 {pair:.17g} {wall:.17g} {wall:.17g} {wall:.17g}"


def liggghts_trajectory(workdir: Path, st: State, dt: float, steps: int, every: int = 1,
                        pair: ContactLaw = PAIR, wall: ContactLaw = WALL, walls: tuple[str, ...] = (),
                        gravity: float | None = None, damping: bool = False) -> np.ndarray:
    """Run LIGGGHTS on the particles of `st` and return (frames, n, 9) = x, v, omega every
    `every` steps (frame k is step (k+1)*every)."""
    workdir.mkdir(parents=True, exist_ok=True)
    lo, hi = st.x.min(0) - 0.01, st.x.max(0) + 0.01
    lo[2] = min(lo[2], -0.002)
    atoms = "\n".join(f"{i} 1 {2 * r:.17g} {RHO:.17g} {x[0]:.17g} {x[1]:.17g} {x[2]:.17g}"
                      for i, r, x in zip(st.ids, st.radius, st.x))
    vels = "\n".join(f"{i} " + " ".join(f"{c:.17g}" for c in (*v, *w)) for i, v, w in zip(st.ids, st.v, st.omega))
    (workdir / "data.txt").write_text(
        f"mini DEM regression\n\n{st.n} atoms\n2 atom types\n\n{lo[0]} {hi[0]} xlo xhi\n{lo[1]} {hi[1]} ylo yhi\n"
        f"{lo[2]} {hi[2]} zlo zhi\n\nAtoms\n\n{atoms}\n\nVelocities\n\n{vels}\n")
    model = "model hertz/stiffness tangential history"
    wall_fixes = "\n".join(f"fix w{k} all wall/gran {model} primitive type 2 {w} tangential_damping on limitForce on"
                           for k, w in enumerate(walls))
    variables, names = [], []
    for n, i in enumerate(st.ids):
        for q in ("x", "y", "z", "vx", "vy", "vz"):
            variables.append(f"variable {q}{n} equal {q}[{i}]")
            names.append(f"${{{q}{n}}}")
        for c, q in enumerate(("wx", "wy", "wz"), start=1):
            variables.append(f"variable {q}{n} equal c_om[{i}][{c}]")
            names.append(f"${{{q}{n}}}")
    deck = f"""atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data data.txt
neighbor {0.5 * R} bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype {RAPESEED.youngs_modulus} {RAPESEED.youngs_modulus}
fix m2 all property/global poissonsRatio peratomtype {RAPESEED.poisson_ratio} {RAPESEED.poisson_ratio}
fix m3 all property/global coefficientFriction peratomtypepair {_matrix(pair.friction, wall.friction)}
fix m4 all property/global kn peratomtypepair {_matrix(pair.kn_ij, wall.kn_ij)}
fix m5 all property/global kt peratomtypepair {_matrix(pair.kt_ij, wall.kt_ij)}
fix m6 all property/global gamman peratomtypepair {_matrix(pair.gamman_ij, wall.gamman_ij)}
fix m7 all property/global gammat peratomtypepair {_matrix(pair.gammat_ij if damping else 0.0, wall.gammat_ij if damping else 0.0)}
pair_style gran {model} tangential_damping on limitForce on
pair_coeff * *
timestep {dt:.17g}
{wall_fixes}
{f'fix grav all gravity {gravity:.17g} vector 0 0 -1' if gravity else ''}
fix integr all nve/sphere
compute om all property/atom omegax omegay omegaz
{chr(10).join(variables)}
fix out all print {every} "{' '.join(names)}" file traj.txt screen no title none
thermo {max(steps, 1)}
run {steps}
"""
    (workdir / "in.deck").write_text(deck)
    proc = subprocess.run(["liggghts", "-in", "in.deck", "-log", "log.liggghts"], cwd=workdir,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    data = np.loadtxt(workdir / "traj.txt", ndmin=2)
    return data.reshape(data.shape[0], st.n, 9)


def minidem_trajectory(st: State, dt: float, steps: int, every: int = 1, walls=(), gravity=None,
                       damping: bool = False, pair: ContactLaw = PAIR, wall: ContactLaw = WALL) -> np.ndarray:
    """The same run in the mini DEM, in the layout of liggghts_trajectory."""
    sim = Simulation(Scene(dt=dt, pair_law=pair, wall_law=wall, density=RHO, skin=0.5 * R, gravity=gravity,
                           walls=tuple(walls), friction=True, tangential_damping=damping), st)
    frames = []
    for k in range(1, steps + 1):
        sim.step()
        if k % every == 0:
            frames.append(np.concatenate([st.x, st.v, st.omega], axis=1).copy())
    return np.array(frames)


def collision_measures(traj: np.ndarray, kind: str, dt: float, v: float):
    """Restitution, contact time and peak overlap from a per-step trajectory."""
    if kind == "pair":
        overlap = 2 * R - np.linalg.norm(traj[:, 0, :3] - traj[:, 1, :3], axis=1)
        v_out = traj[-1, 1, 3] - traj[-1, 0, 3]
    else:
        overlap = R - traj[:, 0, 2]
        v_out = traj[-1, 0, 5]
    return v_out / v, np.count_nonzero(overlap > 0) * dt, float(overlap.max())


def start_gap(speed: float, dt: float, steps: int = 10) -> float:
    """A gap closed after steps - 1/2 steps of flight: the overlap is never exactly 0.0 at a
    step, where LIGGGHTS's primitive wall already counts a contact (it accumulates shear with
    kt = 0, doubling the first tangential force) and the mini DEM does not."""
    return (steps - 0.5) * speed * dt


def head_on_state(kind: str, v: float, gap: float) -> State:
    if kind == "pair":
        return State.spheres([[-R - gap / 2, 0, 0], [R + gap / 2, 0, 0]], R, RHO,
                             v=[[v / 2, 0, 0], [-v / 2, 0, 0]])
    return State.spheres([[0, 0, R + gap]], R, RHO, v=[[0, 0, -v]])


@pytest.mark.liggghts
@pytest.mark.parametrize("kind", ["pair", "wall"])
@pytest.mark.parametrize("v", [0.01, 0.1, 1.0, 5.0])
def test_head_on_collisions_agree_between_liggghts_minidem_and_reference(tmp_path, kind, v):
    ref = physics.kuwabara_kono_collision(PAIR if kind == "pair" else WALL, v)
    dt = ref.contact_time / 1000.0       # t_c/1000: the step the issue suggests for 0.5 %
    lead = 10                             # start 10 steps of flight away from contact
    steps = lead + int(1.1 * ref.contact_time / dt)
    walls = ("zplane 0.0",) if kind == "wall" else ()
    lig = collision_measures(liggghts_trajectory(tmp_path, head_on_state(kind, v, start_gap(v, dt, lead)), dt, steps,
                                                 walls=walls), kind, dt, v)
    mini = collision_measures(minidem_trajectory(head_on_state(kind, v, start_gap(v, dt, lead)), dt, steps,
                                                 walls=(floor(),) if walls else ()), kind, dt, v)
    expected = (ref.restitution, ref.contact_time, ref.peak_overlap)
    for got in (lig, mini):
        # 0.5 %: the tolerance; t_c is resolved to one step (0.1 %)
        assert got == pytest.approx(expected, rel=5e-3)
    # the two engines integrate the same equations with the same scheme: they agree to round-off
    # (measured ~1e-14; 1e-9 leaves room for the 15 printed digits of LIGGGHTS's output)
    assert mini == pytest.approx(lig, rel=1e-9)


@pytest.mark.liggghts
@pytest.mark.parametrize("angle", [10, 20, 30, 40, 50, 60, 70, 80])
def test_oblique_wall_collisions_agree_in_rebound_tangential_velocity_and_spin(tmp_path, angle):
    v = 1.0
    ref = physics.kuwabara_kono_collision(WALL, v)
    dt = ref.contact_time / 1000.0
    a = math.radians(angle)     # incidence angle from the wall normal
    lead = 10
    vn = v * math.cos(a)
    st = lambda: State.spheres([[0, 0, R + start_gap(vn, dt, lead)]], R, RHO, v=[[v * math.sin(a), 0, -vn]])  # noqa: E731
    steps = lead + int(1.3 * ref.contact_time / dt)
    lig = liggghts_trajectory(tmp_path, st(), dt, steps, every=steps, walls=("zplane 0.0",))[-1, 0]
    mini = minidem_trajectory(st(), dt, steps, every=steps, walls=(floor(),))[-1, 0]
    assert mini[2] > R and lig[2] > R          # the contact is over in both
    # sticking (small angles: the spring reverses the slip, w R > vx after the contact) or gross
    # sliding (large angles, w R < vx): the issue asks for 1 %; the engines agree to round-off
    # (measured <= 3e-15 relative from 10 to 80 degrees), so 1e-9 is asserted, far inside 1 %
    assert mini[3] == pytest.approx(lig[3], rel=1e-9)
    assert mini[7] == pytest.approx(lig[7], rel=1e-9)
    # the regime, from the rebound: gross sliding leaves the contact point still slipping forward
    # (w R < vx, Coulomb impulse < 2/7 of the tangential momentum); below ~45 degrees the
    # spring has stuck and reversed the slip (w R > vx). Both regimes are in the parametrisation.
    sliding = mini[7] * R < mini[3]
    assert sliding == (angle >= 50) and (lig[7] * R < lig[3]) == sliding


WALL_HALF_WIDTH = 0.005      # side walls 5 mm from the axis


@pytest.mark.liggghts
@pytest.mark.parametrize("kind", ["xplane", "zcylinder"])
def test_side_walls_agree_with_liggghts_for_a_spinning_oblique_impact(tmp_path, kind):
    """The cuboid's side plane and the cylinder (pushing inward) against LIGGGHTS's primitives:
    a spinning sphere hits the wall at 45 degrees with gravity on; the rebound agrees."""
    v = 0.5
    ref = physics.kuwabara_kono_collision(WALL, v)
    dt = ref.contact_time / 500.0
    h = WALL_HALF_WIDTH
    lead = 10
    vn = v * math.sqrt(0.5)
    x0 = h - R - start_gap(vn, dt, lead)
    st = lambda: State.spheres([[x0, 0.0, 0.01]], R, RHO, v=[[vn, vn, 0.0]], omega=[[30.0, -20.0, 50.0]])  # noqa: E731
    steps = lead + int(1.5 * ref.contact_time / dt)
    if kind == "xplane":
        deck_wall, wall = f"xplane {h}", PlaneWall("x_hi", (h, 0.0, 0.0), (-1.0, 0.0, 0.0))
    else:
        deck_wall, wall = f"zcylinder {h} 0.0 0.0", CylinderWall("side", h)
    lig = liggghts_trajectory(tmp_path, st(), dt, steps, every=steps, walls=(deck_wall,), gravity=G)[-1, 0]
    mini = minidem_trajectory(st(), dt, steps, every=steps, walls=(wall,), gravity=G)[-1, 0]
    assert mini[3] < 0 and lig[3] < 0                    # it bounced off the wall
    # same equations and scheme: round-off agreement (1e-9 leaves room for 15 printed digits)
    assert mini[3:] == pytest.approx(lig[3:], rel=1e-9, abs=1e-9 * v / R * 1e-3)


def column(n: int) -> State:
    """n spheres stacked on the axis, just touching each other and the floor, at rest."""
    return State.spheres([[0, 0, R + 2 * R * k] for k in range(n)], R, RHO)


@pytest.mark.liggghts
@pytest.mark.parametrize("n", [1, 5])
def test_static_overlaps_equal_the_hertz_balance(tmp_path, n):
    dt = 0.15 * physics.rayleigh_time(R, RAPESEED)     # the paper cases' step
    steps = int(0.05 / dt)                             # 50 ms: >100 damped oscillation periods
    weight = physics.sphere_mass(R, RHO) * G
    expect = [physics.static_overlap(WALL, n * weight)] + \
             [physics.static_overlap(PAIR, (n - k) * weight) for k in range(1, n)]
    for traj in (liggghts_trajectory(tmp_path, column(n), dt, steps, every=steps, walls=("zplane 0.0",), gravity=G),
                 minidem_trajectory(column(n), dt, steps, every=steps, walls=(floor(),), gravity=G)):
        z = traj[-1, :, 2]
        got = [R - z[0]] + [2 * R - (z[k] - z[k - 1]) for k in range(1, n)]
        # 0.1 %: the tolerance. 15 printed digits of z ~ 1e-3 m resolve 1e-18 m, and the
        # overlaps are ~4e-7 m; the residual speed after 50 ms is checked to be negligible too.
        assert got == pytest.approx(expect, rel=1e-3)
        assert np.abs(traj[-1, :, 5]).max() < 1e-6
