"""Redraw the committed study figures (timestep.png, stiffness.png) from the committed tables:
the points (<name>_points.csv) and the seed-to-seed noise the tables state (<name>.md), with the
figure code of contactnet.study.report. Run from the checkout: `python docs/study/make_figures.py`."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd

from contactnet.study.report import pareto_figure

HERE = Path(__file__).resolve().parent
STUDIES = ("timestep", "timestep_full", "stiffness")


def stated_noise(markdown: str) -> dict[str, float]:
    """The 'Seed-to-seed noise (...): name value, name value' numbers of a study's table."""
    found = re.search(r"Seed-to-seed noise[^:]*:\s*(.*?)\.(?:\s|$)", markdown)
    pairs = re.findall(r"([a-z_]+) ([0-9.e+-]+)", found.group(1)) if found else []
    return {name: float(value) for name, value in pairs}


def reference_of(markdown: str) -> str | None:
    """The setting the table marks 'reference'."""
    # the verdict column may be followed by others (the detectable difference)
    found = re.search(r"^\| ([^|]+?) \|.*\| reference \|", markdown, flags=re.M)
    return found.group(1) if found else None


def redraw(name: str) -> Path:
    """<name>.png from <name>_points.csv and <name>.md."""
    markdown = (HERE / f"{name}.md").read_text(encoding="utf-8")
    points = pd.read_csv(HERE / f"{name}_points.csv")
    provenance = re.search(r"^Provenance: (.*)$", markdown, flags=re.M)
    path = HERE / f"{name}.png"
    pareto_figure(points, stated_noise(markdown), path, reference_of(markdown),
                  provenance.group(1) if provenance else None)
    return path


if __name__ == "__main__":
    for study in STUDIES:
        print(redraw(study))
