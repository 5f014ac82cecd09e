"""Occupancy over time and the pedestrian simulation (JuPedSim): the model, its files, the metrics, the command."""
from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

pytest.importorskip("jupedsim")

from panav.errors import InputError
from panav.occupancy import CalendarWarning, Meeting, clock, hhmm, load_occupancy, typical_day

ROOMS = [("office_1", "office", 18.0), ("office_2", "office", 30.0), ("conferenceRoom_1", "conferenceRoom", 30.0),
         ("WC_1", "WC", 6.0), ("pantry_1", "pantry", 12.0), ("hallway_1", "hallway", 40.0)]


def test_the_typical_day_is_seeded_and_its_people_follow_the_clock():
    a, b = typical_day(ROOMS, seed=4), typical_day(ROOMS, seed=4)
    assert a == b and a.seats == {"office_1": 2, "office_2": 3, "conferenceRoom_1": 12}
    assert a.present("office_2", clock("10:00")) == pytest.approx(3 * 0.85)
    assert a.present("office_2", clock("03:00")) == 0.0
    lunch = a.trips(clock("12:00"), clock("13:00"), seed=1)
    morning = a.trips(clock("10:00"), clock("11:00"), seed=1)
    assert sum(t.destination == "pantry_1" for t in lunch) > sum(t.destination == "pantry_1" for t in morning)
    assert all(clock("12:00") <= t.depart_s < clock("13:00") for t in lunch)
    assert a.trips(clock("12:00"), clock("13:00"), seed=1) == lunch  # the same seed, the same walks
    m = Meeting("conferenceRoom_1", clock("10:00"), clock("10:55"), 10)
    occ = a.with_meeting(m)
    out = [t for t in occ.trips(clock("10:55"), clock("11:00"), seed=2) if t.purpose == "meeting"]
    assert len(out) == 10 and all(t.origin == "conferenceRoom_1" for t in out)
    expected = [t for t in occ.expected_trips(clock("10:55"), clock("11:00")) if t.purpose == "meeting"]
    assert sum(t.weight for t in expected) == pytest.approx(10)
    assert hhmm(clock("10:55")) == "10:55"
    with pytest.raises(InputError, match="HH:MM"):
        clock("25 past ten")


def test_an_occupancy_file_and_a_calendar_replace_the_typical_meetings(tmp_path):
    (tmp_path / "board.ics").write_text(
        "BEGIN:VCALENDAR\r\nVERSION:2.0\r\nPRODID:-//test//EN\r\n"
        "BEGIN:VEVENT\r\nUID:1\r\nDTSTART:20261221T140000\r\nDTEND:20261221T143000\r\nSUMMARY:review\r\n"
        "LOCATION:Conference Room 1\r\nATTENDEE:mailto:a@x\r\nATTENDEE:mailto:b@x\r\nEND:VEVENT\r\n"
        "BEGIN:VEVENT\r\nUID:2\r\nDTSTART:20261221T150000\r\nDTEND:20261221T153000\r\nLOCATION:Mars\r\nEND:VEVENT\r\n"
        "END:VCALENDAR\r\n")
    (tmp_path / "occ.yaml").write_text(
        "seed: 2\nseats: {office_1: 4}\nmeetings:\n  - {room: conferenceRoom_1, start: '10:00', end: '10:55', "
        "people: 9}\ncalendars:\n  - {file: board.ics}\n")
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        occ = load_occupancy(tmp_path / "occ.yaml", ROOMS)
    assert any(isinstance(w.message, CalendarWarning) and "1 event(s) skipped" in str(w.message) for w in seen)
    assert occ.seats["office_1"] == 4 and occ.seed == 2
    assert [(m.room, hhmm(m.start_s), hhmm(m.end_s), m.people) for m in occ.meetings] == [
        ("conferenceRoom_1", "10:00", "10:55", 9), ("conferenceRoom_1", "14:00", "14:30", 3)]
    (tmp_path / "bad.yaml").write_text("meetings:\n  - {room: boardroom, start: '10:00', end: '11:00'}\n")
    with pytest.raises(InputError, match="no room named 'boardroom'"):
        load_occupancy(tmp_path / "bad.yaml", ROOMS)
    (tmp_path / "typo.yaml").write_text("meetngs: []\n")
    with pytest.raises(InputError, match="unknown key"):
        load_occupancy(tmp_path / "typo.yaml", ROOMS)


def test_an_encounter_is_counted_once_per_approach(small_mapdir):
    from panav.maps import load_bundle
    from panav.simulation import SimRun, sim_world, trip_cost

    world = sim_world(load_bundle(small_mapdir))
    hall = world.anchors[next(r for r, t in zip(world.rooms, world.types) if t == "hallway")]
    a = hall[0]
    ways = [np.array(v, float) for v in ((1, 0), (-1, 0), (0, 1), (0, -1))]
    u = next(v for v in ways if world.line_of_sight(a[None], (a + 2.6 * v)[None])[0])  # along the corridor
    F = 100
    t = np.arange(F) * 0.2
    robot = np.tile(a, (F, 1))
    person = np.full((F, 1, 2), np.nan, np.float32)
    person[10:20, 0] = a + 1.0 * u  # close, then gone, then close again: two approaches
    person[40:50, 0] = a + 1.5 * u
    person[50:60, 0] = a + 2.5 * u  # still within 3 m: the same approach
    person[60:70, 0] = a + 1.0 * u
    run = SimRun(t, robot, person, np.zeros((0, 2)), np.zeros(0, np.int32), 0.0, float(t[-1]), 1)
    cost = trip_cost(run, world, sigma_m=2.0)
    assert cost.encounters == 2
    assert cost.exposure_person_s == pytest.approx(40 * 0.2)
    assert cost.wait_s == pytest.approx(99 * 0.2)  # it never moved
    assert cost.p_risk_dynamic > 0


def test_the_simulated_floor_lies_where_the_map_is_whatever_its_cell(small_built, small_coarse_built):
    """A 4 cm bundle's coarse cells are 8 cm (two of its cells), not the 10 cm a 2 cm or 5 cm bundle gets: its
    walkable area, sight grid and anchors lie where the 2 cm bundle's do, not stretched by 10/8."""
    from panav.simulation import sim_world

    fine, coarse = sim_world(small_built.bundle), sim_world(small_coarse_built.bundle)
    assert fine.cell_m == pytest.approx(0.1) and coarse.cell_m == pytest.approx(0.08)
    assert np.allclose(fine.walkable.bounds, coarse.walkable.bounds, atol=0.15)
    assert coarse.walkable.area == pytest.approx(fine.walkable.area, rel=0.05)
    for room in fine.rooms:  # every anchor of the coarse floor is in its own room on the fine one
        pts = coarse.anchors[room]
        assert (np.asarray(fine.rooms)[fine.room_at(pts)] == room).all() if len(pts) else True


def test_a_path_that_starts_by_a_wall_sets_the_robot_down_clear_of_it(navigator_parts, monkeypatch):
    """The simulator refuses an agent nearer a wall than its radius: for a robot wider than the people's 0.25 m
    margin (0.3 m), a path whose first waypoint lies 0.26 m from the walkable area's edge still sets the robot down,
    and it arrives."""
    import shapely

    import panav.simulation.episode as episode
    from panav.simulation import simulate_segment
    from panav.simulation.episode import path_waypoints

    monkeypatch.setattr(episode, "robot_radius_m", 0.3)
    robot_radius_m = 0.3

    _, world, opts = navigator_parts
    path = opts.astar.path_xy
    ring = shapely.buffer(world.walkable, -0.26).exterior  # points 0.26 m from the edge
    at = ring.project(shapely.Point(*path[0]))
    lead = None
    for back in np.arange(0.0, 3.0, 0.25):  # a straight stretch of that line beside the path's start
        a, b = ring.interpolate(at - back), ring.interpolate(at - back + 2.0)
        cand = np.vstack([[a.x, a.y], [b.x, b.y], path])
        first = path_waypoints(cand)[0]
        if world.walkable.boundary.distance(shapely.Point(*first)) < robot_radius_m:
            lead = cand
            break
    assert lead is not None
    run = simulate_segment(world, [], {}, t0_s=36000.0, t_end_s=36300.0, robot_path_xy=lead, seed=0)
    assert np.isfinite(run.arrive_s)


def test_the_robot_passes_every_gap_the_planner_takes_it_through():
    """Two rooms joined by a 0.45 m gap: the planner's 0.2 m robot fits (0.4 m), so the simulated robot must pass it
    too, whatever the coarse walkable area's half-cell edges (a 0.3 m robot stood before it)."""
    import shapely

    from panav.occupancy.world import SimWorld
    from panav.planning.costmap import robot_radius_default
    from panav.simulation import simulate_segment
    from panav.simulation.episode import robot_radius_m

    gap = 0.45  # [m]
    walk = shapely.union_all([shapely.box(0, 0, 4, 4), shapely.box(4, 2 - gap / 2, 4.3, 2 + gap / 2),
                              shapely.box(4.3, 0, 8, 4)])
    inner = shapely.buffer(walk, -0.1)
    shapely.prepare(inner)
    world = SimWorld(walk, np.ones((40, 80), bool), (0.0, 0.0), np.zeros((40, 80), np.int32), ("a",), ("office",),
                     {"a": np.zeros((0, 2))}, {"a": np.zeros((0, 2))}, inner)
    assert 2 * robot_radius_m < gap and 2 * robot_radius_default <= gap
    run = simulate_segment(world, [], {}, t0_s=0.0, t_end_s=60.0, robot_path_xy=np.array([[1.0, 2.0], [7.0, 2.0]]))
    assert np.isfinite(run.arrive_s) and run.arrive_s < 20.0


def test_simulate_runs_every_policy_and_writes_its_results(small_mapdir, tmp_path, cli):
    eps = tmp_path / "episodes.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    code, out, err = cli("simulate", "--episodes", eps, "--runs", "2", "--scenarios", "meeting", "--depart-within",
                         "60", "--policies", "shortest,privacy-path,timed,replan,oracle,selector:privacy",
                         "-o", tmp_path / "S")
    assert code == 0, err
    res = json.loads((tmp_path / "S" / "results.json").read_text())
    rows = {r["policy"]: r for r in res["table"]}
    assert set(rows) == {"shortest", "privacy-path", "timed", "replan", "oracle", "selector:privacy"}
    runs = res["buildings"]["small"]["episodes"][0]["scenarios"]["meeting"]["runs"]
    assert len(runs) == 2 and all(r[p]["arrived"] for r in runs for p in rows)
    assert all(0 <= r["timed"]["chose_wait_s"] <= 60 for r in runs)
    assert (tmp_path / "S" / "results.png").read_bytes()[:4] == b"\x89PNG" and "| small |" in out
    assert (tmp_path / "S" / "replay_small_meeting.png").read_bytes()[:4] == b"\x89PNG"
    code, _, err = cli("simulate", "--episodes", eps, "--policies", "teleport", "-o", tmp_path / "T")
    assert code == 2 and "unknown policy: teleport" in err
    _replay_in_a_browser(tmp_path / "S" / "report.html")


def _replay_in_a_browser(report):
    """The simulation page's time slider moves every policy's robot and the people, with no script error."""
    import re
    import shutil

    text = report.read_text()
    data = json.loads(re.search(r'<script id="data" type="application/json">(.*?)</script>', text, re.S).group(1))
    rp = data["replays"][0]
    assert set(rp["robots"]) == {"shortest", "privacy-path", "timed", "replan", "oracle", "selector:privacy"}
    assert len(rp["t_s"]) >= 10 and all(len(tr) == len(rp["t_s"]) for tr in rp["robots"].values())
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        return  # the page's data is checked above; the browser part needs Debian's chromium (.ci/run installs it)
    pw = pytest.importorskip("playwright.sync_api")
    with pw.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            errors, requests = [], []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("request", lambda r: requests.append(r.url))
            page.goto(report.resolve().as_uri())
            canvas = page.locator("[data-testid=replay]").first
            pw.expect(canvas).to_have_attribute("data-frame", "0")
            slider = page.locator("[data-testid=time-slider]").first
            last = str(len(rp["t_s"]) - 1)
            slider.fill(last)
            pw.expect(canvas).to_have_attribute("data-frame", last)
            pw.expect(page.locator("[data-testid=clock]").first).to_contain_text(rp["clock"][-1])
            assert page.locator("table#table tr").count() == 1 + len(data["table"])
            assert not errors, errors
            assert all(u.startswith(("file:", "data:")) for u in requests), requests  # nothing from the network
        finally:
            browser.close()


@pytest.fixture(scope="module")
def navigator_parts(small_mapdir):
    from panav.live import plan_options
    from panav.maps import load_bundle
    from panav.occupancy import sim_world

    b = load_bundle(small_mapdir)
    return b, sim_world(b), plan_options(b, "office_1", "WC_1")


def test_the_navigator_keeps_its_route_and_goes_round_or_waits_for_a_crowd_it_sees(navigator_parts):
    from panav.live import LiveOptions, Navigator
    from panav.occupancy import typical_day, bundle_rooms

    b, world, plan = navigator_parts
    occ = typical_day(bundle_rooms(b), seed=0)
    t0 = clock("10:00")
    nav = Navigator(b, "office_1", "WC_1", t_s=t0, occupancy=occ, world=world, plan=plan,
                    options=LiveOptions(depart_within_s=60))
    first = nav.decision
    assert first.route in {o.origin for o in plan.all} and 0 <= first.wait_s <= 60
    pose = first.waypoints_m[0]
    d = nav.next_waypoints(pose, t0 + 1)
    assert not d.changed and d.route == first.route and np.allclose(d.waypoints_m[0], pose)
    assert d.seconds < 5  # the update's own clock is reported (the 200 ms target is benchmark bench_dynamic)
    # ten people standing where only the current route goes (farthest from every other route): it goes round them
    # or waits for them to go
    from panav.live import along

    def dense(p, n):
        return along(p, np.linspace(0, np.linalg.norm(np.diff(p, axis=0), axis=1).sum(), n))

    path = d.waypoints_m
    pts = dense(path, 200)
    def gap(a, b):
        return np.min(np.linalg.norm(a[:, None] - b[None], axis=2), axis=1)

    others = [q for q in (dense(o.path_xy, 400) for o in plan.all) if gap(q, pts).max() > 1.0]  # other ways
    others = np.concatenate(others)
    away = gap(pts, others)
    assert away.max() > 3.0  # the small floor's routes part ways
    crowd = pts[int(away.argmax())] + np.random.default_rng(0).normal(0, 0.3, (10, 2))
    nav.observe(crowd, t0 + 2)
    nav.observe(crowd, t0 + 3)  # still there: standing
    d2 = nav.next_waypoints(pose, t0 + 3)
    assert d2.changed or d2.wait_s > 0
    if d2.changed:
        assert np.min(np.linalg.norm(d2.waypoints_m[:, None] - crowd[None], axis=2)) > 1.0


def test_the_navigator_speaks_the_robot_s_frame(navigator_parts):
    from dataclasses import replace

    from panav.live import LiveOptions, Navigator

    b, world, plan = navigator_parts
    yaw = 0.5
    moved = replace(b, alignment={"x_m": 10.0, "y_m": -4.0, "yaw_rad": yaw})
    ref = Navigator(b, "office_1", "WC_1", t_s=clock("10:00"), world=world, plan=plan,
                    options=LiveOptions(depart_within_s=0))
    nav = Navigator(moved, "office_1", "WC_1", t_s=clock("10:00"), world=world, plan=plan,
                    options=LiveOptions(depart_within_s=0), robot_frame=True)
    c, s = np.cos(yaw), np.sin(yaw)
    to_robot = ref.decision.waypoints_m @ np.array([[c, s], [-s, c]]) + [10.0, -4.0]
    np.testing.assert_allclose(nav.decision.waypoints_m, to_robot, atol=1e-9)
    d = nav.next_waypoints(to_robot[0], clock("10:00") + 1)  # a pose in the robot's frame
    np.testing.assert_allclose(d.waypoints_m[0], to_robot[0], atol=1e-6)


def test_plan_at_a_time_chooses_for_the_people_expected_then(small_mapdir, tmp_path, cli):
    (tmp_path / "occ.yaml").write_text("meetings:\n  - {room: conferenceRoom_1, start: '10:00', end: '10:56', "
                                       "people: 12}\n")
    code, out, err = cli("plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "--selector", "privacy",
                         "--at", "10:55", "--depart-within", "1m", "--occupancy", tmp_path / "occ.yaml",
                         "-o", tmp_path / "P")
    assert code == 0, err
    plan = json.loads((tmp_path / "P" / "plan.json").read_text())
    t = plan["params"]["time"]
    assert t["at"] == "10:55" and t["depart_within_s"] == 60 and 0 <= t["wait_s"] <= 60
    assert plan["selected"] == t["selected"] and {c["id"] for c in t["candidates"]} == {c["id"] for c in
                                                                                         plan["candidates"]}
    assert t["meetings_running"] or t["wait_s"] > 0  # the meeting of 12 runs at 10:55, unless it waited past 10:56
    assert "at 10:55: leave" in out and "Occupancy at departure" in (tmp_path / "P" / "report.html").read_text()
    code, _, err = cli("plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "--depart-within", "60",
                       "-o", tmp_path / "Q")
    assert code == 2 and "go with --at" in err
    code, _, err = cli("plan", small_mapdir, "--start", "office_1", "--goal", "WC_1", "--at", "10:55",
                       "--depart-within", "soon", "-o", tmp_path / "Q")
    assert code == 2 and "a duration such as 120" in err


@pytest.mark.slow  # starts a local Ray instance (15-20 s)
def test_ray_runs_give_the_threads_results(small_mapdir, tmp_path, cli):
    pytest.importorskip("ray")
    eps = tmp_path / "episodes.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    common = ["simulate", "--episodes", eps, "--runs", "3", "--scenarios", "lunch", "--policies",
              "shortest,privacy-path,replan"]
    assert cli(*common, "-o", tmp_path / "L")[0] == 0
    code, _, err = cli(*common, "--executor", "ray", "-o", tmp_path / "R")
    assert code == 0, err
    local, ray = (json.loads((tmp_path / d / "results.json").read_text()) for d in ("L", "R"))
    assert ray["options"]["executor"] == "ray" and local["table"] == ray["table"]  # seeded: the same runs


def test_the_sampled_predictor_walks_futures_drawn_from_the_schedule(navigator_parts):
    from panav.live import Option
    from panav.occupancy import typical_day, bundle_rooms
    from panav.simulation.policies import sampled_predictor

    b, world, plan = navigator_parts
    occ = typical_day(bundle_rooms(b), seed=0).with_meeting(Meeting("conferenceRoom_1", clock("10:00"),
                                                                     clock("10:55"), 12))
    p = sampled_predictor(world, occ, clock("10:55"), 120.0, exclude=("office_1", "WC_1"), futures=3)
    assert p.who.shape[0] == len(p.times) == 120 and p.who.shape[1] == len(p.weight)
    assert np.allclose(p.weight, 1 / 3)  # every person of a future stands for a third
    walking = np.isfinite(p.who[:, :, 0]).any(axis=0) & ~np.isfinite(p.who[:, :, 0]).all(axis=0)
    assert walking.sum() >= 12  # the meeting's people walk out in each future (12 of them in 3 futures at least)
    o = plan.privacy
    assert np.isfinite(p.cost(Option(o.path_xy, o.length_m, 0.0, o.origin)))


def test_the_rollout_chooser_walks_every_option_and_keeps_the_static_path_unless_clearly_beaten(navigator_parts,
                                                                                                monkeypatch):
    import panav.simulation.policies as P
    from panav.live import prefer_static_margin, with_waits
    from panav.occupancy import typical_day, bundle_rooms

    b, world, plan = navigator_parts
    occ = typical_day(bundle_rooms(b), seed=0).with_meeting(Meeting("conferenceRoom_1", clock("10:00"),
                                                                     clock("10:55"), 12))
    kw = dict(depart_within_s=0.0, exclude=("office_1", "WC_1"), futures=2, seed=5)  # (the waits: the CLI's test)
    r = P.rollout_choice(world, occ, plan, clock("10:55"), 150.0, **kw)
    keys = [f"{o.origin} +{o.wait_s:g} s" for o in with_waits(plan.all, 0.0)]
    assert list(r.options) == keys and len(keys) == len(plan.all)  # every route walked
    cost = {k: v["cost"] for k, v in r.options.items()}
    least = min(keys, key=lambda k: cost[k])  # the first of the least
    static = "privacy-path +0 s"
    if cost[least] >= cost[static] - prefer_static_margin:  # not clearly better: the static path stands
        assert r.to_dict()["chosen"] == static
    assert r.cost == pytest.approx(cost[r.to_dict()["chosen"]], abs=1e-3) and r.cost <= cost[static] + 1e-3
    # asked for no margin nor confidence, the least mean cost is chosen; the futures are the same draws (seeded)
    monkeypatch.setattr(P, "prefer_static_margin", -1e-9)
    monkeypatch.setattr(P, "rollout_se", 0.0)
    again = P.rollout_choice(world, occ, plan, clock("10:55"), 150.0, **kw)
    assert again.options == r.options
    assert again.to_dict()["chosen"] == (least if cost[least] < cost[static] else static)
    # asked for certainty no two futures give, the static path stands
    monkeypatch.setattr(P, "rollout_se", 1e9)
    assert P.rollout_choice(world, occ, plan, clock("10:55"), 150.0, **kw).to_dict()["chosen"] == static


def test_simulate_with_the_rollout_predictor_leaves_as_the_rollouts_chose(small_mapdir, tmp_path, cli):
    eps = tmp_path / "episodes.json"
    eps.write_text(json.dumps({"episodes": [{"area": str(small_mapdir), "start": "office_1", "goal": "WC_1"}]}))
    code, _, err = cli("simulate", "--episodes", eps, "--runs", "2", "--scenarios", "meeting", "--depart-within",
                       "30", "--policies", "privacy-path,timed,replan", "--predictor", "rollout",
                       "--rollout-futures", "1", "-o", tmp_path / "S")
    assert code == 0, err
    sc = json.loads((tmp_path / "S" / "results.json").read_text())["buildings"]["small"]["episodes"][0][
        "scenarios"]["meeting"]
    roll = sc["rollout"]
    assert roll["futures"] == 1 and roll["chosen"] in roll["options"]
    for r in sc["runs"]:  # timed leaves as the rollouts chose, and replan starts from it
        assert f"{r['timed']['route']} +{r['timed']['chose_wait_s']:g} s" == roll["chosen"]
        assert r["timed"]["expected_cost"] == pytest.approx(roll["cost"], abs=1e-3)
    code, _, err = cli("simulate", "--episodes", eps, "--predictor", "crystal-ball", "-o", tmp_path / "T")
    assert code == 2 and "use mean, sampled, rollout" in err


def test_the_schedule_expects_a_meeting_s_walk_out_at_every_moment_of_it(navigator_parts):
    """A robot walking against a meeting's people as they leave meets about as many whenever it sets off within
    their walk-out: the expected walks are spread finely enough in time that none falls between two moments."""
    from dataclasses import replace

    from jupedsim import RoutingEngine

    from panav.live import Option, Predictor
    from panav.occupancy import bundle_rooms, typical_day

    b, world, _ = navigator_parts
    end = clock("10:55")
    occ = typical_day(bundle_rooms(b), seed=0)
    occ = replace(occ, trip_rates={k: 0.0 for k in occ.trip_rates}).with_meeting(
        Meeting("conferenceRoom_1", end - 3000.0, end, 12))  # the meeting's walks only
    pred = Predictor.from_schedule(world, occ, end, 400.0, exclude=tuple(world.rooms))  # nobody seated
    way = np.asarray(RoutingEngine(world.walkable).compute_waypoints(tuple(world.anchors["office_2"][0]),
                                                                     tuple(world.anchors["conferenceRoom_1"][0])))
    length = float(np.linalg.norm(np.diff(way, axis=0), axis=1).sum())
    met = np.array([pred.expected(Option(way, length, float(w), "against"))[0] for w in range(10, 82, 2)])
    assert met.min() > 1.0  # the people walking to office_2 (and beyond) come towards it all along
    assert np.abs(np.diff(met)).max() <= 0.25 * met.mean()  # no jump as the departure moves by 2 s


def test_the_meeting_on_route_scenario_lets_the_meeting_out_beside_the_robot_s_own_way(navigator_parts):
    from panav.occupancy import bundle_rooms, typical_day
    from panav.simulation import SimOptions
    from panav.simulation.runner import SimEpisode, scenario_occupancy

    b, world, plan = navigator_parts
    base = typical_day(bundle_rooms(b), seed=0)
    ep = SimEpisode("office_1", "WC_1")
    t0, occ = scenario_occupancy(base, world, "meeting-on-route", ep, plan)
    added = [m for m in occ.meetings if m.end_s == t0 + 15.0]
    assert len(added) == 1 and added[0].people == 10
    rooms = [r for r, t in zip(world.rooms, world.types) if t in ("conferenceRoom", "auditorium")]

    def gap(r, path):
        return float(np.min(np.linalg.norm(path - world.anchors[r].mean(axis=0), axis=1)))

    assert gap(added[0].room, plan.privacy.path_xy) == min(gap(r, plan.privacy.path_xy) for r in rooms)
    assert SimOptions().scenarios == ("morning", "meeting", "lunch")  # panav simulate's default three
    SimOptions(scenarios=("meeting-on-route",)).validate()


def test_a_meeting_letting_out_empties_its_room_and_its_people_sit_down_where_they_go(navigator_parts):
    """The people of a meeting that ends walk out: from then on they are no longer in the meeting room (its door
    exposes no one), and each sits down in the room their walk ends in, counted there through its door."""
    from dataclasses import replace

    from panav.occupancy import bundle_rooms, typical_day
    from panav.simulation import simulate_segment, trip_cost
    from panav.simulation.episode import SimRun

    b, world, _ = navigator_parts
    end = clock("10:55")
    occ = typical_day(bundle_rooms(b), seed=0)
    occ = replace(occ, trip_rates={k: 0.0 for k in occ.trip_rates}).with_meeting(
        Meeting("conferenceRoom_1", end - 3000.0, end + 5.0, 6))  # the meeting's walks only
    seated = {"conferenceRoom_1": 6}
    run = simulate_segment(world, occ.trips(end - 10.0, end + 120.0, seed=1), seated, t0_s=end - 10.0,
                           t_end_s=end + 120.0, seed=1)
    conf = world.rooms.index("conferenceRoom_1")
    counts = run.seated_counts(run.t_s, len(world.rooms))
    assert counts[0, conf] == 6  # all in the meeting at the start
    walked = np.isfinite(run.people_xy[:, :, 0]).any(axis=0).sum()
    assert walked >= 3 and counts[-1, conf] <= 6 - walked  # each who walked out left the room
    ended = np.isfinite(run.people_xy[:, :, 0]) & ~np.isfinite(run.people_xy[-1:, :, 0])
    if ended.any(axis=0).any():  # a walk that ended sat its walker down elsewhere
        assert counts[-1].sum() - counts[-1, conf] >= 1
    # the metric: a robot standing at the meeting room's door is exposed to the meeting while it lasts, not after
    door = world.doors["conferenceRoom_1"][0]
    F = len(run.t_s)
    still = SimRun(run.t_s, np.tile(door, (F, 1)), np.full((F, 0, 2), np.nan, np.float32), run.seated_xy,
                   run.seated_room, run.t_s[0], float(run.t_s[-1]), 0, 0, run.seated_from_s, run.seated_until_s)
    always = SimRun(run.t_s, np.tile(door, (F, 1)), np.full((F, 0, 2), np.nan, np.float32), run.seated_xy,
                    run.seated_room, run.t_s[0], float(run.t_s[-1]), 0)  # seated throughout: the old count
    share = counts[:, conf].mean() / 6  # of the robot's time, the meeting's people still in their room
    assert share < 0.8
    assert trip_cost(still, world).exposure_person_s == pytest.approx(
        share * trip_cost(always, world).exposure_person_s, rel=0.02)
