"""Run fingerprints: every run records what it was made from, and a run folder is reusable only
for the same case, engine, versions, templates, np and initial particles."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from contactnet import __version__
from contactnet.case import load_case
from contactnet.case.fingerprint import case_hash
from contactnet.engines import run_case
from contactnet.engines.fingerprint import (RunFingerprint, recorded_fingerprint, reuse_verdict, run_fingerprint,
                                            templates_hash)

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases/smoke"


def _small(name: str = "cuboid_in_volume", count: int = 40):
    case = load_case(SMOKE / f"{name}.toml")
    return case.with_changes(particles=replace(case.particles, count=count))


@pytest.fixture(scope="module")
def minidem_run(tmp_path_factory):
    case = _small()
    out = tmp_path_factory.mktemp("fp") / "run"
    record = run_case(case, out, engine="minidem", progress=False)
    assert record.status == "settled"
    return case, out


def test_a_run_records_its_fingerprint(minidem_run):
    case, out = minidem_run
    data = json.loads((out / "run.json").read_text())["fingerprint"]
    assert data["case_hash"] == case_hash(case)
    assert data["engine"] == "minidem" and data["engine_version"] == __version__
    assert data["contactnet_version"] == __version__ and data["np"] == 1
    assert data["templates_hash"] is None and data["initial_hash"] is None
    assert recorded_fingerprint(out) == RunFingerprint.from_json(data)


def test_the_same_case_is_reusable(minidem_run):
    case, out = minidem_run
    assert reuse_verdict(out, case, "minidem", 1) == (True, [])
    # np means nothing to the one-process mini DEM
    assert reuse_verdict(out, case, "minidem", 4) == (True, [])


def test_a_changed_case_says_what_changed(minidem_run):
    case, out = minidem_run
    rough = case.with_changes(particles=replace(case.particles, friction=0.9))
    ok, reasons = reuse_verdict(out, rough, "minidem", 1)
    assert not ok and reasons == [f"particles.friction {case.particles.friction} → 0.9"]


def test_another_engine_is_not_reusable(minidem_run, monkeypatch):
    case, out = minidem_run
    ok, reasons = reuse_verdict(out, case, "liggghts", 1)
    assert not ok and reasons[0] == "engine minidem → liggghts"
    # the deck templates do not count across engines: the engine line says it all
    assert not any(r.startswith("deck templates") for r in reasons)


def test_a_renamed_case_is_still_reusable(minidem_run):
    case, out = minidem_run
    assert reuse_verdict(out, replace(case, name="my_silo"), "minidem", 1) == (True, [])


def test_an_unsettled_or_foreign_folder_is_not_reusable(minidem_run, tmp_path):
    case, out = minidem_run
    copy = tmp_path / "copy"
    copy.mkdir()
    record = json.loads((out / "run.json").read_text())
    (copy / "run.json").write_text(json.dumps({**record, "status": "failed"}))
    assert reuse_verdict(copy, case, "minidem") == (False, ["status failed (reusable: settled)"])
    assert reuse_verdict(copy, case, "minidem", statuses=("settled", "failed")) == (True, [])
    (copy / "run.json").write_text(json.dumps({k: v for k, v in record.items() if k != "fingerprint"}))
    assert reuse_verdict(copy, case, "minidem") == (False, ["the run has no fingerprint (made by an older contactnet)"])
    (copy / "run.json").write_text("{ half a record")
    ok, reasons = reuse_verdict(copy, case, "minidem")
    assert not ok and reasons[0].startswith("cannot read run.json")
    ok, reasons = reuse_verdict(tmp_path / "nowhere", case, "minidem")
    assert not ok and reasons[0].startswith("no run.json")


def test_liggghts_fingerprints_name_templates_np_and_initial(tmp_path, monkeypatch):
    case = _small()
    base = run_fingerprint(case, "liggghts", 1, engine_version="LIGGGHTS-PUBLIC 3.8.0")
    assert base.templates_hash == templates_hash() and base.np == 1
    two = run_fingerprint(case, "liggghts", 2, engine_version="LIGGGHTS-PUBLIC 3.8.0")
    assert base.differences(two) == ["np 1 → 2"]
    newer = run_fingerprint(case, "liggghts", 1, engine_version="LIGGGHTS-PUBLIC 3.8.1")
    assert base.differences(newer) == ["liggghts version LIGGGHTS-PUBLIC 3.8.0 → LIGGGHTS-PUBLIC 3.8.1"]
    start = tmp_path / "start.dump"
    start.write_text("ITEM: TIMESTEP\n0\n")
    seeded = run_fingerprint(case, "liggghts", 1, initial=start, engine_version="LIGGGHTS-PUBLIC 3.8.0")
    assert base.differences(seeded) == [f"initial particles none → {seeded.initial_hash}"]
    # an edited template (CONTACTNET_TEMPLATES points to a copy) changes the fingerprint
    import shutil
    edited = tmp_path / "templates"
    shutil.copytree(ROOT / "liggghts_templates", edited)
    (edited / "settle.j2").write_text((edited / "settle.j2").read_text() + "# edited\n")
    monkeypatch.setenv("CONTACTNET_TEMPLATES", str(edited))
    other = run_fingerprint(case, "liggghts", 1, engine_version="LIGGGHTS-PUBLIC 3.8.0")
    assert base.differences(other) == [f"deck templates {base.templates_hash} → {other.templates_hash}"]
    assert RunFingerprint.from_json(json.loads(json.dumps(other.to_json()))) == other


def test_the_liggghts_version_is_asked_of_the_binary(tmp_path, monkeypatch):
    from contactnet.engines.liggghts import binary

    fake = tmp_path / "liggghts"
    fake.write_text("#!/bin/sh\necho 'LIGGGHTS (Version LIGGGHTS-PUBLIC 9.9.9, compiled 2030)'\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CONTACTNET_LIGGGHTS", str(fake))
    assert binary.liggghts_version() == "LIGGGHTS-PUBLIC 9.9.9"
    fp = run_fingerprint(_small(), "liggghts", 1)
    assert fp.engine_version == "LIGGGHTS-PUBLIC 9.9.9"
    # a binary that does not answer is given up on, with its children, after the probe's timeout
    import time
    hang = tmp_path / "hang"
    hang.write_text("#!/bin/sh\nsleep 60\n")
    hang.chmod(0o755)
    monkeypatch.setattr(binary, "VERSION_PROBE_TIMEOUT", 0.5)
    started = time.monotonic()
    assert binary.liggghts_version(str(hang)) is None
    assert time.monotonic() - started < 5        # not the 60 s of the sleeping child


@pytest.mark.liggghts
def test_probing_the_version_leaves_no_log_in_the_current_folder(tmp_path, monkeypatch):
    """`liggghts -h` writes log.liggghts into the current folder unless told -log none: the
    probe behind every fingerprint ran in the user's folder and left one there (and in git)."""
    from contactnet.engines.liggghts import binary
    binary._probe_version.cache_clear()
    monkeypatch.chdir(tmp_path)
    assert binary.liggghts_version() is not None
    assert not (tmp_path / "log.liggghts").exists()
