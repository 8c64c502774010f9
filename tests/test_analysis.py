"""The analysis of frames: exported files, their keys and shapes, round trips, cross-checks."""

from __future__ import annotations

import gzip
import json
import math

import meshio
import numpy as np
import pandas as pd
import pytest

from contactnet.analysis.pipeline import SUMMARY_KEYS, analyze_frames
from contactnet.errors import ContactnetError
from contactnet.analysis.export import CONTACT_COLUMNS
from contactnet.io.frames import ContactFrame
from contactnet.analysis.stats import ContainerGeometry

from test_analysis_lattices import D, sc_neighbour_pairs, simple_cubic


def _quiet(_message: str) -> None:
    pass


@pytest.fixture(scope="module")
def lattice_analysis(tmp_path_factory):
    """A compressed simple cubic lattice with a pair frame that carries forces and overlaps."""
    out = tmp_path_factory.mktemp("analysis")
    atoms = simple_cubic(10, spacing=D * (1 - 1e-4))
    pairs = sorted(sc_neighbour_pairs(10))
    i = np.array([p[0] for p in pairs]) - 1
    j = np.array([p[1] for p in pairs]) - 1
    force = np.linalg.norm(atoms.positions[j], axis=1)[:, None] * np.array([[0.0, 0.0, 1.0]])
    frame = ContactFrame(0, atoms.ids[i], atoms.ids[j], atoms.positions[i], atoms.positions[j],
                         force_normal=force, delta=np.full(len(pairs), 1e-4 * D))
    result = analyze_frames(atoms, frame, out, container=ContainerGeometry.from_geometry("cuboid", 5 * D),
                            bootstrap=20, figures=False, progress=_quiet)
    return result, out


def test_maps_npz_has_the_documented_arrays_and_shapes(lattice_analysis):
    result, out = lattice_analysis
    with np.load(out / "maps.npz") as data:
        assert set(data.files) == {"counts", "P", "density", "force_map", "theta_edges", "phi_edges", "provenance"}
        for key in ("counts", "P", "density", "force_map"):
            assert data[key].shape == (90, 180)
        assert data["theta_edges"][0] == 0.0 and data["theta_edges"][-1] == pytest.approx(math.pi)
        assert data["phi_edges"].shape == (181,)
        np.testing.assert_array_equal(data["counts"], result.map.counts)
        assert data["force_map"].max() == 1.0
        assert data["P"].sum() == pytest.approx(1.0, abs=1e-12)


def test_summary_json_round_trip(lattice_analysis):
    result, out = lattice_analysis
    summary = json.loads((out / "summary.json").read_text())
    assert set(SUMMARY_KEYS) <= set(summary)
    assert summary["n_particles"] == 1000 and summary["n_contacts"] == 2700
    assert summary["source"] == "pairs" and summary["force_source"] == "dump"
    assert summary["coordination_number"] == pytest.approx(5.4)            # 2 × 2700 / 1000
    # spacing 0.9999 d: the core (|x|, |y| < 3 d) still holds 6 × 6 whole columns per layer over
    # (6 d)², and layers are 0.9999 d apart: π/6 / 0.9999. The core's z ends cut layers off
    # their cell boundaries by up to 1e-4 d each: 2 × 1e-4 d / 6 d ≈ 3e-5 relative per end.
    assert summary["packing_fraction_core"] == pytest.approx(math.pi / 6 / 0.9999, rel=1e-4)
    np.testing.assert_allclose(summary["fabric_tensor"], np.eye(3) / 3, atol=1e-15)
    assert summary["fabric_anisotropy"] == pytest.approx(0.0, abs=1e-13)
    assert summary["equator_fraction"] == pytest.approx(2 / 3)             # x and y contacts
    assert len(summary["theta_profile"]["density"]) == 90
    assert summary["noise"]["resamples"] == 20
    assert summary["timestep"] == 0
    assert summary["output_files"]["maps"] == "maps.npz"


def test_contacts_csv_has_one_row_per_contact(lattice_analysis):
    result, out = lattice_analysis
    with gzip.open(out / "contacts.csv.gz", "rt") as fh:
        table = pd.read_csv(fh, comment="#")    # a provenance line comes first
    assert tuple(table.columns) == CONTACT_COLUMNS
    assert len(table) == result.contacts.n
    np.testing.assert_array_equal(table["id_i"].to_numpy(), result.contacts.id_i)
    # full precision written: unit normals read back to the last bit
    np.testing.assert_array_equal(table[["nx", "ny", "nz"]].to_numpy(), result.contacts.normal)


def test_paraview_files_read_back_with_meshio(lattice_analysis):
    result, out = lattice_analysis
    particles = meshio.read(out / "particles.vtu")
    assert particles.points.shape == (1000, 3)
    assert particles.cells[0].type == "vertex"
    for key in ("radius", "velocity", "coordination"):
        assert key in particles.point_data
    np.testing.assert_allclose(particles.point_data["radius"], D / 2)
    assert particles.point_data["coordination"].sum() == 2 * 2700
    network = meshio.read(out / "contacts.vtu")
    assert network.cells[0].type == "line" and network.cells[0].data.shape == (2700, 2)
    np.testing.assert_allclose(network.cell_data["force"][0], result.contacts.normal_force)
    # each line joins the two centres of its contact
    a, b = network.cells[0].data.T
    np.testing.assert_allclose(np.linalg.norm(network.points[b] - network.points[a], axis=1),
                               D * (1 - 1e-4), rtol=1e-12)


def test_no_temporary_files_are_left(lattice_analysis):
    _, out = lattice_analysis
    assert not [p.name for p in out.iterdir() if ".tmp" in p.name]


def test_frames_of_different_timesteps_are_refused(tmp_path):
    atoms = simple_cubic(3)
    pairs = ContactFrame(100, np.array([1]), np.array([2]))
    with pytest.raises(ContactnetError, match="timestep 0, the contacts from timestep 100"):
        analyze_frames(atoms, pairs, tmp_path, progress=_quiet)


def test_bad_bin_size_is_a_user_error(tmp_path):
    with pytest.raises(ContactnetError, match="divide 180"):
        analyze_frames(simple_cubic(3), None, None, bins_deg=7, progress=_quiet)


def test_geometric_analysis_without_container_assumes_the_bounding_box():
    result = analyze_frames(simple_cubic(10), None, None, bootstrap=5, progress=_quiet)
    assert result.contacts.source == "positions"
    assert result.packing.core_fraction == pytest.approx(math.pi / 6, rel=1e-12)
    assert any("bounding box" in note for note in result.notes)
