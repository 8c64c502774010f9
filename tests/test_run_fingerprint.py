"""Run fingerprints: every run records what it was made from, and a run folder is reusable only
for the same case, engine, versions, LIGGGHTS deck, np and initial particles."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from contactnet import __version__
from contactnet.case import load_case
from contactnet.case.fingerprint import case_hash
from contactnet.engines import run_case
from contactnet.engines.fingerprint import RunFingerprint, recorded_fingerprint, reuse_verdict, run_fingerprint
from contactnet.engines.liggghts.deck_hash import expected_deck_hash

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
    assert data["deck_hash"] is None and data["initial_hash"] is None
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
    # the deck does not count across engines: the engine line says it all
    assert not any(r.startswith("LIGGGHTS deck") for r in reasons)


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


def test_liggghts_fingerprints_name_deck_np_and_initial(tmp_path, monkeypatch):
    case = _small()
    base = run_fingerprint(case, "liggghts", 1, engine_version="LIGGGHTS-PUBLIC 3.8.0")
    assert base.deck_hash == expected_deck_hash(case) and base.np == 1
    two = run_fingerprint(case, "liggghts", 2, engine_version="LIGGGHTS-PUBLIC 3.8.0")
    assert base.differences(two) == ["np 1 → 2"]
    newer = run_fingerprint(case, "liggghts", 1, engine_version="LIGGGHTS-PUBLIC 3.8.1")
    assert base.differences(newer) == ["liggghts version LIGGGHTS-PUBLIC 3.8.0 → LIGGGHTS-PUBLIC 3.8.1"]
    start = tmp_path / "start.dump"
    start.write_text("ITEM: TIMESTEP\n0\n")
    # (not a readable particle set, so its deck is not rendered: the initial hash is the point)
    bare = run_fingerprint(case, "liggghts", 1, engine_version="LIGGGHTS-PUBLIC 3.8.0", with_deck=False)
    seeded = run_fingerprint(case, "liggghts", 1, initial=start, engine_version="LIGGGHTS-PUBLIC 3.8.0",
                             with_deck=False)
    assert bare.differences(seeded) == [f"initial particles none → {seeded.initial_hash}"]
    assert RunFingerprint.from_json(json.loads(json.dumps(base.to_json()))) == base


def _edited_templates(tmp_path, monkeypatch, edit):
    """CONTACTNET_TEMPLATES pointing to a copy of the shipped templates with settle.j2 edited."""
    import shutil
    edited = tmp_path / "templates"
    shutil.copytree(ROOT / "liggghts_templates", edited)
    (edited / "settle.j2").write_text(edit((edited / "settle.j2").read_text()))
    monkeypatch.setenv("CONTACTNET_TEMPLATES", str(edited))


def test_a_template_edit_that_changes_a_command_changes_the_fingerprint(tmp_path, monkeypatch):
    case = _small()
    base = run_fingerprint(case, "liggghts", 1, engine_version="v")
    _edited_templates(tmp_path, monkeypatch, lambda text: text + "thermo_modify    lost warn\n")
    other = run_fingerprint(case, "liggghts", 1, engine_version="v")
    assert base.differences(other) == [f"LIGGGHTS deck {base.deck_hash} → {other.deck_hash}"]


def test_a_comment_or_blank_line_in_a_template_keeps_finished_runs_reusable(tmp_path, monkeypatch):
    # the point of hashing the deck rather than the template folder (issue 18: a comment edit
    # had made every run of the paper's ledger stale)
    case = _small()
    base = run_fingerprint(case, "liggghts", 1, engine_version="v")
    _edited_templates(tmp_path, monkeypatch, lambda text: "# why this block is here\n\n" + text + "   # trailing\n")
    assert run_fingerprint(case, "liggghts", 1, engine_version="v") == base


def test_a_deck_value_the_python_fills_in_changes_the_fingerprint(monkeypatch):
    # a change in the code that fills the templates, which a template hash could not see
    from contactnet.engines.liggghts import deck
    case = _small()
    base = run_fingerprint(case, "liggghts", 1, engine_version="v")
    monkeypatch.setattr(deck, "_g", lambda value: f"{float(value):.6g}")      # fewer digits in every number
    other = run_fingerprint(case, "liggghts", 1, engine_version="v")
    assert other.deck_hash != base.deck_hash and other.case_hash == base.case_hash


def test_the_deck_hash_ignores_the_folder_and_the_case_files_path(tmp_path):
    # the same case from another path (a clone elsewhere) and into another folder: the same deck
    import shutil
    case = _small()
    moved = tmp_path / "elsewhere" / "cuboid_in_volume.toml"
    moved.parent.mkdir()
    shutil.copy(SMOKE / "cuboid_in_volume.toml", moved)
    again = load_case(moved)
    again = again.with_changes(particles=replace(again.particles, count=40))
    assert expected_deck_hash(again) == expected_deck_hash(case)
    # and a different seed is a different deck (the insertion's random seeds)
    assert expected_deck_hash(replace(case, seed=case.seed + 1)) != expected_deck_hash(case)


def test_a_run_made_before_deck_hashes_is_not_reusable_and_says_why():
    case = _small()
    new = run_fingerprint(case, "liggghts", 1, engine_version="v")
    old = {**new.to_json(), "templates_hash": "0123456789abcdef"}
    del old["deck_hash"]
    assert RunFingerprint.from_json(old).differences(new) == [
        f"LIGGGHTS deck not recorded (a run made before decks were hashed) → {new.deck_hash}"]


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


def test_the_same_initial_particles_from_two_paths_give_one_deck_and_others_another(tmp_path):
    # the data file's title names the dump it came from, which LIGGGHTS skips: the same particles
    # from another folder are the same deck (their content is the fingerprint's initial_hash)
    import numpy as np

    from contactnet.io import write_atom_dump
    from contactnet.io.frames import AtomFrame
    case = load_case(SMOKE / "cylinder_in_volume.toml")
    r = case.particles.radius
    x = np.array([[0.0, 0.0, r], [3 * r, 0.0, r], [0.0, 3 * r, r]])
    frame = AtomFrame(0, np.array([10, 20, 30]), x, np.full(3, r), velocities=np.zeros((3, 3)),
                      columns={"type": np.ones(3, dtype=np.int64)})
    columns = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius")
    paths = [tmp_path / "a" / "start.dump", tmp_path / "b" / "other_name.dump"]
    for path in paths:
        path.parent.mkdir()
        write_atom_dump(path, frame, columns=columns)
    assert expected_deck_hash(case, paths[0]) == expected_deck_hash(case, paths[1])
    moved = AtomFrame(0, frame.ids, x + [r, 0.0, 0.0], frame.radii, velocities=frame.velocities, columns=frame.columns)
    write_atom_dump(tmp_path / "moved.dump", moved, columns=columns)
    assert expected_deck_hash(case, tmp_path / "moved.dump") != expected_deck_hash(case, paths[0])
