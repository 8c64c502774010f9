"""One place that draws the progress of many runs: an overall bar (runs finished of planned)
and, below it, the bar of every run going on, as `contactnet run` draws its own.

The runs write their progress to files (engines.progress.RunProgress given a path); a thread of
the pool's process reads them every POLL seconds and draws the bars, so runs in worker
processes never write over each other's lines.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from pathlib import Path

from tqdm import tqdm

from contactnet.engines.progress import read_status

POLL = 0.5      # seconds between two looks at the progress files


class ProgressBoard:
    """The overall bar and one bar per running run, drawn from the progress files in `folder`.

    status_path(name) is the file a run named `name` writes its progress to; finished() counts
    one run done (the pool's on_result calls it). Use as a context manager: the thread stops
    and the bars close on leaving it. With enabled False nothing is drawn and no thread runs.
    """

    def __init__(self, folder: Path, total: int, label: str, enabled: bool = True):
        self.folder = Path(folder)
        self.enabled = enabled
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._bars: dict[str, tqdm] = {}
        self._overall = tqdm(total=total, desc=label, unit="run", file=sys.stderr, dynamic_ncols=True,
                             disable=not enabled, position=0, leave=True)
        self._thread = threading.Thread(target=self._follow, name="progress board", daemon=True)

    def status_path(self, name: str) -> Path:
        """Where the run `name` writes its progress (the folder is made here)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        return self.folder / f"{name}.json"

    def finished(self, *_result) -> None:
        """One more run done (whatever its outcome): the overall bar moves on."""
        with self._lock:
            self._overall.update(1)

    def refresh(self) -> None:
        """Read every progress file once and bring the bars up to date."""
        with self._lock:
            for path in sorted(self.folder.glob("*.json")):
                status = read_status(path)
                if status is None:
                    continue
                name = path.stem
                bar = self._bars.get(name)
                if status.get("done"):
                    if bar is not None:
                        bar.close()
                        del self._bars[name]
                    path.unlink(missing_ok=True)
                    continue
                if bar is None:
                    bar = self._bars[name] = tqdm(total=max(1, int(status["planned"])), desc=name, unit="step",
                                                  unit_scale=True, file=sys.stderr, dynamic_ncols=True,
                                                  disable=not self.enabled, position=len(self._bars) + 1,
                                                  leave=False)
                bar.total = max(bar.total, int(status["step"]), int(status["planned"]))
                bar.update(max(0, int(status["step"]) - bar.n))
                bar.set_postfix_str(f"inserted {status['inserted']}/{status['requested']}", refresh=False)
                bar.refresh()

    def _follow(self) -> None:
        while not self._stop.wait(POLL):
            self.refresh()

    def __enter__(self) -> "ProgressBoard":
        if self.enabled:
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        with self._lock:
            for bar in self._bars.values():
                bar.close()
            self._bars.clear()
            self._overall.close()
            # a run killed before its last write leaves its file: nothing of the board stays behind
            for path in self.folder.glob("*.json"):
                path.unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                self.folder.rmdir()
