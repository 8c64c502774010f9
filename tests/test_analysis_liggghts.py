"""On real LIGGGHTS output: the solver's contact list (pair/gran/local) and the geometric
detection from the atom dump find the same id pairs, and the analysis of the run folder
gives a packing a poured bed can have.

Runs the in-volume smoke cases (300 spheres, a few seconds each) with the project's runner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.pipeline import analyze, analyze_run

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

CASES = Path(__file__).resolve().parents[1] / "cases" / "smoke"


def _quiet(_message: str) -> None:
    pass


@pytest.fixture(scope="module", params=["cuboid_in_volume", "cylinder_in_volume"])
def run_dir(request, tmp_path_factory):
    from contactnet.case import load_case
    from contactnet.engines import run_case

    out = tmp_path_factory.mktemp(request.param)
    record = run_case(load_case(CASES / f"{request.param}.toml"), out / "run", engine="liggghts",
                      progress=False)
    assert record.status == "settled", record.message
    return out / "run"


def test_pair_dump_and_geometric_detection_find_the_same_pairs(run_dir):
    files = sorted(str(p) for p in (run_dir / "post").glob("*.dump"))
    from_pairs = analyze(files, None, contacts_from="pairs", bootstrap=2, figures=False, progress=_quiet)
    # the runner dumps positions at full precision (%.17g-like), so the default tolerance of
    # 1e-6 d (2 nm) only absorbs rounding; a pair with a gap below 2 nm would be the one
    # legitimate difference, and the comparison says how many there are
    from_positions = analyze(files, None, contacts_from="positions", bootstrap=2, figures=False,
                             progress=_quiet)
    assert from_pairs.contacts.n > 0.5 * from_pairs.atoms.n            # a settled bed, not a gas
    assert from_pairs.contacts.pair_set() == from_positions.contacts.pair_set()
    # the solver's delta is the geometric overlap R_i + R_j - |x_j - x_i| of the dumped positions
    c = from_pairs.contacts
    geometric = from_pairs.atoms.radii[c.index_i] + from_pairs.atoms.radii[c.index_j] - np.linalg.norm(
        from_pairs.atoms.positions[c.index_j] - from_pairs.atoms.positions[c.index_i], axis=1)
    # printed with 16 significant digits: |x| ~ 1e-2 m rounds at 1e-18 m, far below 1e-15 m
    np.testing.assert_allclose(c.overlap, geometric, rtol=0, atol=1e-15)
    assert np.all(c.overlap > 0)


def test_g_printed_positions_with_the_print_tolerance_miss_no_solver_contact(run_dir):
    from contactnet.analysis.contacts import detect_contacts, print_precision_tolerance
    from contactnet.io.frames import AtomFrame

    files = sorted(str(p) for p in (run_dir / "post").glob("*.dump"))
    exact = analyze(files, None, contacts_from="pairs", bootstrap=2, figures=False, progress=_quiet)
    atoms = exact.atoms
    # what LIGGGHTS's default dump format (%g, 6 significant digits) would have printed
    printed = np.vectorize(lambda v: float(f"{v:g}"))(atoms.positions)
    rounded = AtomFrame(atoms.timestep, atoms.ids, printed, atoms.radii)
    tol = print_precision_tolerance(printed, 2 * float(atoms.radii.mean()))
    found = detect_contacts(rounded, relative_tolerance=tol).pair_set()
    solver = exact.contacts.pair_set()
    # the tolerance bounds the rounding error of every distance, so no touching pair is lost;
    # pairs closer than the tolerance but not touching may be added (reported, not asserted)
    assert solver <= found
    print(f"{run_dir.parent.name}: %g tolerance {tol:.3g} d, solver {len(solver)} pairs, "
          f"{len(found - solver)} extra")


def test_run_folder_analysis_is_a_plausible_poured_bed(run_dir):
    result = analyze_run(run_dir, bootstrap=20, figures=False, progress=_quiet)
    s = result.summary
    assert s["source"] == "pairs" and s["force_source"] == "dump"
    assert result.packing.container.assumed == "run parameters"
    # PHYSICS.md: poured monodisperse spheres pack at 0.55-0.64 (random loose to random close);
    # a 300-sphere core is a few hundred spheres, so allow 0.50-0.68
    assert 0.50 < s["packing_fraction_core"] < 0.68
    # frictional pours (μ = 0.3): Z between the isostatic limits 4 and 6 without rattlers;
    # the free surface and walls lower the mean over all particles, hence 3-6.5 for it
    assert 3.0 < s["coordination_number"] < 6.5
    assert 3.5 < s["coordination_number_without_rattlers"] < 6.5
    # (no equator-excess check here: with ~600 contacts the equator fraction has a binomial
    # σ ≈ 0.015, as large as the excess a 300-sphere bed shows; that is a claim for 3000)
    assert (run_dir / "analysis" / "maps.npz").is_file()
    print(f"{run_dir.parent.name}: phi_core={s['packing_fraction_core']:.4f} Z={s['coordination_number']:.3f} "
          f"Z_nr={s['coordination_number_without_rattlers']:.3f} eq={s['equator_fraction']:.4f} "
          f"a={s['fabric_anisotropy']:.4f} contacts={s['n_contacts']}")


def test_stress_force_fabric_meets_the_direct_stress_to_what_it_neglects(run_dir):
    """The first-order stress–force–fabric relation against the Love–Weber sum on a settled
    LIGGGHTS bed (issue 13, item 2). It neglects (anisotropy module docstring) the second-order
    products of the anisotropies, the antisymmetric part of the summed σ, the branch lengths'
    spread about l̄, and the distributions' harmonics of degree 4 and more. The first three are
    computed; the last is not, and is allowed as much again as the other three together: the
    difference must stay below twice their sum. The second-order term is of order a² (about
    1 % of p for a_c, a_n ≈ 0.16); the smoke beds show 0.8-1.2 % differences (second-order terms 0.5-0.7 %)."""
    result = analyze_run(run_dir, bootstrap=2, figures=False, progress=_quiet)
    whole = result.summary["network_measures"]["regions"]["whole"]
    check = whole["stress_force_fabric_check"]
    neglected = check["second_order_term"] + check["antisymmetric_part"] + check["branch_length_departure"]
    assert 0 < whole["stress_force_fabric_difference"] < 2 * neglected
    # the stress is compressive and the anisotropies are those of a poured bed (not a lattice)
    assert np.trace(np.array(whole["stress"])) > 0
    assert 0.02 < whole["anisotropy"]["a_c"]["magnitude"] < 0.5
    print(f"{run_dir.parent.name}: SFF difference {whole['stress_force_fabric_difference']:.4f} p, "
          + ", ".join(f"{k} {v:.4f}" for k, v in check.items()))
