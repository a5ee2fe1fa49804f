"""Four batches (processes) started at once on one fresh results database: no error, no lost or duplicate row.

Creating the database is the racy moment (switching it to WAL, creating the schema), so each
repetition uses a new file and the batches open it together, released by a barrier. Each
batch runs what ``swarmpath experiment`` runs (``open_store``, then ``run_batch``) in its own
long-lived worker process; the planning and smoothing results are recorded once by a lone batch
and replayed, so the batches spend their time on the store and ten repetitions stay short
(``test_two_batches_on_one_database`` runs real batches through the command line).
"""

import concurrent.futures as cf
import multiprocessing
import sqlite3

import pytest

from conftest import ROOT
from swarmpath.experiments.executors import InlineExecutor
from swarmpath.experiments.runner import Experiment, run_batch
from swarmpath.experiments.store import open_store
from test_experiments import rows

BATCHES = 4
SCENARIOS = [ROOT / "swarmpath" / "scenarios" / f"{name}.yaml" for name in ("forest", "rooms")]


def experiments(reverse: bool = False) -> list[Experiment]:
    """Two tiny experiments; odd batches take them in the other order, so their inserts interleave."""
    batch = [Experiment(label=str(p), scenario_text=p.read_text(), trajectories=1, repeats=2) for p in SCENARIOS]
    return batch[::-1] if reverse else batch


class Replay(InlineExecutor):
    """Runs each task inline and records its result; with ``recorded``, returns those results instead."""

    def __init__(self, recorded: dict | None = None):
        self.replaying = recorded is not None
        self.recorded = recorded if self.replaying else {}

    def submit(self, fn, *args):
        key = repr((fn.__name__, args))
        if self.replaying:
            f = cf.Future()
            f.set_result(self.recorded[key])
            return f
        f = super().submit(fn, *args)
        self.recorded[key] = f.result()
        return f


_start = None  # in each worker: the barrier shared by the batches


def _share(barrier) -> None:
    global _start
    _start = barrier


def batch(db: str, index: int, recorded: dict) -> str | None:
    """Worker: one batch on ``db``, begun together with the others; its error, or None."""
    try:
        _start.wait(timeout=60)
        with open_store(db) as store:
            run_batch(experiments(reverse=index % 2 == 1), store, Replay(recorded), progress=False)
    except Exception as exc:  # reported by the test, not lost in the worker
        return f"batch {index}: {type(exc).__name__}: {exc}"
    return None


@pytest.fixture(scope="module")
def pool():
    # Fresh processes, each opening its own connection as a separate `swarmpath experiment`
    # would. Forked from one clean server that has imported this module (where there is one),
    # not from the test process and its threads, and without four imports at once (spawn).
    forkserver = "forkserver" in multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if forkserver else "spawn")
    if forkserver:
        ctx.set_forkserver_preload([__name__])
    with ctx.Pool(BATCHES, initializer=_share, initargs=(ctx.Barrier(BATCHES),)) as workers:
        yield workers


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """The rows one batch alone stores, and the task results it computed."""
    db = tmp_path_factory.mktemp("alone") / "alone.sqlite"
    executor = Replay()
    with open_store(db) as store:
        run_batch(experiments(), store, executor, progress=False)
    return rows(db), executor.recorded


@pytest.mark.slow
@pytest.mark.parametrize("repetition", range(10))
def test_four_batches_at_once_on_one_fresh_database(tmp_path, pool, alone, repetition):
    expected, recorded = alone
    db = tmp_path / "shared.sqlite"
    errors = pool.starmap(batch, [(str(db), i, recorded) for i in range(BATCHES)])
    assert errors == [None] * BATCHES
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == len(SCENARIOS)
        assert con.execute("SELECT COUNT(*) FROM trajectories").fetchone()[0] == len(SCENARIOS)
    assert len(expected) == 4 and rows(db) == expected  # every run exactly once, with the same values
