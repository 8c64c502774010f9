"""Reliability suite, container meshes: each way a user's mesh can be wrong is refused through
the CLI with exit status 2, the key and a fix, and no traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from contactnet import cli
from contactnet.case.container_mesh import TriangleMesh, hopper_silo_mesh, write_stl

pytestmark = pytest.mark.reliability

ROOT = Path(__file__).resolve().parents[1]
SMOKE = (ROOT / "cases/examples/hopper_silo_smoke.toml").read_text()
SILO = hopper_silo_mesh(12.0, 60.0, 15.0, 4.0)          # the smoke silo, in mm


def _holed() -> TriangleMesh:
    return TriangleMesh(SILO.points, SILO.triangles[3:])       # three outlet-plate triangles gone


def _flipped() -> TriangleMesh:
    tris = SILO.triangles.copy()
    tris[-1] = tris[-1][::-1]                                   # one top triangle faces inward
    return TriangleMesh(SILO.points, tris)


# (name, mesh written as silo.stl, units, command, words of `what`, key, words of `fix`)
MESH_CLASSES = [
    ("open_mesh", _holed(), "mm", "check", "open below its rim", "container.file", "close the mesh"),
    ("inconsistent_normals", _flipped(), "mm", "check", "face opposite ways", "container.file", "normals"),
    ("millimetres_read_as_metres", SILO, "m", "check", "too large", "container.units", 'units = "mm"'),
    ("metres_read_as_millimetres", SILO.scaled(1e-3), "mm", "check", "too small", "container.units", 'units = "m"'),
    ("particles_larger_than_the_outlet", hopper_silo_mesh(12.0, 60.0, 15.0, 0.9), "mm", "check",
     "narrower than one particle", "container.file", "widen the outlet"),
    ("not_a_mesh", None, "mm", "check", "cannot read the container mesh", "container.file", "STL"),
    ("minidem_refuses_a_user_mesh", SILO, "mm", "run", "analytic walls only", "container.file", "--engine liggghts"),
]


@pytest.mark.parametrize("name,mesh,units,command,what,key,fix", MESH_CLASSES, ids=[c[0] for c in MESH_CLASSES])
def test_bad_mesh_is_refused_with_key_and_fix(tmp_path, capsys, name, mesh, units, command, what, key, fix):
    stl = tmp_path / "silo.stl"
    if mesh is None:
        stl.write_text("solid nothing\nthis is not an STL\n")
    else:
        write_stl(stl, mesh)
    case = tmp_path / "bad.toml"
    case.write_text(SMOKE.replace('file = "hopper_silo_smoke.stl"', 'file = "silo.stl"')
                    .replace('units = "mm"', f'units = "{units}"'))
    args = [command, str(case)] + (["-o", str(tmp_path / "run"), "--engine", "minidem", "--no-progress"]
                                   if command == "run" else [])
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert what in err and f"key '{key}'" in err and fix in err, err
