"""The time loop of the mini DEM: one velocity-Verlet step with neighbour-list upkeep."""

from __future__ import annotations

import numpy as np

from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.forces import PairContactTerm, WallContactTerm
from contactnet.engines.minidem.guard import RunawayGuard
from contactnet.engines.minidem.integrator import drift, half_kick
from contactnet.engines.minidem.neighbors import NeighborList, spatial_order
from contactnet.engines.minidem.scene import Scene, build_force_field
from contactnet.engines.minidem.state import State


class Simulation:
    """A scene and its particles, advanced step by step like LIGGGHTS's Verlet run: forces are
    computed once at set-up, then each step half-kicks, drifts, inserts, updates the neighbour
    list, computes forces and half-kicks again. A RunawayGuard, when given, checks the motion
    at set-up and before every neighbour-list rebuild. A large scene (Scene.sorts) puts the
    particles in cell order at every rebuild: the state, the pair list and the wall history are
    permuted alike, and the contact history follows each pair by its ids."""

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
        self._rebuild()
        self.forces(self.state, self.scene.dt)
        self._set_up = True

    def _rebuild(self) -> None:
        """Rebuild the neighbour list, after a spatial sort where the scene asks for one."""
        s = self.state
        sort = self.scene.sorts(s.n)
        if sort:
            order = spatial_order(s.x, 2.0 * float(s.radius.max()) + self.scene.skin)
            s.permute(order)
            self.neighbors.permute(order)
            self.forces.permute(order)
        self.neighbors.update(s.x, s.radius, s.ids, force=True, memory_order=sort)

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
        self._finish_step(inserted or self.neighbors.needs_rebuild(s.x))

    def _finish_step(self, rebuild: bool) -> None:
        """The rest of a step after the drift: the list upkeep, the forces, the second half kick."""
        s, dt = self.state, self.scene.dt
        if rebuild:
            # a particle has moved by half the skin: the moment to see whether it is running away,
            # before the rebuild spans a cell grid over wherever it went
            if self.guard is not None:
                self.guard.check_motion(s)
            self._rebuild()
        self.forces(s, dt)
        half_kick(s, dt)
        s.step += 1
        s.time += dt

    def run(self, steps: int) -> None:
        """`steps` steps, one Python call each (see advance for the fast path)."""
        for _ in range(steps):
            self.step()

    @property
    def compiled(self) -> bool:
        """Whether advance can take its compiled path: numba is there and the scene uses it."""
        return self.scene.backend == "compiled" and kernels.AVAILABLE

    def advance(self, steps: int) -> None:
        """`steps` steps without insertion, the same to the last bit as run(steps), but in compiled
        stretches between neighbour-list rebuilds (kernels.advance): no Python between steps,
        which at a few hundred particles costs more than the forces. The numpy backend steps one
        by one."""
        if not self.compiled:
            return self.run(steps)
        if not self._set_up:
            self.set_up()
        s, scene, pair = self.state, self.scene, self.pair_term
        walls, gravity = self._wall_term(), scene.gravity
        tangential, damping = pair.switches()
        left = steps
        while left > 0:
            p, (r_eff, kn, cn, gtm, kt, mu), buffers = pair.compiled_arrays(s)
            if walls is not None:
                wall_arrays, w_shear = walls.compiled_arrays(s), walls.shear
            else:
                wall_arrays, w_shear = _NO_WALLS, np.zeros((s.n, 0, 3))
            done, rebuild, s.time = kernels.advance(
                left, s.x, s.v, s.omega, s.force, s.torque, s.radius, s.mass, s.inertia,
                self.neighbors.positions_at_build, self.neighbors.rebuild_distance_sq, scene.dt, s.time,
                p.i, p.j, r_eff, kn, cn, gtm, kt, mu, p.shear, *buffers,
                walls is not None, *wall_arrays, w_shear, pair.limit_force, tangential, damping, gravity is not None,
                0.0 if gravity is None else float(gravity))
            s.step += done
            left -= done
            if done and not rebuild:
                pair.recorded(p, buffers)     # written at the stretch's last step (_finish_step records its own)
            if rebuild:
                # the kernel stopped after this step's drift: the list upkeep and the rest here
                self._finish_step(True)
                left -= 1

    def _wall_term(self) -> WallContactTerm | None:
        return next((t for t in self.forces.terms if isinstance(t, WallContactTerm)), None)


# kernels.advance with no walls: empty arrays of the types it compiles for
_NO_WALLS = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0),
             np.zeros(0), np.zeros(0), np.zeros(0))
