"""The current rules applied to the measures an earlier reproduction stored in its claims.json,
without its runs: what the committed results say under the rules of today, row by row.

Rows whose measures those runs did not store (made before the measure existed) come out as
"n/a" with "awaits the next reproduction" in their cells (figure_claims.AWAITS): re-judging
never invents a number. The per-seed ring test falls back to each seed's stored Schuster
p-value, which the cell says.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from contactnet.errors import ContactnetError
from contactnet.paper import claims as claims_mod


def stored_measures(run: dict[str, Any]) -> claims_mod.RunMeasures | None:
    """A run's RunMeasures from its claims.json entry: the full record when it has one, else the
    older flat fields (measures, bootstrap_sigma, ring_p_value, n_contacts)."""
    if run.get("run_measures"):
        return claims_mod.RunMeasures.from_json(run["run_measures"])
    values = run.get("measures")
    if not values:
        return None
    return claims_mod.RunMeasures({k: float(v) for k, v in values.items()},
                                  {k: float(v) for k, v in (run.get("bootstrap_sigma") or {}).items()},
                                  [], int(values.get("ring_dominant_harmonic", 0)),
                                  float(run.get("ring_p_value", 1.0)), int(run.get("n_contacts", 0)))


def rejudge(data: dict[str, Any]) -> claims_mod.ClaimsTable:
    """The claims table of a claims.json's stored measures under the current rules. A case's
    kind comes from its recorded container and filling (older files: from the paper's case names,
    which CASE_ORDER lists as <container>_<filling>)."""
    per_case, kinds = {}, {}
    for case in data.get("runs", []):
        name = case["name"]
        container, filling = case.get("container"), case.get("filling")
        if container is None or filling is None:
            container, _, filling = name.partition("_")
        kinds[name] = claims_mod.CaseKind(container, filling)
        per_case[name] = [m for m in (stored_measures(r) for r in case["runs"]) if m is not None]
    # the modulus row compares the variant's runs with its base case's, as the reproduction did
    variant, base = data.get("modulus_variant"), (data.get("command") or {}).get("modulus_case")
    modulus = None
    if variant and base in per_case:
        modulus = (base, [m for m in (stored_measures(r) for r in variant["runs"]) if m is not None])
    return claims_mod.claims_table(per_case, kinds, modulus)


def rejudge_file(path: Path) -> claims_mod.ClaimsTable:
    """rejudge() of a claims.json file."""
    try:
        return rejudge(json.loads(Path(path).read_text(encoding="utf-8")))
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ContactnetError(f"cannot re-judge {path}: {exc}", str(path),
                              "give the claims.json a contactnet paper reproduction wrote") from None
