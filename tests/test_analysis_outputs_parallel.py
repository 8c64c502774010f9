"""The files and figures of an analysis, written by tasks in several processes (analysis.outputs,
issue 16): the same files as one process writes, errors and Ctrl-C that come back whole, and
the balanced split of the tasks (parallel.balanced_groups)."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import random
import signal
import threading
import time
from pathlib import Path

import pytest

from contactnet.analysis import outputs, plots
from contactnet.analysis.pipeline import analyze_frames
from contactnet.analysis.projection import angles
from contactnet.analysis.stats import ContainerGeometry
from contactnet.engines.interrupt import Interrupted, signals_interrupt
from contactnet.engines.process import descendants
from contactnet.errors import ContactnetError
from contactnet.parallel import balanced_groups

from test_analysis_lattices import D, simple_cubic

SENDS_SIGHUP = False


def _quiet(_message: str) -> None:
    pass


def _analysis(out: Path | None):
    atoms = simple_cubic(4, spacing=D * (1 - 1e-4), timestep=7)
    return analyze_frames(atoms, None, out, container=ContainerGeometry.from_geometry("cuboid", 2 * D),
                          bootstrap=4, figures=False, progress=_quiet)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# files whose bytes hold the time they were written: the PDFs' CreationDate
TIMESTAMPED = (".pdf",)


def test_two_processes_write_the_same_files_as_one(tmp_path):
    result = _analysis(None)
    phi, theta = angles(result.contacts.normal)
    one = outputs.write_outputs(result, tmp_path / "one", phi, theta, figures=True, cores=1)
    summary_one = json.loads((tmp_path / "one" / "summary.json").read_text())
    two = outputs.write_outputs(result, tmp_path / "two", phi, theta, figures=True, cores=2)
    summary_two = json.loads((tmp_path / "two" / "summary.json").read_text())
    # the same keys in the same order (summary.json lists them), naming the same files
    assert list(one) == list(two) and [p.name for p in one.values()] == [p.name for p in two.values()]
    assert {"network_png", "density_pdf", "measures_png", "maps", "contacts", "particles_vtu"} <= set(one)
    assert summary_one == summary_two
    for key, path in one.items():
        if path.suffix not in TIMESTAMPED:
            assert _digest(path) == _digest(two[key]), key
    # nothing but the set and its manifest: no temporary file of a worker is left behind
    assert {p.name for p in (tmp_path / "two").iterdir()} == {p.name for p in two.values()} | {"analysis_files.json"}


def test_the_groups_really_run_in_other_processes(tmp_path, monkeypatch):
    """With two cores the figures are drawn outside this process (else the split does nothing)."""
    drawn = tmp_path / "pids"
    drawn.mkdir()
    real = plots.density_figure

    def density_noting_its_process(*args, **kwargs):
        (drawn / str(os.getpid())).touch()
        return real(*args, **kwargs)

    monkeypatch.setattr(plots, "density_figure", density_noting_its_process)
    result = _analysis(None)
    outputs.write_outputs(result, tmp_path / "out", *angles(result.contacts.normal), figures=True, cores=2)
    pids = [int(p.name) for p in drawn.iterdir()]
    assert len(pids) == 1 and pids[0] != os.getpid()


def test_an_error_in_a_worker_comes_back_as_itself_and_leaves_no_partial_file(tmp_path, monkeypatch):
    def fails(*args, **kwargs):
        raise ContactnetError("the disk is full", "density figure", "free some space")

    monkeypatch.setattr(plots, "density_figure", fails)
    result = _analysis(None)
    with pytest.raises(ContactnetError) as info:
        outputs.write_outputs(result, tmp_path / "out", *angles(result.contacts.normal), figures=True, cores=2)
    assert info.value.what == "the disk is full" and info.value.fix == "free some space"
    assert not any(p.name.startswith(".") or "tmp" in p.name for p in (tmp_path / "out").iterdir())
    assert not descendants(os.getpid())


def test_ctrl_c_stops_the_workers_at_once(tmp_path, monkeypatch):
    started = tmp_path / "started"

    def slow(*args, **kwargs):
        started.write_text(str(os.getpid()))
        time.sleep(60)

    monkeypatch.setattr(plots, "density_figure", slow)
    result = _analysis(None)
    phi, theta = angles(result.contacts.normal)

    def interrupt_once_drawing() -> None:
        deadline = time.monotonic() + 60
        while not started.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt_once_drawing, daemon=True).start()
    t0 = time.monotonic()
    with signals_interrupt(), pytest.raises(Interrupted) as info:
        outputs.write_outputs(result, tmp_path / "out", phi, theta, figures=True, cores=2)
    # the worker gets the signal within the pool's poll; 20 s leaves room for a loaded machine
    # but not for the 60 s sleep
    assert time.monotonic() - t0 < 20
    assert info.value.signum == signal.SIGINT and "writing the analysis files stopped" in info.value.what
    assert not descendants(os.getpid())


@pytest.mark.parametrize("seed", range(40))
def test_the_split_is_a_partition_within_the_lpt_bound(seed):
    rng = random.Random(seed)
    n, groups = rng.randint(1, 7), rng.randint(1, 3)
    seconds = [rng.uniform(0.01, 2.0) for _ in range(n)]
    split = balanced_groups(seconds, groups)
    assert sorted(k for group in split for k in group) == list(range(n))       # each task once
    assert all(split) and len(split) <= groups and all(group == sorted(group) for group in split)
    makespan = max(sum(seconds[k] for k in group) for group in split)
    best = min(max(sum(s for s, g in zip(seconds, labels) if g == q) for q in range(groups))
               for labels in itertools.product(range(groups), repeat=n))
    # Graham (1969): longest-first list scheduling is within 4/3 - 1/(3m) of the optimum
    assert makespan <= (4 / 3 - 1 / (3 * groups)) * best + 1e-12


def test_the_setup_is_paid_once_a_group_and_steers_the_split():
    # a heavy export (3 s) and two light figures (0.4 s each) that need a 0.5 s import: the
    # figures share one import in one group (0.5 + 0.8 = 1.3 s) beside the export, rather than
    # one of them paying a second import in the export's group (3.9 s)
    assert balanced_groups([3.0, 0.4, 0.4], 2, setup=0.5, needs_setup=[False, True, True]) == [[0], [1, 2]]
    # three 1 s tasks, two of them needing the import: the best makespan is 2.5 s (the two
    # figures and their one import together, or a figure with the export), never 3 s
    split = balanced_groups([1.0, 1.0, 1.0], 2, setup=0.5, needs_setup=[False, True, True])
    loads = [len(group) + (0.5 if any(k > 0 for k in group) else 0.0) for group in split]
    assert max(loads) == pytest.approx(2.5)
    # the import counted once: a light figure joins the other figure's group (1.2 + 0.3 = 1.5 s)
    # and not the export's (1.0 + 0.5 + 0.3 = 1.8 s), which a second import (2.0 s) would reverse
    assert balanced_groups([1.0, 0.7, 0.3], 2, setup=0.5, needs_setup=[False, True, True]) == [[0], [1, 2]]
    # more groups than tasks: one task a group, none empty
    assert sorted(balanced_groups([1.0, 2.0], 4)) == [[0], [1]]


def test_a_constrained_layout_is_solved_before_the_engine_is_dropped(tmp_path):
    """save_figure drops a figure's layout engine to spare savefig a second draw; a constrained
    layout must still be solved by the first save (else the panels keep matplotlib's default
    subplot positions and their labels overlap)."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, constrained_layout=True)
    for ax in axes.flat:
        ax.set_xlabel("a label"), ax.set_ylabel("a label"), ax.set_title("a title")
    default = [ax.get_position().bounds for ax in axes.flat]
    plots.save_figure(fig, tmp_path / "laid_out")
    solved = [ax.get_position().bounds for ax in axes.flat]
    assert fig.get_layout_engine() is None
    # the solved panels differ from the defaults by far more than rounding (figure fractions)
    assert max(abs(a - b) for d, s in zip(default, solved) for a, b in zip(d, s)) > 0.01


def _analyse_into(out: str) -> list[str]:
    """In a pool worker: an analysis with figures into out; the names written."""
    result = _analysis(None)
    files = outputs.write_outputs(result, Path(out), *angles(result.contacts.normal), figures=True)
    return sorted(p.name for p in files.values())


def test_an_analysis_inside_a_pool_worker_writes_its_files_in_that_process(tmp_path):
    """`study` and `paper --jobs N` analyse in the pool's workers, daemonic processes that may
    not start their own (multiprocessing refuses): there the files are written in the worker."""
    from contactnet.engines.pool import run_calls
    [names] = run_calls(_analyse_into, [(str(tmp_path / "out"),)], ["point 0"], 1, what="w", where="here",
                        fix="again")
    assert {"network_7.png", "measures_7.pdf", "contacts.csv.gz", "summary.json"} <= set(names)


def test_a_worker_killed_from_outside_is_a_setup_error_naming_the_folder_and_what_to_do(tmp_path, monkeypatch):
    """The OOM killer's SIGKILL leaves no result: the error names the folder and the files that
    were being written, and says how to go on for an analysis (not a study's --jobs)."""
    from contactnet.errors import SetupError

    def killed(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGKILL)

    monkeypatch.setattr(plots, "density_figure", killed)
    result = _analysis(None)
    with pytest.raises(SetupError) as info:
        outputs.write_outputs(result, tmp_path / "out", *angles(result.contacts.normal), figures=True, cores=2)
    assert "ended by signal 9 without a result" in info.value.what and "density" in info.value.what
    assert str(tmp_path / "out") in info.value.where
    assert "--no-figures" in info.value.fix and "--jobs" not in info.value.fix
    assert not descendants(os.getpid())


def test_a_small_set_of_exports_is_written_here_without_a_fork(tmp_path, monkeypatch):
    """Below PARALLEL_FROM_SECONDS of expected work (64 spheres without figures: microseconds)
    a worker's fork would cost more than it saves: the files are written in this process."""
    seen: list[int] = []
    real = outputs._paraview

    def noting(*args):
        seen.append(os.getpid())
        return real(*args)

    monkeypatch.setattr(outputs, "_paraview", noting)
    monkeypatch.setattr(outputs, "thread_count", lambda: 2)         # as on a machine with two cores
    result = _analysis(None)
    outputs.write_outputs(result, tmp_path / "out", *angles(result.contacts.normal), figures=False)
    assert seen == [os.getpid()]
    assert (tmp_path / "out" / "particles.vtu").is_file() and (tmp_path / "out" / "contacts.csv.gz").is_file()
