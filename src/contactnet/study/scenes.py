"""Scenes of a few explicitly placed particles, run by either engine through the runner.

A single collision (the study's accuracy probe) and the hard cases of the stability suite are
cases whose filling is replaced by an initial particle file (the runner's `initial=`): this
module builds that case from a base case, writes the file and reads the frames back, so
that both engines are driven the same way and nothing here is a second runner or reader.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from contactnet.case import Case
from contactnet.io.frames import AtomFrame
from contactnet.physics.bodies import sphere_inertia, sphere_mass
from contactnet.engines.run_folder import RunRecord

INITIAL_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius")


@dataclass(frozen=True)
class ExplicitParticles:
    """Explicit particles: positions (N, 3) [m], velocities (N, 3) [m/s], one radius [m]."""

    positions: np.ndarray
    velocities: np.ndarray
    radius: float

    def frame(self) -> AtomFrame:
        n = len(self.positions)
        zeros = np.zeros(n)
        return AtomFrame(timestep=0, ids=np.arange(1, n + 1, dtype=np.int64),
                         positions=np.asarray(self.positions, float),
                         radii=np.full(n, self.radius), velocities=np.asarray(self.velocities, float),
                         columns={"type": np.ones(n, dtype=np.int64), "omegax": zeros, "omegay": zeros,
                                  "omegaz": zeros})


def explicit_case(base: Case, count: int, *, effects: Iterable[str] | None = None,
                  duration: float, frame_every: float | None = None) -> Case:
    """`base` made to run exactly `duration` of simulated time with `count` given particles.

    The settling test is disarmed (a zero speed threshold is never reached) so the run lasts
    the whole duration, checked once at the end; frames every `frame_every` seconds (the last
    frame only when None). Effects default to the base case's.
    """
    n = base.numerics
    numerics = replace(n, max_time=duration, check_interval=duration, settle_max_speed=1e-300,
                       settle_kinetic_energy=None)
    output = replace(base.output, dumps=("atoms", "pairs"), every=frame_every, vtk=False)
    return base.with_changes(
        particles=replace(base.particles, count=count), numerics=numerics, output=output,
        effects=frozenset(base.effects if effects is None else effects))


def run_explicit(case: Case, particles: ExplicitParticles, out_dir: Path, engine: str) -> RunRecord:
    """Write the initial particle file and run `case` from it in `out_dir` (replacing it)."""
    from contactnet.engines import run_case
    from contactnet.io import write_atom_dump

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    initial = out_dir.parent / f"{out_dir.name}.initial.dump"
    write_atom_dump(initial, particles.frame(), columns=list(INITIAL_COLUMNS))
    return run_case(case, out_dir, engine=engine, np=1, initial=initial, force=True, progress=False,
                    check_timestep=False)


def atom_frames(run_dir: Path) -> list[AtomFrame]:
    """Every atom frame a run wrote, in time order, sorted by particle id."""
    from contactnet.io import expand_paths, iter_atom_frames

    paths = expand_paths([str(Path(run_dir) / "post" / "atoms_*.dump")])
    frames = sorted(iter_atom_frames(paths), key=lambda f: f.timestep)
    out = []
    for f in frames:
        order = np.argsort(f.ids)
        out.append(replace(f, ids=f.ids[order], positions=f.positions[order], radii=f.radii[order],
                           velocities=None if f.velocities is None else f.velocities[order],
                           columns={k: v[order] for k, v in f.columns.items()}))
    return out


def pair_gap(frame: AtomFrame, i: int = 0, j: int = 1) -> float:
    """Surface gap between particles i and j (negative: overlap)."""
    return float(np.linalg.norm(frame.positions[j] - frame.positions[i]) - frame.radii[i] - frame.radii[j])


def kinetic_energy(frame: AtomFrame, density: float) -> float:
    """Translational plus rotational kinetic energy [J] of a frame (solid spheres)."""
    m = sphere_mass(frame.radii, density)
    ke = 0.5 * np.sum(m * np.sum(frame.velocities ** 2, axis=1))
    if all(k in frame.columns for k in ("omegax", "omegay", "omegaz")):
        w = np.stack([frame.columns[k] for k in ("omegax", "omegay", "omegaz")], axis=1)
        ke += 0.5 * np.sum(sphere_inertia(m, frame.radii) * np.sum(w ** 2, axis=1))
    return float(ke)


def head_on(radius: float, speed: float, gap: float, centre: Sequence[float] = (0.0, 0.0, 0.0),
            axis: Sequence[float] = (1.0, 0.0, 0.0)) -> ExplicitParticles:
    """Two equal spheres on `axis`, `gap` apart at the surfaces, closing at relative `speed`."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    c = np.asarray(centre, float)
    half = radius + gap / 2.0
    pos = np.stack([c - half * a, c + half * a])
    vel = np.stack([0.5 * speed * a, -0.5 * speed * a])
    return ExplicitParticles(pos, vel, radius)
