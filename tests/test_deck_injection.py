"""A case file can never add a LIGGGHTS command (issue 12, security).

Two walls: the case reader refuses control characters in every string field, with the line and
key; the deck renderer's finalize hook refuses any value that could start a command, continue a
line, expand a variable, start a comment or close a quote, so a Case built in memory (a study's
variant, a file name) cannot slip one in either. The LIGGGHTS tests run the real binary: a
hand-made injected deck does run its shell command (so the marker check can fail), and the decks
contactnet writes never do.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
from pathlib import Path

import pytest

from contactnet.case import parse_case
from contactnet.engines.liggghts import find_liggghts
from contactnet.engines.liggghts.deck import render_deck
from contactnet.engines.liggghts.deck_values import CommentText, DeckValueError, comment_text, deck_value
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "cases/smoke/cylinder_in_volume.toml").read_text()
# A small, quick case for the real binary: 20 spheres released from 3 d, 0.05 s at most.
TINY = """
name = "tiny"
description = "DESCRIPTION"
seed = 15485863
[particles]
count = 20
diameter = 0.002
material = MATERIAL
[container]
shape = "cylinder"
diameter_in_diameters = 6
height_in_diameters = 6
[filling]
method = "in_volume"
fill_height_in_diameters = 4
[numerics]
max_time = 0.05
[output]
dumps = ["atoms"]
"""
RAPESEED = '"rapeseed"'
STIFF = ('{ youngs_modulus = 5e9, poisson_ratio = 0.2, bulk_viscosity = 700.0, viscous_poisson = 0.15, '
         'density = 1050.0 }')


def _inject(marker: Path) -> str:
    return f"x\nshell touch {marker}\n#"


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace("\n", "\\n").replace('"', '\\"') + '"'


# every string field of the schema: (key shown in the error, old text, new text with {v})
STRING_FIELDS = [
    ("name", 'name = "cylinder_in_volume"', "name = {v}"),
    ("description", 'description = "Smoke test', "description = {v}\n_x = \"Smoke test"),
    ("particles.material", 'material = "rapeseed"', "material = {v}"),
    ("particles.material", 'material = "rapeseed"',
     "material = {{ youngs_modulus = 8.7e6, poisson_ratio = 0.17, bulk_viscosity = 708.2, "
     "viscous_poisson = 0.15, density = 1050.0, name = {v} }}"),
    ("container.shape", 'shape = "cylinder"', "shape = {v}"),
    ("filling.method", 'method = "in_volume"', "method = {v}"),
    ("contact.model", 'model = "kuwabara_kono"', "model = {v}"),
    ("contact.effective_modulus", 'effective_modulus = "paper"', "effective_modulus = {v}"),
    ("effects.enabled", 'enabled = ["gravity", "walls", "friction"]', 'enabled = ["gravity", {v}]'),
    ("output.dumps", 'dumps = ["atoms", "pairs"]', 'dumps = ["atoms", {v}]'),
]


@pytest.mark.parametrize("key, old, new", STRING_FIELDS, ids=[f"{k}-{i}" for i, (k, _, _) in enumerate(STRING_FIELDS)])
@pytest.mark.parametrize("payload", ["newline", "carriage_return", "nul", "line_separator"])
def test_reader_refuses_control_characters_in_every_string_field(key, old, new, payload, tmp_path):
    control = {"newline": "\n", "carriage_return": "\r", "nul": "\x00", "line_separator": "\u2028"}[payload]
    value = f"x{control}shell touch {tmp_path / 'marker'}{control}#"
    text = BASE.replace(old, new.format(v=_toml_string(value).replace("\r", "\\r").replace("\x00", "\\u0000")
                                        .replace("\u2028", "\\u2028")), 1)
    if key == "description":
        text = text.replace('_x = "Smoke test', "#", 1)
    assert text != BASE
    with pytest.raises(ContactnetError) as info:
        parse_case(text, tmp_path / "bad.toml")
    err = info.value
    assert "control character" in err.what and repr(control) in err.what
    line = next(i for i, l in enumerate(text.splitlines(), 1) if '"x\\' in l)     # the escaped value's line
    assert f"key '{key}'" in err.where and f"line {line}" in err.where and "bad.toml" in err.where
    assert err.fix and not (tmp_path / "marker").exists()


def _case(text: str = BASE):
    return parse_case(text, "case.toml")


def _commands(deck: str) -> list[str]:
    """The command lines of a deck: comments and blank lines left out."""
    return [line for line in deck.splitlines() if line.strip() and not line.lstrip().startswith("#")]


R = dataclasses.replace


def _bypassed(case, value: str) -> dict:
    """Cases with `value` in each string field, built in memory as a study would (no reader)."""
    return {
        "name": R(case, name=value), "description": R(case, description=value),
        "source": R(case, source=Path(f"/tmp/{value}.toml")),
        "particle_material_name": R(case, particles=R(case.particles, material=R(case.particles.material, name=value))),
        "wall_material_name": R(case, walls=R(case.walls, material=R(case.walls.material, name=value))),
        "shape": R(case, container=R(case.container, shape="cylinder" + value)),
        "method": R(case, filling=R(case.filling, method="in_volume" + value)),
        "model": R(case, contact=R(case.contact, model=value)),
        "dumps": R(case, output=R(case.output, dumps=case.output.dumps + (value,))),
        "effects": R(case, effects=case.effects | {value}),
    }


@pytest.mark.parametrize("field", list(_bypassed(_case(), "x")))
def test_renderer_writes_no_command_from_a_case_built_in_memory(field, tmp_path):
    case = _case()
    clean = _commands(render_deck(case, derive(case), tmp_path / "clean").text)
    marker = tmp_path / "marker"
    variant = _bypassed(case, _inject(marker))[field]
    try:
        rendered = render_deck(variant, derive(variant), tmp_path / "run")
    except ContactnetError as exc:
        assert exc.fix and not (tmp_path / "run" / "in.deck").exists()
    else:
        # the value never reached the deck (material names and unknown dumps/effects are not written)
        assert _commands(rendered.text) == clean
        assert "shell" not in rendered.text
    assert not marker.exists()


def test_comment_text_may_hold_what_only_a_command_reads(tmp_path):
    # $, #, quotes and a middle & are not read in a comment (checked with LIGGGHTS below), so a
    # description may use them; the deck's commands are those of the clean case, line for line
    text = BASE.replace('description = "Smoke test', "description = \"$x ${y} # 'q' \\\"dq\\\" & Smoke test", 1)
    case = _case(text)
    deck = render_deck(case, derive(case), tmp_path / "a").text
    plain = _case()
    assert _commands(deck) == _commands(render_deck(plain, derive(plain), tmp_path / "b").text)
    assert "# $x ${y} # 'q' \"dq\" & Smoke test" in deck


@pytest.mark.parametrize("value", ["a\nb", "a\rb", "a\x00b", "a\u2028b", "ends with &", "ends with & "])
def test_comment_filter_refuses_what_ends_a_comment_or_swallows_a_line(value):
    with pytest.raises(DeckValueError):
        comment_text(value)


@pytest.mark.parametrize("value", ["$x", "${x}", "a&b", "a#b", 'a"b', "a'b", "a\nb", "a\rb", float("inf"),
                                   float("nan"), None])
def test_deck_values_that_could_change_a_command_are_refused(value):
    with pytest.raises(DeckValueError):
        deck_value(value)


def test_deck_values_of_a_real_deck_pass_unchanged():
    assert deck_value("hertz/stiffness") == "hertz/stiffness"
    assert deck_value("%d %d %.16g") == "%d %d %.16g"
    assert deck_value(12) == "12" and deck_value(0.5) == "0.5"
    assert deck_value(CommentText("it's $x")) == "it's $x"


def test_a_bypassed_name_names_the_case_in_the_error(tmp_path):
    case = R(_case(), name="a\nb")
    with pytest.raises(DeckValueError) as info:
        render_deck(case, derive(case), tmp_path)
    assert "'a\\nb'" in info.value.where and "case.toml" in info.value.where
    assert not (tmp_path / "in.deck").exists()


def test_deck_adds_hard_particles_above_one_gigapascal(tmp_path):
    stiff = _case(TINY.replace("MATERIAL", STIFF).replace("DESCRIPTION", "stiff"))
    soft = _case(TINY.replace("MATERIAL", RAPESEED).replace("DESCRIPTION", "soft"))
    assert re.search(r"^hard_particles\s+yes$", render_deck(stiff, derive(stiff), tmp_path / "s").text, re.M)
    assert "hard_particles" not in render_deck(soft, derive(soft), tmp_path / "r").text
    # soft spheres in a stiff container: the wall type's modulus needs it as much
    stiff_walls = _case(TINY.replace("MATERIAL", RAPESEED).replace("DESCRIPTION", "walls")
                        .replace("[container]", f"[walls]\nmaterial = {STIFF}\n[container]"))
    assert stiff_walls.walls.material.youngs_modulus > 1e9 > stiff_walls.particles.material.youngs_modulus
    assert "hard_particles  yes" in render_deck(stiff_walls, derive(stiff_walls), tmp_path / "w").text


def _liggghts(run_dir: Path) -> subprocess.CompletedProcess:
    return subprocess.run([find_liggghts(), "-in", "in.deck", "-log", "log.liggghts"], cwd=run_dir,
                          capture_output=True, text=True, errors="replace", timeout=120)


@pytest.mark.liggghts
def test_liggghts_runs_a_stiff_case_that_needs_hard_particles(tmp_path):
    case = _case(TINY.replace("MATERIAL", STIFF).replace("DESCRIPTION", "stiff"))
    rendered = render_deck(case, derive(case), tmp_path / "ok")
    done = _liggghts(rendered.path.parent)
    assert "CONTACTNET_DONE" in done.stdout, done.stdout[-2000:]
    # without the line LIGGGHTS refuses the modulus: the line is what makes the difference
    bare = tmp_path / "bare"
    render_deck(case, derive(case), bare)
    (bare / "in.deck").write_text(re.sub(r"^hard_particles.*$", "", rendered.text, flags=re.M))
    refused = _liggghts(bare)
    assert "youngsModulus <= 1e9" in refused.stdout + refused.stderr


@pytest.mark.liggghts
def test_liggghts_runs_no_shell_command_from_a_case(tmp_path):
    marker = tmp_path / "marker"
    # the control: a deck with the injection the old renderer let through does run it
    case = _case(TINY.replace("MATERIAL", RAPESEED).replace("DESCRIPTION", "tiny"))
    rendered = render_deck(case, derive(case), tmp_path / "injected")
    (tmp_path / "injected" / "in.deck").write_text(rendered.text.replace("# tiny\n", f"# {_inject(marker)}\n", 1))
    _liggghts(tmp_path / "injected")
    assert marker.exists(), "the control deck should have run its shell command"
    marker.unlink()
    # contactnet's deck of a description full of what a command line would read: runs, touches nothing
    description = f"; shell touch {marker} $(touch {marker}) ${{x}} # 'q' \\\"dq\\\" & end"
    case = _case(TINY.replace("MATERIAL", RAPESEED).replace("DESCRIPTION", description))
    rendered = render_deck(case, derive(case), tmp_path / "ours")
    done = _liggghts(rendered.path.parent)
    assert "CONTACTNET_DONE" in done.stdout, done.stdout[-2000:]
    assert not marker.exists()
