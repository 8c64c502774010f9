"""The study against real engines: the collision probe converges to the exact Kuwabara-Kono
collision as the time step shrinks (both engines), and a small LIGGGHTS study runs end to end
through the CLI and is resumed without recomputing anything."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from contactnet.case import load_case, parse_case
from contactnet.cli import main as cli_main
from contactnet.study.collision import measure_collision
from contactnet.study.grid import apply_point

SMOKE = Path(__file__).resolve().parents[1] / "cases" / "smoke" / "cuboid_in_volume.toml"


def _minidem_available() -> bool:
    try:
        from contactnet.engines import minidem
        return hasattr(minidem, "run")
    except ImportError:
        return False


ENGINES = [pytest.param("liggghts", marks=pytest.mark.liggghts),
           pytest.param("minidem", marks=pytest.mark.skipif(not _minidem_available(), reason="no mini DEM"))]


@pytest.mark.parametrize("engine", ENGINES)
def test_collision_probe_converges_at_first_order(engine, tmp_path):
    case = load_case(SMOKE)
    fine = measure_collision(apply_point(case, {"timestep": 0.02}).case, tmp_path / "fine", engine)
    coarse = measure_collision(apply_point(case, {"timestep": 0.1}).case, tmp_path / "coarse", engine)
    # LIGGGHTS measured 0.73 % at 0.02 t_R (0.37 x dt/t_R): 2 % bounds it for either engine
    assert fine.restitution_error < 0.02
    assert fine.peak_overlap_error < 0.02
    # first order in dt: five times the step gives about five times the error (3..8 allows for
    # the phase of the last step at separation)
    assert 3.0 < coarse.restitution_error / fine.restitution_error < 8.0
    # the undamped collision keeps its energy: Verlet's error at 0.02 t_R measured 3e-7
    assert fine.energy_error < 1e-4
    assert fine.impact_speed == pytest.approx(0.6717588853, rel=1e-9)   # free fall from 11.5 d


SMALL_CASE = SMOKE.read_text().replace("count = 300", "count = 60").replace(
    "side_in_diameters = 8.5", "side_in_diameters = 5").replace("height_in_diameters = 12", "height_in_diameters = 10") \
    .replace("fill_height_in_diameters = 11.5", "fill_height_in_diameters = 9.5")


@pytest.mark.liggghts
def test_small_study_end_to_end_and_resumed(tmp_path, capsys):
    path = tmp_path / "small.toml"
    path.write_text(SMALL_CASE)
    parse_case(SMALL_CASE, path)    # a valid case
    out = tmp_path / "study"
    args = ["study", str(path), "--vary", "timestep=0.1,0.3", "--vary", "seed=15485863,32452843",
            "-o", str(out), "--jobs", "2"]
    assert cli_main(args) == 0
    points = pd.read_csv(out / "study.csv")
    assert len(points) == 4 and (points["status"] == "settled").all()
    # cost: steps scale as 1/dt, so the 0.3 t_R points take fewer steps than the 0.1 ones
    steps = points.groupby("timestep")["steps"].mean()
    assert steps[0.3] < steps[0.1]
    assert (points["atom_steps_per_s"] > 0).all()
    # accuracy: the coarse step's collision is further from the exact one
    err = points.groupby("timestep")["restitution_error"].mean()
    assert err[0.3] > err[0.1]
    assert (out / "pareto.png").stat().st_size < 300_000
    md = (out / "study.md").read_text()
    assert "reference" in md and "dt=0.3 tR" in md
    capsys.readouterr()
    # rerun: every task (4 packing points, 2 collision probes) is reused, none recomputed
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/*/result.json")}
    assert cli_main(args) == 0
    assert "6 tasks, 6 reused, 0 to run" in capsys.readouterr().err
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/*/result.json")} == before
    # a point made by another LIGGGHTS (its run.json says so) and a collision probe made by
    # another contactnet are run again, and the study says why; the others are still reused
    packing = next(out.glob("points/*/run/run.json"))
    record = json.loads(packing.read_text())
    record["fingerprint"]["engine_version"] = "LIGGGHTS-PUBLIC 3.7.0"
    packing.write_text(json.dumps(record))
    damped = next(out.glob("collisions/*/damped/run.json"))
    record = json.loads(damped.read_text())
    record["fingerprint"]["contactnet_version"] = "0.0.1"
    damped.write_text(json.dumps(record))
    assert cli_main(args) == 0
    err = capsys.readouterr().err
    assert "6 tasks, 4 reused, 2 to run" in err and "2 finished task(s) are run again" in err, err
    assert "liggghts version LIGGGHTS-PUBLIC 3.7.0 → LIGGGHTS-PUBLIC 3.8" in err
    assert "damped run: contactnet version 0.0.1 → " in err
    # and the two it ran again now carry this code's fingerprints: a third run reuses all six
    assert cli_main(args) == 0
    assert "6 tasks, 6 reused, 0 to run" in capsys.readouterr().err
