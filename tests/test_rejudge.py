"""The committed reproduction re-judged by the current rules (paper/rejudge.py): the rows whose
rule did not change give the verdicts the committed claims.json recorded, and the rows needing
measures those runs did not store say that they await the next reproduction."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from contactnet.errors import ContactnetError
from contactnet.paper.figure_claims import AWAITS
from contactnet.paper.rejudge import rejudge, rejudge_file
from contactnet.paper.verdicts import NOT_APPLICABLE

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "paper" / "claims.json"
UNCHANGED_RULES = ("equator_excess", "bands", "wall_lines")
NEEDS_NEW_MEASURES = ("circles", "strong_spots", "forces_at_concentrations", "wall_line_pairs", "band_spot_offset")


@pytest.mark.skipif(not COMMITTED.is_file(), reason="no committed results/paper/claims.json")
def test_committed_results_rejudge_consistently():
    data = json.loads(COMMITTED.read_text(encoding="utf-8"))
    stored = {c["key"]: c for c in data["claims"]}
    table = {c.key: c for c in rejudge(data).claims}
    for key in UNCHANGED_RULES:
        for case, cell in stored[key]["cells"].items():
            assert table[key].cells[case].verdict == cell["verdict"], (key, case)
            assert table[key].cells[case].mean == pytest.approx(cell["mean"], rel=1e-12)
    for key in NEEDS_NEW_MEASURES:
        for cell in table[key].cells.values():
            assert cell.verdict == NOT_APPLICABLE and cell.text == AWAITS and math.isnan(cell.mean)
    # the ring is judged per seed from the stored per-seed p-values, and says which null it used
    assert all("Schuster" in c.text for c in table["azimuthal_order"].cells.values())


def test_a_file_that_is_not_a_claims_json_is_refused(tmp_path):
    path = tmp_path / "claims.json"
    path.write_text('{"runs": [{"nom": 1}]}', encoding="utf-8")
    with pytest.raises(ContactnetError, match="cannot re-judge"):
        rejudge_file(path)
