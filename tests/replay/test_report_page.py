"""`swarmpath report --html`: one self-contained page with the tables, the figures and a
replay of the stored plan; it opens in headless Chromium with no console error."""

import json
import re

import numpy as np
import pytest

from conftest import ROOT
from swarmpath.cli import main
from swarmpath.experiments.executors import InlineExecutor
from swarmpath.experiments.runner import Experiment, run_batch
from swarmpath.experiments.store import open_store

from browser import Browser, find_chromium

FOREST = ROOT / "swarmpath" / "scenarios" / "forest.yaml"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    pytest.importorskip("matplotlib")
    d = tmp_path_factory.mktemp("report")
    db = d / "r.sqlite"
    with open_store(db) as store:
        run_batch([Experiment(label=str(FOREST), scenario_text=FOREST.read_text(), trajectories=1, repeats=2)],
                  store, InlineExecutor(), progress=False)
    assert main(["report", str(db), "--out", str(d / "out"), "--html"]) == 0
    with open_store(db) as store:
        final = json.loads(store.rows("SELECT final_path FROM runs WHERE repeat = 0")[0][0])
    return d / "out" / "report.html", np.array(final)


def test_report_page_holds_tables_figures_and_the_stored_plan(report):
    file, W = report
    html = file.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    assert "<table>" in html and "Shortcut and minimise" in html
    assert html.count('src="data:image/png;base64,') >= 2
    blobs = re.findall(r'<script type="application/json" id="(replay-\d+)">(.*?)</script>', html, re.S)
    assert [k for k, _ in blobs] == ["replay-0"]
    data = json.loads(blobs[0][1])
    plan = data["tracks"][0]
    P = np.array(plan["P"]).reshape(len(plan["t"]), data["n"], 2)
    # the replay starts at the stored path's start and ends at its end (smooth profile rests there)
    assert np.abs(P[0] - W[0]).max() <= 5e-4 and np.abs(P[-1] - W[-1]).max() <= 5e-4
    assert data["title"].startswith("forest (smoothing, trajectory 0, repeat 0)")


def test_report_page_opens_without_error(report):
    exe = find_chromium()
    if exe is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    file, _ = report
    browser = Browser(exe)
    try:
        browser.open(file.as_uri())
        assert browser.evaluate("swarmpath.viewers.length") == 1
        assert browser.evaluate("Array.from(document.images).every(i => i.complete && i.naturalWidth > 0)")
        assert browser.problems() == []
    finally:
        browser.close()
