"""engines.limits: the step budget, the dump size estimate and the insertion region, at their bounds."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from contactnet.case import load_case
from contactnet.engines.limits import (BYTES_PER_VALUE, MAX_OUTPUT_BYTES, MAX_STEPS, check_insertion_region,
                                       check_output_size, check_step_budget, estimated_frames, frame_bytes)
from contactnet.engines.liggghts.deck import _atom_format, _pair_dump_layout
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
R = dataclasses.replace


def _case(name="cylinder_in_volume"):
    return load_case(ROOT / f"cases/smoke/{name}.toml")


def _with_timestep(case, dt):
    return R(case, numerics=R(case.numerics, timestep=dt, timestep_rayleigh_fraction=None))


def test_step_budget_holds_at_its_bound_and_refuses_one_more():
    case = _case()
    t = case.numerics.max_time
    at_bound = _with_timestep(case, t / MAX_STEPS * (1 + 1e-12))     # ceil() must not round up
    params = derive(at_bound)
    assert params.max_steps <= MAX_STEPS
    check_step_budget(at_bound, params)
    over = _with_timestep(case, t / (MAX_STEPS + 1000))
    params = derive(over)
    assert params.max_steps > MAX_STEPS
    with pytest.raises(ContactnetError) as info:
        check_step_budget(over, params)
    assert f"{params.max_steps:,} steps" in info.value.what and "numerics.timestep" in info.value.where
    assert "stability limit" in info.value.fix


def test_a_frame_of_liggghts_format_fits_the_estimate():
    # the widest value %.16g prints (negative, 16 digits, exponent) in every column: the estimate
    # must not fall below a real frame of the deck's formats
    case = _case()
    widest = "%.16g" % -1.234567890123456e-100
    atom_row = " ".join(widest if f == "%.16g" else "2147483647" for f in _atom_format().split()) + " \n"
    _, pair_format = _pair_dump_layout()
    pair_row = " ".join(widest if f == "%.16g" else "2147483647" for f in pair_format.split()) + " \n"
    per_particle = len(atom_row) + 3 * len(pair_row)      # at most 3 pair rows a particle (Z <= 6)
    assert frame_bytes(case) >= case.particles.count * per_particle
    assert len(widest) + 1 <= BYTES_PER_VALUE


def test_output_size_is_refused_just_above_the_limit_only():
    case = _case()
    params = derive(case)
    per_frame = frame_bytes(case)
    # the number of frames that fits, and one more
    fits = MAX_OUTPUT_BYTES // per_frame

    def with_frames(frames):
        every_steps = math.ceil(params.max_steps / (frames - 1))
        c = R(case, output=R(case.output, every=every_steps * params.timestep))
        return c, estimated_frames(c, params)

    ok, n_ok = with_frames(fits)
    assert n_ok * per_frame <= MAX_OUTPUT_BYTES
    check_output_size(ok, params)
    big, n_big = with_frames(fits * 2)
    assert n_big * per_frame > MAX_OUTPUT_BYTES
    with pytest.raises(ContactnetError) as info:
        check_output_size(big, params)
    assert f"{n_big:,} frames" in info.value.what and "output.every" in info.value.where


def test_insertion_region_must_stay_above_the_floor():
    case = _case("cuboid_dispersed")
    params = derive(case)
    check_insertion_region(case, params)
    low = R(case, filling=R(case.filling, drop_height_in_diameters=1.5))
    params = derive(low)
    assert params.geometry.insertion_z[0] < 0
    with pytest.raises(ContactnetError) as info:
        check_insertion_region(low, params)
    need = 1.5 - params.geometry.insertion_z[0] / case.particles.diameter
    assert f"at least {need:.3g}" in info.value.fix and math.isclose(need, 2.0)


def test_run_case_refuses_before_the_folder_is_touched(tmp_path):
    from contactnet.engines import run_case
    case = _with_timestep(_case(), 1e-9)      # 3 s / 1e-9 s = 3e9 steps
    with pytest.raises(ContactnetError, match="steps, more than"):
        run_case(case, tmp_path / "run", engine="minidem", progress=False)
    assert not (tmp_path / "run").exists()


def test_check_says_the_limits_hold(capsys):
    from contactnet.cli import main
    assert main(["check", str(ROOT / "cases/smoke/cuboid_centric.toml")]) == 0
    assert "ok: within the step budget and the output size limit" in capsys.readouterr().out
