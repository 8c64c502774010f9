"""The network measures inside an analysis: the solver's force on particle i becomes the force
on j with the right sign (compression is positive stress), summary.json carries them NaN-free,
ParaView carries their per-particle and per-contact arrays, and the figure is written."""

from __future__ import annotations

import json

import meshio
import numpy as np
import pytest

from contactnet.analysis.pipeline import analyze_frames
from contactnet.analysis.stats import ContainerGeometry
from contactnet.io.frames import AtomFrame, ContactFrame


def _quiet(_message: str) -> None:
    pass


def test_a_loaded_column_has_positive_vertical_stress_of_the_right_size(tmp_path):
    """Three spheres of radius r stacked on the axis of a cylinder of radius R; each contact
    pushes with F. pair/gran/local's `force` is the force on i (the lower sphere): -F z."""
    r, big_r, force = 0.001, 0.003, 0.02
    z = np.array([r, 3 * r, 5 * r]) - 1e-6 * np.arange(3)          # a hair of overlap
    atoms = AtomFrame(7, np.array([1, 2, 3]), np.stack([np.zeros(3), np.zeros(3), z], axis=1), np.full(3, r))
    pairs = ContactFrame(7, np.array([1, 2]), np.array([2, 3]), atoms.positions[:2], atoms.positions[1:],
                         force=np.array([[0, 0, -force], [0, 0, -force]]),
                         force_normal=np.array([[0, 0, -force], [0, 0, -force]]), delta=np.array([1e-6, 1e-6]))
    container = ContainerGeometry.from_geometry("cylinder", big_r)
    result = analyze_frames(atoms, pairs, tmp_path, container=container, bootstrap=2, progress=_quiet)
    whole = result.summary["network_measures"]["regions"]["whole"]
    # Love–Weber: σ_zz = Σ f_z l_z / V with two contacts of branch 2r - 1e-6 in V = π R² h
    height = float(z.max() + r)
    expected = 2 * force * (2 * r - 1e-6) / (np.pi * big_r ** 2 * height)
    assert whole["stress"][2][2] == pytest.approx(expected, rel=1e-9)
    assert whole["stress"][0][0] == 0.0
    json.dumps(result.summary["network_measures"], allow_nan=False)    # NaN-free
    particles = meshio.read(tmp_path / "particles.vtu")
    contacts = meshio.read(tmp_path / "contacts.vtu")
    assert {"q4", "q6", "w6", "order_kind"} <= set(particles.point_data)
    assert {"strong", "bulk"} <= set(contacts.cell_data)
    assert (tmp_path / "measures_7.png").stat().st_size > 5000
