"""The one exception type for errors a user can cause.

Every message says what went wrong, where (file, line, key, timestep) and how to fix it,
so the CLI can print it without a traceback.
"""

from __future__ import annotations


class ContactnetError(Exception):
    """An error the user can fix: bad case file, missing binary, corrupt dump, solver failure.

    `what` is the problem, `where` locates it (a path, optionally with line, key or timestep),
    `fix` tells the user what to do. `details` carries extra text such as a solver log tail.
    """

    def __init__(self, what: str, where: str | None = None, fix: str | None = None,
                 details: str | None = None):
        self.what = what
        self.where = where
        self.fix = fix
        self.details = details
        super().__init__(self.message)

    @property
    def message(self) -> str:
        parts = [self.what]
        if self.where:
            parts.append(f"  where: {self.where}")
        if self.fix:
            parts.append(f"  fix:   {self.fix}")
        if self.details:
            parts.append(self.details.rstrip())
        return "\n".join(parts)


class SetupError(ContactnetError):
    """The run could not start or could not keep its files: a missing or non-executable binary,
    an unwritable or full disk, a folder held by another run. Nothing was learnt about the
    case, so studies and reproductions retry such a point instead of caching it."""


class RunError(ContactnetError):
    """The solver ran and the case failed: a LIGGGHTS ERROR, an instability, particles lost,
    energy growth. This is an outcome of the case; retrying the same case gives it again."""


def locate(path: object, line: int | None = None, key: str | None = None,
           timestep: int | None = None) -> str:
    """Format a location as 'file, line N, key K, timestep T' with the parts that are known."""
    parts = [str(path)]
    if line is not None:
        parts.append(f"line {line}")
    if timestep is not None:
        parts.append(f"timestep {timestep}")
    if key is not None:
        parts.append(f"key '{key}'")
    return ", ".join(parts)
