"""End to end through the dump writers and readers: `contactnet analyze` on files, patterns,
.gz dumps and a run folder, frame matching and user errors."""

from __future__ import annotations

import gzip
import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from contactnet.analysis.pipeline import DEFAULT_MODULUS_FORMULA, analyze, analyze_run, read_frames
from contactnet.case import load_case, parse_case
from contactnet.case.materials import RAPESEED
from contactnet.physics import contact_law
from contactnet.cli import main
from contactnet.analysis.contacts import detect_contacts
from contactnet.io import write_atom_dump, write_contact_dump
from contactnet.io.frames import ContactFrame
from contactnet.physics.parameters import derive
from contactnet.engines.run_folder import RunRecord, write_record

from test_analysis_lattices import D, simple_cubic

ATOM_COLUMNS = ("id", "x", "y", "z", "vx", "vy", "vz", "radius")
SMOKE_CASE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cuboid_centric.toml"


def _quiet(_message: str) -> None:
    pass


def _pair_frame(atoms, step: int) -> ContactFrame:
    c = detect_contacts(atoms)
    normal_force = c.normal * 1e-3
    return ContactFrame(step, c.id_i, c.id_j, atoms.positions[c.index_i], atoms.positions[c.index_j],
                        force=normal_force, force_normal=normal_force, delta=c.overlap)


@pytest.fixture()
def dumps(tmp_path):
    """Atoms at steps 100 and 200 in one file, pairs at step 100 only: the last frames differ."""
    a100 = simple_cubic(8, spacing=D * (1 - 1e-4), timestep=100)
    a200 = simple_cubic(8, spacing=D * (1 - 2e-4), timestep=200)
    atoms_file, pairs_file = tmp_path / "atoms.dump", tmp_path / "pairs.dump"
    write_atom_dump(atoms_file, a100, columns=ATOM_COLUMNS)
    write_atom_dump(atoms_file, a200, columns=ATOM_COLUMNS, append=True)
    write_contact_dump(pairs_file, _pair_frame(a100, 100))
    return atoms_file, pairs_file, a100


def test_cli_analyses_files_and_picks_the_latest_common_timestep(dumps, tmp_path, capsys):
    atoms_file, pairs_file, a100 = dumps
    out = tmp_path / "out"
    rc = main(["analyze", str(pairs_file), str(atoms_file), "-o", str(out), "--bootstrap", "10", "--no-figures"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "latest common step 100" in printed and "coordination Z" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timestep"] == 100 and summary["source"] == "pairs" and summary["force_source"] == "dump"
    assert summary["n_contacts"] == 3 * 64 * 7                       # SC neighbours of 8³ sites
    assert summary["input_files"]["atoms"] == [str(atoms_file)]
    # forces of 1e-3 N each in the dump: the force map is 1 wherever there are normals
    with np.load(out / "maps.npz") as data:
        assert set(np.unique(data["force_map"])) == {0.0, 1.0}


def test_pairs_and_positions_give_the_same_contacts_from_dumps(dumps, tmp_path):
    atoms_file, pairs_file, _ = dumps
    from_pairs = analyze([atoms_file, pairs_file], None, frame=100, bootstrap=2, figures=False, progress=_quiet)
    from_positions = analyze([atoms_file, pairs_file], None, frame=100, contacts_from="positions",
                             bootstrap=2, figures=False, progress=_quiet)
    assert from_positions.contacts.source == "positions"
    assert from_pairs.contacts.pair_set() == from_positions.contacts.pair_set()
    np.testing.assert_array_equal(from_pairs.map.counts, from_positions.map.counts)


def test_print_tolerance_option_reports_its_value(dumps, tmp_path, capsys):
    atoms_file, pairs_file, _ = dumps
    rc = main(["analyze", str(atoms_file), "-o", str(tmp_path / "o"), "--frame", "100",
               "--tolerance", "print", "--bootstrap", "2", "--no-figures"])
    assert rc == 0
    printed = capsys.readouterr().out
    # the bed reaches z = 0.016 m: 6 digits of a number in [0.01, 0.1) round at 0.5e-7 m, so
    # the bound is 2 sqrt(3) · 0.5e-7 m / 2 mm = 8.66e-5 d
    assert "tolerance for %g-printed positions: 8.66e-05 d" in printed
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["source"] == "positions" and summary["n_contacts"] == 3 * 64 * 7


def test_container_option_sets_the_core(dumps, tmp_path, capsys):
    atoms_file, _, _ = dumps
    out = tmp_path / "o"
    rc = main(["analyze", str(atoms_file), "-o", str(out), "--frame", "100", "--container", f"cuboid:{4 * D}",
               "--bootstrap", "2", "--no-figures"])
    assert rc == 0
    profile = json.loads((out / "summary.json").read_text())["packing_profile"]
    assert profile["container_from"] == "given (--container)"
    assert profile["core_half_widths"] == pytest.approx([2 * D, 2 * D])    # 2 d in from the walls
    with pytest.raises(SystemExit) as bad:                                  # argparse refuses it
        main(["analyze", str(atoms_file), "-o", str(out), "--container", "sphere:1"])
    assert bad.value.code == 2 and "--container takes cuboid" in capsys.readouterr().err


def test_gzipped_dumps_and_patterns_are_read(dumps, tmp_path):
    atoms_file, pairs_file, _ = dumps
    for f in (atoms_file, pairs_file):
        with open(f, "rb") as src, gzip.open(f.with_name(f.name + ".gz"), "wb") as dst:
            shutil.copyfileobj(src, dst)
        f.unlink()
    result = analyze([str(tmp_path / "*.dump.gz")], None, bootstrap=2, figures=False, progress=_quiet)
    assert result.contacts.source == "pairs" and result.atoms.timestep == 100


def test_frame_that_the_pair_dump_lacks_is_a_user_error(dumps, tmp_path, capsys):
    atoms_file, pairs_file, _ = dumps
    rc = main(["analyze", str(atoms_file), str(pairs_file), "-o", str(tmp_path / "o"), "--frame", "200",
               "--no-figures"])
    assert rc == 2
    assert "no frame with timestep 200" in capsys.readouterr().err


def test_files_without_an_output_folder_are_refused(dumps, capsys):
    atoms_file, _, _ = dumps
    assert main(["analyze", str(atoms_file)]) == 2
    assert "-o DIR" in capsys.readouterr().err


def test_run_folder_gives_material_container_and_default_output(tmp_path):
    case = load_case(SMOKE_CASE)
    params = derive(case, check_timestep=False)
    run_dir = tmp_path / "run"
    (run_dir / "post").mkdir(parents=True)
    # an 8-wide lattice inside the smoke case's 8.5 d cuboid: the container comes from
    # run.json, not from the atoms' bounding box
    atoms = simple_cubic(8, spacing=D * (1 - 1e-4), timestep=500)
    write_atom_dump(run_dir / "post" / "atoms_500.dump", atoms, columns=ATOM_COLUMNS)
    frame = _pair_frame(atoms, 500)
    write_contact_dump(run_dir / "post" / "pairs_500.dump", replace(frame, force_normal=None, force=None),
                       keywords=("pos", "id", "delta"))
    record = RunRecord(case_name=case.name, case_file=str(SMOKE_CASE), case_text=SMOKE_CASE.read_text(),
                       engine="liggghts", engine_version="test", command=[], seed=case.seed,
                       parameters=params.to_dict(), pair_keywords=["pos", "id", "delta"], status="settled")
    write_record(run_dir, record)
    result = analyze_run(run_dir, bootstrap=5, figures=False, progress=_quiet)
    assert (run_dir / "analysis" / "summary.json").is_file()
    # no force_normal in the dump: forces are the run's own elastic law k δ^1.5
    assert result.contacts.force_source == "overlap"
    np.testing.assert_allclose(result.contacts.normal_force, params.pair.k * result.contacts.overlap ** 1.5)
    assert result.packing.container.assumed == "run parameters"
    assert result.packing.container.half_widths == pytest.approx((8.5 * D / 2,) * 2)
    # the 8-wide lattice sits inside the 8.5 d box: its core (|x| < 2.25 d) holds 4 × 4 columns
    # of the 0.9999 d lattice over (4.5 d)²: π/6 · 16/20.25 / 0.9999 (z ends as test_analysis)
    expected = math.pi / 6 * 16 / 20.25 / 0.9999
    assert result.summary["packing_fraction_core"] == pytest.approx(expected, rel=1e-4)


def _run_folder(tmp_path, case_text: str, step: int = 500) -> Path:
    """A run folder of the smoke case (given as text) holding a lattice whose pair dump has
    overlaps but no forces: the analysis computes forces with an elastic law."""
    case_file = tmp_path / "case.toml"
    case_file.write_text(case_text)
    case = load_case(case_file)
    run_dir = tmp_path / "run"
    (run_dir / "post").mkdir(parents=True)
    atoms = simple_cubic(8, spacing=D * (1 - 1e-4), timestep=step)
    write_atom_dump(run_dir / "post" / f"atoms_{step}.dump", atoms, columns=ATOM_COLUMNS)
    write_contact_dump(run_dir / "post" / f"pairs_{step}.dump",
                       replace(_pair_frame(atoms, step), force_normal=None, force=None), keywords=("pos", "id", "delta"))
    record = RunRecord(case_name=case.name, case_file=str(case_file), case_text=case_text, engine="liggghts",
                       engine_version="test", command=[], seed=case.seed,
                       parameters=derive(case, check_timestep=False).to_dict(),
                       pair_keywords=["pos", "id", "delta"], status="settled")
    write_record(run_dir, record)
    return run_dir


def test_run_folder_and_plain_dumps_give_the_same_forces_with_the_default_modulus(tmp_path):
    # the smoke case without its effective_modulus line: the case default applies
    text = "\n".join(line for line in SMOKE_CASE.read_text().splitlines() if "effective_modulus" not in line)
    assert parse_case(text).contact.effective_modulus == DEFAULT_MODULUS_FORMULA == "standard"
    run_dir = _run_folder(tmp_path, text)
    as_run = analyze_run(run_dir, tmp_path / "a", bootstrap=2, figures=False, progress=_quiet)
    plain = analyze([str(run_dir / "post" / "*.dump")], None, bootstrap=2, figures=False, progress=_quiet)
    assert as_run.contacts.force_source == plain.contacts.force_source == "overlap"
    # the same law (material, radius, formula) on the same overlaps. rtol 1e-12: the plain
    # analysis takes the radius as the mean of the dumped radii, the run the case's d/2, which
    # can differ in the last bit; the two formulas differ by 17 %
    np.testing.assert_allclose(plain.contacts.normal_force, as_run.contacts.normal_force, rtol=1e-12)
    assert "'standard' effective modulus" in " ".join(plain.notes)


def test_modulus_option_chooses_the_formula_for_plain_dumps_and_run_folders(tmp_path):
    run_dir = _run_folder(tmp_path, SMOKE_CASE.read_text())   # this case names 'paper'
    dumps = str(run_dir / "post" / "*.dump")
    k = {f: contact_law("pair", RAPESEED, RAPESEED, D / 2, 0.0, f).k for f in ("standard", "paper")}
    assert k["paper"] != pytest.approx(k["standard"], rel=0.05)   # the two formulas really differ here
    # rtol 1e-12: the same k δ^1.5 up to a few ulps of a factor sqrt(R*/R*) for equal spheres;
    # contacts.csv.gz prints %.17g, which round-trips
    for formula in ("standard", "paper"):
        out = tmp_path / f"plain_{formula}"
        assert main(["analyze", dumps, "-o", str(out), "--modulus", formula, "--bootstrap", "2", "--no-figures"]) == 0
        table = pd.read_csv(out / "contacts.csv.gz", comment="#")
        np.testing.assert_allclose(table["normal_force"], k[formula] * table["overlap"] ** 1.5, rtol=1e-12)
    # a run folder follows its case ('paper') unless a formula is asked for
    for asked, expected in ((None, "paper"), ("standard", "standard")):
        extra = {} if asked is None else {"modulus_formula": asked}
        result = analyze_run(run_dir, tmp_path / f"run_{asked}", bootstrap=2, figures=False, progress=_quiet, **extra)
        np.testing.assert_allclose(result.contacts.normal_force, k[expected] * result.contacts.overlap ** 1.5,
                                   rtol=1e-12)


def test_frame_zero_is_analysed_and_an_absent_frame_lists_the_steps(tmp_path, capsys):
    # a series as LIGGGHTS writes `dump ... atoms_*.dump`, its first frame at step 0 (a run
    # started from an initial set has its particles there)
    for step in (0, 100):
        atoms = simple_cubic(4, spacing=D * (1 - 1e-4), timestep=step)
        write_atom_dump(tmp_path / f"atoms_{step}.dump", atoms, columns=ATOM_COLUMNS)
        write_contact_dump(tmp_path / f"pairs_{step}.dump", _pair_frame(atoms, step))
    pattern = str(tmp_path / "*.dump")
    out = tmp_path / "o"
    assert main(["analyze", pattern, "-o", str(out), "--frame", "0", "--bootstrap", "2", "--no-figures"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["timestep"] == 0 and summary["n_contacts"] == 3 * 16 * 3      # SC neighbours of 4³ sites
    assert main(["analyze", pattern, "-o", str(out), "--frame", "7", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "no frame with timestep 7; available: 0 100" in err and "atoms_0.dump" in err
    assert "Traceback" not in err


def test_the_latest_of_several_common_steps_is_analysed(tmp_path):
    # atoms at 0, 100, 200 and pairs at 0, 100 (the pair dump of the last step missing): the
    # common steps are 0 and 100, and 100 is the latest
    for step in (0, 100, 200):
        atoms = simple_cubic(3, spacing=D * (1 - 1e-4 * (1 + step / 100)), timestep=step)
        write_atom_dump(tmp_path / f"atoms_{step}.dump", atoms, columns=ATOM_COLUMNS)
        if step < 200:
            write_contact_dump(tmp_path / f"pairs_{step}.dump", _pair_frame(atoms, step))
    result = analyze([str(tmp_path / "*.dump")], None, bootstrap=2, figures=False, progress=_quiet)
    assert result.atoms.timestep == 100 and result.contacts.source == "pairs"
    assert "latest common step 100" in " ".join(result.notes)


# What LIGGGHTS 3.8.0 writes at step 0 of a run that inserts its particles later (copied from
# a smoke run with output.every): no atoms, no entries.
LIGGGHTS_STEP_ZERO = {
    "atoms": "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n0\nITEM: BOX BOUNDS ff ff ff\n-0.0105 0.0105\n-0.0105 0.0105\n"
             "-0.002 0.026\nITEM: ATOMS id type x y z vx vy vz fx fy fz omegax omegay omegaz radius \n",
    "pairs": "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n0\nITEM: BOX BOUNDS ff ff ff\n-0.0105 0.0105\n"
             "-0.0105 0.0105\n-0.002 0.026\nITEM: ENTRIES " + " ".join(f"c_pairs[{k}]" for k in range(1, 17)) + " \n",
}


def test_step_zero_of_a_liggghts_series_is_selected(tmp_path):
    # the frame exists (it is listed as available), so it is read; what the analysis makes of
    # an empty frame is the statistics' business
    for kind, text in LIGGGHTS_STEP_ZERO.items():
        (tmp_path / f"{kind}_0.dump").write_text(text)
    atoms = simple_cubic(3, spacing=D * (1 - 1e-4), timestep=5710)
    write_atom_dump(tmp_path / "atoms_5710.dump", atoms, columns=ATOM_COLUMNS)
    write_contact_dump(tmp_path / "pairs_5710.dump", _pair_frame(atoms, 5710))
    files = sorted(tmp_path.glob("*.dump"))
    atom_files, pair_files = [f for f in files if "atoms" in f.name], [f for f in files if "pairs" in f.name]
    read_zero = read_frames(atom_files, pair_files, frame=0, progress=_quiet)
    assert (read_zero[0].timestep, read_zero[0].n, read_zero[1].timestep, read_zero[1].n) == (0, 0, 0, 0)
    assert read_frames(atom_files, pair_files, frame="last", progress=_quiet)[0].timestep == 5710


def test_the_common_step_is_found_without_parsing_every_frame(tmp_path, monkeypatch):
    from contactnet.io import dump_text
    atoms_file, pairs_file = tmp_path / "atoms.dump", tmp_path / "pairs.dump"
    for k, step in enumerate((100, 200, 300, 400)):   # atoms at four steps in one file, pairs at the first two
        atoms = simple_cubic(3, spacing=D * (1 - 1e-4), timestep=step)
        write_atom_dump(atoms_file, atoms, columns=ATOM_COLUMNS, append=k > 0)
        if step <= 200:
            write_contact_dump(pairs_file, _pair_frame(atoms, step), append=k > 0)
    parsed: list[int] = []
    original = dump_text.parse_table
    monkeypatch.setattr(dump_text, "parse_table", lambda frame: parsed.append(frame.timestep) or original(frame))
    atoms, pairs, _ = read_frames([atoms_file], [pairs_file], progress=_quiet)
    assert atoms.timestep == pairs.timestep == 200
    # the two last frames (400, 200), then the common step of each: the other frames are only scanned
    assert sorted(parsed) == [200, 200, 200, 400]
