"""Case files: every bad input is refused with a message naming file, key, line, value and what
is allowed; the shipped cases load and derive."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from contactnet.case import load_case
from contactnet.engines import prepare_run_dir, run_case
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
# the paper and smoke sets (cases/examples holds the annotated example: tests/test_first_hour_cli.py)
SHIPPED = sorted((ROOT / "cases").glob("*/*.toml"))
BASE = (ROOT / "cases/smoke/cylinder_in_volume.toml").read_text()


def _write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _replace(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def _error(tmp_path: Path, text: str) -> ContactnetError:
    path = _write(tmp_path, text)
    with pytest.raises(ContactnetError) as info:
        load_case(path)
    msg = info.value.message
    assert "bad.toml" in msg            # every message names the file
    return info.value


def _line_of(text: str, needle: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), start=1) if needle in line)


def test_all_shipped_cases_load_and_derive():
    # the paper's six and their smoke versions, plus cases/examples/ (mixtures, meshes: each loads here too)
    assert len([p for p in SHIPPED if p.parent.name != "examples"]) == 12
    assert len([p for p in SHIPPED if p.parent.name == "examples"]) >= 2
    for path in SHIPPED:
        case = load_case(path)
        params = derive(case)
        assert params.timestep <= params.timestep_limit.limit
        # smoke (300) or paper-sized (3000); the tall silo needs 800 for a bed several Janssen
        # decay lengths deep in a 6 d shaft
        assert case.particles.count in ((300, 3000, 800) if path.stem == "tall_silo_smoke" else (300, 3000))


def test_unknown_top_level_key(tmp_path):
    text = "colour = 'red'\n" + BASE
    err = _error(tmp_path, text)
    assert "unknown top-level key 'colour'" in err.what
    assert "line 1" in err.where and "colour" in err.where
    assert "allowed top-level keys: name, description, seed" in err.fix


def test_unknown_section_key(tmp_path):
    text = _replace("count = 300", "count = 300\nshape_factor = 2")
    err = _error(tmp_path, text)
    assert "unknown key 'shape_factor' in [particles]" in err.what
    assert f"line {_line_of(text, 'shape_factor')}" in err.where
    assert "particles.shape_factor" in err.where
    assert "count, diameter, material" in err.fix


def test_unknown_material_property(tmp_path):
    text = BASE.replace('material = "rapeseed"', 'material = { youngs_modulus = 8.7e6, poisson_ratio = 0.17, '
                        'bulk_viscosity = 708.2, viscous_poisson = 0.15, density = 1050, hardness = 3 }', 1)
    err = _error(tmp_path, text)
    assert "unknown material property 'hardness'" in err.what
    assert "particles.material" in err.where and f"line {_line_of(text, 'hardness')}" in err.where
    assert "youngs_modulus" in err.fix


def test_wrong_type(tmp_path):
    text = _replace("count = 300", 'count = "300"')
    err = _error(tmp_path, text)
    assert "'count' must be int, got '300' (str)" in err.what
    assert "particles.count" in err.where and f"line {_line_of(text, 'count =')}" in err.where


def test_bool_for_number(tmp_path):
    text = _replace("diameter = 0.002", "diameter = true")
    err = _error(tmp_path, text)
    assert "'diameter' must be int or float, got True (bool)" in err.what
    assert "particles.diameter" in err.where


@pytest.mark.parametrize("value", ["0", "-0.002"])
def test_diameter_not_positive(tmp_path, value):
    text = _replace("diameter = 0.002", f"diameter = {value}")
    err = _error(tmp_path, text)
    assert f"'diameter' = {float(value) if '.' in value else int(value)!r} is not physical: it must be > 0" in err.what
    assert "particles.diameter" in err.where and f"line {_line_of(text, 'diameter =')}" in err.where


@pytest.mark.parametrize("nu", [0.5, 0.6, -0.1])
def test_poisson_ratio_outside_range(tmp_path, nu):
    text = BASE.replace('material = "rapeseed"', 'material = { youngs_modulus = 8.7e6, poisson_ratio = '
                        f'{nu}, bulk_viscosity = 708.2, viscous_poisson = 0.15, density = 1050 }}', 1)
    err = _error(tmp_path, text)
    assert f"poisson_ratio = {nu} is outside [0, 0.5)" in err.what
    assert "particles.material" in err.where and "0 <= poisson_ratio < 0.5" in err.fix


def test_negative_friction(tmp_path):
    text = _replace("friction = 0.3", "friction = -0.1")
    err = _error(tmp_path, text)
    assert "'friction' = -0.1 is not physical: it must be >= 0" in err.what
    assert "particles.friction" in err.where


def test_count_below_one(tmp_path):
    err = _error(tmp_path, _replace("count = 300", "count = 0"))
    assert "'count' = 0 must be at least 1" in err.what and "particles.count" in err.where


def test_container_too_small_states_largest_count(tmp_path):
    text = _replace("height_in_diameters = 12", "height_in_diameters = 3").replace(
        "fill_height_in_diameters = 11.5", "fill_height_in_diameters = 2.5")
    err = _error(tmp_path, text)
    # volume of a 9.6 d x 3 d cylinder at 0.64 in spheres of volume pi d^3 / 6
    most = int(3.141592653589793 * 9.6 ** 2 / 4 * 3 * 0.64 / (3.141592653589793 / 6))
    assert f"the largest count that fits is {most}" in err.what and "0.64" in err.what
    assert "particles.count" in err.where


def test_invalid_toml(tmp_path):
    text = _replace("count = 300", "count = = 300")
    err = _error(tmp_path, text)
    assert "not valid TOML" in err.what
    assert f"line {_line_of(text, 'count = =')}" in err.where


def test_timestep_above_stability_limit(tmp_path):
    text = _replace("timestep_rayleigh_fraction = 0.15", "timestep_rayleigh_fraction = 0.9")
    case = load_case(_write(tmp_path, text))
    with pytest.raises(ContactnetError) as info:
        derive(case)
    err = info.value
    assert "above the stability limit" in err.what and "0.900 t_R" in err.what
    assert "bad.toml" in err.where and "numerics.timestep_rayleigh_fraction" in err.where
    limit = float(re.search(r"timestep_rayleigh_fraction <= ([0-9.]+)", err.fix).group(1))
    assert 0.15 < limit < 0.9
    # allowed explicitly: no error, the same step
    allowed = load_case(_write(tmp_path, text.replace("[numerics]", "[numerics]\nallow_unstable_timestep = true"),
                               "allowed.toml"))
    assert derive(allowed).timestep_rayleigh_fraction == pytest.approx(0.9)


def test_missing_liggghts_binary(tmp_path, monkeypatch):
    case = load_case(ROOT / "cases/smoke/cylinder_in_volume.toml")
    monkeypatch.delenv("CONTACTNET_LIGGGHTS", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))          # an empty folder: no liggghts on PATH
    with pytest.raises(ContactnetError) as info:
        run_case(case, tmp_path / "run", engine="liggghts")
    assert "LIGGGHTS binary was not found" in info.value.what
    assert "apt-get install -y liggghts" in info.value.fix
    assert not (tmp_path / "run").exists()             # nothing was created
    monkeypatch.setenv("CONTACTNET_LIGGGHTS", str(tmp_path / "no-such-liggghts"))
    with pytest.raises(ContactnetError) as info:
        run_case(case, tmp_path / "run", engine="liggghts")
    assert "CONTACTNET_LIGGGHTS=" in info.value.where


def test_existing_output_folder_needs_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "run.json").write_text("{}")
    with pytest.raises(ContactnetError) as info:
        prepare_run_dir(out, force=False)
    assert "not empty" in info.value.what and "--force" in info.value.fix and str(out) in info.value.where
    prepare_run_dir(out, force=True)
    # --force replaces the previous run's outputs and deletes nothing else
    assert (out / "notes.txt").read_text() == "mine" and not (out / "run.json").exists()


@pytest.mark.parametrize("seed", [0, 2_147_483_647])
def test_seed_outside_liggghts_range(tmp_path, seed):
    # LIGGGHTS refuses seeds above INT_MAX; the case reader must say so before a run starts.
    err = _error(tmp_path, _replace("seed = 15485863", f"seed = {seed}"))
    assert f"'seed' = {seed} must be an integer from 1 to" in err.what and "seed" in err.where


@pytest.mark.parametrize("old, new, key, what", [
    ("fill_height_in_diameters = 11.5", "fill_height_in_diameters = 0.99", "filling.fill_height_in_diameters",
     "'fill_height_in_diameters' = 0.99 is below one particle diameter"),
    ('dumps = ["atoms", "pairs"]', "dumps = []", "output.dumps", "'dumps' = [] asks for no dump"),
    ('dumps = ["atoms", "pairs"]', 'dumps = ["pairs", "pairs"]', "output.dumps", "names 'pairs' twice"),
    ('material = "rapeseed"', 'material = "rigid"', "particles.material", "particles cannot be of material 'rigid'"),
    ("count = 300", "count = 10000001", "particles.count", "'count' = 10000001 is above the 10,000,000"),
    ("diameter = 0.002", "diameter = 1e-31", "particles.diameter", "'diameter' = 1e-31 is outside the magnitudes"),
    ("diameter = 0.002", "diameter = -inf", "particles.diameter", "'diameter' = -inf is not a finite number"),
    ("friction = 0.3", "friction = 1e31", "particles.friction", "'friction' = 1e+31 is outside the magnitudes"),
    ("max_time = 3", "max_time = nan", "numerics.max_time", "'max_time' = nan is not a finite number"),
    ('name = "cylinder_in_volume"', 'name = "a/b"', "name", "'name' = 'a/b' cannot be used"),
    ('300 spheres"', '300 spheres &"', "description", "ends with '&'"),
])
def test_new_refusals_name_value_line_and_key(tmp_path, old, new, key, what):
    text = _replace(old, new)
    err = _error(tmp_path, text)
    assert what in err.what
    assert f"line {_line_of(text, key.split('.')[-1] + ' =')}" in err.where and f"key '{key}'" in err.where
    assert err.fix


def test_magnitude_bounds_are_inclusive(tmp_path):
    # 1e-30 and 1e30 themselves are allowed (MAGNITUDE_RANGE is closed); the case fails later or not at all
    for value in ("1e-30", "1e30"):
        text = _replace("friction = 0.3", f"friction = {value}")
        load_case(_write(tmp_path, text, f"f{value}.toml"))
