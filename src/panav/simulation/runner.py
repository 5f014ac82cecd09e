"""``panav simulate``: policies judged among moving people, over scenarios and runs.

For each map bundle and episode (start, goal, instruction), each **scenario** (a time of day,
:data:`SCENARIOS`) and each **run** (a seed: who walks where when), the people's trips are drawn
from the occupancy model, a run of the people alone is recorded (what ``oracle`` knows), and
each policy's choice (:mod:`panav.simulation.policies`) is simulated with the robot among the
same people (:mod:`panav.simulation.episode`) and costed (:mod:`panav.simulation.metrics`).
Results: per building, scenario and policy, the mean and the 95 % interval (Student's t) over runs
of every cost, and the ratios to ``privacy-path`` and ``shortest``.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..occupancy import Meeting, Occupancy, bundle_rooms, clock, hhmm, typical_day
from .episode import robot_speed_m_s, simulate_segment
from .metrics import trip_cost
from .policies import POLICIES, Option, Oracle, Predictor, choose, wait_step_s
from .world import SimWorld, sim_world

#: name -> (time of day, what it adds): the benchmark's three moments of a typical day
SCENARIOS = {"morning": ("09:20", None), "meeting": ("10:55", "meeting"), "lunch": ("12:05", None)}
depart_within_default_s = 120.0  # [s]
warm_up_s = 90.0  # [s] people walk this long before the request, so corridors are not empty at its start
meeting_people = 10  # the "meeting letting out" scenario's head count
METRICS = ("encounters", "exposure_person_s", "p_risk_dynamic", "travel_time_s", "wait_s")


@dataclass(frozen=True)
class SimEpisode:
    """One trip to simulate: ``start`` and ``goal`` room names and the instruction."""

    start: str
    goal: str
    instruction: str = "send a classified file"


@dataclass
class SimOptions:
    """What ``panav simulate`` can be told (units in the names)."""

    policies: tuple[str, ...] = POLICIES
    runs: int = 20
    seed: int = 0
    scenarios: tuple[str, ...] = tuple(SCENARIOS)
    depart_within_s: float = depart_within_default_s
    max_detour: float = 3.0
    workers: int = 2
    occupancy_file: str | None = None

    def validate(self) -> None:
        bad = [p for p in self.policies if p not in POLICIES]
        if bad:
            raise InputError(f"unknown policy: {', '.join(bad)}", hint=f"use {', '.join(POLICIES)}")
        bad = [s for s in self.scenarios if s not in SCENARIOS]
        if bad:
            raise InputError(f"unknown scenario: {', '.join(bad)}", hint=f"use {', '.join(SCENARIOS)}")
        if not 1 <= self.runs <= 10_000:
            raise InputError(f"--runs must be 1-10000, got {self.runs}")
        if not 0 <= self.depart_within_s <= 3600:
            raise InputError(f"--depart-within must be 0-3600 s, got {self.depart_within_s:g}")
        if not 1.0 <= self.max_detour <= 100:
            raise InputError(f"--max-detour must be 1-100, got {self.max_detour:g}")


@dataclass
class EpisodePlan:
    """The options of one episode: the A* path, the static privacy path, every candidate route; the field's sigma."""

    astar: Option
    privacy: Option
    routes: list[Option]
    sigma_m: float
    cell_m: float
    shortest_m: float
    record: dict = field(default_factory=dict)


def plan_episode(bundle, ep: SimEpisode, *, max_detour: float = 3.0) -> EpisodePlan:
    """Plan ``ep`` once: candidates and A* (:func:`panav.planning.plan_routes`), the privacy path (the
    ``privacy-path`` selector within ``max_detour``), the paper's sigma for the episode [m]."""
    from ..evaluation.risk import risk_field
    from ..pipeline.plan import PlanOptions, apply_selector, selection_input
    from ..planning import plan_routes
    from ..topology import topomap_from_bundle

    graph = topomap_from_bundle(bundle.rooms, bundle.edges).graph()
    plan = plan_routes(bundle.maps, graph, ep.start, ep.goal, instruction=ep.instruction)
    opts = PlanOptions(selector="privacy-path", max_detour=max_detour)
    inp = selection_input(plan, bundle, [], "image/jpeg", opts)
    chosen = apply_selector(plan, "privacy-path", bundle, [], "image/jpeg", opts, inp=inp)
    pp = chosen.candidate(chosen.selected).path
    if plan.baseline is None:
        raise InputError(f"no path from {ep.start} to {ep.goal}")
    base = plan.baseline

    def opt(path, origin):
        return Option(np.asarray(path.waypoints_m, np.float64), float(path.length_m), 0.0, origin)

    rooms = {r.name: r for r in bundle.rooms}
    f = risk_field(bundle.maps.room_id, [r.type for r in bundle.maps.rooms], rooms[ep.start].id, rooms[ep.goal].id)
    res = bundle.grid.resolution
    routes = [opt(c.path, f"route:{c.id}") for c in plan.routes if c.path.length_m <= max_detour * base.length_m]
    return EpisodePlan(opt(base, "astar"), opt(pp, "privacy-path"), routes, float(f.sigma * res), res,
                       float(base.length_m))


def _with_waits(options: list[Option], within_s: float) -> list[Option]:
    waits = np.arange(0.0, within_s + 1e-9, wait_step_s) if within_s > 0 else np.zeros(1)
    return [replace_wait(o, float(w)) for o in options for w in waits]


def replace_wait(o: Option, wait_s: float) -> Option:
    return Option(o.path_xy, o.length_m, wait_s, o.origin)


def scenario_occupancy(base: Occupancy, world: SimWorld, name: str, ep: SimEpisode, plan: EpisodePlan) -> tuple:
    """(request time [s], occupancy) of a scenario: its time of day; "meeting" adds a meeting of
    :data:`meeting_people` in the meeting room nearest the A* path, ending a minute after the request."""
    t0 = clock(SCENARIOS[name][0])
    occ = base
    if SCENARIOS[name][1] == "meeting":
        rooms = [r for r, t in zip(world.rooms, world.types) if t in ("conferenceRoom", "auditorium")
                 and r not in (ep.start, ep.goal)] or [r for r, t in zip(world.rooms, world.types)
                                                       if t == "office" and r not in (ep.start, ep.goal)]
        if rooms:
            def dist(r):
                pts = world.anchors.get(r)
                if pts is None or not len(pts):
                    return math.inf
                return float(np.min(np.linalg.norm(plan.astar.path_xy - pts.mean(axis=0), axis=1)))
            room = min(rooms, key=dist)
            occ = base.with_meeting(Meeting(room, t0 - 3000.0, t0 + 60.0, meeting_people, "letting out"))
    return t0, occ


def _ci95(x: np.ndarray) -> tuple[float, float, float]:
    from scipy import stats

    x = np.asarray(x, np.float64)
    x = x[np.isfinite(x)]
    if not len(x):
        return float("nan"), float("nan"), float("nan")
    m = float(x.mean())
    if len(x) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return m, m - h, m + h


def run_one(world: SimWorld, plan: EpisodePlan, occ: Occupancy, t0: float, *, policies, seed: int,
            depart_within_s: float, ends: tuple[str, str]) -> dict:
    """Every policy's cost on one draw of the people (``seed``)."""
    horizon = depart_within_s + 3.0 * (plan.shortest_m * 3.0) / robot_speed_m_s + 60.0
    trips = occ.trips(t0 - warm_up_s, t0 + horizon, seed=seed)
    seated = occ.seated(t0, seed=seed)
    everything = [plan.astar, plan.privacy] + plan.routes
    options = _with_waits(everything, depart_within_s)
    out = {}
    future = None
    for pol in policies:
        if pol == "shortest":
            o, how = plan.astar, {}
        elif pol == "privacy-path":
            o, how = plan.privacy, {}
        elif pol == "timed":
            o, c = choose(options, Predictor(world, occ, t0, horizon, exclude=ends))
            how = {"expected_cost": round(c, 4)}
        else:  # oracle
            if future is None:
                future = simulate_segment(world, trips, seated, t0_s=t0 - warm_up_s, t_end_s=t0 + horizon,
                                          seed=seed)
            o, c = choose(options, Oracle(world, future, t0, exclude=ends))
            how = {"true_cost": round(c, 4) if math.isfinite(c) else None}
        run = simulate_segment(world, trips, seated, t0_s=t0 - warm_up_s, t_end_s=t0 + horizon,
                               robot_path_xy=o.path_xy, depart_s=t0 + o.wait_s, seed=seed)
        cost = trip_cost(run, world, sigma_m=plan.sigma_m, cell_m=plan.cell_m, t_request_s=t0, exclude=ends)
        out[pol] = {**cost.to_dict(), "route": o.origin, "chose_wait_s": o.wait_s, "walks": run.walks, **how}
    return out


def simulate(bundles: dict, episodes: dict, opts: SimOptions, *, progress=None) -> dict:
    """Simulate ``episodes[name]`` (lists of :class:`SimEpisode`) on ``bundles[name]`` (map bundles).

    Returns the results record (``results.json``): per building, scenario and policy the means and
    95 % intervals over runs, with every run's row.
    """
    opts.validate()
    from ..occupancy import load_occupancy

    out = {"options": {"policies": list(opts.policies), "runs": opts.runs, "seed": opts.seed,
                       "scenarios": {s: SCENARIOS[s][0] for s in opts.scenarios},
                       "depart_within_s": opts.depart_within_s, "max_detour": opts.max_detour,
                       "occupancy": opts.occupancy_file or "typical day"},
           "buildings": {}}
    for name, bundle in bundles.items():  # loop over buildings
        world = sim_world(bundle, seed=opts.seed)
        rooms = bundle_rooms(bundle)
        base = load_occupancy(opts.occupancy_file, rooms, seed=opts.seed) if opts.occupancy_file else \
            typical_day(rooms, seed=opts.seed)
        b_out = {"occupancy": base.to_dict(), "episodes": []}
        for ep in episodes[name]:
            plan = plan_episode(bundle, ep, max_detour=opts.max_detour)
            e_out = {"start": ep.start, "goal": ep.goal, "instruction": ep.instruction,
                     "shortest_m": round(plan.shortest_m, 2), "privacy_path_m": round(plan.privacy.length_m, 2),
                     "routes": len(plan.routes), "scenarios": {}}
            for sc in opts.scenarios:
                t0, occ = scenario_occupancy(base, world, sc, ep, plan)
                seeds = [opts.seed * 100_003 + k for k in range(opts.runs)]

                def one(s, occ=occ, t0=t0):
                    return run_one(world, plan, occ, t0, policies=opts.policies, seed=s,
                                   depart_within_s=opts.depart_within_s, ends=(ep.start, ep.goal))

                with ThreadPoolExecutor(max(1, opts.workers)) as pool:
                    rows = list(pool.map(one, seeds))
                if progress is not None:
                    progress(name, ep, sc, len(rows))
                summary = {}
                for pol in opts.policies:
                    summary[pol] = {}
                    for m in METRICS:
                        mean, lo, hi = _ci95(np.array([r[pol][m] for r in rows], np.float64))
                        summary[pol][m] = {"mean": round(mean, 4), "ci95": [round(lo, 4), round(hi, 4)]}
                    summary[pol]["arrived"] = int(sum(r[pol]["arrived"] for r in rows))
                e_out["scenarios"][sc] = {"time": hhmm(t0), "meetings_running": [m.to_dict() for m in
                                                                                   occ.meetings_at(t0)],
                                          "summary": summary, "runs": rows}
            b_out["episodes"].append(e_out)
        out["buildings"][name] = b_out
    out["table"] = table_rows(out)
    return out


def table_rows(results: dict) -> list[dict]:
    """One row per building, scenario and policy: the means over its episodes' runs, and the ratios of
    encounters and travel time to ``privacy-path`` and ``shortest`` (means of sums)."""
    rows = []
    for name, b in results["buildings"].items():
        scen = {s for e in b["episodes"] for s in e["scenarios"]}
        for sc in sorted(scen):
            per: dict = {}
            for e in b["episodes"]:
                for pol, s in e["scenarios"][sc]["summary"].items():
                    acc = per.setdefault(pol, {m: [] for m in METRICS})
                    for m in METRICS:
                        acc[m].append(s[m])
            ref = {p: {m: float(np.mean([v["mean"] for v in per[p][m]])) for m in METRICS} for p in per}
            for pol, acc in per.items():
                row = {"building": name, "scenario": sc, "policy": pol}
                for m in METRICS:
                    row[m] = round(float(np.mean([v["mean"] for v in acc[m]])), 3)
                    row[m + "_ci95"] = [round(float(np.mean([v["ci95"][0] for v in acc[m]])), 3),
                                        round(float(np.mean([v["ci95"][1] for v in acc[m]])), 3)]
                for other in ("privacy-path", "shortest"):
                    if other in ref and ref[other]["encounters"] > 0:
                        row[f"encounters_vs_{other}"] = round(ref[pol]["encounters"] / ref[other]["encounters"], 3)
                    if other in ref and ref[other]["travel_time_s"] > 0:
                        row[f"time_vs_{other}"] = round(ref[pol]["travel_time_s"] / ref[other]["travel_time_s"], 3)
                rows.append(row)
    return rows


def results_markdown(results: dict) -> str:
    """The results table as Markdown (``results.md``)."""
    lines = ["| building | scenario | policy | encounters [95% CI] | exposure [person-s] | p_risk_dynamic | "
             "travel [s] | wait [s] | enc. vs privacy-path | enc. vs shortest |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in results["table"]:
        lo, hi = r["encounters_ci95"]
        lines.append(f"| {r['building']} | {r['scenario']} | {r['policy']} | {r['encounters']:.2f} [{lo:.2f}, {hi:.2f}] "
                     f"| {r['exposure_person_s']:.1f} | {r['p_risk_dynamic']:.1f} | {r['travel_time_s']:.1f} | "
                     f"{r['wait_s']:.1f} | {r.get('encounters_vs_privacy-path', float('nan')):.2f} | "
                     f"{r.get('encounters_vs_shortest', float('nan')):.2f} |")
    return "\n".join(lines) + "\n"
