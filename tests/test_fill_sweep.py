"""The fill-settings sweep (issue 18): the shipped study file reads, its points are the settings
one at a time, and the machinery runs a sweep and reports which verdicts change, with the
substitute backends of test_paper (seconds) and, once, with LIGGGHTS at smoke size."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.export import MAPS_FILE, SUMMARY_FILE, write_maps, write_summary
from contactnet.analysis.projection import project
from contactnet.errors import ContactnetError
from contactnet.paper.fill_sweep import BASELINE, load_sweep, run_sweep, sweep_points
from contactnet.paper.reproduce import load_cases
from contactnet.paper.results import PaperOptions

from test_claims import isotropic_normals
from test_paper import FakeBackends

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "studies" / "paper_fill_settings.toml"


def test_shipped_sweep_covers_every_open_setting_at_full_size():
    sweep = load_sweep(SHIPPED)
    assert sweep.seeds == 3 and sweep.cases_dir == (ROOT / "cases" / "paper").resolve()
    varied = {(v.filling, v.parameter) for v in sweep.vary}
    assert {("centric", "rate"), ("centric", "drop_height_in_diameters"), ("dispersed", "rate"),
            ("dispersed", "stream_fraction"), ("in_volume", "fill_height_in_diameters")} <= varied
    cases = load_cases(sweep.cases_dir)
    assert all(c.particles.count == 3000 for c in cases)
    points = sweep_points(sweep, cases)          # every value possible for its case (else it raises)
    assert points[0][0] == BASELINE and len(points[0][1]) == 6
    # the 20,000/s dispersed stream is a point, and it reruns only the two dispersed cases
    fast = dict(points)["dispersed rate x10"]
    assert {c.name for c in fast} == {"cuboid_dispersed", "cylinder_dispersed"}
    assert all(c.filling.rate == pytest.approx(20000.0) for c in fast)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_bad_sweep_files_name_the_key(tmp_path):
    smoke = ROOT / "cases" / "smoke"
    with pytest.raises(ContactnetError, match="vary\\[0\\].parameter"):
        load_sweep(_write(tmp_path, f'cases = "{smoke}"\n[[vary]]\nfilling = "centric"\nparameter = "colour"\nfactors = [1.0]\n'))
    with pytest.raises(ContactnetError, match="factors"):
        load_sweep(_write(tmp_path, f'cases = "{smoke}"\n[[vary]]\nfilling = "centric"\nparameter = "rate"\nfactors = [-1]\n'))
    # a drop height above the container is refused when the points are made
    sweep = load_sweep(_write(tmp_path, f'cases = "{smoke}"\n[[vary]]\nfilling = "centric"\n'
                                        'parameter = "drop_height_in_diameters"\nfactors = [3.0]\n'))
    with pytest.raises(ContactnetError, match="drop_height_in_diameters"):
        sweep_points(sweep, load_cases(sweep.cases_dir))


def test_sweep_reports_which_verdicts_change(tmp_path):
    # Substitute backends: centric fills are crystals, except when their drop rate was raised:
    # then they come out isotropic, so every claim the crystal decided changes its verdict
    class RateSensitive(FakeBackends):
        def __init__(self):
            super().__init__()
            self.fast: set[Path] = set()

        def run_case(self, case, out_dir, **kw):
            if case.filling.method == "centric" and case.filling.rate > 250.0:
                self.fast.add(Path(out_dir).resolve())
            super().run_case(case, out_dir, **kw)

        def analyze_run(self, run_dir, out_dir, bins_deg=2.0):
            if Path(run_dir).resolve() not in self.fast:
                return super().analyze_run(run_dir, out_dir, bins_deg)
            normals = isotropic_normals(3000, 5)
            out = Path(out_dir)
            out.mkdir(parents=True, exist_ok=True)
            write_maps(out / MAPS_FILE, project(normals, normal_force=np.ones(len(normals))))
            write_summary(out / SUMMARY_FILE, {"n_particles": 300, "n_contacts": len(normals)})

    smoke = ROOT / "cases" / "smoke"
    path = _write(tmp_path, f'cases = "{smoke}"\nseeds = 1\nonly = ["cylinder_centric", "cylinder_dispersed"]\n'
                            '[[vary]]\nfilling = "centric"\nparameter = "rate"\nfactors = [1.0, 4.0]\n')
    fake = RateSensitive()
    result = run_sweep(load_sweep(path), tmp_path / "out", PaperOptions(progress=False),
                       run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert list(result.tables) == [BASELINE, "centric rate x4"]
    # the changed point reran only the centric case (1 seed): 2 baseline runs + 1
    assert len(fake.runs) == 3
    ring = next(r for r in result.rows if r["claim"] == "equator_excess" and r["case"] == "cylinder_centric")
    assert ring["verdicts"][BASELINE] == "reproduced" and ring["changes"]
    unchanged = next(r for r in result.rows if r["claim"] == "equator_excess" and r["case"] == "cylinder_dispersed")
    assert not unchanged["changes"]
    md = (tmp_path / "out" / "sweep.md").read_text()
    assert "**changes**" in md and "equator_excess (cylinder_centric)" in md
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["rows"] == json.loads(json.dumps(result.rows))


@pytest.mark.liggghts
@pytest.mark.slow
def test_sweep_runs_at_smoke_size_through_the_cli(tmp_path):
    """The shipped machinery end to end with LIGGGHTS: one smoke case, one seed, its stream rate
    x1 and x4 (two runs of 300 spheres): sweep.md lists the claims at both points."""
    import subprocess
    import sys
    smoke = ROOT / "cases" / "smoke"
    path = _write(tmp_path, f'cases = "{smoke}"\nseeds = 1\nonly = ["cylinder_dispersed"]\n'
                            '[[vary]]\nfilling = "dispersed"\nparameter = "rate"\nfactors = [1.0, 4.0]\n')
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "contactnet.cli", "paper", "--sweep", str(path), "-o", str(out),
                           "--engine", "liggghts", "--quiet"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    data = json.loads((out / "sweep.json").read_text())
    assert list(data["tables"]) == [BASELINE, "dispersed rate x4"] and data["failed"] == []
    keys = {r["claim"] for r in data["rows"]}
    assert {"equator_excess", "ordering", "circles", "force_density"} <= keys
    for row in data["rows"]:
        assert set(row["verdicts"]) == {BASELINE, "dispersed rate x4"}
    assert "dispersed rate x4" in done.stdout


@pytest.mark.reliability
def test_a_bad_sweep_file_through_the_cli_exits_2_with_the_key(tmp_path):
    import subprocess
    import sys
    path = _write(tmp_path, f'cases = "{ROOT / "cases" / "smoke"}"\n[[vary]]\nfilling = "poured"\n'
                            'parameter = "rate"\nfactors = [2.0]\n')
    done = subprocess.run([sys.executable, "-m", "contactnet.cli", "paper", "--sweep", str(path), "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 2
    assert "vary[0].filling" in done.stderr and "Traceback" not in done.stderr
