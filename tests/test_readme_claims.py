"""README's claims table is the committed reproduction's (results/paper/claims.json), as
docs/make_claims_table.py writes it: a README that says what the committed runs do not say fails."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("make_claims_table", ROOT / "docs" / "make_claims_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_claims_table_is_the_committed_reproductions():
    gen = _generator()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    claims = json.loads((ROOT / "results" / "paper" / "claims.json").read_text(encoding="utf-8"))
    assert gen.render(readme, claims) == readme, (
        "README's claims table is stale: run  python docs/make_claims_table.py  and commit it")


def test_every_claim_and_case_of_the_reproduction_is_a_row_of_the_table():
    gen = _generator()
    claims = json.loads((ROOT / "results" / "paper" / "claims.json").read_text(encoding="utf-8"))
    text = gen.table(claims)
    rows = text.splitlines()[2:]
    assert len(rows) == len(claims["claims"])
    for row, claim in zip(rows, claims["claims"]):
        assert f"**{claim['verdict']}**" in row
        for case, cell in claim["cells"].items():
            assert f"{case.replace('_', ' ')}: " in row and f"({cell['verdict']})" in row


def test_the_committed_reproduction_was_made_from_the_committed_cases():
    """results/paper names the hash of every case it ran (report_cases): each must be the hash of
    cases/paper as committed, the modulus variant's that of its case with the 'standard' formula,
    so that an edited case (a new time step, say) cannot leave a stale reproduction behind."""
    from contactnet.case import load_case
    from contactnet.case.fingerprint import case_hash
    from contactnet.paper.reproduce import with_standard_modulus
    claims = json.loads((ROOT / "results" / "paper" / "claims.json").read_text(encoding="utf-8"))
    made_from = claims["report_cases"]
    suffix = "_standard_modulus"
    expected = {}
    for name in made_from:
        case = load_case(ROOT / "cases" / "paper" / f"{name.removesuffix(suffix)}.toml")
        expected[name] = case_hash(with_standard_modulus(case) if name.endswith(suffix) else case)
    assert made_from == expected, "results/paper is stale: rerun  contactnet paper -o results/paper --force ..."
    assert len(made_from) == 7       # the six cases and the modulus variant
