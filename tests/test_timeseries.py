"""`contactnet analyze --frames`: the time series of a run (analysis.timeseries).

A mini-DEM run of the cylinder smoke case cut to 100 spheres with a frame every 0.05 s gives a
real run folder of several frames (its run.json has the time step); synthetic lattices written
with the dump writers give a series without run.json."""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import meshio
import numpy as np
import pandas as pd
import pytest

from contactnet.analysis.timeseries import COLUMNS, equator_excess, select_steps
from contactnet.case import parse_case
from contactnet.cli import main
from contactnet.errors import ContactnetError
from contactnet.io import write_atom_dump
from contactnet.physics.parameters import derive

from test_analysis_lattices import D, fcc, simple_cubic

ATOM_COLUMNS = ("id", "x", "y", "z", "vx", "vy", "vz", "radius")
SMOKE_CASE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cylinder_in_volume.toml"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A mini-DEM run of 100 spheres with a frame every 0.05 s (about 6 frames, a few seconds)."""
    from contactnet.engines.minidem import run

    text = SMOKE_CASE.read_text().replace("count = 300", "count = 100")
    text = text.replace('dumps = ["atoms", "pairs"]', 'dumps = ["atoms", "pairs"]\nevery = 0.05')
    assert "every = 0.05" in text and "count = 100" in text
    case = parse_case(text)
    folder = tmp_path_factory.mktemp("series_run")
    run(case, derive(case), folder, progress=False)
    return folder


def _steps_of_files(run_dir: Path) -> list[int]:
    """The dumped timesteps, from the file names the engine wrote (not through the code under test)."""
    return sorted(int(re.search(r"_(\d+)\.dump$", p.name).group(1)) for p in (run_dir / "post").glob("atoms_*.dump"))


def _table(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "timeseries.csv", comment="#")


@pytest.fixture(scope="module")
def all_frames(run_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("series_all")
    assert main(["analyze", str(run_dir), "-o", str(out), "--frames", "all"]) == 0
    return out


def test_all_frames_one_row_each_with_time_from_run_json(run_dir, all_frames):
    steps = _steps_of_files(run_dir)
    assert len(steps) >= 4
    table = _table(all_frames)
    assert list(table.columns) == list(COLUMNS)
    assert table["timestep"].tolist() == steps
    timestep = json.loads((run_dir / "run.json").read_text())["parameters"]["timestep"]
    np.testing.assert_allclose(table["time"], np.array(steps) * timestep, rtol=1e-15)
    first = (all_frames / "timeseries.csv").read_text().splitlines()[0]
    assert first.startswith("# contactnet ") and "minidem" in first and str(run_dir) in first
    for ext in ("png", "pdf"):
        assert (all_frames / f"timeseries.{ext}").stat().st_size > 0
    # the settled end has contacts: the measures are defined there
    last = table.iloc[-1]
    assert last["n_contacts"] > 0 and 0.0 < last["mean_q6"] <= 1.0 and last["mean_normal_force"] > 0


def test_pvd_lists_every_frame_and_each_vtu_reads_back(run_dir, all_frames):
    table = _table(all_frames)
    for name, count in (("particles.pvd", "n_particles"), ("contacts.pvd", "n_contacts")):
        sets = ET.parse(all_frames / name).getroot().find("Collection").findall("DataSet")
        assert len(sets) == len(table)
        for row, entry in zip(table.itertuples(), sets):
            assert float(entry.get("timestep")) == pytest.approx(row.time, rel=1e-15)
            assert f"/{row.timestep}/" in entry.get("file")
            path = all_frames / entry.get("file")
            if count == "n_contacts" and row.n_contacts == 0:
                # meshio 5 cannot read a .vtu without cells back (it fails on the empty
                # connectivity block); the file itself says it has none
                piece = ET.parse(path).getroot().find("UnstructuredGrid").find("Piece")
                assert int(piece.get("NumberOfCells")) == 0
                continue
            mesh = meshio.read(path)
            if count == "n_particles":
                assert len(mesh.points) == row.n_particles
                assert "q6" in mesh.point_data and "coordination" in mesh.point_data
            else:
                assert sum(len(c.data) for c in mesh.cells) == row.n_contacts


def test_subset_and_z_equal_to_the_single_frame_analysis(run_dir, tmp_path, capsys):
    steps = _steps_of_files(run_dir)
    assert len(steps) >= 5
    start, stop = steps[1], steps[-3]        # with STEP 2, STOP itself is the 2nd frame chosen
    out = tmp_path / "series"
    assert main(["analyze", str(run_dir), "-o", str(out), "--frames", f"{start}:{stop}:2", "--no-figures"]) == 0
    table = _table(out)
    # START and STOP included, every 2nd frame of those between
    chosen = steps[1:-2][::2]
    assert chosen[-1] == stop
    assert table["timestep"].tolist() == chosen
    captured = capsys.readouterr()
    assert f"{len(chosen)}/{len(chosen)}" in captured.err          # the progress bar over frames
    assert "no bootstrap" in captured.out                           # the note says the series skips it
    assert not (out / "timeseries.png").exists()
    step = int(table["timestep"].iloc[-1])
    single = tmp_path / "single"
    assert main(["analyze", str(run_dir), "-o", str(single), "--frame", str(step), "--no-figures"]) == 0
    summary = json.loads((single / "summary.json").read_text())
    row = table.set_index("timestep").loc[step]
    # the same frame through the same code: equal to the last bit (%.17g round-trips a double)
    assert row["coordination_number"] == summary["coordination_number"]
    assert row["n_contacts"] == summary["n_contacts"]
    if summary["packing_fraction_core"] is None:
        assert math.isnan(row["packing_fraction_core"])
    else:
        assert row["packing_fraction_core"] == summary["packing_fraction_core"]
    order = summary["network_measures"]["bond_order"]
    assert row["mean_q6"] == order["mean_q6"]
    assert (row["fcc_fraction"], row["hcp_fraction"]) == (order["fractions"]["fcc"], order["fractions"]["hcp"])
    whole = summary["network_measures"]["regions"]["whole"]["anisotropy"]
    assert row["a_c"] == whole["a_c"]["magnitude"]
    # the contacts the single analysis wrote: mean force, and θ for the equator excess computed
    # here from its definition (band share of the sphere (cos 88° - cos 92°)/2 = sin 2°)
    contacts = pd.read_csv(single / "contacts.csv.gz", comment="#")
    assert len(contacts) == row["n_contacts"] > 0
    # the mean of the same doubles, summed in another order: a few ulps
    assert row["mean_normal_force"] == pytest.approx(contacts["normal_force"].mean(), rel=1e-12)
    band = np.degrees(contacts["theta"]).between(88.0, 92.0).mean()
    assert row["equator_excess"] == pytest.approx(band / math.sin(math.radians(2.0)) - 1.0, rel=1e-12)


@pytest.mark.parametrize("spec", ["1:2:0", "abc", "5", "1:2:3:4", "-5:", "99999999:"])
def test_bad_frames_spec_exits_2_listing_the_steps(run_dir, tmp_path, capsys, spec):
    code = main(["analyze", str(run_dir), "-o", str(tmp_path / "out"), f"--frames={spec}"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "available timesteps" in err and str(_steps_of_files(run_dir)[-1]) in err
    assert not (tmp_path / "out" / "timeseries.csv").exists()


def test_frame_and_frames_are_exclusive(run_dir, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["analyze", str(run_dir), "-o", str(tmp_path), "--frame", "0", "--frames", "all"])
    assert exc.value.code == 2 and "not allowed with" in capsys.readouterr().err


# --------------------------------------------------------------------------- without run.json

def test_dump_files_series_without_time_step(tmp_path):
    for step in (100, 200, 300):
        write_atom_dump(tmp_path / f"atoms_{step}.dump", simple_cubic(3, timestep=step), ATOM_COLUMNS)
    out = tmp_path / "out"
    assert main(["analyze", str(tmp_path / "atoms_*.dump"), "-o", str(out), "--frames", "200:", "--no-figures"]) == 0
    table = _table(out)
    assert table["timestep"].tolist() == [200, 300]
    assert table["time"].isna().all()
    # simple cubic from positions: each of the 27 spheres touches its lattice neighbours,
    # 54 bonds (3 axes x 2 bonds per line x 9 lines), Z = 2 x 54 / 27 = 4
    assert table["n_contacts"].tolist() == [54, 54]
    assert table["coordination_number"].tolist() == [4.0, 4.0]
    sets = ET.parse(out / "particles.pvd").getroot().find("Collection").findall("DataSet")
    assert [float(s.get("timestep")) for s in sets] == [200.0, 300.0]


def test_fcc_series_counts_the_particles_with_a_whole_shell(tmp_path):
    lattice = fcc(3)
    for step in (0, 50):
        write_atom_dump(tmp_path / f"atoms_{step}.dump", replace(lattice, timestep=step), ATOM_COLUMNS)
    out = tmp_path / "out"
    assert main(["analyze", str(tmp_path / "atoms_*.dump"), "-o", str(out), "--frames", "all"]) == 0
    table = _table(out)
    assert (out / "timeseries.png").is_file()          # against step, as there is no time
    # the FCC-like particles are those with their 12 neighbours at D (counted here by distance)
    p = lattice.positions
    distance = np.linalg.norm(p[:, None] - p[None], axis=2)
    whole_shell = np.sum(np.sum((distance > 0.5 * D) & (distance < 1.01 * D), axis=1) == 12) / lattice.n
    assert table["fcc_fraction"].tolist() == [whole_shell, whole_shell]
    assert table["hcp_fraction"].tolist() == [0.0, 0.0]
    assert table["timestep"].tolist() == [0, 50]


# --------------------------------------------------------------------------- pieces

def test_select_steps():
    available = [0, 10, 20, 30, 40, 50]
    assert select_steps("all", available) == available
    assert select_steps("10:40:2", available) == [10, 30]
    assert select_steps("10:40", available) == [10, 20, 30, 40]
    assert select_steps(":20", available) == [0, 10, 20]
    assert select_steps("::3", available) == [0, 30]
    assert select_steps("15:25", available) == [20]
    for bad in ("15:19", "0:10:0", "x", "10", ""):
        with pytest.raises(ContactnetError, match="available timesteps: 0 10 20 30 40 50"):
            select_steps(bad, available)


def test_equator_excess():
    rng = np.random.default_rng(3)
    iso = rng.normal(size=(400_000, 3))
    iso /= np.linalg.norm(iso, axis=1)[:, None]
    # isotropic: the band holds a share p = sin(2°) ≈ 0.0349 of the normals; the binomial std
    # of the excess is sqrt((1-p)/(p M)) ≈ 0.0084 for M = 400,000: 4 std
    assert abs(equator_excess(iso)) < 0.034
    # every normal in the band (θ = 90°): density 1/(4π p) in the band, excess 1/p - 1
    ring = np.column_stack([np.cos(np.linspace(0, 6, 50)), np.sin(np.linspace(0, 6, 50)), np.zeros(50)])
    assert equator_excess(ring) == pytest.approx(1.0 / math.sin(math.radians(2.0)) - 1.0, rel=1e-12)
    # none in the band: -1
    assert equator_excess(np.array([[0.0, 0.0, 1.0]])) == -1.0
    assert math.isnan(equator_excess(np.zeros((0, 3))))


def test_a_series_replaces_the_previous_set_whole(tmp_path, run_dir):
    """issue 11.4 for series: a smaller subset into the same folder leaves no frame of the
    larger one behind, and a single-frame analysis there before is cleared too."""
    from contactnet.analysis.timeseries import analyze_series
    out = tmp_path / "out"
    analyze_series([run_dir], out, frames="all", show_progress=False)
    every = sorted((p.name for p in (out / "frames").iterdir()), key=int)
    analyze_series([run_dir], out, frames=f"{every[-1]}:", show_progress=False, figures=False)
    assert sorted(p.name for p in (out / "frames").iterdir()) == [every[-1]]
    assert not (out / "timeseries.png").exists()         # the earlier set's figure went with it
