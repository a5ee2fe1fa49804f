"""The experiments database (SQLite), after OMPL's benchmark database.

Tables: ``experiments`` (one per distinct configuration: scenario content, parameters,
package version, host), ``trajectories`` (one planned raw path per planner seed) and
``runs`` (one shortcut + minimise per trajectory and repeat seed), and ``flights`` (one
simulated flight per reliability run). Every row is committed as soon as it is known;
uniqueness constraints make a resumed or concurrent batch skip what is done instead of
duplicating it. WAL journal and a busy timeout let several batches share one file; opening
one that other batches are creating at the same moment waits for them (:func:`connect`).
"""

from __future__ import annotations

import json
import random
import socket
import sqlite3
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable

from swarmpath import __version__
from swarmpath.errors import SwarmpathError

SCHEMA = """
CREATE TABLE IF NOT EXISTS experiments (
    id INTEGER PRIMARY KEY,
    key TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL,
    scenario TEXT NOT NULL,
    scenario_text TEXT NOT NULL,
    config TEXT NOT NULL,
    version TEXT NOT NULL,
    host TEXT NOT NULL,
    created TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS trajectories (
    id INTEGER PRIMARY KEY,
    experiment_id INTEGER NOT NULL REFERENCES experiments(id),
    trajectory INTEGER NOT NULL,
    plan_seed INTEGER NOT NULL,
    status TEXT NOT NULL,
    message TEXT,
    raw_path TEXT,
    final_path TEXT,
    original_length REAL,
    raw_configurations INTEGER,
    plan_iterations INTEGER,
    plan_nodes INTEGER,
    plan_checks INTEGER,
    plan_time REAL,
    coverage REAL,
    coverage_value REAL,
    created TEXT NOT NULL,
    UNIQUE (experiment_id, trajectory)
);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY,
    experiment_id INTEGER NOT NULL REFERENCES experiments(id),
    trajectory INTEGER NOT NULL,
    repeat INTEGER NOT NULL,
    plan_seed INTEGER NOT NULL,
    smooth_seed INTEGER NOT NULL,
    status TEXT NOT NULL,
    message TEXT,
    original_length REAL,
    raw_configurations INTEGER,
    shortcut_configurations INTEGER,
    shortcut_length REAL,
    minimised_configurations INTEGER,
    minimised_length REAL,
    lower_bound REAL,
    lower_bound_ideal_end REAL,
    coverage REAL,
    coverage_value REAL,
    feasible INTEGER,
    plan_time REAL,
    shortcut_time REAL,
    minimising_time REAL,
    wall_time REAL,
    final_path TEXT,
    created TEXT NOT NULL,
    UNIQUE (experiment_id, trajectory, repeat)
);
CREATE TABLE IF NOT EXISTS flights (
    id INTEGER PRIMARY KEY,
    experiment_id INTEGER NOT NULL REFERENCES experiments(id),
    trajectory INTEGER NOT NULL,
    profile TEXT NOT NULL,
    repeat INTEGER NOT NULL,
    plan_seed INTEGER NOT NULL,
    sim_seed INTEGER NOT NULL,
    status TEXT NOT NULL,
    message TEXT,
    disturbance TEXT,
    duration REAL,
    success INTEGER,
    violations INTEGER,
    first_violation TEXT,
    planned_min_separation REAL,
    flown_min_separation REAL,
    localized_share REAL,
    min_clearance REAL,
    max_tracking_error REAL,
    wall_time REAL,
    created TEXT NOT NULL,
    UNIQUE (experiment_id, trajectory, profile, repeat)
);
"""


#: Columns added since the first schema, per table: (name, SQL type). A database made
#: before them gets them on opening (NULL in old rows), so it stays readable and writable.
ADDED_COLUMNS = {
    "runs": (("lower_bound_ideal_end", "REAL"),),
    # the least slack of each rule flown and planned (metrics.slacks_at), for `robust`
    "flights": tuple((f"{kind}{name}", "REAL") for kind in ("", "planned_")
                     for name in ("clearance", "separation_slack", "range_slack")),
    # the safety margins a trajectory was planned with (JSON), for `robust`
    "trajectories": (("margins", "TEXT"),),
}

BUSY_TIMEOUT_S = 60.0  # how long a batch waits for the others before giving up on the database


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def connect(path: Path) -> sqlite3.Connection:
    """A connection to ``path`` in WAL mode with the schema created, waiting for other openers.

    The busy timeout makes statements wait while another connection writes, with one
    exception that bites when several batches create a database together: switching the
    journal to WAL first reads the file header and then needs the write lock, and SQLite
    refuses that upgrade of a read lock at once (SQLITE_BUSY, busy handler not called, since
    two connections doing the same would deadlock). So that switch is retried with backoff.
    It is a no-op once the file is in WAL mode (the mode is stored in the file).
    """
    db = sqlite3.connect(path, timeout=BUSY_TIMEOUT_S, isolation_level=None)  # autocommit
    try:
        deadline = time.monotonic() + BUSY_TIMEOUT_S
        delay = 0.005
        while True:
            try:
                db.execute("PRAGMA journal_mode=WAL").fetchone()
                break
            except sqlite3.OperationalError as exc:
                if exc.sqlite_errorcode & 0xFF != sqlite3.SQLITE_BUSY or time.monotonic() + delay > deadline:
                    raise
            time.sleep(delay * random.uniform(0.5, 1.5))  # jitter: openers that collided do not retry in step
            delay = min(2 * delay, 0.2)
        # One write transaction for the whole schema and its migration: BEGIN IMMEDIATE
        # takes the write lock up front (waiting for it, busy timeout), so no opener sees a
        # half-made schema, none needs to upgrade a read lock midway, and the columns one
        # opener finds missing are still missing when it adds them. Closing on error rolls it back.
        db.execute("BEGIN IMMEDIATE")
        for statement in SCHEMA.split(";"):
            if statement.strip():
                db.execute(statement)
        for table, columns in ADDED_COLUMNS.items():
            have = {row[1] for row in db.execute(f"PRAGMA table_info({table})")}
            for name, kind in columns:
                if name not in have:
                    db.execute(f"ALTER TABLE {table} ADD COLUMN {name} {kind}")
        db.execute("COMMIT")
    except BaseException:
        db.close()
        raise
    return db


class Store:
    """One experiments database file; open with :func:`open_store`."""

    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            self.db = connect(self.path)
        except sqlite3.DatabaseError as exc:
            if "not a database" in str(exc):
                raise SwarmpathError(f"{self.path}: not a usable SQLite database ({exc})") from None
            raise SwarmpathError(f"{self.path}: cannot open the results database ({exc})") from None
        self.db.row_factory = sqlite3.Row

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ writing

    def experiment(self, *, key: str, kind: str, scenario: str, scenario_text: str, config: dict) -> int:
        """The id of the experiment with this key, created on first use."""
        self.db.execute(
            "INSERT OR IGNORE INTO experiments (key, kind, scenario, scenario_text, config, version, host, created)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (key, kind, scenario, scenario_text, json.dumps(config, sort_keys=True), __version__, socket.gethostname(), now()),
        )
        return int(self.db.execute("SELECT id FROM experiments WHERE key = ?", (key,)).fetchone()[0])

    def insert(self, table: str, row: dict[str, Any]) -> bool:
        """Insert one row and commit it; False if an equal key is already there (skipped)."""
        row = {**row, "created": now()}
        names = ", ".join(row)
        marks = ", ".join("?" for _ in row)
        cur = self.db.execute(f"INSERT OR IGNORE INTO {table} ({names}) VALUES ({marks})", list(row.values()))
        return cur.rowcount == 1

    def insert_many(self, table: str, rows: list[dict[str, Any]]) -> int:
        """Insert rows in one transaction (all or none); returns how many were new."""
        if not rows:
            return 0
        stamp = now()
        names = list(rows[0]) + ["created"]
        sql = f"INSERT OR IGNORE INTO {table} ({', '.join(names)}) VALUES ({', '.join('?' for _ in names)})"
        with self.db:  # BEGIN ... COMMIT
            self.db.execute("BEGIN IMMEDIATE")
            before = self.db.total_changes
            self.db.executemany(sql, [[*r.values(), stamp] for r in rows])
            return self.db.total_changes - before

    # ------------------------------------------------------------------ reading

    def done(self, table: str, experiment_id: int, columns: Iterable[str]) -> set[tuple]:
        cols = ", ".join(columns)
        rows = self.db.execute(f"SELECT {cols} FROM {table} WHERE experiment_id = ?", (experiment_id,))
        return {tuple(r) for r in rows}

    def rows(self, sql: str, params: tuple = ()) -> list[sqlite3.Row]:
        return list(self.db.execute(sql, params))


def open_store(path: str | Path, *, must_exist: bool = False) -> Store:
    """Open (or create) the database at ``path``, with a one-line error if it cannot be."""
    path = Path(path)
    if must_exist and not path.exists():
        raise SwarmpathError(f"{path}: no such results database")
    if not path.parent.exists():
        raise SwarmpathError(f"{path}: folder {path.parent} does not exist")
    if path.exists() and path.is_dir():
        raise SwarmpathError(f"{path}: is a folder, not a database file")
    return Store(path)
