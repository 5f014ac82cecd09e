"""Issue 33: privacy among moving people, in JuPedSim (``panav simulate``'s policies on every archetype).

Floors: the area3 preset in each archetype (seed 3, 5 cm spacing), built as ``panav build`` does.
Episodes: each floor's three paper episodes (office -> farthest office, -> meeting room, -> WC).
Occupancy: the typical day of the floor's rooms (seed 0). Scenarios: the quiet morning (09:20), a meeting
of 10 letting out 15 s after the request in the meeting room nearest the shortest path (10:55), lunch
(12:05), and the same meeting in the room nearest the static privacy path (meeting-on-route: the robot's own
way, where leaving later or going round can pay). RUNS draws of the people per episode and scenario; every
policy meets the same people in a run.

Rows: per archetype and scenario, each policy's mean encounters, exposure, travel time (95 % intervals in
the details) and the ratios the issue's targets name: replan / privacy-path encounters (<= 0.5) at <= 1.25x
its travel time, with whether the oracle (the simulated future) meets that target itself; timed / privacy-path in
the two meeting scenarios (<= 0.7); privacy-path / shortest (<= 0.7, or the row says where it is not). Where
the reference has no encounter at all the ratio is undefined and the row says so. Speed: a 10-minute segment
with 60 walkers on the largest floor (<= 10 s), and one ``Navigator.next_waypoints`` update (<= 0.2 s), each
against the time of one people-only segment of 60 s (the baseline in the same run).

``bench_schedule_calibration``: what the schedule expects of privacy-path leaving now and after each wait,
against the mean of :data:`CALIBRATION_FUTURES` people-only simulated futures per episode (meeting-on-route).

``bench_dynamic_bound``: the replan target against the best route in hindsight, each route walked among the same
people (see its docstring).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from common import Result

ARCHETYPES = ("double-loaded", "core", "wings", "ring")
PRESET = "area3"
SEED = 3
SPACING_M = 0.05  # [m]
RUNS = 20
#: the scenarios of `panav simulate`, and the meeting beside the static privacy path (where timing can pay)
SCENARIO_NAMES = ("morning", "meeting", "lunch", "meeting-on-route")


def _floor(archetype: str, root: Path):
    from panav.evaluation import load_episodes
    from panav.maps import load_bundle

    f = _floor_files(archetype, root)
    return load_bundle(f["maps"]), load_episodes(f["episodes"])[0]


def _ratio(a: float, b: float):
    return round(a / b, 3) if b > 0 else None


def _paired(res: dict, building: str, scenario: str, policy: str, ref: str = "privacy-path") -> dict:
    """``policy``'s encounters less ``ref``'s in the same run (the same people), over every episode's runs: mean,
    95 % interval (Student's t) and the pairs. The policies meet the same people in a run, so the difference is
    measured far more tightly than the two means' own intervals say."""
    from panav.simulation.runner import ci95

    d = np.array([r[policy]["encounters"] - r[ref]["encounters"] for e in res["buildings"][building]["episodes"]
                  for r in e["scenarios"][scenario]["runs"]], np.float64)
    m, lo, hi = ci95(d)
    return {"mean": round(m, 3), "ci95": [round(lo, 3), round(hi, 3)], "pairs": int(len(d)),
            "differs": bool(lo > 0 or hi < 0)}


def _paired_md(res: dict) -> tuple[str, dict]:
    """The table of paired differences (per archetype and scenario) and how many cells differ beyond chance."""
    lines = ["| floor, scenario | timed - privacy-path | replan - privacy-path | oracle - privacy-path | "
             "privacy-path - shortest |", "|---|---|---|---|---|"]
    count = {"timed": 0, "replan": 0, "oracle": 0, "cells": 0}
    for a in ARCHETYPES:
        for sc in SCENARIO_NAMES:
            cells = []
            for pol, ref in (("timed", "privacy-path"), ("replan", "privacy-path"), ("oracle", "privacy-path"),
                             ("privacy-path", "shortest")):
                p = _paired(res, a, sc, pol, ref)
                mark = " *" if p["differs"] else ""
                cells.append(f"{p['mean']:+.2f} [{p['ci95'][0]:+.2f}, {p['ci95'][1]:+.2f}]{mark}")
                if ref == "privacy-path" and p["differs"]:
                    count[pol] += 1
            count["cells"] += 1
            lines.append(f"| {a} {sc} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n", count


PREDICTOR = "mean"  # what timed and replan expect (SimOptions.predictor; the default of panav simulate)


def _dynamic_floor(archetype: str) -> tuple[dict, dict, float]:
    """One archetype's ``panav simulate`` results, its speed figures and its walkable area [m2] (run in a worker:
    the simulations hold the interpreter, so the floors go to processes, not threads)."""
    from panav.simulation import SimEpisode, SimOptions, sim_world, simulate

    with tempfile.TemporaryDirectory() as tmp:
        b, eps = _floor(archetype, Path(tmp))
        per = {archetype: [SimEpisode(e.start, e.goal, e.instruction) for e in eps]}
        res = simulate({archetype: b}, per, SimOptions(runs=RUNS, seed=0, workers=1, scenarios=SCENARIO_NAMES,
                                                        predictor=PREDICTOR))
        return res, _speed({archetype: b}, per), float(sim_world(b).walkable.area)


def bench_dynamic() -> list[Result]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from panav.simulation import results_markdown

    out: list[Result] = []
    t_all = time.perf_counter()
    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        parts = list(pool.map(_dynamic_floor, ARCHETYPES))
    res = {"options": parts[0][0]["options"], "buildings": {}, "table": []}
    for r, _, _ in parts:  # each floor's runs are seeded as if simulated together
        res["buildings"].update(r["buildings"])
        res["table"] += r["table"]
    speed = max(parts, key=lambda p: p[2])[1]  # the floor with the most walkable area
    rows = {(r["building"], r["scenario"], r["policy"]): r for r in res["table"]}
    for a in ARCHETYPES:
        for sc in SCENARIO_NAMES:
            pp, sh = rows[(a, sc, "privacy-path")], rows[(a, sc, "shortest")]
            rp, tm = rows[(a, sc, "replan")], rows[(a, sc, "timed")]
            d = {p: {k: rows[(a, sc, p)][k] for k in ("encounters", "encounters_ci95", "exposure_person_s",
                                                        "travel_time_s", "wait_s", "p_risk_dynamic")}
                 for p in ("shortest", "privacy-path", "timed", "replan", "oracle")}
            r = _ratio(rp["encounters"], pp["encounters"])
            t = _ratio(rp["travel_time_s"], pp["travel_time_s"])
            ok = (r is None and rp["encounters"] == 0) or (r is not None and r <= 0.5)
            orc = rows[(a, sc, "oracle")]  # the bound: does even the simulated future reach the target here?
            o, ot = _ratio(orc["encounters"], pp["encounters"]), _ratio(orc["travel_time_s"], pp["travel_time_s"])
            out.append(Result(33, f"dynamic {a} {sc}: replan / privacy-path encounters", r if r is not None else 0.0,
                              "x", "<= 0.50 at <= 1.25x travel time", bool(ok and t is not None and t <= 1.25),
                              details={"time_ratio": t, "undefined": r is None, "policies": d,
                                       "paired_difference": _paired(res, a, sc, "replan"),
                                       "oracle_ratio": o, "oracle_time_ratio": ot,
                                       "oracle_meets_target": bool(o is not None and o <= 0.5 and ot is not None
                                                                   and ot <= 1.25)}))
            s = _ratio(pp["encounters"], sh["encounters"])
            out.append(Result(33, f"dynamic {a} {sc}: privacy-path / shortest encounters", s if s is not None else 0.0,
                              "x", "<= 0.70 (or said)", s is None and pp["encounters"] == 0 or (s is not None and s <= 0.7),
                              details={"undefined": s is None}))
            if sc.startswith("meeting"):
                m = _ratio(tm["encounters"], pp["encounters"])
                out.append(Result(33, f"dynamic {a} {sc}: timed / privacy-path encounters",
                                  m if m is not None else 0.0, "x", "<= 0.70",
                                  (m is None and tm["encounters"] == 0) or (m is not None and m <= 0.7),
                                  details={"undefined": m is None, "paired_difference": _paired(res, a, sc, "timed"),
                                           **({"rollout_choices": [e["scenarios"][sc]["rollout"]["chosen"]
                                                                   for e in res["buildings"][a]["episodes"]]}
                                              if PREDICTOR == "rollout" else {})}))
    out.append(Result(33, "simulated 10 min with 60 walkers (largest floor)", speed["segment_s"], "s", "<= 10",
                      speed["segment_s"] <= 10.0, baseline="one 60 s segment of the same floor with no walker",
                      ratio=round(speed["segment_s"] / speed["baseline_s"], 2), details=speed))
    out.append(Result(33, "live Navigator.next_waypoints update (largest floor)", speed["update_s"], "s", "<= 0.2",
                      speed["update_s"] <= 0.2, baseline="one 60 s segment of the same floor with no walker",
                      ratio=round(speed["update_s"] / speed["baseline_s"], 3), details=speed))
    paired_md, count = _paired_md(res)
    out.append(Result(33, "dynamic paired differences: cells where timed or replan differs from privacy-path",
                      count["timed"] + count["replan"], "cells", "report", True,
                      details={"table_md": paired_md, "counts": count,
                               "note": "encounters per trip, the policy's less the reference's in the same run; "
                                       "* where the 95 % interval excludes 0"}))
    out.append(Result(33, "dynamic benchmark wall time", round(time.perf_counter() - t_all, 1), "s", "report", True,
                      details={"table_md": results_markdown(res), "runs": RUNS, "archetypes": list(ARCHETYPES)}))
    return out


def _speed(bundles: dict, per: dict) -> dict:
    """The segment and update timings on the floor with the most walkable area."""
    from panav.live import LiveOptions, Navigator
    from panav.occupancy import Trip, clock, typical_day, bundle_rooms
    from panav.simulation import sim_world, simulate_segment

    name = max(bundles, key=lambda a: sim_world(bundles[a]).walkable.area)
    b = bundles[name]
    w = sim_world(b)
    occ = typical_day(bundle_rooms(b), seed=0)
    rng = np.random.default_rng(1)
    rooms = [r for r, t in zip(w.rooms, w.types) if t != "hallway" and len(w.anchors[r])]
    t0 = clock("10:00")
    trips = [Trip(float(t0 + rng.uniform(0, 540)), rooms[rng.integers(len(rooms))], rooms[rng.integers(len(rooms))],
                  "meeting") for _ in range(60)]
    trips = [tr for tr in trips if tr.origin != tr.destination]
    t = time.perf_counter()
    simulate_segment(w, [], {}, t0_s=t0, t_end_s=t0 + 60)
    base = time.perf_counter() - t
    t = time.perf_counter()
    run = simulate_segment(w, trips, {}, t0_s=t0, t_end_s=t0 + 600)
    seg = time.perf_counter() - t
    ep = per[name][0]
    nav = Navigator(b, ep.start, ep.goal, t_s=t0, occupancy=occ, options=LiveOptions(), world=w)
    path = nav.decision.waypoints_m
    upd = []
    for k in range(10):  # the robot along its route, seeing the walkers of the segment's frames
        pose = path[min(len(path) - 1, k)]
        f = min(len(run.t_s) - 1, 50 * k)
        seen = run.people_xy[f][np.isfinite(run.people_xy[f][:, 0])]
        nav.observe(seen, t0 + k)
        tt = time.perf_counter()
        nav.next_waypoints(pose, t0 + k)
        upd.append(time.perf_counter() - tt)
    return {"floor": name, "walkers": len(trips), "walks": run.walks, "segment_s": round(seg, 3),
            "baseline_s": round(base, 3), "update_s": round(float(np.max(upd)), 4),
            "update_median_s": round(float(np.median(upd)), 4)}


CALIBRATION_FUTURES = 60  # simulated futures per episode: 20 runs could not rank the waits (see the docs)
CALIBRATION_SCENARIO = "meeting-on-route"  # the meeting beside the robot's own way: where the waits differ most


def _calibrate(job) -> dict:
    """One episode's schedule against simulated futures: for privacy-path leaving now and after each wait, the
    encounters the schedule expects and their mean [95 % half-width] over people-only futures of the same floor
    (each future scores every wait, as the oracle scores its options)."""
    import warnings

    warnings.simplefilter("ignore")
    from panav.evaluation import load_episodes
    from panav.live import LiveOptions, Predictor, plan_options, prediction_horizon_s, with_waits
    from panav.maps import load_bundle
    from panav.occupancy import bundle_rooms, sim_world, typical_day
    from panav.simulation import SimEpisode, simulate_segment
    from panav.simulation.policies import oracle_predictor
    from panav.simulation.runner import scenario_occupancy, warm_up_s

    archetype, mapdir, episodes, k = job
    b = load_bundle(mapdir)
    e = load_episodes(episodes)[0][k]
    ep = SimEpisode(e.start, e.goal, e.instruction)
    w = sim_world(b)
    live = LiveOptions()
    plan = plan_options(b, ep.start, ep.goal, instruction=ep.instruction, max_detour=live.max_detour)
    t0, occ = scenario_occupancy(typical_day(bundle_rooms(b), seed=0), w, CALIBRATION_SCENARIO, ep, plan)
    horizon = prediction_horizon_s(plan, live)
    options = with_waits([plan.privacy], live.depart_within_s)
    schedule = Predictor.from_schedule(w, occ, t0, horizon, exclude=(ep.start, ep.goal))
    seen = np.zeros((CALIBRATION_FUTURES, len(options)))
    for i in range(CALIBRATION_FUTURES):  # loop over futures: each a JuPedSim run of a few seconds
        seed = 1000 + i  # not the dynamic benchmark's run seeds
        fut = simulate_segment(w, occ.trips(t0 - warm_up_s, t0 + horizon, seed=seed), occ.seated(t0, seed=seed),
                               t0_s=t0 - warm_up_s, t_end_s=t0 + horizon, seed=seed)
        scorer = oracle_predictor(w, fut, t0, exclude=(ep.start, ep.goal))
        seen[i] = [scorer.expected(o)[0] for o in options]
    half = 1.96 * seen.std(axis=0, ddof=1) / np.sqrt(len(seen))
    return {"archetype": archetype, "episode": f"{ep.start} -> {ep.goal}",
            "waits_s": [o.wait_s for o in options],
            "schedule": [round(schedule.expected(o)[0], 3) for o in options],
            "futures": [round(float(v), 3) for v in seen.mean(axis=0)], "futures_ci95": [round(float(v), 3) for v in half]}


def bench_schedule_calibration() -> list[Result]:
    """Issue 33: is what the schedule expects what the simulation gives? Every archetype's three episodes in the
    meeting-on-route scenario: privacy-path leaving now and after 30-120 s, the schedule's expected encounters
    beside the mean of :data:`CALIBRATION_FUTURES` people-only simulated futures. Rows: the mean absolute error,
    how often the schedule's best wait is the futures' best or within their interval of it, and the encounters the
    schedule's pick meets in the futures against leaving now (what timing saves when the schedule chooses)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        jobs = []
        for a in ARCHETYPES:
            w = _floor_files(a, root)
            jobs += [(a, w["maps"], w["episodes"], k) for k in range(3)]
        with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
            rows = list(pool.map(_calibrate, jobs))
    err, agree, saved = [], 0, []
    for r in rows:
        s, f, h = np.asarray(r["schedule"]), np.asarray(r["futures"]), np.asarray(r["futures_ci95"])
        err.append(float(np.abs(s - f).mean()))
        pick, best = int(np.argmin(s)), int(np.argmin(f))
        r["schedule_pick_wait_s"], r["futures_best_wait_s"] = r["waits_s"][pick], r["waits_s"][best]
        agree += bool(f[pick] - f[best] <= h[pick] + h[best])
        saved.append((f[pick], f[0]))
    pick_sum, now_sum = sum(x for x, _ in saved), sum(y for _, y in saved)
    details = {"episodes": rows, "futures": CALIBRATION_FUTURES, "scenario": CALIBRATION_SCENARIO,
               "seconds": round(time.perf_counter() - t, 1)}
    return [Result(33, "schedule vs simulated futures: mean abs. error of expected encounters", round(float(np.mean(err)), 3),
                   "encounters", "report", True, details=details),
            Result(33, "schedule vs simulated futures: its best wait within the futures' interval of theirs",
                   round(agree / len(rows), 3), "share", "report", True,
                   details={"episodes": len(rows)}),
            Result(33, "schedule vs simulated futures: its pick / leaving now, encounters in the futures",
                   round(pick_sum / now_sum, 3) if now_sum > 0 else 0.0, "x", "report", True,
                   details={"pick_sum": round(pick_sum, 3), "now_sum": round(now_sum, 3)})]


def _floor_files(archetype: str, root: Path) -> dict:
    """The area3 floor of an archetype built as the dynamic benchmark's: its map folder and episodes file."""
    from panav.pipeline import build_bundle, write_bundle
    from panav.synth import synthesize

    w = synthesize(root / archetype, preset=PRESET, archetype=archetype, seed=SEED, spacing_m=SPACING_M)
    maps = root / archetype / "maps" / "Area_1"
    write_bundle(build_bundle(w["s3dis"]), maps)
    return {"maps": str(maps), "episodes": str(w["episodes"])}


def _fixed_choice(grid: np.ndarray, ref: int, *, budget: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The best single option for an episode chosen on the draws' means rather than per draw: what a policy that
    knew the people's distribution (not their future) could do by choosing one route and one moment.

    ``grid``: float64 (draws, options, 3): encounters, travel time [s], wait [s]; ``ref``: privacy-path leaving
    now. In sample: the option of fewest mean encounters (ties: the shorter mean time) over every draw, scored on
    the same draws (optimistic: it is chosen on its own noise). Held out: for each draw, the option chosen on the
    others, scored on that draw (pessimistic with few draws: the choice is noisy). With ``budget`` the options are
    those whose mean time is within :data:`BOUND_TIME_X` of privacy-path's, else all of them.

    Returns the in-sample encounters per draw, the held-out ones, and the held-out choice's wait [s] per draw.
    """
    held = [_fixed_pick(np.delete(grid, j, axis=0), ref, budget=budget) for j in range(grid.shape[0])]  # a dozen
    rows = np.arange(grid.shape[0])
    return grid[:, _fixed_pick(grid, ref, budget=budget), 0], grid[rows, held, 0], grid[rows, held, 2]


def _fixed_pick(grid: np.ndarray, ref: int, *, budget: bool) -> int:
    """The column of ``grid`` (see :func:`_fixed_choice`) of fewest mean encounters, ties the shorter mean time;
    with ``budget`` among those within :data:`BOUND_TIME_X` of column ``ref``'s mean time."""
    enc, secs = grid[:, :, 0].mean(axis=0), grid[:, :, 1].mean(axis=0)
    idx = np.flatnonzero(secs <= BOUND_TIME_X * secs[ref] + 1e-9) if budget else np.arange(len(enc))
    return int(idx[np.lexsort((secs[idx], enc[idx]))[0]])


BOUND_RUNS = 12  # draws of the people per episode and scenario for the hindsight bound (each simulates every option)
BOUND_TIME_X = 1.25  # the targets' travel-time budget, in privacy-path's travel times


def _bound_grids(archetype: str) -> dict:
    """One floor's hindsight grids: per scenario, per episode, every option walked among each draw's people.

    Returns ``{scenario: [(grid, ref, labels), ...]}``, one per episode: ``grid`` float64 (draws, options, 3) of
    encounters, travel time [s] and wait [s]; ``ref`` the column of privacy-path leaving now; ``labels`` each
    option's route and wait. Run in a worker."""
    from panav.live import LiveOptions, plan_options, with_waits
    from panav.occupancy import bundle_rooms, typical_day
    from panav.simulation import sim_world
    from panav.simulation.episode import robot_speed_m_s
    from panav.simulation.policies import walk_options
    from panav.simulation.runner import prediction_horizon_s, scenario_occupancy, warm_up_s

    live = LiveOptions()
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        bundle, eps = _floor(archetype, Path(tmp))
        world = sim_world(bundle, seed=0)
        base = typical_day(bundle_rooms(bundle), seed=0)
        for sc in SCENARIO_NAMES:
            out[sc] = []
            for ep in eps:
                plan = plan_options(bundle, ep.start, ep.goal, instruction=ep.instruction)
                t0, occ = scenario_occupancy(base, world, sc, ep, plan)
                horizon = prediction_horizon_s(plan, live)
                every = with_waits(plan.all, live.depart_within_s)
                reach_s = BOUND_TIME_X * plan.privacy.length_m / robot_speed_m_s  # privacy-path's budget, nominal
                # a meeting's departure bound needs them all; else only what could fit the budget (with slack for
                # the people in the way)
                options = every if sc.startswith("meeting") else [
                    o for o in every if o.length_m / robot_speed_m_s + o.wait_s <= 1.1 * reach_s]
                ref = next(i for i, o in enumerate(options) if o.origin == plan.privacy.origin and o.wait_s == 0)
                waits = np.array([o.wait_s for o in options])
                grid = np.stack([  # the bench's own draws: seed k
                    np.column_stack([w[:, 0], w[:, 2], waits]) for w in (
                        walk_options(world, occ, plan, options, t0, horizon, seed=k, exclude=(ep.start, ep.goal),
                                     warm_up_s=warm_up_s) for k in range(BOUND_RUNS))])
                out[sc].append((grid, ref, [o.label for o in options]))
    return out


def bench_dynamic_bound() -> list[Result]:
    """What the replan and timed targets ask, against the best any route (and moment) could do knowing the future
    or the people's distribution.

    For each draw of the people, every route panav offers (the candidates, A* and the privacy path) is walked by
    the robot in the simulation itself, among people who react to it, leaving at the request and after each wait
    (:data:`panav.live.wait_step_s` apart) up to ``depart_within_s``. The budget bound keeps, per draw, the
    (route, wait) of fewest encounters whose travel time is within :data:`BOUND_TIME_X` of privacy-path's leaving
    at once (ties: the shorter time): the replan target's budget. A wait fits it only with a route shorter than
    privacy-path (A* on double-loaded); options that cannot fit are not walked outside the meeting scenarios. In
    the meeting scenarios the departure bound keeps the (route, wait) of fewest encounters with no budget on time
    (what ``timed`` may choose). These bounds are per draw, so no policy that chooses one route and a moment can
    beat them; ``replan`` may also pause or switch on the way, which is why they are a guide to the targets' reach,
    not a proof.

    The same grids also give the best *single* option per trip (:func:`_fixed_choice`): what a policy that knew
    the distribution of the people exactly, but not the draw, could do. ``timed`` is such a policy; its target is
    measured against this bound."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from panav.live import LiveOptions

    live = LiveOptions()
    with ProcessPoolExecutor(2, mp_context=mp.get_context("spawn")) as pool:
        grids = dict(zip(ARCHETYPES, pool.map(_bound_grids, ARCHETYPES)))

    def rel(x: float, ref: float) -> str:
        return "-" if ref <= 0 else f"{x / ref:.2f}"

    route_rows: list[Result] = []
    timing: list[Result] = []
    for a in ARCHETYPES:
        for sc in SCENARIO_NAMES:
            meeting = sc.startswith("meeting")
            cols = {k: [] for k in ("pp", "pp_t", "best", "best_t", "fits", "dep", "dep_w", "dep_t", "opts",
                                    "fix_in", "fix_out", "dfix_in", "dfix_out", "dfix_w")}
            chosen = []
            for grid, ref, labels in grids[a][sc]:
                enc, secs = grid[:, :, 0], grid[:, :, 1]
                fits = secs <= BOUND_TIME_X * secs[:, ref:ref + 1] + 1e-9
                key = np.where(fits, enc * 1e6 + secs, np.inf)  # fewest encounters, then the shorter time
                top = np.argmin(key, axis=1)
                dep = np.argmin(enc * 1e6 + secs, axis=1)
                rows = np.arange(len(grid))
                cols["pp"] += list(enc[:, ref])
                cols["pp_t"] += list(secs[:, ref])
                cols["best"] += list(enc[rows, top])
                cols["best_t"] += list(secs[rows, top])
                cols["fits"] += list(fits.sum(axis=1))
                cols["opts"].append(grid.shape[1])
                fin, fout, _ = _fixed_choice(grid, ref, budget=True)
                cols["fix_in"] += list(fin)
                cols["fix_out"] += list(fout)
                if meeting:
                    cols["dep"] += list(enc[rows, dep])
                    cols["dep_w"] += list(grid[rows, dep, 2])
                    cols["dep_t"] += list(secs[rows, dep])
                    din, dout, dw = _fixed_choice(grid, ref, budget=False)
                    chosen.append(labels[_fixed_pick(grid, ref, budget=False)])
                    cols["dfix_in"] += list(din)
                    cols["dfix_out"] += list(dout)
                    cols["dfix_w"] += list(dw)
            m = {k: float(np.mean(v)) if v else 0.0 for k, v in cols.items()}
            r = _ratio(m["best"], m["pp"])
            route_rows.append(Result(
                33, f"dynamic {a} {sc}: best route and wait in hindsight within 1.25x travel time / privacy-path "
                    "encounters", r if r is not None else 0.0, "x", "report (the replan target asks <= 0.50)", True,
                details={"privacy_path_encounters": round(m["pp"], 3), "best_encounters": round(m["best"], 3),
                         "time_ratio": _ratio(m["best_t"], m["pp_t"]), "options_within_budget": round(m["fits"], 2),
                         "fixed_in_sample_encounters": round(m["fix_in"], 3),
                         "fixed_held_out_encounters": round(m["fix_out"], 3),
                         "draws": len(cols["pp"]), "undefined": r is None}))
            if meeting:
                d = _ratio(m["dep"], m["pp"])
                timing.append(Result(
                    33, f"dynamic {a} {sc}: best route and departure in hindsight / privacy-path encounters",
                    d if d is not None else 0.0, "x", "report (the timed target asks <= 0.70)", True,
                    details={"privacy_path_encounters": round(m["pp"], 3), "best_encounters": round(m["dep"], 3),
                             "mean_wait_s": round(m["dep_w"], 1), "time_ratio": _ratio(m["dep_t"], m["pp_t"]),
                             "options": round(m["opts"], 1), "fixed_in_sample_encounters": round(m["dfix_in"], 3),
                             "fixed_held_out_encounters": round(m["dfix_out"], 3),
                             "fixed_held_out_mean_wait_s": round(m["dfix_w"], 1), "fixed_choice": chosen,
                             "draws": len(cols["pp"]), "undefined": d is None}))

    def fixed(d: dict, key: str) -> str:
        return f"{d[key]:.3f} ({rel(d[key], d['privacy_path_encounters'])})"

    md = ["| floor, scenario | privacy-path | best in hindsight within the budget | ratio | its travel time | "
          "options in budget | one option per trip, chosen on the draws | chosen on the other draws |",
          "|---|---|---|---|---|---|---|---|"]
    md += [f"| {r.name.split(':')[0].removeprefix('dynamic ')} | {r.details['privacy_path_encounters']:.3f} | "
           f"{r.details['best_encounters']:.3f} | {'-' if r.details['undefined'] else format(r.value, '.2f')} | "
           f"{r.details['time_ratio']:.2f}x | {r.details['options_within_budget']:.1f} | "
           f"{fixed(r.details, 'fixed_in_sample_encounters')} | {fixed(r.details, 'fixed_held_out_encounters')} |"
           for r in route_rows]
    tmd = ["| floor, scenario | privacy-path | best route and departure in hindsight | ratio | its mean wait | "
           "its travel time | one option per trip, chosen on the draws | chosen on the other draws | its mean wait |",
           "|---|---|---|---|---|---|---|---|---|"]
    tmd += [f"| {r.name.split(':')[0].removeprefix('dynamic ')} | {r.details['privacy_path_encounters']:.3f} | "
            f"{r.details['best_encounters']:.3f} | {'-' if r.details['undefined'] else format(r.value, '.2f')} | "
            f"{r.details['mean_wait_s']:.0f} s | {r.details['time_ratio']:.2f}x | "
            f"{fixed(r.details, 'fixed_in_sample_encounters')} | {fixed(r.details, 'fixed_held_out_encounters')} | "
            f"{r.details['fixed_held_out_mean_wait_s']:.0f} s |" for r in timing]

    def within(rows: list[Result], limit: float, key: str) -> int:
        return sum(1 for r in rows if not r.details["undefined"]
                   and r.details[key] <= limit * r.details["privacy_path_encounters"] + 1e-12)

    some = sum(1 for r in route_rows if not r.details["undefined"])
    t_some = sum(1 for r in timing if not r.details["undefined"])
    out = route_rows + [Result(33, "dynamic hindsight route bound", within(route_rows, 0.5, "best_encounters"),
                               "cells", f"report (of {some} with an encounter)", True,
                               details={"table_md": "\n".join(md) + "\n", "cells_with_encounters": some,
                                        "runs": BOUND_RUNS})]
    out += timing
    out.append(Result(33, "dynamic hindsight departure bound", within(timing, 0.7, "best_encounters"), "cells",
                      f"report (of {t_some} meeting cells with an encounter)", True,
                      details={"table_md": "\n".join(tmd) + "\n", "cells_with_encounters": t_some,
                               "runs": BOUND_RUNS, "waits_s": f"0-{live.depart_within_s:g} every 30"}))
    for name, rows, limit, key, n in (
            ("one route and moment per trip, chosen on the draws: cells within the replan target", route_rows, 0.5,
             "fixed_in_sample_encounters", some),
            ("one route and moment per trip, chosen on the other draws: cells within the replan target", route_rows,
             0.5, "fixed_held_out_encounters", some),
            ("one route and departure per trip, chosen on the draws: meeting cells within the timed target", timing,
             0.7, "fixed_in_sample_encounters", t_some),
            ("one route and departure per trip, chosen on the other draws: meeting cells within the timed target",
             timing, 0.7, "fixed_held_out_encounters", t_some)):
        out.append(Result(33, f"dynamic {name}", within(rows, limit, key), "cells",
                          f"report (of {n} with an encounter)", True, details={"runs": BOUND_RUNS, "limit": limit}))
    return out


BENCHES = [bench_dynamic, bench_schedule_calibration, bench_dynamic_bound]
