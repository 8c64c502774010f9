"""The time loop of the mini DEM: one velocity-Verlet step with neighbour-list upkeep."""

from __future__ import annotations

from contactnet.engines.minidem.forces import PairContactTerm
from contactnet.engines.minidem.guard import RunawayGuard
from contactnet.engines.minidem.integrator import drift, half_kick
from contactnet.engines.minidem.neighbors import NeighborList
from contactnet.engines.minidem.scene import Scene, build_force_field
from contactnet.engines.minidem.state import State


class Simulation:
    """A scene and its particles, advanced step by step like LIGGGHTS's Verlet run: forces are
    computed once at set-up, then each step half-kicks, drifts, inserts, updates the neighbour
    list, computes forces and half-kicks again. A RunawayGuard, when given, checks the motion
    at set-up and before every neighbour-list rebuild."""

    def __init__(self, scene: Scene, state: State | None = None, guard: RunawayGuard | None = None):
        self.scene = scene
        self.state = state if state is not None else State.empty()
        self.guard = guard
        self.neighbors = NeighborList(scene.skin)
        self.forces = build_force_field(scene, self.neighbors)
        self._set_up = False

    @property
    def pair_term(self) -> PairContactTerm:
        term = self.forces.terms[0]
        assert isinstance(term, PairContactTerm)
        return term

    def set_up(self) -> None:
        """Build the neighbour list and compute the forces of the initial state."""
        if self.guard is not None:
            self.guard.check_motion(self.state)
        self.neighbors.update(self.state.x, self.state.radius, self.state.ids, force=True)
        self.forces(self.state, self.scene.dt)
        self._set_up = True

    def step(self, new_particles: State | None = None) -> None:
        """Advance one time step; `new_particles` (with ids) are inserted after the drift."""
        if not self._set_up:
            self.set_up()
        s, dt = self.state, self.scene.dt
        half_kick(s, dt)
        drift(s, dt)
        inserted = new_particles is not None and new_particles.n > 0
        if inserted:
            s.append(new_particles)
        if inserted or self.neighbors.needs_rebuild(s.x):
            # a particle has moved by half the skin: the moment to see whether it is running away,
            # before the rebuild spans a cell grid over wherever it went
            if self.guard is not None:
                self.guard.check_motion(s)
            self.neighbors.update(s.x, s.radius, s.ids, force=True)
        self.forces(s, dt)
        half_kick(s, dt)
        s.step += 1
        s.time += dt

    def run(self, steps: int) -> None:
        for _ in range(steps):
            self.step()
