"""An empty network is a valid result (issue 12): zero contacts, one atom or no atom at all give
NaN-free outputs (strict JSON summary, finite maps) and a note saying why the fabric is
undefined; bad analysis options are refused by argparse (exit 2) without a traceback."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from contactnet.analysis.stats import fabric
from contactnet.cli import main
from contactnet.io import write_atom_dump
from contactnet.io.frames import AtomFrame

ROOT = Path(__file__).resolve().parents[1]
R = 0.001
COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "radius")
FRAMES = {
    # two spheres 5 diameters apart: particles, but no contact
    "zero_contacts": np.array([[0.0, 0.0, R], [10 * R, 0.0, R]]),
    "one_atom": np.array([[0.0, 0.0, R]]),
    "no_atom": np.zeros((0, 3)),
}


def _strict(constant: str):
    raise AssertionError(f"summary.json holds {constant}, which is not JSON")


def _dump(tmp_path: Path, positions: np.ndarray) -> Path:
    n = len(positions)
    frame = AtomFrame(100, np.arange(1, n + 1), positions, np.full(n, R), velocities=np.zeros((n, 3)),
                      columns={"type": np.ones(n, dtype=np.int64)})
    path = tmp_path / "atoms_100.dump"
    write_atom_dump(path, frame, columns=COLUMNS)
    return path


def test_fabric_of_no_contact_is_undefined_not_an_error():
    f = fabric(np.zeros((0, 3)))
    assert np.isnan(f.tensor).all() and np.isnan(f.eigenvalues).all() and math.isnan(f.anisotropy)


@pytest.mark.parametrize("name", list(FRAMES))
def test_an_empty_network_is_analysed_with_nan_free_outputs(name, tmp_path, capsys):
    dump = _dump(tmp_path, FRAMES[name])
    out = tmp_path / "out"
    assert main(["analyze", str(dump), "-o", str(out), "--bootstrap", "2"]) == 0
    printed = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text(), parse_constant=_strict)
    assert summary["n_contacts"] == 0 and summary["n_particles"] == len(FRAMES[name])
    assert summary["fabric_anisotropy"] is None and summary["equator_fraction"] is None
    assert any("no particle-particle contacts" in note for note in summary["notes"])
    assert "note: no particle-particle contacts" in printed and "fabric anisotropy a" in printed
    assert "undefined" in printed
    for key in ("network_png", "density_png", "maps"):
        assert (out / summary["output_files"][key]).is_file()
    maps = np.load(out / summary["output_files"]["maps"])
    for array in maps.values():
        if array.dtype.kind == "f":
            assert np.isfinite(array).all()
    if name == "no_atom":
        assert any("no particles" in note for note in summary["notes"])


@pytest.mark.parametrize("option, value", [("--bins", "0"), ("--bins", "-2"), ("--bins", "7"), ("--bins", "nan"),
                                           ("--bins", "inf"), ("--bins", "360"), ("--tolerance", "-1"),
                                           ("--tolerance", "nan"), ("--tolerance", "inf"), ("--tolerance", "x"),
                                           ("--radius", "0"), ("--radius", "nan"), ("--seed", "-1"),
                                           ("--bootstrap", "1"), ("--container", "cuboid:nan")])
def test_bad_analysis_options_are_argparse_errors(option, value, tmp_path, capsys):
    dump = _dump(tmp_path, FRAMES["zero_contacts"])
    with pytest.raises(SystemExit) as info:
        main(["analyze", str(dump), "-o", str(tmp_path / "out"), option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"error: argument {option}" in err and value in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_bad_option_through_the_real_cli_has_no_traceback(tmp_path):
    dump = _dump(tmp_path, FRAMES["zero_contacts"])
    done = subprocess.run([sys.executable, "-m", "contactnet.cli", "analyze", str(dump), "-o", str(tmp_path / "o"),
                           "--bins", "0"], capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert "argument --bins" in done.stderr and "divides 180" in done.stderr


def test_good_options_still_parse(tmp_path):
    dump = _dump(tmp_path, FRAMES["zero_contacts"])
    assert main(["analyze", str(dump), "-o", str(tmp_path / "o"), "--bins", "5", "--tolerance", "0",
                 "--radius", "0.001", "--seed", "0", "--bootstrap", "2", "--no-figures"]) == 0
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["bins_deg"] == 5.0


@pytest.mark.parametrize("name", list(FRAMES))
@pytest.mark.parametrize("extra", ["--tolerance print", "--contacts-from positions", "pair dump"])
def test_empty_networks_through_every_contact_source_raise_no_warning(name, extra, tmp_path, capsys):
    import warnings

    from contactnet.io import write_contact_dump
    from contactnet.io.frames import ContactFrame

    dump = _dump(tmp_path, FRAMES[name])
    args = ["analyze", str(dump), "-o", str(tmp_path / "out"), "--bootstrap", "2", "--no-figures"]
    if extra == "pair dump":
        none, no_vectors = np.zeros(0, np.int64), np.zeros((0, 3))
        pairs = ContactFrame(100, none, none, no_vectors, no_vectors, force=no_vectors, force_normal=no_vectors,
                             delta=np.zeros(0))
        write_contact_dump(tmp_path / "pairs_100.dump", pairs, keywords=["pos", "id", "force", "force_normal", "delta"])
        args.insert(2, str(tmp_path / "pairs_100.dump"))
    else:
        args += extra.split()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)     # a mean of nothing would warn
        assert main(args) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text(), parse_constant=_strict)
    assert summary["n_contacts"] == 0
