"""An analysis folder is owned by the analysis (issue 11, point 4): a new analysis into the same
folder replaces the previous set whole (no figure, vtu or table of the previous frame remains),
and never deletes a file it did not write."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from contactnet.analysis.folder import MANIFEST_FILE, previous_set
from contactnet.analysis.pipeline import analyze_frames
from contactnet.analysis.stats import ContainerGeometry
from contactnet.errors import ContactnetError

from test_analysis_lattices import D, simple_cubic


def _quiet(_message: str) -> None:
    pass


def _analyse(out: Path, step: int, figures: bool) -> set[str]:
    """Analyse a 4³ lattice frame of timestep `step` (geometric contacts) into out; the names written."""
    atoms = simple_cubic(4, spacing=D * (1 - 1e-4), timestep=step)
    result = analyze_frames(atoms, None, out, container=ContainerGeometry.from_geometry("cuboid", 2 * D),
                            bootstrap=2, figures=figures, progress=_quiet)
    return {p.name for p in result.files.values()}


def _listing(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_a_new_analysis_replaces_the_previous_set_whole(tmp_path):
    out = tmp_path / "analysis"
    first = _analyse(out, 100, figures=True)
    assert "network_100.png" in first and "density_100.pdf" in first
    (out / "my_notes.txt").write_text("the user's own file")
    second = _analyse(out, 200, figures=True)
    # exactly the second set (and the manifest, and the user's file): nothing of step 100 remains
    assert _listing(out) == second | {MANIFEST_FILE, "my_notes.txt"}
    assert not any("100" in name for name in _listing(out))
    third = _analyse(out, 300, figures=False)
    assert _listing(out) == third | {MANIFEST_FILE, "my_notes.txt"}
    assert not any(name.endswith((".png", ".pdf")) for name in _listing(out))
    assert (out / "my_notes.txt").read_text() == "the user's own file"
    assert set(json.loads((out / MANIFEST_FILE).read_text())["files"]) == third


def test_a_folder_from_before_manifests_is_recognised_by_its_summary(tmp_path):
    out = tmp_path / "analysis"
    _analyse(out, 100, figures=True)
    (out / MANIFEST_FILE).unlink()          # as an analysis made before manifests left it
    second = _analyse(out, 200, figures=True)
    assert _listing(out) == second | {MANIFEST_FILE}


def test_the_manifest_never_reaches_outside_the_folder(tmp_path):
    out = tmp_path / "analysis"
    out.mkdir()
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    (out / MANIFEST_FILE).write_text(json.dumps({"files": ["../precious.txt", str(outside), "maps.npz"]}))
    assert previous_set(out) == ["maps.npz"]
    _analyse(out, 100, figures=False)
    assert outside.read_text() == "keep"


def test_an_unreadable_manifest_is_the_projects_error(tmp_path):
    out = tmp_path / "analysis"
    out.mkdir()
    (out / MANIFEST_FILE).write_text("{not json")
    with pytest.raises(ContactnetError) as err:
        _analyse(out, 100, figures=False)
    assert MANIFEST_FILE in err.value.where


def test_an_interrupted_analysis_leaves_a_manifest_covering_what_it_wrote(tmp_path, monkeypatch):
    """A write that fails half-way (a full disk at summary.json) must not leave files the next
    analysis cannot recognise as the analysis's own."""
    from contactnet.analysis import export

    out = tmp_path / "analysis"

    def disk_full(*_args, **_kwargs):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as patch:
        patch.setattr(export, "write_summary", disk_full)
        with pytest.raises(OSError):
            _analyse(out, 100, figures=True)
    assert "network_100.png" in _listing(out)        # written before the failure
    second = _analyse(out, 200, figures=True)
    assert _listing(out) == second | {MANIFEST_FILE}
