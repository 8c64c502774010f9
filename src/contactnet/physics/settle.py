"""The settle criterion, defined once: when a packing counts as settled, rendered into the
LIGGGHTS deck (liggghts_templates/settle.j2) and evaluated by the mini DEM from the same
definition (SettleMonitor), so that both engines mean the same thing by "settled".

The packing is looked at every check interval. A check is *quiet* when every particle is in,
the fastest moves slower than numerics.settle_max_speed and (when given) the mean
translational kinetic energy per particle is below numerics.settle_kinetic_energy. A quiet
instant proves nothing: a falling sphere is slow right after its release and at the top of a
bounce. So the run is settled only when, in addition,

1. the free-fall time from the release height has passed since the first check that found
   every particle inserted (the last one inserted has had the time to reach the floor), and
2. the checks have been quiet over a window longer than both the time a sphere in free flight
   spends below the speed threshold (2 v_s / g, around the top of a bounce) and
   QUIET_CONTACT_TIMES contact times of the slowest collision the threshold still counts as
   moving (a sphere resting in a contact that is still ringing is not at rest yet).

Both are counted in checks, which both engines can count the same way: the criterion holds
at the check where `checks_all_in >= checks_after_insertion` and `quiet_checks >= quiet_checks_needed`.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

from contactnet.case import Case
from contactnet.physics.bodies import free_fall_time
from contactnet.physics.collision import kuwabara_kono_collision
from contactnet.physics.parameters import CaseParameters, release_height

# Contact times the quiet checks must span: a damped Kuwabara-Kono contact of the paper's
# rapeseed loses more than 80 % of its energy per contact (e < 0.4 at all speeds, PHYSICS.md),
# so after five contact times a collision that was still going on when the threshold was
# reached has rung down by more than (1/e^2)^5 ~ 1e4 in energy.
QUIET_CONTACT_TIMES = 5

# The slowest collision whose contact time the window is measured in [m/s]. A contact lasts
# longer the slower it is, but only as v^(-1/5): at 1 mm/s 1.6 times as long as at 10 mm/s. A
# threshold below it is a criterion switched off on purpose (study scenes use 1e-300 m/s, at
# which the collision could not even be integrated), not a physical one.
SLOWEST_COLLISION = 1e-3

# The quantities a check looks at, by the names both engines give them (settle.j2 defines the
# LIGGGHTS variables v_inserted, v_vmax and v_ke_per_particle).
_OPERATORS = {">=": operator.ge, "<": operator.lt}


@dataclass(frozen=True)
class Release:
    """Where the particles start: the highest centre above the floor [m], the fastest start
    speed [m/s] and how many particles there are (all of a filling, or of an initial set)."""

    height: float
    speed: float
    count: int
    source: str      # "filling" or "initial set", for the explanation


def filling_release(case: Case) -> Release:
    """The release of a case's filling: its drop (or fill) height and inlet speed."""
    return Release(release_height(case), case.filling.initial_speed, case.particles.count, "filling")


def initial_release(positions, velocities, count: int) -> Release:
    """The release of an initial particle set: its highest centre and its fastest particle."""
    import numpy as np

    x = np.asarray(positions, float).reshape(-1, 3)
    v = np.asarray(velocities, float).reshape(-1, 3) if velocities is not None else np.zeros_like(x)
    height = float(x[:, 2].max()) if len(x) else 0.0
    speed = float(np.sqrt(np.einsum("ij,ij->i", v, v)).max()) if len(v) else 0.0
    return Release(height, speed, count, "initial set")


@dataclass(frozen=True)
class SettleCriterion:
    """What "settled" means for one run (see the module docstring). Times in s, speeds in m/s,
    energies in J per particle; counts of checks are what both engines compare."""

    particles: int
    max_speed: float
    kinetic_energy: float | None
    check_every_steps: int
    check_interval: float          # check_every_steps x dt: the time between two checks
    release: Release
    gravity: float
    fall_time: float               # from the release height at the release speed (0 without gravity)
    contact_time: float            # KK pair collision at max_speed
    quiet_window: float            # max(2 v_s / g, QUIET_CONTACT_TIMES contact times)
    checks_after_insertion: int    # 1 + ceil(fall_time / check_interval)
    quiet_checks_needed: int       # 1 + ceil(quiet_window / check_interval)

    def terms(self) -> tuple[tuple[str, str, float], ...]:
        """The conditions of a quiet check as (quantity, operator, threshold)."""
        out: list[tuple[str, str, float]] = [("inserted", ">=", self.particles), ("vmax", "<", self.max_speed)]
        if self.kinetic_energy is not None:
            out.append(("ke_per_particle", "<", self.kinetic_energy))
        return tuple(out)

    def is_quiet(self, inserted: int, vmax: float, ke_per_particle: float) -> bool:
        """Whether one check is quiet, from the same terms the deck renders."""
        values = {"inserted": inserted, "vmax": vmax, "ke_per_particle": ke_per_particle}
        return all(_OPERATORS[op](values[name], limit) for name, op, limit in self.terms())

    def liggghts_quiet_condition(self, number) -> str:
        """The quiet condition as a LIGGGHTS equal-style expression over the deck's variables;
        `number` formats a threshold as the deck formats numbers."""
        return " && ".join(f"v_{name} {op} {number(limit)}" for name, op, limit in self.terms())

    def liggghts_settled_condition(self) -> str:
        """The settled condition over the deck's two check counters (see settle.j2)."""
        return (f"v_checks_all_in >= {self.checks_after_insertion} && "
                f"v_quiet_checks >= {self.quiet_checks_needed}")

    @property
    def earliest_time(self) -> float:
        """The earliest simulated time the criterion can hold, if the last particle went in at
        `insertion_end` (0 for an initial set or an in-volume fill): see explain()."""
        return (self.checks_after_insertion - 1) * self.check_interval

    def explain(self, insertion_end: float = 0.0) -> list[str]:
        """The criterion in words, with where its minimum times come from."""
        ke = (f" and the mean kinetic energy below {self.kinetic_energy:g} J per particle"
              if self.kinetic_energy is not None else "")
        g = self.gravity
        fall = (f"the free fall from the release height {self.release.height * 1e3:.3g} mm of the "
                f"{self.release.source} at {self.release.speed:g} m/s takes {self.fall_time * 1e3:.4g} ms under "
                f"g = {g:g} m/s^2" if g > 0 else "without gravity nothing falls: no fall time")
        flight = (f"2 v_s / g = {2.0 * self.max_speed / g * 1e3:.3g} ms (a sphere in flight is slower than "
                  f"v_s only that long, around the top of a bounce)" if g > 0 else "no flight without gravity")
        earliest = insertion_end + max(self.earliest_time, (self.quiet_checks_needed - 1) * self.check_interval)
        return [
            f"settled when a check (every {self.check_every_steps} steps = {self.check_interval:.4g} s) finds all "
            f"{self.particles} particles in, the fastest slower than v_s = {self.max_speed:g} m/s{ke},",
            f"  and {fall}: it must have passed since the first check with every particle in "
            f"({self.checks_after_insertion} such checks),",
            f"  and the checks have been quiet for {self.quiet_window * 1e3:.3g} ms "
            f"({self.quiet_checks_needed} quiet checks in a row): the longer of {flight} and "
            f"{QUIET_CONTACT_TIMES} contact times of a collision at v_s ({self.contact_time * 1e6:.0f} us each)",
            f"  so no run can settle before t = {earliest:.4g} s"
            + (f" (insertion ends at {insertion_end:.4g} s)" if insertion_end > 0 else ""),
        ]

    def monitor(self) -> "SettleMonitor":
        return SettleMonitor(self)


class SettleMonitor:
    """The criterion's two counters, updated once per check exactly as the deck updates its
    variables checks_all_in and quiet_checks (settle.j2)."""

    def __init__(self, criterion: SettleCriterion):
        self.criterion = criterion
        self.checks_all_in = 0
        self.quiet_checks = 0

    def observe(self, inserted: int, vmax: float, ke_per_particle: float) -> bool:
        """Take one check's numbers; True when the packing is settled."""
        c = self.criterion
        self.checks_all_in = (self.checks_all_in + 1) if inserted >= c.particles else 0
        self.quiet_checks = (self.quiet_checks + 1) if c.is_quiet(inserted, vmax, ke_per_particle) else 0
        return self.checks_all_in >= c.checks_after_insertion and self.quiet_checks >= c.quiet_checks_needed


def _checks_spanning(duration: float, interval: float) -> int:
    """Checks needed so that the first and the last lie at least `duration` apart."""
    # a hair of relative slack so that a duration of exactly k intervals needs k + 1 checks, not k + 2
    return 1 + max(0, math.ceil(duration / interval * (1.0 - 1e-12)))


def settle_criterion(case: Case, params: CaseParameters, release: Release | None = None) -> SettleCriterion:
    """The criterion of a run of `case`: its filling's release, or that of an initial set."""
    release = release if release is not None else filling_release(case)
    num = case.numerics
    g = case.gravity if case.has("gravity") else 0.0
    interval = params.check_every_steps * params.timestep
    fall = free_fall_time(release.height, release.speed, g) if g > 0 else 0.0
    contact = kuwabara_kono_collision(params.pair, max(num.settle_max_speed, SLOWEST_COLLISION),
                                      limit_force=case.contact.limit_force, rtol=1e-8).contact_time
    window = QUIET_CONTACT_TIMES * contact
    if g > 0:
        window = max(window, 2.0 * num.settle_max_speed / g)
    return SettleCriterion(
        particles=release.count, max_speed=num.settle_max_speed, kinetic_energy=num.settle_kinetic_energy,
        check_every_steps=params.check_every_steps, check_interval=interval, release=release, gravity=g,
        fall_time=fall, contact_time=contact, quiet_window=window,
        checks_after_insertion=_checks_spanning(fall, interval),
        quiet_checks_needed=_checks_spanning(window, interval))
