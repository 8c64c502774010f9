"""Fuzzed case files: any value in any key gives a Case or a ContactnetError, never another
exception, and a Case that passes gives a deck without a foreign command (or a ContactnetError)."""

from __future__ import annotations

import json
import math
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactnet.case import parse_case
from contactnet.engines.limits import check_run_limits
from contactnet.engines.liggghts.deck import render_deck
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import derive

pytestmark = pytest.mark.reliability

ROOT = Path(__file__).resolve().parents[1]
BASES = [(ROOT / f"cases/smoke/{name}.toml").read_text() for name in ("cylinder_in_volume", "cuboid_centric",
                                                                       "cuboid_dispersed")]
# the commands a contactnet deck may hold: anything else came from the case
COMMANDS = {"atom_style", "atom_modify", "boundary", "newton", "soft_particles", "hard_particles", "communicate",
            "units", "read_data", "region", "create_box", "neighbor", "neigh_modify", "fix", "pair_style",
            "pair_coeff", "timestep", "variable", "compute", "thermo_style", "thermo", "thermo_modify", "dump",
            "dump_modify", "label", "run", "print", "if", "jump", "unfix", "undump", "write_restart"}


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value == math.inf else "-inf" if value == -math.inf
                                               else repr(value))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return str(value)


SCALARS = (st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, -0.0, 1e-300, 1e300, 1e-9, 0.5])
           | st.integers(-2**63, 2**63 - 1) | st.sampled_from([0, 1, 3, 1000000000]) | st.booleans()
           | st.text(alphabet=st.sampled_from(list("ab_$#&'\"\n\r\t\x00\u2028 /.")), max_size=8)
           | st.sampled_from(["atoms", "pairs", "rigid", "rapeseed", "cuboid", "cylinder", "centric", "dispersed",
                              "in_volume", "hertz_restitution", "gravity", "walls"]))
VALUES = SCALARS | st.lists(SCALARS, max_size=3)


@st.composite
def mangled_cases(draw):
    text = draw(st.sampled_from(BASES))
    lines = text.splitlines()
    keyed = [i for i, line in enumerate(lines) if "=" in line]
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.sampled_from(keyed))
        key, old = lines[i].split("=", 1)
        original = tomllib.loads(f"v = {old}")["v"]
        if isinstance(original, (int, float)) and not isinstance(original, bool) and draw(st.booleans()):
            # a value near the original: most such cases are valid and reach the deck renderer
            value = type(original)(original * draw(st.sampled_from([0.01, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0])))
        else:
            value = draw(VALUES)
        lines[i] = f"{key}= {_toml(value)}"
    return "\n".join(lines) + "\n"


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mangled_cases())
def test_mangled_case_files_give_a_case_or_a_contactnet_error(text):
    try:
        case = parse_case(text, "fuzz.toml")
        params = derive(case)
        check_run_limits(case, params)
        with tempfile.TemporaryDirectory() as tmp:
            deck = render_deck(case, params, Path(tmp)).text
    except ContactnetError as exc:
        assert exc.what and exc.where
        return
    commands = {line.split()[0] for line in deck.splitlines() if line.strip() and not line.lstrip().startswith("#")}
    assert commands <= COMMANDS, commands - COMMANDS
    assert not any(ch in deck for ch in "\r\x00\u2028")
