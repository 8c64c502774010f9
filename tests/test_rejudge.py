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

COMMITTED = Path(__file__).resolve().parents[1] / "results" / "paper" / "claims.json"


@pytest.mark.skipif(not COMMITTED.is_file(), reason="no committed results/paper/claims.json")
def test_committed_results_are_judged_by_the_current_rules():
    """The committed reproduction was made under the current rules: re-judging its stored
    measures gives every verdict and mean it recorded, and no row awaits a measure."""
    data = json.loads(COMMITTED.read_text(encoding="utf-8"))
    stored = {c["key"]: c for c in data["claims"]}
    table = {c.key: c for c in rejudge(data).claims}
    assert set(table) == set(stored)
    for key, claim in stored.items():
        assert table[key].verdict == claim["verdict"], key
        for case, cell in claim["cells"].items():
            again = table[key].cells[case]
            assert again.verdict == cell["verdict"], (key, case)
            assert again.text != AWAITS, (key, case)
            if cell["mean"] is not None and not math.isnan(cell["mean"]):
                assert again.mean == pytest.approx(cell["mean"], rel=1e-12), (key, case)
    # the ring is judged per seed with the particle-resampling null, which the runs now store
    assert all("particle-resampling" in c.text for c in table["azimuthal_order"].cells.values())


def test_a_file_that_is_not_a_claims_json_is_refused(tmp_path):
    path = tmp_path / "claims.json"
    path.write_text('{"runs": [{"nom": 1}]}', encoding="utf-8")
    with pytest.raises(ContactnetError, match="cannot re-judge"):
        rejudge_file(path)
