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
from contactnet.paper.fill_sweep import BASELINE, load_sweep, point_seeds, run_sweep, sweep_points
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
    # the case text a run records is the changed case, not the baseline's (Case.replace edits it)
    assert all("rate = 20000" in c.text for c in fast)
    # the two production steps against each other in every case: the centric and dispersed fills
    # (production 0.15 t_R) at a third, the dispersed with one seed, the centric with three; the
    # in-volume fills (production 0.05 t_R) at three times, three seeds
    by_case = {c.name: c.numerics.timestep_rayleigh_fraction for c in cases}
    assert {n: f for n, f in by_case.items()} == {n: (0.05 if "in_volume" in n else 0.15) for n in by_case}
    labels = [f"{m} numerics.timestep_rayleigh_fraction x{f}" for m, f in
              (("centric", "0.333333"), ("dispersed", "0.333333"), ("in_volume", "3"))]
    step = [c for label in labels for c in dict(points)[label]]
    assert sorted(c.name for c in step) == sorted(c.name for c in cases)
    assert all(c.numerics.timestep_rayleigh_fraction == pytest.approx(0.15 if c.filling.method == "in_volume" else 0.05)
               for c in step)
    assert [point_seeds(sweep)[label] for label in labels] == [3, 1, 3]
    assert point_seeds(sweep).get("centric rate x0.4", sweep.seeds) == 3
    # 100/s takes 30 s to insert 3000 spheres: the point's runs get 60 s, the baseline's keep 30 s
    slow = dict(points)["centric rate x0.4"]
    assert all(c.numerics.max_time == 60.0 and c.filling.rate == pytest.approx(100.0) for c in slow)
    assert all(c.numerics.max_time == 30.0 for c in points[0][1] if c.filling.method == "centric")
    assert point_seeds(sweep)["dispersed rate x10"] == 3


def test_a_point_scales_to_the_value_a_case_file_would_give():
    """0.15 x 1/3 in floating point is 0.049999999999999996: the point's case must be the case
    whose file says 0.05 (same hash, so the same fingerprint and a reusable run), and 38 d x 0.7
    is 26.6 d."""
    from contactnet.case import load_case
    from contactnet.case.fingerprint import case_hash
    from contactnet.paper.fill_sweep import Vary, changed_case
    centric = load_case(ROOT / "cases" / "paper" / "cylinder_centric.toml")
    step = Vary("centric", "numerics.timestep_rayleigh_fraction", (1 / 3,))
    scaled = changed_case(centric, step, 1 / 3)
    assert scaled.numerics.timestep_rayleigh_fraction == 0.05
    assert case_hash(scaled) == case_hash(centric.replace({"numerics.timestep_rayleigh_fraction": 0.05}))
    in_volume = load_case(ROOT / "cases" / "paper" / "cylinder_in_volume.toml")
    height = changed_case(in_volume, Vary("in_volume", "fill_height_in_diameters", (0.7,)), 0.7)
    assert height.filling.fill_height_in_diameters == 26.6


def test_a_point_the_engines_refuse_is_refused_before_any_run(tmp_path):
    """Centric rate x4 (1000/s) cannot be delivered one by one from a 0.5 m/s inlet (the sphere
    before falls 0.5 mm of its 2 mm between two): run, it would fill at ~259/s and be judged as
    if it were 1000/s. The sweep refuses the point with its case and key before running anything."""
    smoke = ROOT / "cases" / "smoke"
    sweep = load_sweep(_write(tmp_path, f'cases = "{smoke}"\nseeds = 1\n'
                                        '[[vary]]\nfilling = "centric"\nparameter = "rate"\nfactors = [4.0]\n'))
    with pytest.raises(ContactnetError, match="centric rate x4 gives cuboid_centric a case the engines refuse") as err:
        sweep_points(sweep, load_cases(sweep.cases_dir))
    assert err.value.where == "cuboid_centric: filling.rate" and "at most 259/s" in err.value.fix


def test_a_point_whose_fill_outlasts_max_time_is_refused_unless_its_table_gives_one(tmp_path):
    """A run still inserting at numerics.max_time stops unsettled and the point is never judged:
    the smoke centric fill at 250/s x 0.05 (12.5/s) takes 24 s for 300 spheres, past the case's
    5 s. Refused with the max_time to give; with `max_time` in its table the point's cases have it."""
    from contactnet.physics.parameters import fill_end_time as fill_end
    smoke = ROOT / "cases" / "smoke"
    table = '[[vary]]\nfilling = "centric"\nparameter = "rate"\nfactors = [0.05]\n'
    sweep = load_sweep(_write(tmp_path, f'cases = "{smoke}"\nseeds = 1\n' + table))
    cases = load_cases(sweep.cases_dir)
    with pytest.raises(ContactnetError, match="past numerics.max_time = 5 s") as err:
        sweep_points(sweep, cases)
    assert err.value.where == "cuboid_centric: numerics.max_time" and "max_time = 40" in err.value.fix
    # 24.07 s: 25 s is enough to be judged (the check is on the fill, not on the settling), 24 s is not
    longer = load_sweep(_write(tmp_path, f'cases = "{smoke}"\nseeds = 1\n' + table + "max_time = 25\n"))
    slow = dict(sweep_points(longer, cases))["centric rate x0.05"]
    assert all(c.numerics.max_time == 25.0 and 24.0 < fill_end(c) < 25.0 for c in slow)
    with pytest.raises(ContactnetError, match="past numerics.max_time = 24 s"):
        sweep_points(load_sweep(_write(tmp_path, f'cases = "{smoke}"\nseeds = 1\n' + table + "max_time = 24\n")),
                     cases)
    with pytest.raises(ContactnetError, match="vary.0..max_time"):
        load_sweep(_write(tmp_path, f'cases = "{smoke}"\n' + table + "max_time = -1\n"))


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
    with pytest.raises(ContactnetError, match="vary\\[0\\].seeds"):
        load_sweep(_write(tmp_path, f'cases = "{smoke}"\n[[vary]]\nparameter = "numerics.timestep_rayleigh_fraction"\n'
                                    'factors = [0.5]\nseeds = 0\n'))
    with pytest.raises(ContactnetError, match="sweep.toml: report"):
        load_sweep(_write(tmp_path, f'cases = "{smoke}"\nreport = 3\n[[vary]]\nfilling = "centric"\n'
                                    'parameter = "rate"\nfactors = [2.0]\n'))
    # "all" cases is for the settings outside [filling]; a fill setting names its method
    with pytest.raises(ContactnetError, match="vary\\[0\\].filling"):
        load_sweep(_write(tmp_path, f'cases = "{smoke}"\n[[vary]]\nfilling = "all"\nparameter = "rate"\nfactors = [2.0]\n'))
    # a drop height above the container is refused when the points are made
    sweep = load_sweep(_write(tmp_path, f'cases = "{smoke}"\n[[vary]]\nfilling = "centric"\n'
                                        'parameter = "drop_height_in_diameters"\nfactors = [3.0]\n'))
    with pytest.raises(ContactnetError, match="drop_height_in_diameters"):
        sweep_points(sweep, load_cases(sweep.cases_dir))


def test_sweep_reports_which_verdicts_change(tmp_path):
    # Substitute backends: centric fills are crystals, except when their drop rate was lowered:
    # then they come out isotropic, so every claim the crystal decided changes its verdict
    class RateSensitive(FakeBackends):
        def __init__(self):
            super().__init__()
            self.slow: set[Path] = set()

        def run_case(self, case, out_dir, **kw):
            if case.filling.method == "centric" and case.filling.rate < 250.0:
                self.slow.add(Path(out_dir).resolve())
            super().run_case(case, out_dir, **kw)

        def analyze_run(self, run_dir, out_dir, bins_deg=2.0):
            if Path(run_dir).resolve() not in self.slow:
                return super().analyze_run(run_dir, out_dir, bins_deg)
            normals = isotropic_normals(3000, 5)
            out = Path(out_dir)
            out.mkdir(parents=True, exist_ok=True)
            write_maps(out / MAPS_FILE, project(normals, normal_force=np.ones(len(normals))))
            write_summary(out / SUMMARY_FILE, {"n_particles": 300, "n_contacts": len(normals)})

    smoke = ROOT / "cases" / "smoke"
    path = _write(tmp_path, f'cases = "{smoke}"\nseeds = 1\nonly = ["cylinder_centric", "cylinder_dispersed"]\n'
                            'report = "committed"\n'
                            '[[vary]]\nfilling = "centric"\nparameter = "rate"\nfactors = [1.0, 0.25]\n')
    fake = RateSensitive()
    result = run_sweep(load_sweep(path), tmp_path / "out", PaperOptions(progress=False),
                       run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert list(result.tables) == [BASELINE, "centric rate x0.25"]
    # the changed point reran only the centric case (1 seed): 2 baseline runs + 1
    assert len(fake.runs) == 3
    ring = next(r for r in result.rows if r["claim"] == "equator_excess" and r["case"] == "cylinder_centric")
    assert ring["verdicts"][BASELINE] == "reproduced" and ring["changes"]
    unchanged = next(r for r in result.rows if r["claim"] == "equator_excess" and r["case"] == "cylinder_dispersed")
    assert not unchanged["changes"]
    md = (tmp_path / "out" / "sweep.md").read_text()
    assert "**changes**" in md and "equator_excess (cylinder_centric)" in md
    # the measures behind it: the isotropic fill's equator excess moved, in the centric case only
    # (the point reran nothing else); one seed against one: the bootstrap noise alone
    shifts = result.shifts["centric rate x0.25"]
    assert {s.case for s in shifts} == {"cylinder_centric"}
    equator = next(s for s in shifts if s.measure == "equator_excess")
    assert equator.moved and equator.seeds == (1, 1) and equator.difference < 0
    assert "## Measures that moved" in md and "### centric rate x0.25" in md
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["shifts"]["centric rate x0.25"]
    assert json.loads((tmp_path / "out" / "sweep.json").read_text())["rows"] == json.loads(json.dumps(result.rows))
    # the report folder the file names (beside the sweep file) gets the same two files
    committed = path.parent / "committed"
    assert (committed / "sweep.md").read_text() == md
    assert json.loads((committed / "sweep.json").read_text())["rows"] == json.loads(json.dumps(result.rows))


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


class FingerprintedFake(FakeBackends):
    """The fake runs with the fingerprint a real mini DEM run writes (engines.fingerprint), so the
    ledger can match them; every run is counted."""

    def run_case(self, case, out_dir, *, engine, np, force, progress):
        from contactnet.engines.fingerprint import run_fingerprint
        from contactnet.engines.run_folder import RunRecord, write_record
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        self.runs.append((case.name, case.seed, case.contact.effective_modulus))
        write_record(out_dir, RunRecord(case.name, str(case.source), case.text, "minidem", "0.1.0", [], case.seed,
                                        {}, status="settled", wall_time=0.5,
                                        fingerprint=run_fingerprint(case, "minidem", np).to_json()))


def _ledger_sweep(tmp_path: Path) -> Path:
    smoke = ROOT / "cases" / "smoke"
    return _write(tmp_path, f'cases = "{smoke}"\nseeds = 2\nonly = ["cylinder_centric", "cylinder_dispersed"]\n'
                            'ledger = "ledger"\n'
                            '[[vary]]\nfilling = "centric"\nparameter = "rate"\nfactors = [1.0, 0.25]\n')


def test_a_sweep_goes_on_from_its_ledger_on_a_machine_without_its_run_folders(tmp_path):
    """The ledger (one JSON per analysed run) stands for the run folders: a second sitting with the
    run folders gone runs nothing and judges the same verdicts; a changed case is run again."""
    import shutil
    sweep = load_sweep(_ledger_sweep(tmp_path))
    assert sweep.ledger == (tmp_path / "ledger").resolve()
    fake = FingerprintedFake()
    options = PaperOptions(progress=False, engine="minidem")
    first = run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    # baseline 2 cases x 2 seeds + the centric case at x0.25, 2 seeds
    assert len(fake.runs) == 6 and not first.pending
    entries = sorted((tmp_path / "ledger").glob("*.json"))
    assert len(entries) == 6
    stamps = {p.name: p.read_text() for p in entries}
    import time
    time.sleep(1.1)                 # entries carry the second they were written
    # a reused run folder rewrites no entry (a committed ledger does not change by being read)
    run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert len(fake.runs) == 6
    assert {p.name: p.read_text() for p in sorted((tmp_path / "ledger").glob("*.json"))} == stamps
    shutil.rmtree(tmp_path / "out")                       # another machine: no run folders
    again = run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert len(fake.runs) == 6                            # nothing run again
    assert again.rows == first.rows
    # an entry made from another deck (here: its case hash edited) is not taken: that run is redone
    victim = entries[0]
    data = json.loads(victim.read_text())
    data["fingerprint"]["case_hash"] = "0" * 16
    victim.write_text(json.dumps(data))
    shutil.rmtree(tmp_path / "out")
    run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert len(fake.runs) == 7


def test_a_run_budget_leaves_points_pending_not_judged_on_fewer_seeds(tmp_path):
    sweep = load_sweep(_ledger_sweep(tmp_path))
    fake = FingerprintedFake()
    options = PaperOptions(progress=False, engine="minidem", max_new_runs=5)
    part = run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    # 4 baseline runs, then 1 of the 2 the x0.25 point needs: the point is pending, not judged
    assert len(fake.runs) == 5
    assert list(part.tables) == [BASELINE] and part.pending == {"centric rate x0.25": "1 of 2 runs"}
    assert "centric rate x0.25: 1 of 2 runs" in (tmp_path / "out" / "sweep.md").read_text()
    whole = run_sweep(sweep, tmp_path / "out", replace_budget(options, 5), run_case=fake.run_case,
                      analyze_run=fake.analyze_run)
    assert len(fake.runs) == 6 and not whole.pending and list(whole.tables) == [BASELINE, "centric rate x0.25"]
    # with no budget left, a sweep whose baseline is not complete judges nothing
    fresh = FingerprintedFake()
    none = run_sweep(sweep, tmp_path / "other", replace_budget(options, 0, ledger=tmp_path / "empty"),
                     run_case=fresh.run_case, analyze_run=fresh.analyze_run)
    assert fresh.runs == [] and none.tables == {} and none.rows == [] and set(none.pending) == {
        BASELINE, "centric rate x0.25"}


def test_a_complete_point_waits_for_an_incomplete_baseline_without_raising(tmp_path):
    """The baseline's runs changed (a case edit) while a point's runs are all in the ledger: the
    report says the point waits for the baseline (this raised a KeyError once, when the paper's
    in-volume cases changed their step and the sweep was reported with --max-runs 0)."""
    sweep = load_sweep(_ledger_sweep(tmp_path))
    fake = FingerprintedFake()
    options = PaperOptions(progress=False, engine="minidem")
    run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    # the dispersed case's baseline entries made from another deck: its baseline must be run again
    for entry in (tmp_path / "ledger").glob("cylinder_dispersed-*.json"):
        entry.unlink()
    import shutil
    shutil.rmtree(tmp_path / "out")
    waiting = run_sweep(sweep, tmp_path / "out", replace_budget(options, 0), run_case=fake.run_case,
                        analyze_run=fake.analyze_run)
    assert len(fake.runs) == 6 and waiting.tables == {}
    assert waiting.pending == {BASELINE: "2 of 4 runs", "centric rate x0.25": "all 2 runs in, waiting for the baseline"}
    assert "waiting for the baseline" in (tmp_path / "out" / "sweep.md").read_text()


def replace_budget(options, budget, ledger=None):
    from dataclasses import replace
    return replace(options, max_new_runs=budget, **({"ledger_dir": ledger} if ledger else {}))


def test_a_ledger_that_cannot_be_written_fails_the_seed_with_the_folder_and_keeps_the_run(tmp_path):
    """A file where the ledger folder should be (as root, a read-only folder would still be
    written): the seed is reported as a set-up failure naming the ledger, its run folder stays and
    is reused next time, and nothing raises."""
    sweep = load_sweep(_ledger_sweep(tmp_path))
    (tmp_path / "ledger").write_text("not a folder")
    fake = FingerprintedFake()
    options = PaperOptions(progress=False, engine="minidem")
    result = run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert result.failed and all("cannot write the ledger entry" in f for f in result.failed)
    assert len(fake.runs) == 6
    (tmp_path / "ledger").unlink()
    again = run_sweep(sweep, tmp_path / "out", options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert len(fake.runs) == 6 and not again.failed and len(list((tmp_path / "ledger").glob("*.json"))) == 6


def test_a_point_of_fewer_seeds_is_compared_with_the_baseline_on_the_same_seeds(tmp_path):
    # The time-step point has one seed per case against the baseline's two. The substitute
    # backends ignore the time step, so the point's runs are the baseline's first seed again:
    # nothing may be flagged as changed, although some verdicts of one seed differ from those of
    # two (fewer seeds decide less), which comparing with the full baseline would flag.
    smoke = ROOT / "cases" / "smoke"
    path = _write(tmp_path, f'cases = "{smoke}"\nseeds = 2\nonly = ["cylinder_centric", "cylinder_dispersed"]\n'
                            '[[vary]]\nparameter = "numerics.timestep_rayleigh_fraction"\nfactors = [0.5]\nseeds = 1\n')
    fake = FakeBackends()
    result = run_sweep(load_sweep(path), tmp_path / "out", PaperOptions(progress=False),
                       run_case=fake.run_case, analyze_run=fake.analyze_run)
    point = "all numerics.timestep_rayleigh_fraction x0.5"
    assert result.references == {point: "baseline, 1 seed"}
    assert list(result.tables) == [BASELINE, "baseline, 1 seed", point]
    assert len(fake.runs) == 2 * 2 + 2          # 2 cases x 2 seeds, then 1 seed of each again
    assert not any(r["changes"] for r in result.rows)
    differ = [r for r in result.rows if r["verdicts"]["baseline, 1 seed"] != r["verdicts"][BASELINE]]
    assert differ, "the fake should give some verdict that one seed cannot decide"
    assert all(r["verdicts"][point] == r["verdicts"]["baseline, 1 seed"] for r in result.rows)
    assert "compared with the baseline judged on the same first seeds" in (tmp_path / "out" / "sweep.md").read_text()
