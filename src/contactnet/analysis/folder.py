"""The analysis folder's manifest: a new analysis replaces the previous analysis's set whole.

An analysis folder is owned by the analysis that writes it (issue 11, point 4), so figures,
frames or tables of an earlier analysis (another frame, other dumps) never lie next to new ones.

What an analysis wrote is listed in a manifest, `analysis_files.json`, in the folder. Before the
new set is written, the files the previous manifest lists are removed, and the new manifest
names every file the new analysis is about to write; a write that is interrupted half-way still
leaves a manifest that covers what it wrote. Files the manifest does not list (a user's notes,
anything else sharing an -o folder) are never touched. A folder written before manifests existed
is recognised by its summary.json, whose "output_files" names the rest of that analysis's set.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

from contactnet.analysis.export import SUMMARY_FILE
from contactnet.atomic import write_text_atomic
from contactnet.errors import ContactnetError

MANIFEST_FILE = "analysis_files.json"


def _plain_name(name: object) -> bool:
    """A bare file name inside the folder: never a path that could reach outside it."""
    return (isinstance(name, str) and name not in ("", ".", "..", MANIFEST_FILE)
            and "/" not in name and "\\" not in name and Path(name).name == name)


def _read_manifest(path: Path) -> list[str]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ContactnetError(f"cannot read the analysis manifest: {exc}", str(path),
                              "it lists the files of the previous analysis, which a new one replaces; "
                              "delete the folder's analysis files (or the whole folder) and analyse again") from None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list):
        raise ContactnetError("the analysis manifest has no list 'files'", f"{path}, key 'files'",
                              "delete the folder's analysis files (or the whole folder) and analyse again")
    return [name for name in files if _plain_name(name)]


def _legacy_set(summary: Path) -> list[str]:
    """The set of an analysis made before manifests: its summary.json and the files it names."""
    try:
        data = json.loads(summary.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return []           # not a summary an analysis wrote: nothing is known to be ours
    listed = data.get("output_files") if isinstance(data, dict) else None
    if not isinstance(listed, dict):
        return []
    return [SUMMARY_FILE] + [name for name in listed.values() if _plain_name(name)]


def previous_set(out_dir: Path) -> list[str]:
    """The file names the previous analysis in out_dir wrote (empty for a new folder)."""
    manifest = out_dir / MANIFEST_FILE
    if manifest.exists():
        return _read_manifest(manifest)
    summary = out_dir / SUMMARY_FILE
    return _legacy_set(summary) if summary.is_file() else []


def write_manifest(out_dir: Path, names: Iterable[str]) -> None:
    """Record `names` as the analysis set of out_dir."""
    body = {"written_by": "contactnet analysis", "files": sorted(set(names))}
    write_text_atomic(out_dir / MANIFEST_FILE, json.dumps(body, indent=2) + "\n")


def take_folder(out_dir: Path, planned: Iterable[str]) -> None:
    """Make out_dir the folder of a new analysis that will write `planned`: create it, remove
    the previous analysis's set, and record the planned set before anything is written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in previous_set(out_dir):
        target = out_dir / name
        if target.is_file() or target.is_symlink():
            target.unlink(missing_ok=True)
    write_manifest(out_dir, planned)
