"""The Python API (contactnet.api): names loaded lazily, Case.replace, run, analyze, study,
its pdoc page and the example notebook, executed as CI executes it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import contactnet
from contactnet.errors import ContactnetError

ROOT = Path(__file__).resolve().parents[1]
ANNOTATED = ROOT / "cases/examples/annotated.toml"
PUBLIC = ("load_case", "run", "analyze", "study", "Analysis", "Run", "Case", "StudyOutcome")


def test_import_contactnet_is_light():
    code = "import sys, contactnet; print(sorted(m for m in ('numpy', 'pandas', 'scipy', 'numba', 'matplotlib') if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT / "src")}, timeout=60)
    assert done.stdout.strip() == "[]", done.stderr


def test_public_names_resolve_and_study_stays_callable():
    for name in PUBLIC:
        assert getattr(contactnet, name) is not None and name in dir(contactnet)
    import importlib
    importlib.import_module("contactnet.study.grid")     # the package becomes the attribute `contactnet.study`
    assert callable(contactnet.study)
    with pytest.raises(AttributeError):
        contactnet.no_such_name


def test_replace_changes_keys_keeps_comments_and_validates():
    case = contactnet.load_case(ANNOTATED)
    changed = case.replace({"particles.count": 120, "effects.enabled": ["gravity", "walls"],
                            "numerics.settle_kinetic_energy": 2e-12}, seed=7)
    assert changed.particles.count == 120 and changed.seed == 7
    assert changed.effects == frozenset({"gravity", "walls"})
    assert changed.numerics.settle_kinetic_energy == 2e-12
    assert case.particles.count == 300                    # the original is untouched
    # the text a run records says what is run, and the comments stay
    assert "count = 120" in changed.text and "seed = 7  # every random choice takes it" in changed.text
    assert case.replace().text == case.text              # no change, no edit
    with pytest.raises(ContactnetError) as exc:
        case.replace({"particles.count": 0})
    assert "particles.count" in exc.value.where
    # a key this file lacks (its walls take particles.friction by default) is added
    smoke = contactnet.load_case("smoke/cuboid_in_volume")
    assert "rolling_friction" not in smoke.text
    assert smoke.replace({"particles.rolling_friction": 0.1}).particles.rolling_friction == 0.1


def test_replace_adds_missing_keys_and_sections(tmp_path):
    from contactnet.case.edit import edit_text

    text = 'seed = 1\n\n[particles]\ncount = 3  # c\n'
    edited = edit_text(text, {"particles.friction": 0.5, "walls.friction": 0.25, "name": "x"})
    import tomllib
    data = tomllib.loads(edited)
    assert data == {"seed": 1, "name": "x", "particles": {"count": 3, "friction": 0.5}, "walls": {"friction": 0.25}}
    assert "count = 3  # c" in edited


def test_load_case_takes_shipped_names_and_says_what_is_missing():
    assert contactnet.load_case("smoke/cylinder_in_volume").particles.count == 300
    with pytest.raises(ContactnetError, match="case file not found") as exc:
        contactnet.load_case("smoke/no_such_case")
    assert "contactnet cases list" in exc.value.fix


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("api") / "run"
    # 120 spheres in the mini DEM: seconds, enough contacts for maps
    case = contactnet.load_case("smoke/cylinder_in_volume").replace({"particles.count": 120})
    return contactnet.run(case, out, engine="minidem")


def test_run_and_analyze_give_typed_results(small_run):
    assert isinstance(small_run, contactnet.Run) and small_run.settled
    assert json.loads((small_run.folder / "run.json").read_text())["case_text"].count("count = 120") == 1
    analysis = contactnet.analyze(small_run, bins=5, bootstrap=4)
    assert isinstance(analysis, contactnet.Analysis)
    n = analysis.summary["n_contacts"]
    assert analysis.maps.counts.shape == (36, 72)                   # 5° cells
    assert int(analysis.maps.counts.sum()) == 2 * n                 # each contact is counted as n and -n
    contacts = analysis.contacts
    assert len(contacts) == n and {"phi", "theta", "normal_force"} <= set(contacts.columns)
    assert np.allclose(np.linalg.norm(contacts[["nx", "ny", "nz"]].to_numpy(), axis=1), 1.0)
    assert len(analysis.particles) == 120
    np.testing.assert_array_equal(analysis.particles[["x", "y", "z"]].to_numpy(), analysis.result.atoms.positions)
    assert analysis.particles["coordination"].sum() == 2 * n
    profile = analysis.theta_profile
    assert len(profile) == 36 and profile["probability"].sum() == pytest.approx(1.0)
    assert analysis.out == small_run.folder / "analysis" and analysis.figures["network"].is_file()
    fig = analysis.draw_maps()
    assert len(fig.axes) >= 4


def test_study_through_the_api(small_run, tmp_path):
    case = contactnet.load_case("smoke/cylinder_in_volume").replace({"particles.count": 60})
    outcome = contactnet.study(case, {"timestep": [0.15, 0.3]}, tmp_path / "study", engine="minidem", jobs=1)
    assert outcome.failed == []
    table = outcome.table()
    assert len(table) >= 2 and outcome.files["figure"].is_file()


def test_api_page_builds_with_pdoc(tmp_path):
    done = subprocess.run([sys.executable, "-m", "pdoc", "contactnet.api", "-o", str(tmp_path)],
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
                          timeout=300)
    assert done.returncode == 0, done.stderr
    page = (tmp_path / "contactnet" / "api.html").read_text(encoding="utf-8")
    for name in ("load_case", "run", "analyze", "study", "Analysis.maps", "Analysis.contacts", "Case.replace"):
        assert f'id="{name}"' in page, name


@pytest.mark.slow
def test_example_notebook_runs(tmp_path, monkeypatch):
    import nbclient
    import nbformat

    notebook = nbformat.read(ROOT / "docs/example.ipynb", as_version=4)
    # the committed notebook holds no outputs: they are made here, and by whoever runs it
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")
    # the kernel imports this checkout's contactnet (absolute: the kernel runs in tmp_path)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    client = nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()        # raises CellExecutionError on the first cell that fails
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 2                                     # the four panels and the density map
    assert (tmp_path / "runs/notebook/analysis/summary.json").is_file()
