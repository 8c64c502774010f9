"""From a Case to the numbers both engines run with: contact laws, time step, geometry in metres.

This is the "contact parameters (physics)" arrow of the design: the deck generator and the
mini DEM take a `CaseParameters` and nothing else derived.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from contactnet import physics
from contactnet.case import Case, expected_fill_height, key_location
from contactnet.case.container_mesh import radius_profile
from contactnet.errors import ContactnetError
from contactnet.physics import ContactLaw, TimestepLimit


@dataclass(frozen=True)
class Geometry:
    """Container and insertion geometry in metres; floor at z = 0, axis at x = y = 0.

    half_width: half the cuboid side or the cylinder radius. box: (3, 2) simulation box.
    insertion: the region particles are created in, as (shape, x/y half-size or radius, z_lo, z_hi).
    """

    shape: str
    half_width: float
    height: float
    box: tuple[tuple[float, float], ...]
    insertion_shape: str          # "cylinder" or "block"
    insertion_half_width: float
    insertion_z: tuple[float, float]


@dataclass(frozen=True)
class CaseParameters:
    pair: ContactLaw
    wall: ContactLaw
    rayleigh_time: float
    timestep: float
    timestep_limit: TimestepLimit
    impact_speed: float
    expected_fill_height: float
    check_every_steps: int
    max_steps: int
    insertion_steps: int
    geometry: Geometry
    # model hertz only: the coefficientRestitution inputs (pair, wall) that rebound like
    # Kuwabara-Kono at contact.restitution_speed, and those KK targets
    hertz_restitution: float | None
    hertz_restitution_wall: float | None = None
    hertz_restitution_target: tuple[float, float] | None = None

    @property
    def timestep_rayleigh_fraction(self) -> float:
        return self.timestep / self.rayleigh_time

    def to_dict(self) -> dict:
        out = asdict(self)
        out["timestep_rayleigh_fraction"] = self.timestep_rayleigh_fraction
        return out


def release_height(case: Case) -> float:
    """Height [m] particles start from: the fill height of an in-volume fill, else the drop height."""
    f = case.filling
    return (f.fill_height_in_diameters if f.method == "in_volume" else f.drop_height_in_diameters) \
        * case.particles.diameter


def largest_impact_speed(case: Case) -> float:
    """Fastest expected contact: free fall from the drop (or fill) height plus the inlet speed."""
    g = case.gravity if case.has("gravity") else 0.0
    return max(physics.free_fall_speed(release_height(case), case.filling.initial_speed, g), 0.1)


def geometry(case: Case) -> Geometry:
    """Container, box and insertion region of a case in metres."""
    d = case.particles.diameter
    r = d / 2.0
    c, f = case.container, case.filling
    half = c.width_in_diameters * d / 2.0
    height = c.height_in_diameters * d
    margin = d
    box = ((-half - margin, half + margin), (-half - margin, half + margin), (-margin, height + margin))
    top = f.drop_height_in_diameters * d
    if f.method == "in_volume" and c.mesh is not None:
        radius, z_lo = _mesh_fill_region(case)
        return Geometry(c.shape, half, height, box, "cylinder", radius, (z_lo, f.fill_height_in_diameters * d))
    if f.method == "in_volume":
        # all_in yes keeps every sphere inside the region, so the region may touch the walls
        return Geometry(c.shape, half, height, box, "cylinder" if c.shape == "cylinder" else "block",
                        half, (0.0, f.fill_height_in_diameters * d))
    if f.method == "centric":
        # a short cylinder on the axis, a little wider than one sphere so that all_in can place it
        # The inlet must be long enough that the previous sphere, moving at the inlet speed, has
        # left it before the next one is placed (one sphere per insertion event).
        length = max(1.2 * d, 1.5 * f.initial_speed / f.rate + d)
        return Geometry(c.shape, half, height, box, "cylinder", 0.6 * d, (top - length, top))
    # dispersed: a stream over stream_fraction of the cross-section (area fraction)
    width = half * math.sqrt(f.stream_fraction)
    width = min(width, half - r)
    return Geometry(c.shape, half, height, box, "cylinder" if c.shape == "cylinder" else "block",
                    width, (top - 2.0 * d, top))


# Heights at which a mesh container's cross-section is sampled for an in-volume fill region,
# and the share of its widest radius above which it counts as the straight part (a silo's
# shaft): 400 samples resolve a hopper's slope to 0.25 % of the height.
MESH_PROFILE_SAMPLES = 400
STRAIGHT_FRACTION = 0.98


def _mesh_fill_region(case: Case) -> tuple[float, float]:
    """(radius, lowest z) of the cylinder an in-volume fill of a mesh container fills: the part of
    the container below the fill height where it is nearly as wide as at its widest (a silo's shaft
    above the hopper), narrowed to the smallest radius found there."""
    mesh, d = case.container.mesh, case.particles.diameter
    top = case.filling.fill_height_in_diameters * d
    z = np.linspace(0.0, top, MESH_PROFILE_SAMPLES)
    r = radius_profile(mesh, z)
    straight = np.nan_to_num(r, nan=0.0) >= STRAIGHT_FRACTION * np.nanmax(r)
    # the highest sample below which the profile stops being straight
    narrow = np.flatnonzero(~straight)
    first = int(narrow[-1]) + 1 if narrow.size else 0
    if first >= z.size - 1 or top - z[first] < d:
        raise ContactnetError(
            f"an in-volume fill fills the straight part of a mesh container below the fill height, and the container "
            f"{case.container.mesh_file!r} has less than one diameter of it below {top:.4g} m",
            key_location(case, "filling.fill_height_in_diameters"),
            "raise filling.fill_height_in_diameters above the hopper, or use filling.method = \"dispersed\"")
    return float(np.min(r[first:])), float(z[first])


def output_every_steps(case: Case, params: CaseParameters) -> int | None:
    """Steps between dump frames (output.every in simulated seconds), None for the final frame only."""
    return max(1, round(case.output.every / params.timestep)) if case.output.every else None


def centric_insert_every_steps(case: Case, params: CaseParameters) -> int:
    """Steps between the one-sphere insertion events of a centric fill at filling.rate."""
    return max(1, round(1.0 / (case.filling.rate * params.timestep)))


def contact_laws(case: Case) -> tuple[ContactLaw, ContactLaw]:
    """The particle-particle and particle-wall laws of a case (derive's pair and wall), without
    the time-step limit and the model hertz calibration that derive also integrates."""
    p = case.particles
    formula = case.contact.effective_modulus
    tangential_damping = case.has("tangential_damping")
    pair = physics.contact_law("pair", p.material, p.material, p.radius,
                               p.friction if case.has("friction") else 0.0, formula, tangential_damping)
    wall = physics.contact_law("wall", p.material, case.walls.material, p.radius,
                               case.walls.friction if case.has("friction") else 0.0, formula, tangential_damping)
    return pair, wall


def derive(case: Case, *, check_timestep: bool = True) -> CaseParameters:
    """Every derived number of a case. Refuses a time step above the stability limit unless
    the case allows it (numerics.allow_unstable_timestep) or check_timestep is False."""
    p = case.particles
    pair, wall = contact_laws(case)
    t_r = physics.rayleigh_time(p.radius, p.material)
    dt = case.numerics.timestep if case.numerics.timestep is not None else case.numerics.timestep_rayleigh_fraction * t_r
    v = largest_impact_speed(case)
    limit = physics.timestep_limit([pair, wall] if case.has("walls") else [pair], p.material, p.radius, v)
    if check_timestep:
        _check_timestep(case, dt, limit)
    check_every = max(1, round(case.numerics.check_interval / dt))
    if case.filling.method == "in_volume":
        insertion_time = 0.0
    else:
        insertion_time = p.count / case.filling.rate
    e_hertz = e_hertz_wall = targets = None
    if case.contact.model == "hertz_restitution":
        e_hertz, e_hertz_wall, targets = _hertz_inputs(case, pair, wall)
    return CaseParameters(
        pair=pair, wall=wall, rayleigh_time=t_r, timestep=dt, timestep_limit=limit, impact_speed=v,
        expected_fill_height=expected_fill_height(case),
        check_every_steps=check_every,
        max_steps=int(math.ceil(case.numerics.max_time / dt)),
        insertion_steps=int(math.ceil(insertion_time / dt)),
        geometry=geometry(case),
        hertz_restitution=e_hertz, hertz_restitution_wall=e_hertz_wall, hertz_restitution_target=targets,
    )


def check_timestep(case: Case, params: CaseParameters) -> None:
    """Raise the located ContactnetError of derive() when the time step of `params` is above
    its stability limit and the case does not allow it (for callers that derived without the check)."""
    _check_timestep(case, params.timestep, params.timestep_limit)


def _check_timestep(case: Case, dt: float, limit: TimestepLimit) -> None:
    if dt <= limit.limit or case.numerics.allow_unstable_timestep:
        return
    t_r = limit.rayleigh_time
    key = "numerics.timestep" if case.numerics.timestep is not None else "numerics.timestep_rayleigh_fraction"
    raise ContactnetError(
        f"time step {dt:.4g} s ({dt / t_r:.3f} t_R) is above the stability limit "
        f"{limit.limit:.4g} s ({limit.limit / t_r:.3f} t_R): {limit.reason}",
        key_location(case, key),
        f"lower the time step to at most {limit.limit:.4g} s "
        f"(timestep_rayleigh_fraction <= {limit.limit / t_r:.3f}), or set "
        "numerics.allow_unstable_timestep = true to run anyway")


def _hertz_inputs(case: Case, pair: ContactLaw, wall: ContactLaw) -> tuple[float, float, tuple[float, float]]:
    """Inputs of LIGGGHTS model hertz that rebound like Kuwabara-Kono at restitution_speed.

    LIGGGHTS computes its own Y* with the Hertz (squared) formula from youngsModulus and
    poissonsRatio, so that is the modulus the calibration integrates with.
    """
    v = case.contact.restitution_speed
    p = case.particles.material
    inputs, targets = [], []
    for law, other in ((pair, p), (wall, case.walls.material)):
        target = physics.equivalent_restitution(law, v)
        youngs_star = physics.effective_modulus(p, other, "standard")
        try:
            inputs.append(physics.hertz_input_restitution(law, youngs_star, target, v, case.contact.limit_force))
        except ValueError as exc:
            raise ContactnetError(
                f"contact.model 'hertz_restitution' cannot match Kuwabara-Kono for {law.kind} contacts: {exc}",
                key_location(case, "contact.limit_force"),
                "set contact.limit_force = false (model hertz then rebounds with exactly its input e), "
                "or use contact.model = 'kuwabara_kono'") from None
        targets.append(target)
    return inputs[0], inputs[1], (targets[0], targets[1])
