"""`swarmpath view`: one self-contained page; opened in headless Chromium, the team moves
with the slider (screenshots differ where the MAVs are), play advances time, the readout
names the closest pair and the least clearance, ids show (all of them at 50 MAVs once
zoomed), the mouse zooms and pans, the time lives in the URL, an infeasible plan is shown
with the checker's violations marked at their place and time; no console error, no
request beyond the file itself. A flight of another scenario or team is refused."""

import io
import json
import os
import re

import numpy as np
import pytest
import shapely

import swarmpath
from conftest import ROOT
from swarmpath.cli import main
from swarmpath.errors import SwarmpathError
from swarmpath.geometry.feasibility import FeasibilityChecker
from swarmpath.plans import load_plan, save_plan
from swarmpath.scenario.io import load_scenario, scenario_from_mapping
from swarmpath.simulation.flight import Flight, save_flight
from swarmpath.timing.schedule import schedule

from browser import Browser, find_chromium

CORRIDOR = ROOT / "swarmpath" / "scenarios" / "corridor.yaml"
FOREST = ROOT / "swarmpath" / "scenarios" / "forest.yaml"
EXAMPLE = ROOT / "swarmpath" / "examples" / "corridor-plan.json"
#: A team of 50 in a 0.6 m grid, flown straight across an open map: ids crowd at full view.
GRID = {
    "name": "grid-50",
    "world": {"bounds": [0, 0, 60, 40], "obstacles": [[[40, 5], [45, 5], [45, 10], [40, 10]]],
              "goal_areas": [[[48, 28], [58, 28], [58, 38], [48, 38]]]},
    "team": {"start": [[2 + 0.6 * (i % 10), 2 + 0.6 * (i // 10)] for i in range(50)]},
    "constraints": {"min_separation": 0.5, "max_range": 1.0},
}


def fake_flight(path, n, offset=0.3):
    """A flight that sways off the timed ``path`` (a TimedPath) along x."""
    t = np.arange(int(path.duration / 0.01) + 1) * 0.01
    planned = np.concatenate([path.evaluate(t), np.full((len(t), n, 1), 2.0)], axis=-1)
    flown = planned + offset * np.sin(t / 3)[:, None, None] * np.array([1.0, 0.0, 0.0])
    return Flight(t=t, positions=flown, planned=planned, velocities=np.zeros_like(planned),
                  lost_at=np.full(n, np.inf), meta={"vehicle": "crazyflie"})


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The corridor example, timed, with a made-up flight: its page."""
    d = tmp_path_factory.mktemp("view")
    scenario = load_scenario(CORRIDOR)
    plan, result, _ = schedule(load_plan(EXAMPLE, scenario), FeasibilityChecker(scenario), profile="smooth")
    save_plan(d / "plan.json", plan)
    save_flight(d / "flight", fake_flight(result.path, 3), {"scenario": "corridor"})
    out = d / "page.html"
    assert main(["view", str(CORRIDOR), str(d / "plan.json"), "--flight", str(d / "flight"), "--out", str(out)]) == 0
    return out, scenario, result.path


def bad_plan(d):
    """The corridor example with MAV 2 inside an obstacle at configuration 1 and MAVs 0, 1
    0.45 m apart at configuration 3: infeasible, by two rules at two places."""
    doc = json.loads(EXAMPLE.read_text())
    W = np.array(doc["waypoints"])
    W[1, 2] = [12.6, 3.8]
    W[3, 1] = [15.2, 9.6]
    doc["waypoints"] = W.tolist()
    (d / "bad.json").write_text(json.dumps(doc))
    return d / "bad.json", W


@pytest.fixture(scope="module")
def infeasible(tmp_path_factory):
    d = tmp_path_factory.mktemp("infeasible")
    file, W = bad_plan(d)
    out = d / "bad.html"
    import contextlib

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        # stop keeps the team on the segments, through the bad configurations (snap, the
        # default, rounds those corners and may miss them)
        code = main(["view", str(CORRIDOR), str(file), "--out", str(out), "--profile", "stop"])
    return out, file, W, code, err.getvalue()


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    scenario = scenario_from_mapping(GRID)
    W = np.stack([scenario.team.start, scenario.team.start + [20.0, 15.0]])
    out = swarmpath.view(scenario, W, tmp_path_factory.mktemp("grid") / "grid.html")
    return out, scenario


def data_of(html: str) -> dict:
    blob = re.search(r'<script type="application/json" id="replay-0">(.*?)</script>', html, re.S).group(1)
    return json.loads(blob)


def clearance_oracle(scenario, q):
    """Each centre's distance to the bounds' edges or an obstacle's boundary, negative
    inside an obstacle (shapely, point by point), minus mav_radius: (n,) m."""
    xmin, ymin, xmax, ymax = scenario.world.bounds
    obstacles = [shapely.Polygon(o) for o in scenario.world.obstacles]
    out = []
    for x, y in q:
        p = shapely.Point(x, y)
        d = min(x - xmin, xmax - x, y - ymin, ymax - y)
        for o in obstacles:
            d = min(d, -o.exterior.distance(p) if o.contains(p) else o.distance(p))
        out.append(d - scenario.team.mav_radius)
    return np.array(out)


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
    assert data["marks"] == [] and data["marks_total"] == 0  # feasible plan, clean flight


def test_each_frame_carries_its_closest_pair_and_least_clearance(page, infeasible):
    for file, scenario in ((page[0], page[1]), (infeasible[0], page[1])):
        data = data_of(file.read_text())
        I, J = data["pairs"]
        for tr in data["tracks"]:
            m = len(tr["t"])
            P = np.array(tr["P"]).reshape(m, data["n"], 2)
            d = np.linalg.norm(P[:, I] - P[:, J], axis=-1)
            frames = np.arange(m)
            assert np.allclose(d[frames, tr["pair"]], d.min(axis=1), atol=2e-3)  # positions are rounded to 1 mm
            assert np.allclose(tr["closest"], d.min(axis=1), atol=2e-3)
            for k in range(0, m, 37):
                c = clearance_oracle(scenario, P[k])
                assert abs(tr["clear"][k] - c.min()) <= 2e-3
                assert c[tr["clear_mav"][k]] <= c.min() + 2e-3
                to = np.array(tr["clear_to"][2 * k:2 * k + 2])  # the point it is measured to
                assert abs(np.linalg.norm(P[k, tr["clear_mav"][k]] - to) - abs(c.min())) <= 3e-3


def test_an_infeasible_plan_is_shown_with_the_checkers_violations(infeasible, page):
    file, plan_file, W, code, err = infeasible
    scenario, path = page[1], page[2]
    assert code == 0 and file.exists()
    assert f"{plan_file}: the waypoint path is infeasible (4 violations, first: obstacles: MAV 2" in err
    assert "the timed trajectory is infeasible" in err
    data = data_of(file.read_text())
    found = FeasibilityChecker(scenario).violations(W)
    waypoints = [m for m in data["marks"] if m["source"] == "waypoints"]
    assert [(m["rule"], m["mavs"], m["text"]) for m in waypoints] == [(v.rule, list(v.mavs), str(v)) for v in found]
    assert {m["rule"] for m in data["marks"] if m["source"] == "trajectory"} == {"obstacles", "separation"}
    plan = data["tracks"][0]
    t = np.array(plan["t"])
    P = np.array(plan["P"]).reshape(len(t), 3, 2)
    for m, v in zip(waypoints, found):
        assert np.allclose(m["place"], v.place, atol=1e-3)
        # at the mark's time the team is where the checker's record puts it (the page's frame nearest it)
        k = int(np.argmin(np.abs(t - m["t"])))
        q = W[v.index] + v.s * (W[v.index + 1] - W[v.index])
        assert np.abs(P[k] - q).max() <= 0.06  # a frame is 0.05 s, at most 2 m/s apart
        if v.rule == "separation":
            assert abs(np.linalg.norm(P[k, 0] - P[k, 1]) - float(v.detail.split()[1])) <= 0.06


def test_a_flight_of_another_scenario_or_team_is_refused(page, tmp_path, capsys):
    file, scenario, path = page
    plan = file.parent / "plan.json"
    other = fake_flight(path, 3)
    moved = Flight(t=other.t, positions=other.positions, planned=other.planned + [1.0, 0.0, 0.0],
                   velocities=other.velocities, lost_at=other.lost_at, meta={})
    save_flight(tmp_path / "team", moved, {"scenario": "corridor"})
    save_flight(tmp_path / "named", other, {"scenario": "forest"})
    forest = load_scenario(FOREST)
    for folder, expect in (("team", "flight.npz: a flight of another team: its planned start is 1 m from team.start"),
                           ("named", "flight.json: a flight of scenario 'forest', not of")):
        out = tmp_path / f"{folder}.html"
        assert main(["view", str(CORRIDOR), str(plan), "--flight", str(tmp_path / folder), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"swarmpath: error: {tmp_path / folder / expect.split(':')[0]}") and expect in err
        assert "\n" not in err and not out.exists()
    if forest.n != 3:  # another team size: named too
        with pytest.raises(SwarmpathError, match=f"a flight of 3 MAVs, but .* has {forest.n}"):
            swarmpath.view(forest, np.stack([forest.team.start] * 2), tmp_path / "x.html", flight=other)
    with pytest.raises(SwarmpathError, match="the flight: a flight of another team"):
        swarmpath.view(scenario, load_plan(plan, scenario), tmp_path / "api.html", flight=moved)
    assert not (tmp_path / "api.html").exists()


# ---------------------------------------------------------------------------- in Chromium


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


def shot(browser):
    Image = pytest.importorskip("PIL.Image")
    return np.asarray(Image.open(io.BytesIO(browser.screenshot())).convert("RGB"), dtype=int)


def patch(img, x, y, r=6):
    return img[int(y) - r:int(y) + r + 1, int(x) - r:int(x) + r + 1]


def on_page(browser, x, y):
    """The page pixel of map pixel (x, y) of the first viewer."""
    box = browser.evaluate("(() => { const b = swarmpath.viewers[0].mapCanvas.getBoundingClientRect(); return [b.left, b.top]; })()")
    return box[0] + x, box[1] + y


def set_time(browser, t):
    return browser.evaluate(f"""(() => {{
        const v = swarmpath.viewers[0];
        v.slider.value = String({t});
        v.slider.dispatchEvent(new Event('input'));
        return v.time; }})()""")


def test_browser_moves_the_team_with_the_slider(page, browser, tmp_path):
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
        shots.append(shot(browser))
        where.append([(state["left"] + x, state["top"] + y) for x, y in state["px"]])
    a, b = shots
    assert a.shape == b.shape and a.shape[0] > 400
    for positions in where:  # where the MAVs are at either time, the pictures differ
        for x, y in positions:
            assert np.abs(patch(a, x, y) - patch(b, x, y)).sum() > 1000, (x, y)
    # far from every MAV, the map is the same (the bottom-left corner of the map, above the axis)
    corner = browser.evaluate("(() => { const v = swarmpath.viewers[0]; const b = v.mapCanvas.getBoundingClientRect();"
                              " const [x, y] = v.toPixel(0.3, 19.7); return [b.left + x, b.top + y]; })()")
    assert np.array_equal(patch(a, *corner), patch(b, *corner))

    # play moves time forward by itself (waiting for it, not for a while)
    browser.evaluate("(() => { const v = swarmpath.viewers[0]; v.setTime(0); v.speed = 10; v.playButton.click(); })()")
    browser.wait_until("swarmpath.viewers[0].time > 0.5")
    browser.evaluate("swarmpath.viewers[0].playButton.click()")
    assert browser.evaluate("swarmpath.viewers[0].playing") is False

    assert browser.problems() == []
    assert {u for u in browser.requests() if not u.startswith("data:")} == {file.as_uri()}


def test_browser_names_the_closest_pair_and_the_least_clearance(page, browser):
    file, scenario, path = page
    browser.open(file.as_uri())
    data = data_of(file.read_text())
    I, J = data["pairs"]
    for frac in (0.1, 0.45, 0.8):
        t = set_time(browser, data["tracks"][0]["t"][-1] * frac)
        shown = browser.evaluate("swarmpath.viewers[0].readout()")
        cells = browser.evaluate("""Array.from(swarmpath.viewers[0].readoutTable.querySelectorAll('td'))
                                      .map(c => [c.className, c.dataset.track, c.textContent])""")
        for tr in data["tracks"]:
            m = len(tr["t"])
            k = int(np.searchsorted(tr["t"], t + 1e-9) - 1)
            P = np.array(tr["P"]).reshape(m, 3, 2)[k]
            d = np.linalg.norm(P[I] - P[J], axis=-1)
            c = clearance_oracle(scenario, P)
            got = shown[tr["label"]]
            assert got["frame"] == k
            assert abs(got["distance"] - d.min()) <= 2e-3 and abs(np.linalg.norm(P[got["pair"][0]] - P[got["pair"][1]]) - d.min()) <= 2e-3
            assert abs(got["clearance"] - c.min()) <= 2e-3 and c[got["clearanceMav"]] <= c.min() + 2e-3
            text = {cls.split()[0]: s for cls, track, s in cells if track == tr["label"]}
            assert text["sp-pair"] == f"MAVs {got['pair'][0]}, {got['pair'][1]}: {got['distance']:.3f} m"
            assert text["sp-clear"] == f"MAV {got['clearanceMav']}: {got['clearance']:.3f} m"
            assert text["sp-loc"] == f"{got['edges']} edges"
    assert browser.problems() == []


def test_browser_zooms_pans_and_shows_every_id_at_50_mavs(grid, browser):
    file, scenario = grid
    browser.open(file.as_uri())
    v = "swarmpath.viewers[0]"
    n = scenario.n
    assert browser.evaluate(f"{v}.labelsShown") < n  # 0.6 m apart at full view: ids would cover each other
    full = shot(browser)
    # dragging pans by the pointer's way, in metres at this zoom: the team to the middle
    left, top = on_page(browser, 0, 0)
    x0, y0 = (round(c) for c in on_page(browser, *browser.evaluate(f"{v}.toPixel(4.7, 3.35)")))  # events carry whole pixels
    x, y = (round(c) for c in on_page(browser, *browser.evaluate(f"[46 + {v}.plotW / 2, 10 + {v}.plotH / 2]")))
    before, scale = browser.evaluate(f"[{v}.center, {v}.scale]")
    browser.drag((x0, y0), (x, y))
    after = browser.wait_until(f"{v}.center[0] !== {before[0]} && {v}.center")
    assert np.allclose([before[0] - after[0], after[1] - before[1]], [(x - x0) / scale, (y - y0) / scale], atol=1e-9)
    # the mouse wheel zooms around the pointer: the world point under it stays put
    under = browser.evaluate(f"{v}.toWorld({x - left}, {y - top})")
    for _ in range(4):
        browser.mouse("mouseWheel", x, y, deltaY=-240)
    zoom = browser.wait_until(f"{v}.zoom > 4 && {v}.zoom")
    assert np.allclose(browser.evaluate(f"{v}.toWorld({x - left}, {y - top})"), under, atol=1e-9)
    inside = browser.evaluate(f"""(() => {{ const v = {v}; const P = v.positionsAt('plan', v.time);
        return P.filter(([x, y]) => {{ const [a, b] = v.toPixel(x, y);
          return a > 46 && a < 46 + v.plotW - 20 && b > 22 && b < 10 + v.plotH; }}).length; }})()""")
    assert inside == n and browser.evaluate(f"{v}.labelsShown") == n  # zoomed in, every id shows
    zoomed = shot(browser)
    assert np.abs(zoomed - full).sum() > 0
    # a label is drawn where its box is: ids off, that patch changes
    i, bx, by, bw, bh = browser.evaluate(f"{v}.labelBoxes[7]")
    lx, ly = on_page(browser, bx + bw / 2, by + bh / 2)
    box = browser.evaluate(f"(() => {{ const b = {v}.idsBox.getBoundingClientRect(); return [b.left + b.width / 2, b.top + b.height / 2]; }})()")
    browser.click(*box)
    assert browser.wait_until(f"{v}.showIds === false && {v}.labelsShown === 0")
    assert np.abs(patch(zoomed, lx, ly, 4) - patch(shot(browser), lx, ly, 4)).sum() > 500
    browser.click(*box)
    browser.wait_until(f"{v}.showIds")
    # the buttons zoom about the middle; reset shows the whole map again
    browser.evaluate(f"{v}.zoomIn.click()")
    assert abs(browser.evaluate(f"{v}.zoom") - zoom * 1.6) < 1e-9
    browser.evaluate(f"{v}.resetButton.click()")
    assert browser.evaluate(f"{v}.zoom") == 1
    a, b, c, d = (round(x) for x in browser.evaluate(f"(() => {{ const b = {v}.mapCanvas.getBoundingClientRect(); return [b.left, b.top, b.right, b.bottom]; }})()"))
    assert np.array_equal(shot(browser)[b:d, a:c], full[b:d, a:c])  # the map as it was
    assert browser.problems() == []


def test_browser_keeps_the_time_in_the_url(page, browser):
    file, _, _ = page
    browser.open(file.as_uri() + "#t=12.5")
    assert browser.evaluate("swarmpath.viewers[0].time") == 12.5
    assert browser.evaluate("swarmpath.viewers[0].slider.value") == "12.5"
    t = set_time(browser, 20.3)
    assert browser.wait_until(f"location.hash === '#t={t:.2f}'")
    browser.evaluate("location.hash = '#t=3'")  # edited by hand: the page follows
    assert browser.wait_until("swarmpath.viewers[0].time === 3")
    assert browser.problems() == []


def test_browser_marks_an_infeasible_plan_where_and_when(infeasible, browser):
    file = infeasible[0]
    browser.open(file.as_uri())
    v = "swarmpath.viewers[0]"
    marks = browser.evaluate(f"{v}.marks")
    assert browser.evaluate("document.querySelector('.sp-banner').textContent").startswith("INFEASIBLE PLAN")
    end = browser.evaluate(f"{v}.end")
    quiet = max(np.linspace(0, end, 200), key=lambda t: min(abs(t - m["t"]) for m in marks))  # far from every mark
    set_time(browser, quiet)
    assert browser.evaluate(f"{v}.activeMarks().length") == 0
    unlit = shot(browser)

    def crimson(img, x, y):  # pixels of the lit mark's ring (radius 13 px), crimson (220, 20, 60)
        yy, xx = np.mgrid[-16:17, -16:17]
        ring = (np.hypot(xx, yy) >= 12) & (np.hypot(xx, yy) <= 14)
        px = img[int(y) - 16:int(y) + 17, int(x) - 16:int(x) + 17][ring]
        return int((np.abs(px - [220, 20, 60]).sum(axis=1) < 90).sum())

    for m in marks[:1] + [x for x in marks if x["rule"] == "separation"][:1]:
        # the list item takes the slider there; the mark lights up at its place
        browser.evaluate(f"{v}.markItems[{marks.index(m)}].click()")
        assert browser.evaluate(f"{v}.time") == m["t"]
        assert m in browser.evaluate(f"{v}.activeMarks()")
        assert browser.evaluate(f"{v}.markItems[{marks.index(m)}].classList.contains('sp-lit')")
        assert browser.wait_until(f"location.hash === '#t={m['t']:.2f}'")
        x, y = on_page(browser, *browser.evaluate(f"{v}.toPixel({m['place'][0]}, {m['place'][1]})"))
        assert crimson(shot(browser), x, y) > crimson(unlit, x, y) + 20  # (other marks' crosses may be near)
        assert m["rule"] in browser.evaluate(f"{v}.nowMarks.textContent")
    assert browser.problems() == []


def test_a_flight_that_broke_the_rules_is_marked_with_the_judges_episodes(page, tmp_path):
    from swarmpath.simulation import judge

    file, scenario, path = page
    swerving = fake_flight(path, 3, offset=2.5)  # 2.5 m sways: into the corridor's walls and out
    report = judge(swerving, FeasibilityChecker(scenario), scenario)
    assert report.violations
    out = swarmpath.view(scenario, load_plan(file.parent / "plan.json", scenario), tmp_path / "swerve.html", flight=swerving)
    data = data_of(out.read_text())
    flown = [m for m in data["marks"] if m["source"] == "flight"]
    assert sorted((m["rule"], m["mavs"], m["t"], m["until"], m["text"]) for m in flown) == sorted(
        (v.rule, list(v.mavs), round(v.time, 3), round(v.until, 3), str(v)) for v in report.violations)
    assert all(m["source"] == "flight" for m in data["marks"])  # the plan itself is feasible
