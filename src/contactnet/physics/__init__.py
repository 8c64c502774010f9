"""Physics, written once: the contact law and its LIGGGHTS mapping, time scales, the
single-collision integrator, the parameters derived from a case, and the settle criterion.
Both engines, the study and the analysis take their numbers from here.

The package namespace re-exports the law, time scales and collision integrator, so
`from contactnet import physics; physics.contact_law(...)` reads as one vocabulary.
"""

from contactnet.physics.bodies import (SPHERE_INERTIA_FACTOR, STANDARD_GRAVITY, free_fall_speed, free_fall_time,
                                       sphere_inertia, sphere_mass)
from contactnet.physics.collision import (CollisionResult, equivalent_restitution, hertz_input_restitution,
                                          hertz_model_collision, integrate_collision, kuwabara_kono_collision,
                                          restitution_curve)
from contactnet.physics.contact_law import (HERTZ_MODEL_MIN_RESTITUTION, HERTZ_TIME_PREFACTOR, MODULUS_FORMULAS,
                                            ContactLaw, ModulusFormula, contact_law, effective_modulus,
                                            effective_shear_modulus, effective_viscosity, hertz_contact_time,
                                            hertz_peak_overlap, kk_normal_force, liggghts_hertz_force,
                                            mindlin_history_force, static_overlap)
from contactnet.physics.timescales import VERLET_SAFETY, TimestepLimit, damped_verlet_bound, rayleigh_time, timestep_limit

__all__ = [
    "SPHERE_INERTIA_FACTOR", "STANDARD_GRAVITY", "free_fall_speed", "free_fall_time", "sphere_inertia", "sphere_mass",
    "CollisionResult", "equivalent_restitution", "hertz_input_restitution", "hertz_model_collision",
    "integrate_collision", "kuwabara_kono_collision", "restitution_curve",
    "HERTZ_MODEL_MIN_RESTITUTION", "HERTZ_TIME_PREFACTOR", "MODULUS_FORMULAS", "ContactLaw", "ModulusFormula",
    "contact_law", "effective_modulus", "effective_shear_modulus", "effective_viscosity", "hertz_contact_time",
    "hertz_peak_overlap", "kk_normal_force", "liggghts_hertz_force", "mindlin_history_force", "static_overlap",
    "VERLET_SAFETY", "TimestepLimit", "damped_verlet_bound", "rayleigh_time", "timestep_limit",
]
