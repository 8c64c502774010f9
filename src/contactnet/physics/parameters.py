"""From a Case to the numbers both engines run with: contact laws, time step, geometry in metres.

This is the "contact parameters (physics)" arrow of the design: the deck generator and the
mini DEM take a `CaseParameters` and nothing else derived.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from contactnet import physics
from contactnet.case import Case, ClassTable, expected_fill_height, key_location, particle_classes
from contactnet.case.container_mesh import radius_profile
from contactnet.errors import ContactnetError
from contactnet.physics import ContactLaw, TimestepLimit
from contactnet.physics.class_laws import ClassLaws, class_laws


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

    def all_in_volume(self, radius: float) -> float:
        """Volume [m³] of the part of the insertion region where a sphere of `radius` fits whole:
        the region shrunk by the radius on every face (LIGGGHTS's all_in yes; the part its
        region volume_mc measures). 0 when no such sphere fits."""
        height = max(self.insertion_z[1] - self.insertion_z[0] - 2.0 * radius, 0.0)
        inner = max(self.insertion_half_width - radius, 0.0)
        area = math.pi * inner ** 2 if self.insertion_shape == "cylinder" else (2.0 * inner) ** 2
        return area * height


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
    # the particle classes and the law of every class pair and class-wall contact; pair and
    # wall above are class 1's (the only ones without a mixture). skin: the neighbour skin [m].
    classes: ClassTable | None = None
    laws: ClassLaws | None = None
    skin: float | None = None

    @property
    def timestep_rayleigh_fraction(self) -> float:
        return self.timestep / self.rayleigh_time

    def to_dict(self) -> dict:
        out = asdict(self)
        out["timestep_rayleigh_fraction"] = self.timestep_rayleigh_fraction
        # a single class repeats pair and wall: only a mixture lists its classes and laws
        out.pop("classes"), out.pop("laws")
        if self.classes is not None and self.classes.count > 1:
            out["classes"] = [{"type": c.atom_type, "species": c.species_name, "diameter": c.diameter,
                               "number_fraction": c.number_fraction, "material": c.material.name}
                              for c in self.classes.classes]
            out["laws"] = asdict(self.laws)
        return out


def largest_diameter(case: Case) -> float:
    """The diameter of the largest particle class [m] (particles.diameter without a mixture)."""
    return case.particles.diameter if case.mixture is None else particle_classes(case).largest.diameter


def centric_rate_limit(case: Case) -> float:
    """The fastest centric rate [1/s] that can drop spheres one by one on the axis: between two
    insertions the previous sphere must fall one (largest) diameter, from filling.initial_speed
    under the case's gravity, or the next has no room at the top of the inlet: both engines then
    insert fewer than asked (a sphere waits for room), so the fill runs at this rate whatever
    filling.rate says. 259/s for 2 mm spheres at 0.5 m/s, the paper cases' 250/s just below it."""
    g = case.gravity if case.has("gravity") else 0.0
    return 1.0 / physics.free_fall_time(largest_diameter(case), case.filling.initial_speed, g)


def _check_centric_rate(case: Case) -> None:
    if case.filling.method != "centric" or case.filling.rate <= centric_rate_limit(case):
        return
    d, tau = largest_diameter(case), 1.0 / case.filling.rate
    g = case.gravity if case.has("gravity") else 0.0
    fallen = case.filling.initial_speed * tau + 0.5 * g * tau ** 2
    speed = (d - 0.5 * g * tau ** 2) / tau          # the inlet speed that falls d in tau
    raise ContactnetError(
        f"a centric fill at {case.filling.rate:g}/s places a sphere every {tau * 1e3:.3g} ms, in which the one "
        f"before falls {fallen * 1e3:.3g} mm from filling.initial_speed = {case.filling.initial_speed:g} m/s: "
        f"less than a diameter ({d * 1e3:.3g} mm), so the next has no room on the axis",
        key_location(case, "filling.rate"),
        f"lower filling.rate to at most {math.floor(centric_rate_limit(case)):d}/s, or raise filling.initial_speed "
        f"to at least {math.ceil(speed * 100) / 100:g} m/s (or fill by filling.method = \"dispersed\")")


def fill_end_time(case: Case) -> float:
    """When the last sphere of a case's fill has been inserted and has fallen to the floor [s]:
    count / rate for a centric or dispersed fill (0 in volume), plus a free fall from the release
    height at the inlet speed. A run whose numerics.max_time ends before this cannot settle."""
    f = case.filling
    g = case.gravity if case.has("gravity") else 0.0
    inserting = 0.0 if f.method == "in_volume" else case.particles.count / f.rate
    return inserting + physics.free_fall_time(release_height(case), f.initial_speed, g)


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
    """Container, box and insertion region of a case in metres: the container in units of
    particles.diameter, the inlet and the margins sized for the largest particle."""
    d = case.particles.diameter
    c, f = case.container, case.filling
    half = c.width_in_diameters * d / 2.0
    height = c.height_in_diameters * d
    top = f.drop_height_in_diameters * d
    fill_top = f.fill_height_in_diameters * d
    d = largest_diameter(case)
    r = d / 2.0
    margin = d
    # a settlement step lowers the floor below z = 0: the box reaches as far below it
    lowest = -case.settlement.drop(case.particles.diameter) if case.settlement is not None else 0.0
    box = ((-half - margin, half + margin), (-half - margin, half + margin), (lowest - margin, height + margin))
    if f.method == "in_volume" and c.mesh is not None:
        radius, z_lo = _mesh_fill_region(case)
        return Geometry(c.shape, half, height, box, "cylinder", radius, (z_lo, fill_top))
    if f.method == "in_volume":
        # all_in yes keeps every sphere inside the region, so the region may touch the walls
        return Geometry(c.shape, half, height, box, "cylinder" if c.shape == "cylinder" else "block",
                        half, (0.0, fill_top))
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
    """The particle-particle and particle-wall laws of a case's first class (derive's pair and
    wall; the only class without a mixture), without the time-step limit and the model hertz
    calibration that derive also integrates."""
    laws = class_laws(case, particle_classes(case))
    return laws.pair[0][0], laws.wall[0]


def derive(case: Case, *, check_timestep: bool = True) -> CaseParameters:
    """Every derived number of a case. Refuses a time step above the stability limit unless
    the case allows it (numerics.allow_unstable_timestep) or check_timestep is False."""
    p = case.particles
    table = particle_classes(case)
    laws = class_laws(case, table)
    pair, wall = laws.pair[0][0], laws.wall[0]
    # the fastest class (the smallest, or the stiffest and lightest material) sets the Rayleigh time
    fastest = min(table.classes, key=lambda c: physics.rayleigh_time(c.radius, c.material))
    t_r = physics.rayleigh_time(fastest.radius, fastest.material)
    dt = case.numerics.timestep if case.numerics.timestep is not None else case.numerics.timestep_rayleigh_fraction * t_r
    v = largest_impact_speed(case)
    # the stability limit from the contacts of the extreme classes of each type (all of them
    # without a mixture): a size between two others lies between them in stiffness and mass too
    extremes = table.extreme_classes()
    pair_laws = [laws.pair[a][b] for a in extremes for b in extremes if a <= b]
    wall_laws = [laws.wall[a] for a in extremes]
    limit = physics.timestep_limit(pair_laws + wall_laws if case.has("walls") else pair_laws,
                                   fastest.material, fastest.radius, v)
    if check_timestep:
        _check_timestep(case, dt, limit)
    _check_centric_rate(case)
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
        classes=table, laws=laws, skin=case.numerics.skin_in_diameters * largest_diameter(case),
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
