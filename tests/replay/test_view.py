"""`swarmpath view`: one self-contained page; opened in headless Chromium, the team moves
with the slider (screenshots differ where the MAVs are), play advances time, no console
error, no request beyond the file itself."""

import io
import json
import os
import re

import numpy as np
import pytest

from conftest import ROOT
from swarmpath.cli import main
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plan import load_plan, save_plan
from swarmpath.scenario.io import load_scenario
from swarmpath.simulation.flight import Flight, save_flight
from swarmpath.timing.schedule import schedule

from browser import Browser, find_chromium

CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"
EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The corridor example, timed, with a made-up flight: its page."""
    d = tmp_path_factory.mktemp("view")
    scenario = load_scenario(CORRIDOR)
    plan, result, _ = schedule(load_plan(EXAMPLE, scenario), FeasibilityChecker(scenario), profile="smooth")
    save_plan(d / "plan.json", plan)
    path = result.path
    t = np.arange(int(path.duration / 0.01) + 1) * 0.01
    planned = np.concatenate([path.evaluate(t), np.full((len(t), 3, 1), 2.0)], axis=-1)
    flown = planned + 0.3 * np.sin(t / 3)[:, None, None] * np.array([1.0, 0.0, 0.0])
    save_flight(d / "flight", Flight(t=t, positions=flown, planned=planned, velocities=np.zeros_like(planned),
                                     lost_at=np.full(3, np.inf), meta={"vehicle": "crazyflie"}))
    out = d / "page.html"
    assert main(["view", str(CORRIDOR), str(d / "plan.json"), "--flight", str(d / "flight"), "--out", str(out)]) == 0
    return out, scenario, path


def data_of(html: str) -> dict:
    blob = re.search(r'<script type="application/json" id="replay-0">(.*?)</script>', html, re.S).group(1)
    return json.loads(blob)


def test_page_is_self_contained_and_carries_the_plan(page):
    file, scenario, path = page
    html = file.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)  # no CDN, no remote file
    assert "<script src" not in html and "<link rel=\"stylesheet\"" not in html
    data = data_of(html)
    plan, flight = data["tracks"]
    assert (plan["label"], flight["label"]) == ("plan", "flight")
    t = np.array(plan["t"])
    P = np.array(plan["P"]).reshape(len(t), 3, 2)
    assert np.abs(P - path.evaluate(t)).max() <= 5e-4  # millimetres
    assert data["constraints"] == {"min_separation": 0.5, "max_range": 4.0, "localization": "connected"}
    # every edge run covers frames where the pair is within range, and nothing else
    on = np.zeros((len(t), 3), dtype=bool)
    for p, a, b in plan["edges"]:
        on[a:b, p] = True
    I, J = np.triu_indices(3, k=1)
    assert np.array_equal(on, np.linalg.norm(P[:, I] - P[:, J], axis=-1) <= 4.0 + 1e-3)


@pytest.fixture(scope="module")
def browser():
    exe = find_chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing: .ci/run installs Debian's chromium package")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    b = Browser(exe)
    yield b
    b.close()


def test_browser_moves_the_team_with_the_slider(page, browser, tmp_path):
    Image = pytest.importorskip("PIL.Image")
    file, scenario, path = page
    browser.open(file.as_uri())
    shots, where = [], []
    for frac in (0.2, 0.6):
        state = browser.evaluate(f"""(() => {{
            const v = swarmpath.viewers[0];
            v.slider.value = String(v.end * {frac});
            v.slider.dispatchEvent(new Event('input'));
            const box = v.mapCanvas.getBoundingClientRect();
            const px = v.positionsAt('plan', v.time).map(([x, y]) => v.toPixel(x, y));
            return {{time: v.time, left: box.left, top: box.top, px, clock: v.clock.textContent}};
        }})()""")
        assert state["clock"].startswith(f"t = {state['time']:.2f} s")
        shots.append(np.asarray(Image.open(io.BytesIO(browser.screenshot())).convert("RGB"), dtype=int))
        where.append([(state["left"] + x, state["top"] + y) for x, y in state["px"]])
        Image.fromarray(shots[-1].astype(np.uint8)).save(tmp_path / f"view-{frac}.png")
    a, b = shots
    assert a.shape == b.shape and a.shape[0] > 400

    def patch(img, x, y, r=6):
        return img[int(y) - r:int(y) + r + 1, int(x) - r:int(x) + r + 1]

    for positions in where:  # where the MAVs are at either time, the pictures differ
        for x, y in positions:
            assert np.abs(patch(a, x, y) - patch(b, x, y)).sum() > 1000, (x, y)
    # far from every MAV, the map is the same (the bottom-right corner of the map)
    corner = browser.evaluate("(() => { const v = swarmpath.viewers[0]; const b = v.mapCanvas.getBoundingClientRect();"
                              " return [b.right - 20, b.bottom - 20]; })()")
    assert np.array_equal(patch(a, *corner), patch(b, *corner))

    # play moves time forward by itself
    browser.evaluate("(() => { const v = swarmpath.viewers[0]; v.setTime(0); v.speed = 10; v.playButton.click(); })()")
    browser.evaluate("new Promise(r => setTimeout(r, 600))")
    moved = browser.evaluate("(() => { const v = swarmpath.viewers[0]; const t = v.time; v.playButton.click(); return t; })()")
    assert moved > 0.5

    assert browser.problems() == []
    assert {u for u in browser.requests() if not u.startswith("data:")} == {file.as_uri()}
