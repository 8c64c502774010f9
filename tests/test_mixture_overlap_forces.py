"""Forces from overlaps in a mixture: every contact takes the law of its own two classes.

Two materials of very different stiffness (E 8.7 MPa against 870 MPa, a factor 100) and unequal
radii (0.8 mm against 1.2 mm), so that using one class's E* or R* for another pair is off by
far more than rounding. The expected force is Hertz's closed form written out here,
F = 4/3 E*_ab sqrt(R*_ab) δ^1.5 with 1/E*_ab = (1 - ν_a²)/E_a + (1 - ν_b²)/E_b (the "standard"
effective modulus) and R*_ab = R_a R_b/(R_a + R_b), not taken from the code under test.
The comparison is to 1e-12 relative: the same formula in double precision.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.contacts import detect_contacts
from contactnet.analysis.pipeline import run_inputs
from contactnet.case import parse_case, particle_classes
from contactnet.commands.generate import generated_record
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.run_folder import write_record
from contactnet.io.frames import AtomFrame
from contactnet.io.writers import write_atom_dump
from contactnet.physics.class_laws import class_laws
from contactnet.physics.parameters import derive

SOFT = {"E": 8.7e6, "nu": 0.17, "r": 0.0008}
HARD = {"E": 8.7e8, "nu": 0.3, "r": 0.0012}

CASE = f"""
name = "two_materials"
seed = 15485863

[particles]
count = 100
diameter = 0.002

[types.soft]
material = {{ name = "soft", youngs_modulus = {SOFT['E']}, poisson_ratio = {SOFT['nu']}, bulk_viscosity = 700.0, viscous_poisson = 0.15, density = 1050.0 }}
number_fraction = 0.5
diameter = {2 * SOFT['r']}

[types.hard]
material = {{ name = "hard", youngs_modulus = {HARD['E']}, poisson_ratio = {HARD['nu']}, bulk_viscosity = 900.0, viscous_poisson = 0.2, density = 1200.0 }}
number_fraction = 0.5
diameter = {2 * HARD['r']}

[friction]
soft-soft = 0.3
soft-hard = 0.3
hard-hard = 0.3

[container]
shape = "cylinder"
diameter_in_diameters = 10
height_in_diameters = 14

[filling]
method = "in_volume"
fill_height_in_diameters = 13

[contact]
model = "kuwabara_kono"
effective_modulus = "standard"

[output]
dumps = ["atoms"]
"""


def hertz(a: dict, b: dict, overlap: float) -> float:
    e_star = 1.0 / ((1.0 - a["nu"] ** 2) / a["E"] + (1.0 - b["nu"] ** 2) / b["E"])
    r_star = a["r"] * b["r"] / (a["r"] + b["r"])
    return 4.0 / 3.0 * e_star * math.sqrt(r_star) * overlap ** 1.5


def scene(case):
    """Three isolated pairs, soft-hard, soft-soft and hard-hard, each with its own overlap,
    the atom types those the case gives its classes."""
    type_of = {name: t for t, name in particle_classes(case).species_of_type().items()}
    pairs = [(SOFT, "soft", HARD, "hard", 2e-6), (SOFT, "soft", SOFT, "soft", 3e-6), (HARD, "hard", HARD, "hard", 5e-6)]
    positions, radii, types, expected = [], [], [], {}
    for k, (a, na, b, nb, overlap) in enumerate(pairs):
        x = 0.02 * k                                    # pairs 20 mm apart: no contact between them
        positions += [[x, 0.0, 0.01], [x + a["r"] + b["r"] - overlap, 0.0, 0.01]]
        radii += [a["r"], b["r"]]
        types += [type_of[na], type_of[nb]]
        expected[(2 * k + 1, 2 * k + 2)] = hertz(a, b, overlap)
    atoms = AtomFrame(0, np.arange(1, 7, dtype=np.int64), np.array(positions), np.array(radii),
                      velocities=np.zeros((6, 3)), columns={"type": np.array(types, dtype=np.int64)})
    return atoms, expected


def forces_by_pair(contacts) -> dict:
    return {(int(i), int(j)): float(f) for i, j, f in zip(contacts.id_i, contacts.id_j, contacts.normal_force)}


def test_each_pair_of_a_mixture_has_its_own_hertz_law():
    case = parse_case(CASE)
    atoms, expected = scene(case)
    contacts = detect_contacts(atoms, law=class_laws(case, particle_classes(case)), force_from="overlap")
    got = forces_by_pair(contacts)
    assert set(got) == set(expected)
    for pair, force in expected.items():
        assert got[pair] == pytest.approx(force, rel=1e-12), pair


def test_a_run_folder_of_a_mixture_gives_the_analysis_every_pair_law(tmp_path):
    """The path a run's analysis takes (run.json's case → the law handed to the contacts)."""
    case_file = tmp_path / "two_materials.toml"
    case_file.write_text(CASE)
    case = parse_case(CASE, case_file)
    atoms, expected = scene(case)
    run = tmp_path / "run"
    run.mkdir()
    params = derive(case)
    write_record(run, generated_record(case, params, render_deck(case, params, run)))
    write_atom_dump(run / "post" / "atoms_0.dump", atoms, columns=("id", "type", "x", "y", "z", "radius"))
    _, kw = run_inputs(run)
    contacts = detect_contacts(atoms, law=kw["law"], force_from="overlap")
    got = forces_by_pair(contacts)
    for pair, force in expected.items():
        assert got[pair] == pytest.approx(force, rel=1e-12), pair


@pytest.mark.reliability
@pytest.mark.parametrize("wrong_type", [0, 3])
def test_an_atom_type_outside_the_cases_classes_is_a_user_error(wrong_type):
    """Dumps analysed with another case's classes (a type the case has not): a ContactnetError
    naming the type and the fix, not an IndexError from the law table."""
    from contactnet.errors import ContactnetError
    case = parse_case(CASE)
    atoms, _ = scene(case)
    atoms.columns["type"][1] = wrong_type
    with pytest.raises(ContactnetError, match=f"atom type {wrong_type} is not one of the case's 2 particle classes"):
        detect_contacts(atoms, law=class_laws(case, particle_classes(case)), force_from="overlap")
