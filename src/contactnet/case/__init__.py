"""The case file: the scene model (dataclasses), its schema and located reader, and the
named materials. `load_case(path)` is the entry point."""

from contactnet.case.materials import NAMED_MATERIALS, RAPESEED, RIGID, Material
from contactnet.case.model import (CONTACT_MODELS, CONTAINER_SHAPES, DUMP_KINDS, EFFECTS, FILLING_METHODS,
                                   MAX_PARTICLES, MAX_SEED, POURED_PACKING, RANDOM_CLOSE_PACKING, WALL_KINDS, Case,
                                   Contact, Container, Filling, Mixture, Numerics, Output, Particles, ParticleType,
                                   Settlement, SizeDistribution, Walls)
from contactnet.case.classes import ClassTable, ParticleClass, capacity, expected_fill_height, particle_classes
from contactnet.case.reader import key_location, load_case, parse_case

__all__ = [
    "NAMED_MATERIALS", "RAPESEED", "RIGID", "Material",
    "CONTACT_MODELS", "CONTAINER_SHAPES", "DUMP_KINDS", "EFFECTS", "FILLING_METHODS", "MAX_PARTICLES", "MAX_SEED",
    "POURED_PACKING", "RANDOM_CLOSE_PACKING", "Case", "Contact", "Container", "Filling", "Numerics",
    "Output", "Particles", "WALL_KINDS", "Walls", "capacity", "Mixture", "ParticleType", "Settlement", "SizeDistribution",
    "ClassTable", "ParticleClass", "particle_classes", "expected_fill_height", "key_location", "load_case",
    "parse_case",
]
