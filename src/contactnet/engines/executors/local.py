"""The local executor: the calls in worker processes of this machine (engines.pool), as
`contactnet study` and `contactnet paper` have always run them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from contactnet.engines.executors.base import Calls


@dataclass(frozen=True)
class LocalExecutor:
    """`jobs` calls at once in worker processes, or one after another in this process."""

    name: str = "local"

    def run(self, calls: Calls, *, jobs: int = 1, in_process: bool = False,
            on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
        # here: a single `contactnet run` makes this executor but never calls it (no pool to import)
        from contactnet.engines.pool import run_calls

        return run_calls(calls.fn, calls.args, calls.labels, jobs, what=calls.what, where=calls.where,
                         fix=calls.fix, on_result=on_result, in_process=in_process)
