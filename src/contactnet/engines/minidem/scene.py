"""The mini DEM's scene: everything a run needs, resolved from a Case and its CaseParameters,
and the refusal of whatever the engine does not implement (before anything runs)."""

from __future__ import annotations

from dataclasses import dataclass, field

from contactnet.case import Case, key_location
from contactnet.errors import ContactnetError, locate
from contactnet.physics.parameters import CaseParameters, Geometry
from contactnet.physics import ContactLaw
from contactnet.physics.class_laws import ClassLaws
from contactnet.engines.minidem.forces import (ForceField, GravityTerm, LawTable, PairContactTerm, TangentialHistory, Term,
                                               WallContactTerm)
from contactnet.engines.minidem import kernels
from contactnet.engines.minidem.neighbors import NeighborList
from contactnet.engines.minidem.walls import Wall, container_walls

# Effects this engine computes; anything else a case lists is refused by name.
IMPLEMENTED_EFFECTS = frozenset({"gravity", "walls", "friction", "tangential_damping"})
IMPLEMENTED_MODELS = ("kuwabara_kono",)

# From how many particles the state is put in cell order at each neighbour-list rebuild (LIGGGHTS
# `atom_modify sort`). The pair loop alone on the settled beds of benchmarks/bench_minidem.py,
# bed order / cell order (min of 7 interleaved repeats, loaded machine): 1.01 at 300, 1.05 at
# 3000, 1.51 at 10000 spheres; a jittered lattice in random order: 2.7 at 30000. Below a few
# thousand the particle arrays (~200 B a particle) fit in a core's L2 cache; there the order in
# which the forces are summed (and the particles' places, which tests and users index) is kept.
SPATIAL_SORT_FROM = 5000


@dataclass(frozen=True)
class Scene:
    """A resolved mini DEM scene. gravity is None without the gravity effect; walls is empty
    without the walls effect; friction switches the tangential spring-slider on. laws: the law
    of every particle class pair and class-wall contact (None: pair_law and wall_law for the one
    class of type 1); density is the one class's (the state carries each particle's mass)."""

    dt: float
    pair_law: ContactLaw
    wall_law: ContactLaw
    density: float
    skin: float
    limit_force: bool = True
    gravity: float | None = None
    walls: tuple[Wall, ...] = ()
    friction: bool = False
    tangential_damping: bool = False
    geometry: Geometry | None = None
    effects: frozenset[str] = field(default_factory=frozenset)
    # "compiled": the numba loops of kernels.py where numba is installed; "numpy": vectorised numpy
    backend: str = "compiled"
    laws: ClassLaws | None = None
    # put the particles in cell order at every neighbour-list rebuild from this many particles on
    # (None: never), so that the pair loop walks memory in order; the frames keep the order the
    # particles came in, but the forces are summed in another order (round-off)
    sort_from: int | None = SPATIAL_SORT_FROM

    def sorts(self, n: int) -> bool:
        """Whether a state of n particles is put in cell order at a rebuild."""
        return self.sort_from is not None and n >= self.sort_from

    @property
    def class_laws(self) -> ClassLaws:
        return self.laws if self.laws is not None else ClassLaws(((self.pair_law,),), (self.wall_law,))

    def describe(self) -> dict:
        """The scene as plain data, written to scene.json beside the run."""
        return {
            "engine": "minidem",
            "timestep": self.dt,
            "effects": sorted(self.effects),
            "terms": self.term_names(),
            "gravity": self.gravity,
            "limit_force": self.limit_force,
            "skin": self.skin,
            "density": self.density,
            "walls": [w.describe() for w in self.walls],
            "pair_law": self.pair_law.__dict__,
            "wall_law": self.wall_law.__dict__,
            "classes": self.class_laws.count,
            "integrator": "velocity Verlet (nve/sphere), I = 2/5 m R^2",
            "normal_model": "hertz/stiffness (Kuwabara-Kono)",
            "tangential_model": "history" if self.friction else "off",
            "neighbor_list": "cell list, rebuilt when a particle moved more than skin/2",
            "spatial_sort": ("off" if self.sort_from is None else
                             f"cell order at every rebuild from {self.sort_from} particles on"),
            "backend": "compiled (numba)" if self.backend == "compiled" and kernels.AVAILABLE else "numpy",
        }

    def term_names(self) -> list[str]:
        names = ["pair_contact"]
        if self.walls:
            names.append("wall_contact")
        if self.gravity is not None:
            names.append("gravity")
        return names


def refuse_unsupported(case: Case) -> None:
    """Raise ContactnetError naming the first feature of `case` this engine does not implement."""
    where = case.source or "<case>"
    missing = sorted(case.effects - IMPLEMENTED_EFFECTS)
    if missing:
        raise ContactnetError(
            f"the mini DEM does not implement the effect(s) {', '.join(repr(m) for m in missing)}",
            locate(where, key="effects.enabled"),
            "remove them from effects.enabled, or run with the LIGGGHTS engine (--engine liggghts)")
    if case.contact.model not in IMPLEMENTED_MODELS:
        raise ContactnetError(
            f"the mini DEM does not implement contact.model = {case.contact.model!r} "
            f"(it implements {', '.join(IMPLEMENTED_MODELS)})",
            locate(where, key="contact.model"),
            "use contact.model = 'kuwabara_kono', or run with the LIGGGHTS engine (--engine liggghts)")
    if case.container.shape == "mesh":
        raise ContactnetError(
            f"the mini DEM has analytic walls only (floor, planes, cylinder) and cannot run the container mesh "
            f"{case.container.mesh_file!r}", key_location(case, "container.file"),
            "run this case with LIGGGHTS (--engine liggghts), or use shape = \"cuboid\" or \"cylinder\"")
    if case.settlement is not None:
        raise ContactnetError(
            "the mini DEM's floor is the fixed plane z = 0: it cannot lower it for the settlement step",
            key_location(case, "settlement.floor_drop_in_diameters"),
            "run this case with LIGGGHTS (--engine liggghts), or remove the [settlement] section")
    if case.output.vtk:
        raise ContactnetError("the mini DEM does not write VTK dumps (output.vtk = true)",
                              locate(where, key="output.vtk"),
                              "set output.vtk = false (the text dumps are written), or run with LIGGGHTS")


def scene_from_case(case: Case, params: CaseParameters) -> Scene:
    """The scene of a case: its laws and time step from `params`, only the effects it lists."""
    refuse_unsupported(case)
    return Scene(
        dt=params.timestep, pair_law=params.pair, wall_law=params.wall,
        density=case.particles.material.density,
        skin=params.skin if params.skin is not None else case.numerics.skin_in_diameters * case.particles.diameter,
        limit_force=case.contact.limit_force,
        gravity=case.gravity if case.has("gravity") else None,
        walls=tuple(container_walls(params.geometry)) if case.has("walls") else (),
        friction=case.has("friction"),
        tangential_damping=case.has("tangential_damping"),
        geometry=params.geometry,
        effects=case.effects,
        laws=params.laws,
    )


def build_force_field(scene: Scene, neighbors: NeighborList) -> ForceField:
    """Compose the force loop from the scene's effects and no others."""
    def tangential() -> TangentialHistory | None:
        return TangentialHistory(scene.tangential_damping) if scene.friction else None

    compiled = scene.backend == "compiled"
    laws = scene.class_laws
    terms: list[Term] = [PairContactTerm(LawTable.pairs(laws), scene.limit_force, neighbors, tangential(), compiled)]
    if scene.walls:
        terms.append(WallContactTerm(LawTable.walls(laws), scene.limit_force, list(scene.walls), tangential(), compiled))
    if scene.gravity is not None:
        terms.append(GravityTerm(scene.gravity))
    return ForceField(terms)
