"""The mini DEM's watch over a run: particles that leave the box or pass through a wall,
speeds past the physical bound, NaN, and mechanical energy growing with no source
(contactnet.physics.runaway defines the bounds). A breach raises RunError naming the
particles by id, within seconds: the motion checks run before every neighbour-list rebuild
(which a fast particle forces every few steps, and which would otherwise build a cell grid
over the escaped particle's whole flight until memory runs out), the energy check at every
settle check.
"""

from __future__ import annotations

import numpy as np

from contactnet.engines.initial_set import ids_text
from contactnet.engines.minidem.state import State
from contactnet.errors import RunError, locate
from contactnet.physics.runaway import (ENERGY_GROWTH_TOLERANCE, RUNAWAY_FIX, EnergyBudget, RunawayBounds,
                                        mechanical_energy)

# How many of the most energetic particles an energy-growth message names.
_NAMED = 10


class RunawayGuard:
    """Checks a State against the RunawayBounds and EnergyBudget of physics.runaway."""

    def __init__(self, bounds: RunawayBounds, energy: EnergyBudget, gravity: float, where: str):
        self.bounds = bounds
        self.energy = energy
        self.gravity = gravity
        self.where = where

    def _fail(self, what: str, s: State) -> RunError:
        return RunError(what, locate(self.where, timestep=s.step) + f" (t = {s.time:.4g} s)", RUNAWAY_FIX)

    def check_motion(self, s: State) -> None:
        """Raise RunError if a particle is NaN, outside the box, through a wall or too fast."""
        bad = np.flatnonzero(~(np.isfinite(s.x).all(axis=1) & np.isfinite(s.v).all(axis=1)))
        if bad.size:
            raise self._fail(f"the mini DEM blew up: position or velocity of particle(s) {ids_text(s.ids[bad])} "
                             "is not a number", s)
        out = self.bounds.outside_box(s.x)
        if out.size:
            x, y, z = s.x[out[0]]
            box = ", ".join(f"{lo:.4g}..{hi:.4g}" for lo, hi in self.bounds.box)
            raise self._fail(f"{out.size} of {s.n} particles left the simulation box "
                             f"(LIGGGHTS would lose them): id(s) {ids_text(s.ids[out])}; id {int(s.ids[out[0]])} "
                             f"is at ({x:.4g}, {y:.4g}, {z:.4g}) m, the box spans x, y, z = {box} m", s)
        through = self.bounds.through_walls(s.x)
        if through.size:
            raise self._fail(f"{through.size} particle(s) passed through a container wall: id(s) "
                             f"{ids_text(s.ids[through])}", s)
        fast = self.bounds.too_fast(s.v)
        if fast.size:
            speed = np.sqrt(np.einsum("ij,ij->i", s.v[fast], s.v[fast]))
            raise self._fail(f"{fast.size} particle(s) move faster than the physical bound "
                             f"{self.bounds.speed:.3g} m/s (up to {float(speed.max()):.3g} m/s): id(s) "
                             f"{ids_text(s.ids[fast])}; the bound is {self.bounds.reason()}", s)

    def check_energy(self, s: State) -> None:
        """Raise RunError if the mechanical energy exceeds what the particles can have brought in."""
        if s.n == 0:
            return
        energy = mechanical_energy(s.mass, s.inertia, s.x, s.v, s.omega, self.gravity)
        total, limit = float(energy.sum()), self.energy.limit(s.n)
        if total > limit:
            top = s.ids[np.argsort(energy)[::-1][:_NAMED]]
            raise self._fail(f"the mechanical energy grew to {total:.4g} J with no source: {s.n} particles can have "
                             f"brought at most {limit:.4g} J (their release energy, {ENERGY_GROWTH_TOLERANCE:g} of it "
                             f"for the integrator); the most energetic: id(s) {ids_text(top)}", s)
