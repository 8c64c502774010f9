"""Engine selection: 'auto' falls back to the mini DEM and says so; refusals touch nothing."""

from __future__ import annotations

import dataclasses

import pytest

import contactnet.engines as engines
from contactnet.case import load_case
from contactnet.errors import ContactnetError


def test_auto_without_liggghts_takes_the_mini_dem_and_says_so(monkeypatch, capsys):
    monkeypatch.setattr(engines, "find_liggghts", lambda: None)
    assert engines.select_engine("auto") == "minidem"
    err = capsys.readouterr().err
    assert "LIGGGHTS is not installed" in err and "mini DEM" in err and "apt-get install" in err


def test_a_case_the_mini_dem_cannot_run_is_refused_before_the_folder_exists(tmp_path):
    case = load_case("cases/smoke/cuboid_in_volume.toml")
    case = dataclasses.replace(case, particles=dataclasses.replace(case.particles, rolling_friction=0.05),
                               effects=case.effects | {"rolling_resistance"})
    out = tmp_path / "run"
    with pytest.raises(ContactnetError) as info:
        engines.run_case(case, out, engine="minidem", progress=False)
    assert "rolling_resistance" in info.value.message
    assert not out.exists()


def test_unknown_engine_is_refused():
    with pytest.raises(ContactnetError, match="unknown engine"):
        engines.select_engine("lammps")
