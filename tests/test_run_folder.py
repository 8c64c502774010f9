"""The run-folder contract: what a run writes is listed once (run_folder.RUN_FOLDER_CONTRACT),
`run --force` clears all of it and nothing else, and two runs cannot share a folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from contactnet import cli
from contactnet.case import load_case
from contactnet.engines import run_case
from contactnet.engines.lock import LOCK_NAME, RunFolderLock
from contactnet.engines.run_folder import (RUN_FOLDER_CONTRACT, claim_run_folder, clear_previous_run,
                                           previous_run_files)
from contactnet.errors import SetupError

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases/smoke"


def _small_case_file(tmp_path: Path, name: str = "cuboid_in_volume", count: int = 40, **changes: str) -> Path:
    text = (SMOKE / f"{name}.toml").read_text().replace("count = 300", f"count = {count}")
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"{name}_{count}.toml"
    path.write_text(text)
    return path


def test_force_clears_every_file_of_the_contract_and_keeps_the_rest(tmp_path):
    # one file (or folder with files) for every entry of the contract, as the name patterns allow
    made = []
    for entry in RUN_FOLDER_CONTRACT:
        name = entry.pattern.replace("*", "7")
        path = tmp_path / name
        if entry.folder:
            (path / "sub").mkdir(parents=True)
            (path / "sub" / "frame_7.vtu").write_text("old")
            (path / "atoms_7.dump").write_text("old")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text("old")
        made.append(path)
    (tmp_path / "notes.txt").write_text("mine")
    assert sorted(previous_run_files(tmp_path)) == sorted(made)
    clear_previous_run(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


@pytest.mark.liggghts
def test_run_force_leaves_nothing_of_a_liggghts_run_behind(tmp_path, capsys):
    """A LIGGGHTS run with VTK frames and an analysis, then a mini DEM run --force into the same
    folder: no deck, log.liggghts, VTK frame, restart, stale dump or figure survives, and the
    analysis of the folder is the analysis of the new run's last frame."""
    first = _small_case_file(tmp_path, "cuboid_in_volume", 60, **{"max_time = 3": "max_time = 0.2",
                             'dumps = ["atoms", "pairs"]': 'dumps = ["atoms", "pairs"]\nevery = 0.05\nvtk = true'})
    out = tmp_path / "run"
    assert cli.main(["run", str(first), "-o", str(out), "--engine", "liggghts", "--no-progress"]) in (0, 1)
    if not (out / "analysis").is_dir():                       # a time-limited run is not analysed: do it
        assert cli.main(["analyze", str(out)]) == 0
    old_steps = {p.name for p in (out / "post").iterdir()}
    assert any(n.endswith(".vtu") for n in old_steps) and (out / "post/final.restart").is_file()
    assert any((out / "analysis").glob("network_*.png"))
    (out / "notes.txt").write_text("mine")

    second = _small_case_file(tmp_path, "cuboid_in_volume", 120)
    assert cli.main(["run", str(second), "-o", str(out), "--engine", "minidem", "--force", "--no-progress"]) == 0
    record = json.loads((out / "run.json").read_text())
    assert record["engine"] == "minidem" and record["status"] == "settled"
    names = {p.name for p in out.iterdir()}
    assert names == {"run.json", "scene.json", "log.minidem", "post", "analysis", "notes.txt"}
    assert {p.name for p in (out / "post").iterdir()} == {f"atoms_{record['steps']}.dump", f"pairs_{record['steps']}.dump"}
    figures = sorted(p.name for p in (out / "analysis").glob("network_*"))
    assert figures == [f"network_{record['steps']}.pdf", f"network_{record['steps']}.png"]
    summary = json.loads((out / "analysis/summary.json").read_text())
    assert summary["timestep"] == record["steps"] and summary["n_particles"] == 120


def test_a_folder_in_use_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    # the holder is another process: the lock is per open file, so hold it from a child
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from contactnet.engines.lock import RunFolderLock\n"
        f"lock = RunFolderLock({str(out)!r}).acquire(); print('held', flush=True); time.sleep(60)")],
        stdout=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(SetupError) as info:
            with claim_run_folder(out, force=True):
                pass
        assert f"pid {holder.pid}" in info.value.what and "in use by another contactnet run" in info.value.what
        assert f"wait for process {holder.pid}" in info.value.fix
        assert RunFolderLock(out).held()
    finally:
        holder.kill()
        holder.wait()
    # the kernel dropped the dead holder's lock: the folder can be taken now
    assert not RunFolderLock(out).held()
    with claim_run_folder(out, force=True) as folder:
        assert (folder / LOCK_NAME).is_file()
    assert not (out / LOCK_NAME).exists()            # released and removed at the end


def test_a_refused_folder_keeps_its_files_and_no_lock(tmp_path):
    out = tmp_path / "new"
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "run.json").write_text("{}")
    with pytest.raises(SetupError, match="not empty"):
        with claim_run_folder(tmp_path / "used", force=False):
            pass
    assert (tmp_path / "used" / "run.json").read_text() == "{}" and not (tmp_path / "used" / LOCK_NAME).exists()
    with claim_run_folder(out, force=False):
        pass
    assert out.is_dir() and list(out.iterdir()) == []


def test_a_run_record_is_final_after_every_engine_run(tmp_path):
    case = load_case(SMOKE / "cuboid_in_volume.toml")
    case = case.with_changes(particles=replace(case.particles, count=20))
    record = run_case(case, tmp_path / "run", engine="minidem", progress=False)
    data = json.loads((tmp_path / "run" / "run.json").read_text())
    assert data["status"] == record.status == "settled"
    assert data["wall_time"] > 0 and data["fingerprint"]["engine"] == "minidem"


@pytest.mark.parametrize("content, message", [
    ("[1, 2]", "does not hold a run record"),
    ('{"case_name": "x"}', "lacks the key 'case_text'"),
    ("{broken", "cannot read run.json"),
    (b"\xff\xfe\x00", "cannot read run.json"),
])
def test_a_malformed_run_json_is_a_user_error(tmp_path, content, message):
    from contactnet.engines.run_folder import read_record
    from contactnet.errors import ContactnetError

    path = tmp_path / "run.json"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(ContactnetError, match=message):
        read_record(tmp_path)


def test_a_run_json_field_of_the_wrong_type_is_named(tmp_path):
    from contactnet.engines.run_folder import RunRecord, read_record, write_record
    from contactnet.errors import ContactnetError

    write_record(tmp_path, RunRecord("c", None, "text", "minidem", "0.1", ["x"], 1, {}))
    assert read_record(tmp_path).case_name == "c"
    data = json.loads((tmp_path / "run.json").read_text())
    for key, bad in (("command", "liggghts -in in.deck"), ("seed", True), ("pairs_pattern", 3)):
        (tmp_path / "run.json").write_text(json.dumps({**data, key: bad}))
        with pytest.raises(ContactnetError) as info:
            read_record(tmp_path)
        assert f"'{key}'" in info.value.what and f"key '{key}'" in info.value.where
