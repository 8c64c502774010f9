"""The reduced reproduction in CI: `contactnet paper --cases cases/smoke --seeds 1` with LIGGGHTS.

Six 300-sphere fills plus the modulus variant, about a minute on two cores. Checks that the
command completes, that claims.json and report.html are complete, and two physical facts every
pour on a flat floor shows (PHYSICS.md): normals concentrate at the equator, and the mean
coordination of a settled frictional pour is near the isostatic range.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = [
    pytest.mark.liggghts,
    pytest.mark.slow,
    pytest.mark.skipif(importlib.util.find_spec("contactnet.engines.liggghts") is None
                       or importlib.util.find_spec("contactnet.analysis.pipeline") is None,
                       reason="the runner or the analysis is not in this checkout"),
]


@pytest.fixture(scope="module")
def smoke_reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper_smoke")
    done = subprocess.run([sys.executable, "-m", "contactnet.cli", "paper", "--cases", str(ROOT / "cases" / "smoke"),
                           "--seeds", "1", "-o", str(out), "--engine", "liggghts", "--quiet",
                           # the real runner and analysis through the worker pool, as the
                           # committed full-size reproduction was run
                           "--jobs", "2"],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return out, json.loads((out / "claims.json").read_text())


def test_claims_json_has_every_claim_for_every_case(smoke_reproduction):
    _, data = smoke_reproduction
    assert len(data["cases"]) == 6
    keys = [c["key"] for c in data["claims"]]
    assert keys == ["equator_excess", "bands", "azimuthal_order", "wall_lines", "ordering",
                    "force_density",
                    # the statements about single figures (issue 18)
                    "circles", "strong_spots", "forces_at_concentrations", "equator_weakest",
                    "wall_line_pairs", "cylinder_more_diffuse", "band_strength", "band_spot_offset",
                    "effective_modulus"]
    for claim in data["claims"][:-1]:
        assert set(claim["cells"]) == set(data["cases"]), claim["key"]
        for cell in claim["cells"].values():
            assert cell["verdict"] in ("reproduced", "not reproduced", "undecidable", "n/a")


def test_every_run_settled_and_was_measured(smoke_reproduction):
    _, data = smoke_reproduction
    runs = [run for case in data["runs"] for run in case["runs"]]
    assert len(runs) == 6 and data["command"]["jobs"] == 2
    for run in runs:
        assert run["status"] == "settled" and run["measures"] is not None, run
        # the measures a map cannot give: the particle-resampling ring test (contacts.csv.gz)
        # and the bond-order crystal fraction (summary.json)
        assert 0.0 <= run["measures"]["ring_robust_p"] <= 1.0, run["measures"]
        assert 0.0 <= run["measures"]["crystal_fraction"] <= 1.0, run["measures"]


def test_flat_floor_concentrates_normals_at_the_equator(smoke_reproduction):
    _, data = smoke_reproduction
    cells = {c["key"]: c for c in data["claims"]}["equator_excess"]["cells"]
    # PHYSICS.md: every method shows the equator concentration; the excess is a density ratio
    # minus 1, so > 0 means more than isotropic. Smoke noise (σ ≈ 0.3 for ~600 contacts) is far
    # below the excess seen in pours (> 1), so requiring > 0 everywhere cannot pass by noise.
    for case, cell in cells.items():
        assert cell["mean"] > 0.0, (case, cell)


def test_coordination_of_settled_pours_is_physical(smoke_reproduction):
    _, data = smoke_reproduction
    for case in data["runs"]:
        n = case["runs"][0]["n_contacts"]
        z = 2 * n / case["particles"]
        # Contacts between particles only (walls not counted): below the frictional bulk value
        # 4.5-5.5 of PHYSICS.md because a 300-sphere bed has most spheres at a wall or the
        # floor; above 3, the mean of a mechanically stable bed supported partly by walls.
        assert 3.0 < z < 6.0, (case["name"], z)


def test_report_html_is_complete(smoke_reproduction):
    out, data = smoke_reproduction
    html = (out / "report.html").read_text()
    for case in data["cases"]:
        assert f"figures/{case}.png" in html and (out / "figures" / f"{case}.png").is_file()
    assert "figures/comparison.png" in html and "smoke-scale" in html
