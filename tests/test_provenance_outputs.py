"""Every output of an analysis names what made it (issue 11.2): the engine and its version,
the case and its hash, the contactnet version; plain dumps say "engine unknown"."""

from __future__ import annotations

import gzip
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from contactnet import __version__
from contactnet.analysis import outputs, plots
from contactnet.analysis.export import read_provenance
from contactnet.analysis.pipeline import analyze, analyze_run
from contactnet.case import load_case
from contactnet.case.fingerprint import case_hash
from contactnet.engines.run_folder import RunRecord, write_record
from contactnet.io import write_atom_dump, write_contact_dump

from test_analysis_cli import ATOM_COLUMNS, SMOKE_CASE, _pair_frame, _quiet
from test_analysis_lattices import D, simple_cubic


@pytest.fixture()
def footers(monkeypatch):
    """The text lines each saved figure carries (the figures are not written)."""
    seen: dict[str, list[str]] = {}

    def capture(fig, stem, dpi=130):
        seen[str(stem)] = [t.get_text() for t in fig.texts]
        import matplotlib.pyplot as plt
        plt.close(fig)
        return [Path(f"{stem}.png"), Path(f"{stem}.pdf")]
    monkeypatch.setattr(plots, "save_figure", capture)
    # the figures drawn in this process, where `seen` is (with more cores they are drawn in
    # worker processes: analysis.outputs)
    monkeypatch.setattr(outputs, "thread_count", lambda: 1)
    return seen


def _run_folder(tmp_path, seed_offset: int = 0):
    case = load_case(SMOKE_CASE)
    run_dir = tmp_path / "run"
    (run_dir / "post").mkdir(parents=True)
    atoms = simple_cubic(6, spacing=D * (1 - 1e-4), timestep=500)
    write_atom_dump(run_dir / "post" / "atoms_500.dump", atoms, columns=ATOM_COLUMNS)
    write_contact_dump(run_dir / "post" / "pairs_500.dump", _pair_frame(atoms, 500))
    seed = case.seed + seed_offset
    write_record(run_dir, RunRecord(case.name, str(SMOKE_CASE), SMOKE_CASE.read_text(), "minidem", "0.1.0", [],
                                    seed, {}, status="settled"))
    return case, run_dir, replace(case, seed=seed)


def test_run_folder_outputs_name_engine_case_hash_and_version(tmp_path, footers):
    _, run_dir, ran = _run_folder(tmp_path, seed_offset=1000)
    analyze_run(run_dir, bootstrap=5, progress=_quiet)
    out = run_dir / "analysis"
    made = json.loads((out / "summary.json").read_text())["provenance"]
    # no fingerprint recorded: the hash is the recorded case text's with the run's own seed
    assert made == {"source": str(run_dir), "engine": "minidem", "engine_version": "0.1.0",
                    "case_name": ran.name, "case_hash": case_hash(ran), "case_hash_from": "case text",
                    "contactnet_version": __version__}
    assert case_hash(ran) != case_hash(load_case(SMOKE_CASE))          # the seed is content
    assert read_provenance(out / "maps.npz").to_json() == made
    with gzip.open(out / "contacts.csv.gz", "rt") as fh:
        first = fh.readline()
    line = f"contactnet {__version__}: minidem 0.1.0, case {ran.name} (hash {case_hash(ran)}), run {run_dir}"
    assert first == f"# {line}\n"
    assert len(footers) == 2 and all(texts[-1] == line for texts in footers.values())


def test_plain_dumps_say_engine_unknown(tmp_path, footers):
    atoms = simple_cubic(5, spacing=D * (1 - 1e-4), timestep=7)
    atoms_file, pairs_file = tmp_path / "a.dump", tmp_path / "p.dump"
    write_atom_dump(atoms_file, atoms, columns=ATOM_COLUMNS)
    write_contact_dump(pairs_file, _pair_frame(atoms, 7))
    analyze([atoms_file, pairs_file], tmp_path / "out", bootstrap=5, progress=_quiet)
    made = json.loads((tmp_path / "out" / "summary.json").read_text())["provenance"]
    assert made["engine"] is None and made["case_hash"] is None
    expected = f"contactnet {__version__}: dumps from {atoms_file}, {pairs_file}, engine unknown"
    assert read_provenance(tmp_path / "out" / "maps.npz").line() == expected
    assert all(texts[-1] == expected for texts in footers.values())
    np.testing.assert_equal(len(footers), 2)
