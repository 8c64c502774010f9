"""What a reproduction may reuse, where it writes, what it says it was made by, and how it
fails (issue 11: fingerprints, provenance, no committed folder by default, error kinds).

The engine and the analysis are the substitutes of test_paper.py; the runs they leave carry
the fingerprint the reproduction stamps, so the reuse rules are tested on real run.json files.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from contactnet.analysis.provenance import recorded_fingerprint, reuse_verdict
from contactnet.case import load_case
from contactnet.cli import main as cli_main
from contactnet.engines.run_folder import RunRecord, read_record, write_record
from contactnet.errors import ContactnetError, RunError, SetupError
from contactnet.paper import claims
from contactnet.paper.reproduce import PaperOptions, reproduce, seeded
from contactnet.paper.results import SeedRun

from test_paper import SMOKE, FakeBackends

ROOT = Path(__file__).resolve().parents[1]


def _cases(tmp_path: Path, names=("cylinder_dispersed",), edit=None) -> Path:
    """A case folder holding copies of smoke cases (optionally edited)."""
    folder = tmp_path / "cases"
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        text = (SMOKE / f"{name}.toml").read_text()
        (folder / f"{name}.toml").write_text(edit(text) if edit else text)
    return folder


def _options(out: Path, cases: Path, **kw) -> PaperOptions:
    kw.setdefault("engine", "liggghts")
    return PaperOptions(out_dir=out, cases_dir=cases, seeds=1, modulus_case=None, progress=False, **kw)


def test_a_changed_friction_is_redone_with_a_line_saying_why(tmp_path, capsys):
    cases = _cases(tmp_path)
    first = FakeBackends()
    reproduce(_options(tmp_path / "out", cases), run_case=first.run_case, analyze_run=first.analyze_run)
    assert len(first.runs) == 1
    _cases(tmp_path, edit=lambda t: t.replace("friction = 0.3", "friction = 0.9", 1))
    second = FakeBackends()
    capsys.readouterr()
    with pytest.raises(ContactnetError, match="other cases or fingerprints"):    # its report is of μ = 0.3
        reproduce(_options(tmp_path / "out", cases), run_case=second.run_case, analyze_run=second.analyze_run)
    assert second.runs == []
    result = reproduce(_options(tmp_path / "out", cases, force=True), run_case=second.run_case,
                       analyze_run=second.analyze_run)
    assert len(second.runs) == 1                                  # redone, not reused
    err = capsys.readouterr().err
    assert "particles.friction 0.3 → 0.9" in err                  # the why, even with progress off
    assert result.cases[0].runs[0].redone_because == "particles.friction 0.3 → 0.9"
    # the stamp now holds the new case: a third invocation reuses it
    third = FakeBackends()
    reproduce(_options(tmp_path / "out", cases), run_case=third.run_case, analyze_run=third.analyze_run)
    assert third.runs == []


def test_a_run_of_another_engine_is_not_reused(tmp_path):
    cases = _cases(tmp_path)
    fake = FakeBackends()
    reproduce(_options(tmp_path / "out", cases, engine="minidem"), run_case=fake.run_case,
              analyze_run=fake.analyze_run)
    run_dir = tmp_path / "out" / "runs" / "cylinder_dispersed" / "seed0"
    assert recorded_fingerprint(run_dir)["engine"] == "minidem"
    again = FakeBackends()
    with pytest.raises(ContactnetError, match="engine minidem → liggghts"):     # a report of the mini DEM
        reproduce(_options(tmp_path / "out", cases, engine="liggghts"), run_case=again.run_case,
                  analyze_run=again.analyze_run)
    result = reproduce(_options(tmp_path / "out", cases, engine="liggghts", force=True), run_case=again.run_case,
                       analyze_run=again.analyze_run)
    assert len(again.runs) == 1 and "engine minidem → liggghts" in result.cases[0].runs[0].redone_because
    data = json.loads((tmp_path / "out" / "claims.json").read_text())
    assert data["provenance"]["engine"] == "liggghts"


def test_no_rerun_refuses_before_running_anything(tmp_path):
    cases = _cases(tmp_path, names=("cylinder_dispersed", "cuboid_dispersed"))
    fake = FakeBackends()
    reproduce(_options(tmp_path / "out", cases), run_case=fake.run_case, analyze_run=fake.analyze_run)
    _cases(tmp_path, names=("cuboid_dispersed",), edit=lambda t: t.replace("friction = 0.3", "friction = 0.9", 1))
    again = FakeBackends()
    with pytest.raises(ContactnetError, match=r"cuboid_dispersed seed0: particles.friction 0.3 → 0.9"):
        reproduce(_options(tmp_path / "out", cases, no_rerun=True, force=True), run_case=again.run_case,
                  analyze_run=again.analyze_run)
    assert again.runs == []


def test_reuse_verdict_reads_a_top_level_fingerprint_and_np(tmp_path):
    case = seeded(load_case(SMOKE / "cuboid_centric.toml"), 0)
    # the top-level fingerprint is the one every engine run records (engines.fingerprint)
    from contactnet.engines.fingerprint import run_fingerprint
    record = RunRecord(case.name, None, case.text, "liggghts", "3.8.0", ["mpirun", "-np", "2", "liggghts"],
                       case.seed, {}, status="settled")
    write_record(tmp_path, record)
    raw = json.loads((tmp_path / "run.json").read_text())
    raw["fingerprint"] = run_fingerprint(case, "liggghts", 2).to_json()
    (tmp_path / "run.json").write_text(json.dumps(raw))
    assert reuse_verdict(tmp_path, case, "liggghts", 2).reusable
    verdict = reuse_verdict(tmp_path, case, "liggghts", 1)
    assert not verdict.reusable and verdict.reasons == ["np 2 → 1"]
    raw["status"] = "failed"              # no failure kind recorded: maybe a set-up failure, so retried
    (tmp_path / "run.json").write_text(json.dumps(raw))
    assert not reuse_verdict(tmp_path, case, "liggghts", 2).reusable
    raw["extra"]["failure_kind"] = "run_error"    # the life cycle's word: an answer of the case, kept
    (tmp_path / "run.json").write_text(json.dumps(raw))
    assert reuse_verdict(tmp_path, case, "liggghts", 2).outcome == "run_error"
    raw["extra"]["failure_kind"] = "setup_error"
    (tmp_path / "run.json").write_text(json.dumps(raw))
    assert not reuse_verdict(tmp_path, case, "liggghts", 2).reusable


def test_default_output_folder_is_not_committed():
    from contactnet.cli import build_parser
    args = build_parser().parse_args(["paper"])
    assert args.out == PaperOptions().out_dir
    # git itself says whether a file there would be committed: it must be ignored
    probe = args.out / "claims.json"
    done = subprocess.run(["git", "check-ignore", "-q", str(probe)], cwd=ROOT)
    assert done.returncode == 0, f"{probe} is not ignored by .gitignore"


def test_writing_over_a_report_of_other_cases_needs_force(tmp_path):
    out = tmp_path / "out"
    fake = FakeBackends()
    reproduce(_options(out, _cases(tmp_path / "a")), run_case=fake.run_case, analyze_run=fake.analyze_run)
    other = _cases(tmp_path / "b", names=("cuboid_centric",))
    with pytest.raises(ContactnetError, match="other cases or fingerprints") as exc:
        reproduce(_options(out, other), run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert "--force" in exc.value.fix
    edited = _cases(tmp_path / "c", edit=lambda t: t.replace("friction = 0.3", "friction = 0.5", 1))
    with pytest.raises(ContactnetError, match="cylinder_dispersed"):      # same name, other fingerprint
        reproduce(_options(out, edited), run_case=fake.run_case, analyze_run=fake.analyze_run)
    reproduce(_options(out, other, force=True), run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert json.loads((out / "claims.json").read_text())["cases"] == ["cuboid_centric"]
    # the committed report has no recorded cases: it is never replaced without --force
    committed = tmp_path / "committed"
    committed.mkdir()
    (committed / "report.html").write_text("<html></html>")
    with pytest.raises(ContactnetError, match="not recorded"):
        reproduce(_options(committed, other), run_case=fake.run_case, analyze_run=fake.analyze_run)


def test_a_setup_failure_is_retried_and_a_run_error_is_kept(tmp_path):
    cases = _cases(tmp_path, names=("cylinder_dispersed", "cuboid_dispersed"))
    fake = FakeBackends()

    def run_case(case, out_dir, **kw):
        if case.name == "cylinder_dispersed":
            raise SetupError("LIGGGHTS is not installed", "liggghts", "apt-get install liggghts")
        fake.run_case(case, out_dir, **kw)
        record = read_record(out_dir)          # as an engine leaves a failed run
        record.status, record.message = "failed", "particles lost"
        write_record(out_dir, record)
        raise RunError("particles lost", str(out_dir), "lower the time step")

    result = reproduce(_options(tmp_path / "out", cases), run_case=run_case, analyze_run=fake.analyze_run)
    runs = {r.name: r.runs[0] for r in result.cases}
    assert runs["cylinder_dispersed"].setup_failure and "set-up failure" in runs["cylinder_dispersed"].error
    assert not runs["cuboid_dispersed"].setup_failure and "particles lost" in runs["cuboid_dispersed"].error
    assert len(result.failed) == 2
    # next time: the set-up failure is tried again, the run error is an outcome and is kept
    again = FakeBackends()
    result = reproduce(_options(tmp_path / "out", cases), run_case=again.run_case, analyze_run=again.analyze_run)
    assert [r[0] for r in again.runs] == ["cylinder_dispersed"]
    runs = {r.name: r.runs[0] for r in result.cases}
    assert runs["cuboid_dispersed"].reused and "kept from an earlier invocation" in runs["cuboid_dispersed"].error


def test_cli_exits_2_and_names_the_failed_runs(tmp_path, monkeypatch, capsys):
    fake = FakeBackends()

    def analyze(run_dir, out_dir, bins_deg=2.0):
        raise ContactnetError("corrupt dump", str(run_dir), "rerun")

    monkeypatch.setattr("contactnet.paper.reproduce._default_backends", lambda: (fake.run_case, analyze))
    code = cli_main(["paper", "--cases", str(_cases(tmp_path)), "-o", str(tmp_path / "out"), "--seeds", "1",
                     "--modulus-case", "none", "--quiet", "--engine", "liggghts"])
    assert code == 2
    err = capsys.readouterr().err
    assert "1 run(s) failed" in err and "cylinder_dispersed seed0: corrupt dump" in err


def test_a_mini_dem_reproduction_says_so_in_its_header_and_outputs(tmp_path, capsys):
    fake = FakeBackends()
    reproduce(_options(tmp_path / "out", _cases(tmp_path), engine="minidem"), run_case=fake.run_case,
              analyze_run=fake.analyze_run)
    assert "runs on the built-in mini DEM" in capsys.readouterr().err
    html = (tmp_path / "out" / "report.html").read_text()
    header = html[:html.index("<h2>")]
    assert "Made by the built-in mini DEM, not by LIGGGHTS" in header
    case = load_case(tmp_path / "cases" / "cylinder_dispersed.toml")
    from contactnet.case.fingerprint import case_hash
    assert case_hash(case) in header and "contactnet 0.1.0" in header
    data = json.loads((tmp_path / "out" / "claims.json").read_text())
    run = data["runs"][0]["runs"][0]
    assert run["provenance"]["case_hash"] == case_hash(seeded(case, 0))
    assert run["provenance"]["case_hash_from"] == "fingerprint"
    assert data["report_cases"] == {"cylinder_dispersed": case_hash(case)}


def test_a_renamed_cuboid_is_judged_as_a_cuboid(tmp_path):
    # issue 11.5: verdicts come from the content. The fake analysis gives isotropic normals, so
    # the cuboid's claimed wall lines are 'undecidable'; judged as a cylinder (lines claimed
    # absent) the same numbers would read 'reproduced'.
    folder = tmp_path / "cases"
    folder.mkdir()
    text = (SMOKE / "cuboid_in_volume.toml").read_text().replace('name = "cuboid_in_volume"', 'name = "my_silo"')
    (folder / "my_silo.toml").write_text(text)
    fake = FakeBackends()
    result = reproduce(_options(tmp_path / "out", folder), run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert result.cases[0].kind == claims.CaseKind("cuboid", "in_volume")
    cell = {c.key: c for c in result.table.claims}["wall_lines"].cells["my_silo"]
    assert cell.verdict == claims.UNDECIDABLE


def test_seed_run_round_trips_through_json(tmp_path):
    fake = FakeBackends()
    result = reproduce(_options(tmp_path / "out", _cases(tmp_path)), run_case=fake.run_case,
                       analyze_run=fake.analyze_run)
    run = result.cases[0].runs[0]
    back = SeedRun.from_json(json.loads(json.dumps(run.to_json())), run.case_name)
    assert back == SeedRun(**{**run.__dict__, "summary": {}})     # the summary stays in its folder


def test_liggghts_asked_for_and_missing_is_refused_before_any_run(tmp_path, monkeypatch, capsys):
    # a set-up failure of the whole reproduction: one message, exit 2, nothing written
    monkeypatch.setenv("CONTACTNET_LIGGGHTS", str(tmp_path / "no-such-liggghts"))
    out = tmp_path / "out"
    with pytest.raises(SetupError, match="LIGGGHTS binary was not found"):
        reproduce(_options(out, _cases(tmp_path), engine="liggghts"))
    assert not out.exists()
    code = cli_main(["paper", "--cases", str(tmp_path / "cases"), "-o", str(out), "--engine", "liggghts", "--quiet"])
    assert code == 2 and "LIGGGHTS binary was not found" in capsys.readouterr().err


def test_a_run_without_fingerprint_is_judged_by_the_case_it_recorded(tmp_path):
    # runs made before fingerprints: their recorded case text (with their seed) is the content
    case = seeded(load_case(SMOKE / "cuboid_centric.toml"), 1)
    write_record(tmp_path, RunRecord(case.name, None, case.text, "liggghts", "3.8.0", [], case.seed, {},
                                     status="settled"))
    assert reuse_verdict(tmp_path, case, "liggghts", 1).reusable
    assert reuse_verdict(tmp_path, case, "minidem", 1).reasons == ["engine liggghts → minidem"]
    edited = seeded(load_case(SMOKE / "cuboid_centric.toml"), 2)        # another seed
    assert reuse_verdict(tmp_path, edited, "liggghts", 1).reasons == [f"seed {case.seed} → {edited.seed}"]
    from contactnet.case import parse_case
    friction = parse_case(case.text.replace("friction = 0.3", "friction = 0.9", 1), "x.toml")
    verdict = reuse_verdict(tmp_path, seeded(friction, 1), "liggghts", 1)
    assert verdict.reasons == ["particles.friction 0.3 → 0.9"]
    write_record(tmp_path, RunRecord(case.name, None, "not toml [", "liggghts", "3.8.0", [], case.seed, {},
                                     status="settled"))
    assert not reuse_verdict(tmp_path, case, "liggghts", 1).reusable
