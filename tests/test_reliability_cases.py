"""Reliability suite, case files: each class is a distinct way a user can get a case wrong.

Every class goes through the real command line (`python -m contactnet.cli check|generate CASE`)
and must give exit status 2, one error message that says what went wrong, where (the file and,
for a key, its line and name) and how to fix it, no traceback, no deck, and never a shell command
run through LIGGGHTS (the injection classes name a marker file that must not appear).

An interpreter start costs ~1 s here (most of it scipy), so every class runs through the CLI's
entry point `contactnet.cli.main` (what `python -m contactnet.cli` calls) inside one fresh
interpreter, with its stdout and stderr captured and any escaping exception printed as Python
would print it; a sample of END_TO_END classes also runs as its own `python -m contactnet.cli`
process. That keeps the suite within its 40 s budget on a loaded 2-core machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "cases/smoke/cylinder_in_volume.toml").read_text()
DISPERSED = (ROOT / "cases/smoke/cuboid_dispersed.toml").read_text()
INLINE = ('material = { youngs_modulus = 8.7e6, poisson_ratio = 0.17, bulk_viscosity = 708.2, '
          'viscous_poisson = 0.15, density = 1050.0%s }')

pytestmark = pytest.mark.reliability


def _replace(old: str, new: str, base: str = BASE) -> str:
    assert old in base, old
    return base.replace(old, new, 1)


@dataclass(frozen=True)
class CaseClass:
    """One way to get a case wrong: the file's text (or bytes), the command that must refuse it,
    the key the message must name (None when no key applies) and words its `what` must contain."""

    name: str
    text: str | bytes | None           # None: the file does not exist
    what: str
    key: str | None
    command: str = "check"
    file_name: str = "bad.toml"
    marker: bool = False               # the text names MARKER, which must never be created


MARKER = "{marker}"
INJECT = f"x\\nshell touch {MARKER}\\n#"

CLASSES = [
    # --- security: control characters in every string field of the schema
    CaseClass("newline_in_name", _replace('name = "cylinder_in_volume"', f'name = "{INJECT}"'),
              "control character", "name", "generate", marker=True),
    CaseClass("newline_in_description", _replace('description = "Smoke', f'description = "{INJECT} Smoke'),
              "control character", "description", "generate", marker=True),
    CaseClass("newline_in_particle_material_name", _replace('material = "rapeseed"', f'material = "{INJECT}"'),
              "control character", "particles.material", "generate", marker=True),
    CaseClass("newline_in_inline_material_name",
              _replace('material = "rapeseed"', INLINE % f', name = "{INJECT}"'),
              "control character", "particles.material", "generate", marker=True),
    CaseClass("newline_in_wall_material", BASE.replace('material = "rapeseed"', f'material = "{INJECT}"').replace(
        f'material = "{INJECT}"', 'material = "rapeseed"', 1), "control character", "walls.material", "generate",
        marker=True),
    CaseClass("newline_in_shape", _replace('shape = "cylinder"', f'shape = "cylinder{INJECT}"'),
              "control character", "container.shape", "generate", marker=True),
    CaseClass("newline_in_method", _replace('method = "in_volume"', f'method = "in_volume{INJECT}"'),
              "control character", "filling.method", "generate", marker=True),
    CaseClass("newline_in_contact_model", _replace('model = "kuwabara_kono"', f'model = "{INJECT}"'),
              "control character", "contact.model", "generate", marker=True),
    CaseClass("newline_in_effective_modulus", _replace('effective_modulus = "paper"',
                                                       f'effective_modulus = "{INJECT}"'),
              "control character", "contact.effective_modulus", "generate", marker=True),
    CaseClass("newline_in_effects_entry", _replace('enabled = ["gravity", "walls", "friction"]',
                                                   f'enabled = ["gravity", "{INJECT}"]'),
              "control character", "effects.enabled", "generate", marker=True),
    CaseClass("newline_in_dumps_entry", _replace('dumps = ["atoms", "pairs"]', f'dumps = ["atoms", "{INJECT}"]'),
              "control character", "output.dumps", "generate", marker=True),
    CaseClass("newline_in_key_name", _replace("count = 300", '"a\\nb" = 1\ncount = 300'),
              "control character", "particles.a\\nb"),
    CaseClass("carriage_return_in_name", _replace('name = "cylinder_in_volume"', 'name = "a\\rb"'),
              "control character", "name"),
    CaseClass("line_separator_in_description", _replace('description = "Smoke', 'description = "a\\u2028b'),
              "control character", "description"),
    CaseClass("description_ends_in_line_continuation", _replace('300 spheres"', '300 spheres &"'),
              "line continuation", "description", "generate"),
    CaseClass("name_is_a_path", _replace('name = "cylinder_in_volume"', 'name = "../../elsewhere"'),
              "folder", "name"),
    CaseClass("newline_in_case_file_name", BASE, "control character", None, "generate",
              file_name="a\nshell touch marker\n#.toml", marker=True),
    # --- the validator: cases no engine can run
    CaseClass("fill_height_below_one_diameter", _replace("fill_height_in_diameters = 11.5",
                                                         "fill_height_in_diameters = 0.5"),
              "below one particle diameter", "filling.fill_height_in_diameters"),
    CaseClass("drop_height_below_one_diameter", _replace("drop_height_in_diameters = 11",
                                                         "drop_height_in_diameters = 0.5", DISPERSED),
              "below one particle diameter", "filling.drop_height_in_diameters"),
    CaseClass("container_lower_than_one_diameter", _replace("height_in_diameters = 12", "height_in_diameters = 0.5"),
              "lower than one particle", "container.height_in_diameters"),
    # no drop height given: its default (container height - 1 d) is what is too low, so the
    # message names the container height the user wrote, not a key the file does not hold
    CaseClass("default_drop_height_below_one_diameter",
              _replace("drop_height_in_diameters = 11\n", "",
                       _replace("height_in_diameters = 12", "height_in_diameters = 1.5", DISPERSED)),
              "default filling.drop_height_in_diameters", "container.height_in_diameters"),
    CaseClass("insertion_region_below_the_floor", _replace("drop_height_in_diameters = 11",
                                                           "drop_height_in_diameters = 1.5", DISPERSED),
              "below the floor", "filling.drop_height_in_diameters"),
    CaseClass("output_every_writes_gigabytes", _replace('dumps = ["atoms", "pairs"]',
                                                        'dumps = ["atoms", "pairs"]\nevery = 1e-6'),
              "GB limit", "output.every"),
    CaseClass("timestep_1e-300", _replace("timestep_rayleigh_fraction = 0.15", "timestep = 1e-300"),
              "outside the magnitudes", "numerics.timestep"),
    CaseClass("timestep_needs_too_many_steps", _replace("timestep_rayleigh_fraction = 0.15", "timestep = 1e-9"),
              "steps, more than", "numerics.timestep"),
    CaseClass("rayleigh_fraction_needs_too_many_steps",
              _replace("timestep_rayleigh_fraction = 0.15", "timestep_rayleigh_fraction = 1e-6"),
              "steps, more than", "numerics.timestep_rayleigh_fraction"),
    CaseClass("check_interval_too_long", _replace("max_time = 3", "max_time = 3\ncheck_interval = 1e6"),
              "steps, more than", "numerics.check_interval"),
    CaseClass("count_1e9_float", _replace("count = 300", "count = 1e9"), "must be int", "particles.count"),
    CaseClass("count_above_any_run", _replace("count = 300", "count = 1000000000"),
              "particles contactnet can run", "particles.count"),
    CaseClass("count_above_capacity", _replace("count = 300", "count = 30000"),
              "cannot hold", "particles.count"),
    CaseClass("dumps_empty", _replace('dumps = ["atoms", "pairs"]', "dumps = []"), "no dump", "output.dumps"),
    CaseClass("dumps_repeated", _replace('dumps = ["atoms", "pairs"]', 'dumps = ["atoms", "atoms"]'),
              "twice", "output.dumps"),
    CaseClass("rigid_particles", _replace('material = "rapeseed"', 'material = "rigid"'),
              "walls only", "particles.material"),
    CaseClass("infinite_diameter", _replace("diameter = 0.002", "diameter = inf"),
              "not a finite number", "particles.diameter"),
    CaseClass("nan_friction", _replace("friction = 0.3", "friction = nan"), "not a finite number",
              "particles.friction"),
    CaseClass("youngs_modulus_1e300", _replace('material = "rapeseed"', INLINE.replace("8.7e6", "1e300") % ""),
              "outside the magnitudes", "particles.material"),
    CaseClass("diameter_1e-300", _replace("diameter = 0.002", "diameter = 1e-300"),
              "outside the magnitudes", "particles.diameter"),
    CaseClass("gravity_1e300", _replace('enabled = ["gravity", "walls", "friction"]',
                                        'enabled = ["gravity", "walls", "friction"]\ngravity = 1e300'),
              "outside the magnitudes", "effects.gravity"),
    # --- what the reader refused before (kept in the suite so that it stays so)
    CaseClass("unknown_key", _replace("count = 300", "count = 300\ncolour = 2"), "unknown key", "particles.colour"),
    CaseClass("unknown_section", BASE + "\n[colours]\nred = 1\n", "unknown section", "colours"),
    CaseClass("wrong_type", _replace("diameter = 0.002", 'diameter = "2 mm"'), "must be int or float",
              "particles.diameter"),
    CaseClass("invalid_toml", _replace("count = 300", "count = = 300"), "not valid TOML", None),
    CaseClass("missing_section", BASE.replace("[filling]", "[fillings]"), "unknown section", "fillings"),
    CaseClass("container_narrower_than_a_particle", _replace("diameter_in_diameters = 9.6",
                                                             "diameter_in_diameters = 0.5"),
              "narrower than one particle", "container.diameter_in_diameters"),
    CaseClass("seed_above_int_max", _replace("seed = 15485863", "seed = 3000000000"), "must be an integer from 1",
              "seed"),
    CaseClass("timestep_above_stability_limit", _replace("timestep_rayleigh_fraction = 0.15",
                                                         "timestep_rayleigh_fraction = 0.9"),
              "above the stability limit", "numerics.timestep_rayleigh_fraction"),
    CaseClass("case_file_missing", None, "case file not found", None),
    CaseClass("case_file_not_utf8", b"name = \"\xff\xfe\"\n", "cannot read case file", None),
]


def _command(case_class: CaseClass, tmp: Path) -> tuple[Path, list[str]]:
    folder = tmp / case_class.name
    folder.mkdir()
    path = folder / case_class.file_name
    text = case_class.text
    if isinstance(text, str):
        path.write_text(text.replace(MARKER, str(folder / "marker")), encoding="utf-8")
    elif isinstance(text, bytes):
        path.write_bytes(text)
    args = [sys.executable, "-m", "contactnet.cli", case_class.command, str(path)]
    if case_class.command == "generate":
        args += ["-o", str(folder / "run")]
    return path, args


# one class per family: injection through a field and through the file name, a validator limit,
# a magnitude, a type, invalid TOML, a missing file
END_TO_END = ("newline_in_name", "newline_in_case_file_name", "output_every_writes_gigabytes",
              "timestep_1e-300", "count_1e9_float", "invalid_toml", "case_file_missing", "rigid_particles")

# Runs each argv through contactnet.cli.main as `python -m contactnet.cli` would: exit status from
# its return value or SystemExit (argparse), an escaping exception printed as a traceback.
_DRIVER = """
import contextlib, io, json, os, sys, traceback
from contactnet import cli
results = {}
for name, argv, cwd in json.load(sys.stdin):
    os.chdir(cwd)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = cli.main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            traceback.print_exc()
            code = 1
    results[name] = [code, out.getvalue(), err.getvalue()]
json.dump(results, sys.stdout)
"""


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    """Every class through the CLI: name -> (case path, CompletedProcess-like result)."""
    tmp = tmp_path_factory.mktemp("cases")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    commands = {c.name: _command(c, tmp) for c in CLASSES}
    batch = [(name, args[3:], str(path.parent)) for name, (path, args) in commands.items()]
    done = subprocess.run([sys.executable, "-c", _DRIVER], input=json.dumps(batch), capture_output=True,
                          text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    results = {name: (commands[name][0], subprocess.CompletedProcess(commands[name][1], *values))
               for name, values in json.loads(done.stdout).items()}

    def run(name):
        path, args = commands[name]
        return name, (path, subprocess.run(args, capture_output=True, text=True, env=env, timeout=120,
                                           cwd=path.parent))

    with ThreadPoolExecutor(4) as pool:
        end_to_end = dict(pool.map(run, END_TO_END))
    return results, end_to_end


def test_the_suite_covers_at_least_25_classes():
    assert len({c.name for c in CLASSES}) == len(CLASSES) >= 25


@pytest.mark.parametrize("case_class", CLASSES, ids=lambda c: c.name)
def test_case_class_is_refused_clearly(case_class, outcomes):
    path, done = outcomes[0][case_class.name]
    _assert_refused_clearly(case_class, path, done)


@pytest.mark.parametrize("name", END_TO_END)
def test_case_class_is_refused_by_its_own_process(name, outcomes):
    path, done = outcomes[1][name]
    _assert_refused_clearly(next(c for c in CLASSES if c.name == name), path, done)


def _assert_refused_clearly(case_class: CaseClass, path: Path, done: subprocess.CompletedProcess) -> None:
    err = done.stderr
    assert done.returncode == 2, (done.returncode, done.stdout, err)
    assert "Traceback" not in err
    # one message: the CLI's prefix once, then what / where / fix
    assert err.count(f"contactnet {case_class.command}: error:") == 1, err
    assert case_class.what in err, err
    where = next(line for line in err.splitlines() if line.startswith("  where: "))
    assert "  fix:   " in err
    if case_class.text is None or isinstance(case_class.text, bytes) or case_class.key is None:
        assert path.name.splitlines()[0] in err
    else:
        assert path.name in where and f"key '{case_class.key}'" in where, where
        assert "line " in where, where
    assert not (path.parent / "run" / "in.deck").exists()
    if case_class.marker:
        assert not (path.parent / "marker").exists() and not (path.parent / "run" / "marker").exists()
