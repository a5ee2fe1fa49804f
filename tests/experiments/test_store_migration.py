"""A database made before a column was added stays readable and writable (store.ADDED_COLUMNS)."""

import concurrent.futures as cf
import json
import sqlite3

from swarmpath.experiments import store as store_module
from swarmpath.experiments.report import summary, table_51
from swarmpath.experiments.store import open_store

OLD_RUN = {"experiment_id": 1, "trajectory": 0, "repeat": 0, "plan_seed": 0, "smooth_seed": 1, "status": "ok",
           "original_length": 12.0, "shortcut_configurations": 3, "minimised_length": 10.0, "lower_bound": 9.5,
           "minimising_time": 0.1, "feasible": 1, "created": "then"}


def old_database(path):
    """The schema without the added columns, one experiment and one run in it."""
    schema = store_module.SCHEMA
    for columns in store_module.ADDED_COLUMNS.values():
        for name, kind in columns:
            schema = schema.replace(f"    {name} {kind},\n", "")
    with sqlite3.connect(path) as con:
        con.executescript(schema)
        con.execute("INSERT INTO experiments (key, kind, scenario, scenario_text, config, version, host, created)"
                    " VALUES ('k', 'smoothing', 'forest', '', ?, '0', 'h', 'then')", (json.dumps({"seed": 0}),))
        con.execute("INSERT INTO trajectories (experiment_id, trajectory, plan_seed, status, created)"
                    " VALUES (1, 0, 0, 'ok', 'then')")
        con.execute(f"INSERT INTO runs ({', '.join(OLD_RUN)}) VALUES ({', '.join('?' * len(OLD_RUN))})", list(OLD_RUN.values()))
        assert "lower_bound_ideal_end" not in {r[1] for r in con.execute("PRAGMA table_info(runs)")}


def test_old_database_gains_the_columns_and_reports(tmp_path):
    db = tmp_path / "old.sqlite"
    old_database(db)
    with open_store(db) as store:
        row = store.rows("SELECT * FROM runs")[0]
        assert row["lower_bound_ideal_end"] is None and row["minimised_length"] == 10.0
        header, rows = summary(store)
        ideal = header.index("length / ideal-end bound")
        assert rows[0][ideal] == "-" and rows[0][header.index("length / lower bound")].startswith("1.053")
        assert table_51(store, 1, 0)[1][0][-1] == "-"
        assert store.insert("runs", {**OLD_RUN, "repeat": 1, "lower_bound_ideal_end": 8.0, "created": None})
        header, rows = summary(store)
        assert rows[0][ideal].startswith("1.250")  # only the new row has the bound


def test_many_openers_migrate_an_old_database_once(tmp_path):
    db = tmp_path / "old.sqlite"
    old_database(db)

    def open_and_count(_):
        with open_store(db) as store:
            return len(store.rows("SELECT lower_bound_ideal_end FROM runs"))

    with cf.ThreadPoolExecutor(6) as pool:
        assert list(pool.map(open_and_count, range(6))) == [1] * 6
    with sqlite3.connect(db) as con:
        names = [r[1] for r in con.execute("PRAGMA table_info(runs)")]
        assert names.count("lower_bound_ideal_end") == 1
        assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
