"""The case files contactnet ships: the paper's six scenes, their smoke-scale copies and the
annotated example, found in a checkout (the top-level cases/ folder, where users edit them) or
in an installed wheel (pyproject installs cases/ as contactnet/cases), so that `contactnet paper`
and `contactnet cases` work outside the repository and no message names a folder the user lacks.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from contactnet.errors import ContactnetError

# The sets, in the order `contactnet cases list` shows them, with what each is for.
CASE_SETS: dict[str, str] = {
    "paper": "the paper's six scenes: 3000 rapeseed spheres, d = 2 mm (minutes to a quarter hour each)",
    "smoke": "the same six with 300 spheres in proportionally smaller containers (seconds each)",
    "examples": "an annotated case file with every key explained",
}
HOW_TO_SEE = "`contactnet cases list` shows the shipped cases; `contactnet cases copy smoke DIR` copies a set"


@dataclass(frozen=True)
class ShippedCase:
    """One shipped case file: its set ('smoke'), its name ('cylinder_in_volume') and where it is."""

    set_name: str
    name: str
    path: Path

    @property
    def full_name(self) -> str:
        """'smoke/cylinder_in_volume': how `contactnet cases copy` names it."""
        return f"{self.set_name}/{self.name}"


def cases_root() -> Path:
    """The folder holding the sets: the checkout's cases/ (three levels above this file:
    src/contactnet/case/), else the copy a wheel installs as contactnet/cases."""
    here = Path(__file__).resolve()
    checkout = here.parents[3]
    candidates = [checkout / "cases"] if (checkout / "pyproject.toml").is_file() else []
    candidates.append(here.parents[1] / "cases")
    for candidate in candidates:
        if any((candidate / name).is_dir() for name in CASE_SETS):
            return candidate
    raise ContactnetError("the shipped case files were not found", ", ".join(map(str, candidates)),
                          "reinstall contactnet (pip install contactnet): its wheel carries them")


def shipped_cases(set_name: str | None = None) -> list[ShippedCase]:
    """Every shipped case (of one set), sets in CASE_SETS order, names sorted."""
    root = cases_root()
    names = CASE_SETS if set_name is None else [_known_set(set_name)]
    return [ShippedCase(s, path.stem, path) for s in names for path in sorted((root / s).glob("*.toml"))]


def _known_set(set_name: str) -> str:
    if set_name not in CASE_SETS:
        raise ContactnetError(f"no shipped case set {set_name!r}", set_name,
                              f"choose one of {', '.join(CASE_SETS)} ({HOW_TO_SEE})")
    return set_name


def shipped_set_dir(set_name: str) -> Path:
    """The folder of one shipped set ('paper', 'smoke', 'examples')."""
    return cases_root() / _known_set(set_name)


def resolve_cases_dir(text: str | Path) -> Path:
    """A folder of case files as a user names it: an existing folder, or a shipped set by name
    ('smoke'), also written as the checkout path 'cases/smoke' where no such folder exists here."""
    path = Path(text)
    if path.is_dir():
        return path
    if path.name in CASE_SETS and str(path) in (path.name, f"cases/{path.name}"):
        return shipped_set_dir(path.name)
    raise ContactnetError(f"no folder of case files {str(text)!r}", str(text),
                          f"give an existing folder or a shipped set ({', '.join(CASE_SETS)}); {HOW_TO_SEE}")


def find_shipped(name: str) -> list[ShippedCase]:
    """The shipped cases a name means: a set ('smoke': all of it), 'set/case', or a case name
    that only one set holds. Raises a ContactnetError for none or an ambiguous case name."""
    if name in CASE_SETS:
        return shipped_cases(name)
    set_name, _, case_name = name.rpartition("/")
    found = [c for c in shipped_cases(set_name or None) if c.name == case_name.removesuffix(".toml")]
    if not found:
        raise ContactnetError(f"no shipped case {name!r}", name, HOW_TO_SEE)
    if len(found) > 1:
        raise ContactnetError(f"{name!r} is in several sets", name,
                              f"name one of {', '.join(c.full_name for c in found)}")
    return found


def copy_shipped(name: str, dest: str | Path, *, force: bool = False) -> list[Path]:
    """Copy the shipped cases `name` means (see find_shipped) into the folder dest (made if
    missing); returns the new files. An existing file is kept unless force: edits are not lost."""
    cases = find_shipped(name)
    dest = Path(dest)
    targets = [dest / c.path.name for c in cases]
    present = [t for t in targets if t.exists()]
    if present and not force:
        raise ContactnetError(f"{len(present)} file(s) exist already: {', '.join(t.name for t in present)}",
                              str(dest), "copy into another folder, or add --force to write over them")
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for case, target in zip(cases, targets):
            shutil.copyfile(case.path, target)
    except OSError as exc:
        raise ContactnetError(f"cannot copy the case files: {exc.strerror}", str(exc.filename or dest),
                              "choose a folder you can write to") from None
    return targets
