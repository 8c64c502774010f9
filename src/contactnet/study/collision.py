"""The study's accuracy probe: one head-on collision run by the ENGINE at a point's own time
step and material, against the exact Kuwabara-Kono collision of physics.

Two spheres close at the case's typical impact speed in zero gravity with no walls; every
step is dumped, so the peak overlap is the largest the engine produced and the restitution is
the relative speed after separation over the speed before. An undamped copy (c ~ 0)
measures the energy error |e^2 - 1| of the integrator alone (B x 1e-9: the
formulas divide by B, and 1 - e ~ 1e-10 from so little damping).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from contactnet import physics
from contactnet.case import Case
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive
from contactnet.study.metrics import relative_error
from contactnet.study.scenes import atom_frames, explicit_case, head_on, pair_gap, run_explicit

# Surface gap at the start, in radii: small, so the approach costs few steps, yet larger than
# one step of relative motion at the time steps a study uses (0.35 t_R x 1 m/s ~ 0.01 R).
START_GAP_IN_RADII = 0.05
# Run for this many exact contact times after touching: a damped KK contact lasts longer than
# the exact one only through the time step's error, and the spheres must be apart at the end.
CONTACT_TIMES_AFTER_TOUCH = 2.5
ELASTIC_DAMPING_FACTOR = 1e-9


@dataclass(frozen=True)
class CollisionMeasurement:
    """One engine collision and its exact counterpart (SI units)."""

    impact_speed: float
    restitution: float
    peak_overlap: float
    exact_restitution: float
    exact_peak_overlap: float
    exact_contact_time: float
    elastic_restitution: float
    wall_time: float

    @property
    def energy_error(self) -> float:
        """|e^2 - 1| of the undamped collision: the kinetic energy the integrator lost or made."""
        return abs(self.elastic_restitution ** 2 - 1.0)

    @property
    def restitution_error(self) -> float | None:
        return relative_error(self.restitution, self.exact_restitution)

    @property
    def peak_overlap_error(self) -> float | None:
        return relative_error(self.peak_overlap, self.exact_peak_overlap)

    def to_dict(self) -> dict:
        out = asdict(self)
        out.update(energy_error=self.energy_error, restitution_error=self.restitution_error,
                   peak_overlap_error=self.peak_overlap_error)
        return out


@dataclass(frozen=True)
class EngineCollision:
    restitution: float
    peak_overlap: float


def engine_collision(case: Case, out_dir: Path, engine: str, impact_speed: float,
                     duration: float) -> EngineCollision:
    """Run two spheres head-on in `case`'s container centre with `engine` and measure them."""
    r = case.particles.radius
    params = derive(case, check_timestep=False)
    centre = (0.0, 0.0, params.geometry.height / 2.0)
    start = head_on(r, impact_speed, START_GAP_IN_RADII * r, centre)
    run_case = explicit_case(case, 2, effects=(), duration=duration, frame_every=params.timestep)
    run_explicit(run_case, start, out_dir, engine)
    frames = atom_frames(out_dir)
    if len(frames) < 3 or any(f.n != 2 for f in frames):
        raise ContactnetError(f"the collision run in {out_dir} did not keep two particles in every frame",
                              str(out_dir), "look at its log; the time step may be far too large")
    gaps = np.array([pair_gap(f) for f in frames])
    last = frames[-1]
    if gaps[-1] <= 0:
        raise ContactnetError(f"the spheres of the collision run in {out_dir} are still in contact at its end",
                              str(out_dir), "the contact lasted far longer than the exact one: "
                              "the time step is too large for this material")
    axis = (last.positions[1] - last.positions[0]) / np.linalg.norm(last.positions[1] - last.positions[0])
    v_out = float(np.dot(last.velocities[1] - last.velocities[0], axis))
    return EngineCollision(restitution=v_out / impact_speed, peak_overlap=float(max(0.0, -gaps.min())))


def measure_collision(case: Case, out_dir: Path, engine: str, impact_speed: float | None = None) -> CollisionMeasurement:
    """Damped and undamped head-on collisions of `case`'s particles with `engine`, at
    `impact_speed` (default: the case's params.impact_speed), beside the exact KK result."""
    t0 = time.perf_counter()
    params = derive(case, check_timestep=False)
    v = params.impact_speed if impact_speed is None else impact_speed
    exact = physics.kuwabara_kono_collision(params.pair, v, limit_force=case.contact.limit_force)
    duration = START_GAP_IN_RADII * case.particles.radius / v + CONTACT_TIMES_AFTER_TOUCH * exact.contact_time
    damped = engine_collision(case, Path(out_dir) / "damped", engine, v, duration)
    p = case.particles
    # B = 0 divides by zero in the effective-viscosity formula: a factor 1e-9 leaves
    # 1 - e ~ 1e-10 (Ramirez series), far below any integrator error measured here
    elastic_material = replace(p.material, bulk_viscosity=p.material.bulk_viscosity * ELASTIC_DAMPING_FACTOR)
    elastic_case = case.with_changes(particles=replace(p, material=elastic_material))
    undamped_time = physics.hertz_contact_time(params.pair, v)
    elastic = engine_collision(elastic_case, Path(out_dir) / "elastic", engine, v,
                               START_GAP_IN_RADII * p.radius / v + CONTACT_TIMES_AFTER_TOUCH * undamped_time)
    return CollisionMeasurement(
        impact_speed=v, restitution=damped.restitution, peak_overlap=damped.peak_overlap,
        exact_restitution=exact.restitution, exact_peak_overlap=exact.peak_overlap,
        exact_contact_time=exact.contact_time, elastic_restitution=elastic.restitution,
        wall_time=time.perf_counter() - t0)
