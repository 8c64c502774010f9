"""`contactnet check CASE`: validate a case and print every derived number the run will use.

Exits non-zero (through the ContactnetError of parameters.derive) when the time step is above
the stability limit, when max_time ends before the filling has inserted every particle, or
(engines.limits) when the run would take too many steps or write too much, after printing the
numbers that show why.
"""

from __future__ import annotations

import argparse

from contactnet import physics
from contactnet.case import Case, key_location, load_case
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import CaseParameters, check_timestep, derive
from contactnet.engines.limits import check_run_limits
from contactnet.engines.progress import estimated_steps
from contactnet.physics.runaway import run_limits

# The impact speeds at which the restitution is shown: the range of a pour (PHYSICS.md quotes 0.1, 1 m/s).
RESTITUTION_SPEEDS = (0.1, 1.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("case", metavar="CASE", help="a case file (TOML)")


def report(case: Case, params: CaseParameters) -> str:
    """The derived parameters of a case as readable lines."""
    d = case.particles.diameter
    lines = [f"case {case.name} ({case.source})",
             f"  {case.particles.count} spheres, d = {d:g} m, {case.container.shape} container, "
             f"{case.filling.method} filling, effects: {', '.join(sorted(case.effects)) or 'none'}",
             f"  contact model {case.contact.model}, effective modulus '{case.contact.effective_modulus}', "
             f"limitForce {'on' if case.contact.limit_force else 'off'}"]
    for law in (params.pair, params.wall):
        lines.append(f"  {law.kind}: E* = {law.E_star:.5g} Pa  R* = {law.R_star:.4g} m  M* = {law.M_star:.5g} kg")
        lines.append(f"        k = {law.k:.5g} N m^-3/2  c = {law.c:.5g} N s m^-3/2  "
                     f"kn_ij = {law.kn_ij:.5g}  gamman_ij = {law.gamman_ij:.5g}  kt_ij = {law.kt_ij:.5g}  "
                     f"friction = {law.friction:g}")
        for v in RESTITUTION_SPEEDS:
            col = physics.kuwabara_kono_collision(law, v, limit_force=case.contact.limit_force)
            lines.append(f"        at {v:g} m/s: restitution e = {col.restitution:.4f}, contact time "
                         f"{col.contact_time * 1e6:.1f} us, peak overlap {col.peak_overlap * 1e6:.2f} um")
    if case.mixture is not None:
        lines.append(f"  {params.classes.count} particle classes (size classes of each type; each its own "
                     "LIGGGHTS atom type), their contact laws in the deck's per-type-pair matrices:")
        lines += [f"    {line}" for line in params.classes.describe()]
    if params.hertz_restitution is not None:
        lines.append(f"  model hertz restitution e = {params.hertz_restitution:.4f} "
                     f"(Kuwabara-Kono at {case.contact.restitution_speed:g} m/s)")
    lim = params.timestep_limit
    lines += [f"  Rayleigh time t_R = {params.rayleigh_time * 1e6:.2f} us",
              f"  time step dt = {params.timestep:.4g} s = {params.timestep_rayleigh_fraction:.3f} t_R",
              f"  stability limit {lim.limit:.4g} s = {lim.limit / params.rayleigh_time:.3f} t_R "
              f"(largest impact speed {params.impact_speed:.3g} m/s)",
              f"    reason: {lim.reason}",
              f"  expected fill height {params.expected_fill_height / d:.1f} d "
              f"(container height {case.container.height_in_diameters:g} d)",
              f"  estimated steps {estimated_steps(case, params)} (insertion {params.insertion_steps}, "
              f"at most {params.max_steps}, checked every {params.check_every_steps})"]
    if case.settlement is not None:
        s, d = case.settlement, case.particles.diameter
        lines.append(f"  settlement step: once settled, the floor is lowered by {s.drop(d) * 1e3:.3g} mm "
                     f"({s.floor_drop_in_diameters:g} d) at {s.floor_speed:g} m/s ({s.drop_time(d):.3g} s), "
                     "then the bed settles again (as many quiet checks in a row as the fill needed)")
    lines += settle_lines(case, params)
    return "\n".join(lines)


def settle_lines(case: Case, params: CaseParameters) -> list[str]:
    """The settle criterion and the runaway bound both engines apply, with where they come from."""
    limits = run_limits(case, params)
    explanation = limits.settle.explain(params.insertion_steps * params.timestep)
    return ([f"  {explanation[0]}"] + [f"  {line}" for line in explanation[1:]] +
            [f"  runaway: a run stops with an error when a particle leaves the box, passes through a wall or "
             f"moves faster than {limits.runaway.speed:.3g} m/s",
             f"    = {limits.runaway.reason()}"])


def check_insertion_time(case: Case, params: CaseParameters) -> None:
    """Refuse a case whose numerics.max_time ends before its filling has inserted every particle:
    such a run can only stop short (a run reports it afterwards; check says it before)."""
    insertion = params.insertion_steps * params.timestep
    if params.max_steps < params.insertion_steps:
        raise ContactnetError(
            f"numerics.max_time = {case.numerics.max_time:g} s ends before the insertion does "
            f"({case.particles.count} particles at {case.filling.rate:g} per second take {insertion:.4g} s)",
            key_location(case, "numerics.max_time"),
            f"raise numerics.max_time above {insertion:.4g} s plus the settling time, or raise filling.rate")
    if case.settlement is not None:
        lowering = case.settlement.drop_time(case.particles.diameter)
        if insertion + lowering >= case.numerics.max_time:
            raise ContactnetError(
                f"numerics.max_time = {case.numerics.max_time:g} s ends before the insertion ({insertion:.4g} s) and "
                f"the floor's lowering ({lowering:.4g} s) are done", key_location(case, "numerics.max_time"),
                f"raise numerics.max_time above {insertion + lowering:.4g} s plus two settling times, "
                "or raise settlement.floor_speed")


def main(args: argparse.Namespace) -> int:
    case = load_case(args.case)
    params = derive(case, check_timestep=False)
    print(report(case, params))
    check_timestep(case, params)    # the located error when the time step is above the limit
    print("  ok: the time step is within the stability limit")
    check_insertion_time(case, params)
    print("  ok: max_time leaves room for the whole insertion" + (" and the floor's lowering" if case.settlement else ""))
    check_run_limits(case, params)  # steps, output size, insertion region, as a run would refuse them
    print("  ok: within the step budget and the output size limit")
    return 0
