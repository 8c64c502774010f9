"""Limits past which no engine can run a case, checked from the derived parameters before
anything is written: the number of steps, the size of the dumps, and an insertion region that
must lie above the floor.

The case reader refuses what the file alone shows; these need the time step (which may be a
fraction of the Rayleigh time) and the dump layout, so they live here, beside the run folder
that fixes that layout. Errors name the file, line and key through `case.key_location`.
"""

from __future__ import annotations

from contactnet.case import Case, key_location
from contactnet.engines.run_folder import ATOM_COLUMNS, PAIR_KEYWORDS
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import CaseParameters, output_every_steps

# At the measured ~6e3 steps per second of a 3000-sphere run on one core (LIGGGHTS.md: 35 s for
# a settling run of ~2e5 steps) 1e8 steps are about 5 hours of the smallest useful bed; a case
# that needs more is a time step or max_time typo, not a plan. It also keeps every `run N`,
# `thermo N` and `dump N` of a deck below LIGGGHTS's int limit (2^31 - 1).
MAX_STEPS = 100_000_000
# The dumps of a run are read back whole by the analysis; beyond 5 GB they fill a laptop's disk
# and take longer to read than to write. State the estimate so the user can see the arithmetic.
MAX_OUTPUT_BYTES = 5_000_000_000
# A value printed with %.16g takes at most 23 characters ("-1.234567890123456e-05") plus a space.
BYTES_PER_VALUE = 24
# Pair rows per particle in a frame: half the coordination number, which stays below 6 in
# random packings of spheres (PHYSICS.md: 4.5-5.5 for frictional pours).
PAIRS_PER_PARTICLE = 3.0


def _timestep_key(case: Case) -> str:
    return "numerics.timestep" if case.numerics.timestep is not None else "numerics.timestep_rayleigh_fraction"


def check_step_budget(case: Case, params: CaseParameters) -> None:
    """Refuse a case whose max_time needs more than MAX_STEPS steps, or whose check interval does."""
    dt_key, dt = _timestep_key(case), params.timestep
    fix = (f"raise the time step ({dt_key}; the stability limit is {params.timestep_limit.limit:.4g} s)")
    if params.max_steps > MAX_STEPS:
        raise ContactnetError(
            f"numerics.max_time = {case.numerics.max_time:g} s at a time step of {dt:.4g} s is "
            f"{params.max_steps:,} steps, more than the {MAX_STEPS:,} any run can take",
            key_location(case, dt_key), f"{fix} or lower numerics.max_time")
    if params.check_every_steps > MAX_STEPS:
        raise ContactnetError(
            f"numerics.check_interval = {case.numerics.check_interval:g} s at a time step of {dt:.4g} s is "
            f"{params.check_every_steps:,} steps, more than the {MAX_STEPS:,} any run can take",
            key_location(case, "numerics.check_interval"), f"lower numerics.check_interval or {fix}")


def frame_bytes(case: Case) -> int:
    """Estimated bytes of one frame of the case's dumps (atoms, pairs, VTK) at BYTES_PER_VALUE."""
    n = case.particles.count
    atom_row = len(ATOM_COLUMNS) * BYTES_PER_VALUE
    from contactnet.io.pair_keywords import PAIR_KEYWORD_COLUMNS  # here: the io package is not light

    pair_row = sum(len(PAIR_KEYWORD_COLUMNS[k]) for k in PAIR_KEYWORDS) * BYTES_PER_VALUE
    total = 0.0
    if "atoms" in case.output.dumps:
        total += n * atom_row
    if "pairs" in case.output.dumps:
        total += n * PAIRS_PER_PARTICLE * pair_row
    if case.output.vtk:
        total += n * atom_row
    return int(total)


def estimated_frames(case: Case, params: CaseParameters) -> int:
    """Frames a run may write at most: one every output.every up to max_time, plus the final one."""
    every = output_every_steps(case, params)
    return 1 + (params.max_steps // every if every else 0)


def check_output_size(case: Case, params: CaseParameters) -> None:
    """Refuse a case whose dumps may grow beyond MAX_OUTPUT_BYTES (frames x frame size)."""
    frames, per_frame = estimated_frames(case, params), frame_bytes(case)
    size = frames * per_frame
    if size <= MAX_OUTPUT_BYTES:
        return
    key = "output.every" if case.output.every else "particles.count"
    every = f"output.every = {case.output.every:g} s" if case.output.every else "the final frame only"
    raise ContactnetError(
        f"the dumps may reach {size / 1e9:.3g} GB ({frames:,} frames of ~{per_frame / 1e6:.3g} MB: "
        f"{case.particles.count} particles, {every}, up to numerics.max_time = {case.numerics.max_time:g} s), "
        f"above the {MAX_OUTPUT_BYTES / 1e9:g} GB limit",
        key_location(case, key),
        "raise output.every (or leave it out for the final frame only), list fewer output.dumps, "
        "or lower numerics.max_time" if case.output.every else "lower particles.count or list fewer output.dumps")


def check_insertion_region(case: Case, params: CaseParameters) -> None:
    """Refuse a filling whose insertion region reaches below the floor (spheres created there are lost)."""
    z_lo = params.geometry.insertion_z[0]
    if case.filling.method == "in_volume" or z_lo >= 0.0:
        return
    d = case.particles.diameter
    need = case.filling.drop_height_in_diameters - z_lo / d
    raise ContactnetError(
        f"filling.drop_height_in_diameters = {case.filling.drop_height_in_diameters:g} puts the {case.filling.method} "
        f"insertion region {-z_lo / d:.3g} d below the floor", key_location(case, "filling.drop_height_in_diameters"),
        f"raise filling.drop_height_in_diameters to at least {need:.3g} (and container.height_in_diameters if needed)")


def check_run_limits(case: Case, params: CaseParameters) -> None:
    """Every limit of this module; called before a deck or a scene is written, and by `check`."""
    check_step_budget(case, params)
    check_output_size(case, params)
    check_insertion_region(case, params)
