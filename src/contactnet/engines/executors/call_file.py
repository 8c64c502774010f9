"""`python -m contactnet.engines.executors.call_file CALL.pkl`: run one pickled call of an
emitted job-array script (sbatch_script) and leave its outcome in CALL.result.pkl.

Exit status 0 when the call returned, 1 when it raised (the error is printed to the task's log).
"""

from __future__ import annotations

import pickle
import sys
from pathlib import Path

from contactnet.atomic import write_bytes_atomic
from contactnet.engines.executors.base import remote_call


def result_path(call: Path) -> Path:
    """Where the outcome of a call file is written."""
    return call.with_name(call.name.removesuffix(".pkl") + ".result.pkl")


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m contactnet.engines.executors.call_file CALL.pkl", file=sys.stderr)
        return 2
    call = Path(argv[0])
    fn, args = pickle.loads(call.read_bytes())
    message = remote_call(fn, args)
    try:
        data = pickle.dumps(message)
    except Exception as exc:           # noqa: BLE001 - an unpicklable result or error
        message = ("error", RuntimeError(f"cannot pickle the outcome: {exc}"), "")
        data = pickle.dumps(message)
    write_bytes_atomic(result_path(call), data)
    if message[0] != "ok":
        print(message[2] or message[1], file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
