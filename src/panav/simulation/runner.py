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

import functools
import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..occupancy import Meeting, Occupancy, bundle_rooms, clock, hhmm, typical_day
from .episode import simulate_segment
from .metrics import trip_cost
from ..live import EpisodeOptions, LiveOptions, Navigator, Predictor, plan_options, prediction_horizon_s, with_waits
from ..occupancy.world import SimWorld, sim_world
from .policies import POLICIES, choose, control_s, oracle_predictor, rollout_choice, sampled_predictor

#: name -> (time of day, what it adds): the benchmark's three moments of a typical day
SCENARIOS = {"morning": ("09:20", None), "meeting": ("10:55", "meeting"), "lunch": ("12:05", None),
             "meeting-on-route": ("10:55", "meeting-on-route")}
DEFAULT_SCENARIOS = ("morning", "meeting", "lunch")  #: what ``panav simulate`` runs unless told
depart_within_default_s = 120.0  # [s]
warm_up_s = 90.0  # [s] people walk this long before the request, so corridors are not empty at its start
meeting_people = 10  # the "meeting letting out" scenario's head count
meeting_ends_after_s = 15.0  # [s] after the request, that meeting ends: its people walk out as the robot sets off
SELECTOR_PREFIX = "selector:"  #: a policy ``selector:NAME``: that panav plan selector's choice among the candidates
PREDICTORS = ("mean", "sampled", "rollout")  #: what timed and replan expect (:class:`SimOptions`)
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
    scenarios: tuple[str, ...] = DEFAULT_SCENARIOS
    depart_within_s: float = depart_within_default_s
    max_detour: float = 3.0
    workers: int = 2
    occupancy_file: str | None = None
    plan_options: object = None  # PlanOptions for the ``selector:NAME`` policies (the VLM's settings); None: defaults
    predictor: str = "mean"  # what timed and replan expect: mean (weighted walks), sampled (futures drawn, walked)
    #                          or rollout (their first choice: every option walked by the robot among futures drawn)
    rollout_futures: int = 12  # futures of the rollout predictor
    executor: str = "local"  # local (threads) or ray (pip install 'panav[ray]'): where the runs go
    ray_address: str | None = None  # an existing Ray cluster (None: a local instance for this run)

    def validate(self) -> None:
        bad = [p for p in self.policies if p not in POLICIES and not p.startswith(SELECTOR_PREFIX)]
        if bad:
            raise InputError(f"unknown policy: {', '.join(bad)}",
                             hint=f"use {', '.join(POLICIES)} or {SELECTOR_PREFIX}NAME (a panav plan selector)")
        sels = [p[len(SELECTOR_PREFIX):] for p in self.policies if p.startswith(SELECTOR_PREFIX)]
        if sels:
            from ..pipeline.plan import PlanOptions
            from ..selection import check_selectors

            check_selectors(tuple(sels), (self.plan_options or PlanOptions()).selection_options())
        bad = [s for s in self.scenarios if s not in SCENARIOS]
        if bad:
            raise InputError(f"unknown scenario: {', '.join(bad)}", hint=f"use {', '.join(SCENARIOS)}")
        if self.predictor not in PREDICTORS:
            raise InputError(f"unknown predictor '{self.predictor}'", hint=f"use {', '.join(PREDICTORS)}")
        if not 1 <= self.rollout_futures <= 1000:
            raise InputError(f"--rollout-futures must be 1-1000, got {self.rollout_futures}")
        if self.executor not in ("local", "ray"):
            raise InputError(f"unknown executor '{self.executor}'", hint="use local or ray")
        if not 1 <= self.runs <= 10_000:
            raise InputError(f"--runs must be 1-10000, got {self.runs}")
        if not 0 <= self.depart_within_s <= 3600:
            raise InputError(f"--depart-within must be 0-3600 s, got {self.depart_within_s:g}")
        if not 1.0 <= self.max_detour <= 100:
            raise InputError(f"--max-detour must be 1-100, got {self.max_detour:g}")


def scenario_occupancy(base: Occupancy, world: SimWorld, name: str, ep: SimEpisode, plan: EpisodeOptions) -> tuple:
    """(request time [s], occupancy) of a scenario: its time of day; "meeting" adds a meeting of
    :data:`meeting_people` in the meeting room nearest the A* path, ending :data:`meeting_ends_after_s` after the
    request; "meeting-on-route" the same meeting in the room nearest the static privacy path (the one the robot
    takes unless it chooses otherwise: where leaving later or another way can pay)."""
    t0 = clock(SCENARIOS[name][0])
    occ = base
    kind = SCENARIOS[name][1]
    if kind in ("meeting", "meeting-on-route"):
        beside = plan.privacy.path_xy if kind == "meeting-on-route" else plan.astar.path_xy
        rooms = [r for r, t in zip(world.rooms, world.types) if t in ("conferenceRoom", "auditorium")
                 and r not in (ep.start, ep.goal)] or [r for r, t in zip(world.rooms, world.types)
                                                       if t == "office" and r not in (ep.start, ep.goal)]
        if rooms:
            def dist(r):
                pts = world.anchors.get(r)
                if pts is None or not len(pts):
                    return math.inf
                return float(np.min(np.linalg.norm(beside - pts.mean(axis=0), axis=1)))
            room = min(rooms, key=dist)
            occ = base.with_meeting(Meeting(room, t0 - 3000.0, t0 + meeting_ends_after_s, meeting_people,
                                            "letting out"))
    return t0, occ


def selector_picks(bundle, world: SimWorld, ep: SimEpisode, opts: SimOptions, occ: Occupancy, t0: float) -> dict:
    """Each ``selector:NAME`` policy's choice for one episode and scenario, as ``panav plan --at`` makes it (a VLM
    sees the moment in its prompt and leaves after its pick's best wait; an offline selector's pick leaves now):
    policy -> (Option, record)."""
    from dataclasses import replace as dc_replace

    from ..live import Option as LiveOption, plan_at
    from ..pipeline.plan import PlanOptions

    out = {}
    base = opts.plan_options or PlanOptions()
    for pol in (p for p in opts.policies if p.startswith(SELECTOR_PREFIX)):
        name = pol[len(SELECTOR_PREFIX):]
        p, _ = plan_at(bundle, ep.start, ep.goal, ep.instruction, dc_replace(base, selector=name), t_s=t0,
                       depart_within_s=opts.depart_within_s if name.startswith("vlm") else 0.0, occupancy=occ,
                       world=world)
        rec = p.params["time"]
        c = p.candidate(rec["selector_choice"])  # the selector's own pick (plan --at replaces an offline one)
        wait = rec["wait_s"] if name.startswith("vlm") else 0.0
        out[pol] = (LiveOption(np.asarray(c.path.waypoints_m, np.float64), float(c.path.length_m), float(wait),
                               f"candidate:{c.id}"), {"selector_choice": rec["selector_choice"]})
    return out


def ci95(x: np.ndarray) -> tuple[float, float, float]:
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


def run_one(world: SimWorld, plan: EpisodeOptions, occ: Occupancy, t0: float, *, policies, seed: int,
            live: LiveOptions, ends: tuple[str, str], navigator: Navigator, keep: dict | None = None,
            picks: dict | None = None) -> dict:
    """Every policy's cost on one draw of the people (``seed``); ``navigator``: the trip's
    :class:`~panav.live.Navigator` at its request (its first choice, and the schedule's expectations), shared by
    the runs; ``keep``: a dict that receives each policy's :class:`SimRun`."""
    horizon = prediction_horizon_s(plan, live)
    trips = occ.trips(t0 - warm_up_s, t0 + horizon, seed=seed)
    seated = occ.seated(t0, seed=seed)
    options = with_waits(plan.all, live.depart_within_s)
    out = {}
    future = None
    for pol in policies:
        controller = None
        how: dict = {}
        if pol.startswith(SELECTOR_PREFIX):  # chosen once per episode and scenario (``picks``)
            o, how = picks[pol]
        elif pol == "shortest":
            o = plan.astar
        elif pol == "privacy-path":
            o = plan.privacy
        elif pol in ("timed", "replan"):
            o = navigator.first
            how = {"expected_cost": round(navigator.first_decision.cost, 4)}
            if pol == "replan":
                controller = _replanner(navigator.fresh())
        else:  # oracle
            if future is None:
                future = simulate_segment(world, trips, seated, t0_s=t0 - warm_up_s, t_end_s=t0 + horizon,
                                          seed=seed)
            o, c = choose(options, oracle_predictor(world, future, t0, exclude=ends))
            how = {"true_cost": round(c, 4) if math.isfinite(c) else None}
        run = simulate_segment(world, trips, seated, t0_s=t0 - warm_up_s, t_end_s=t0 + horizon,
                               robot_path_xy=o.path_xy, depart_s=t0 + o.wait_s, seed=seed, controller=controller,
                               control_s=control_s, sensor_range_m=live.sensor_range_m)
        if keep is not None:
            keep[pol] = run
        cost = trip_cost(run, world, sigma_m=plan.sigma_m, cell_m=plan.cell_m, t_request_s=t0, exclude=ends)
        out[pol] = {**cost.to_dict(), "route": o.origin, "chose_wait_s": o.wait_s, "walks": run.walks,
                    "switches": run.switches, **how}
    return out


def _replanner(nav: Navigator):
    """The simulation's controller of a replanning robot: what it sees goes to ``nav``, which chooses again."""
    def controller(t, here, seen):
        nav.observe(seen, t)
        d = nav.next_waypoints(here, t)
        return (d.waypoints_m if d.changed else None), d.wait_s

    return controller


def _run_seed(world, plan, occ, t0, policies, live, ends, navigator, picks, seed):
    """:func:`run_one` for one seed (picklable as a partial: the Ray executor's task)."""
    return run_one(world, plan, occ, t0, policies=policies, seed=seed, live=live, ends=ends, navigator=navigator,
                   picks=picks)


def simulate(bundles: dict, episodes: dict, opts: SimOptions, *, progress=None, replays: dict | None = None) -> dict:
    """Simulate ``episodes[name]`` (lists of :class:`SimEpisode`) on ``bundles[name]`` (map bundles).

    With ``opts.executor == "ray"`` the runs are Ray tasks of one Ray session.
    ``replays``: a dict that receives, per (building, scenario), the first episode and its first run's
    :class:`~panav.simulation.episode.SimRun` per policy (for :func:`panav.render.replay_image`).

    Returns the results record (``results.json``): per building, scenario and policy the means and
    95 % intervals over runs, with every run's row.
    """
    opts.validate()
    if opts.executor == "ray":
        from ..evaluation.executors import ray_session

        with ray_session(opts.ray_address):
            return _simulate(bundles, episodes, opts, progress=progress, replays=replays)
    return _simulate(bundles, episodes, opts, progress=progress, replays=replays)


def _simulate(bundles: dict, episodes: dict, opts: SimOptions, *, progress=None, replays: dict | None = None) -> dict:
    """The body of :func:`simulate`."""
    opts.validate()
    from ..occupancy import load_occupancy

    out = {"options": {"policies": list(opts.policies), "runs": opts.runs, "seed": opts.seed,
                       "scenarios": {s: SCENARIOS[s][0] for s in opts.scenarios},
                       "depart_within_s": opts.depart_within_s, "max_detour": opts.max_detour,
                       "occupancy": opts.occupancy_file or "typical day", "executor": opts.executor},
           "buildings": {}}
    for name, bundle in bundles.items():  # loop over buildings
        world = sim_world(bundle, seed=opts.seed)
        rooms = bundle_rooms(bundle)
        base = load_occupancy(opts.occupancy_file, rooms, seed=opts.seed) if opts.occupancy_file else \
            typical_day(rooms, seed=opts.seed)
        b_out = {"occupancy": base.to_dict(), "episodes": []}
        for ep in episodes[name]:
            plan = plan_options(bundle, ep.start, ep.goal, instruction=ep.instruction, max_detour=opts.max_detour)
            live = LiveOptions(depart_within_s=opts.depart_within_s, max_detour=opts.max_detour)
            e_out = {"start": ep.start, "goal": ep.goal, "instruction": ep.instruction,
                     "shortest_m": round(plan.shortest_m, 2), "privacy_path_m": round(plan.privacy.length_m, 2),
                     "routes": len(plan.routes), "scenarios": {}}
            for sc in opts.scenarios:
                t0, occ = scenario_occupancy(base, world, sc, ep, plan)
                seeds = [opts.seed * 100_003 + k for k in range(opts.runs)]
                if opts.predictor == "sampled":
                    pred = sampled_predictor(world, occ, t0, prediction_horizon_s(plan, live),
                                             exclude=(ep.start, ep.goal), seed=opts.seed)
                else:
                    pred = Predictor.from_schedule(world, occ, t0, prediction_horizon_s(plan, live),
                                                   exclude=(ep.start, ep.goal))
                first = None
                if opts.predictor == "rollout" and any(p in ("timed", "replan") for p in opts.policies):
                    roll = rollout_choice(world, occ, plan, t0, prediction_horizon_s(plan, live),
                                          depart_within_s=live.depart_within_s, exclude=(ep.start, ep.goal),
                                          futures=opts.rollout_futures, seed=opts.seed, warm_up_s=warm_up_s,
                                          workers=opts.workers)
                    first = (roll.option, roll.cost)
                # the first choice, once: every run starts from it
                nav = Navigator(bundle, ep.start, ep.goal, t_s=t0, occupancy=occ, options=live, world=world,
                                plan=plan, predictor=pred, first=first)
                picks = selector_picks(bundle, world, ep, opts, occ, t0) if any(
                    p.startswith(SELECTOR_PREFIX) for p in opts.policies) else {}
                one = functools.partial(_run_seed, world, plan, occ, t0, opts.policies, live, (ep.start, ep.goal),
                                        nav, picks)

                kept: dict = {}
                first_row = run_one(world, plan, occ, t0, policies=opts.policies, seed=seeds[0], live=live,
                                    ends=(ep.start, ep.goal), navigator=nav, keep=kept, picks=picks)
                if opts.executor == "ray":
                    from ..evaluation.executors import map_on_ray

                    rows = [first_row] + map_on_ray(one, seeds[1:])
                else:
                    with ThreadPoolExecutor(max(1, opts.workers)) as pool:
                        rows = [first_row] + list(pool.map(one, seeds[1:]))
                if replays is not None and ep is episodes[name][0]:
                    replays[(name, sc)] = (ep, kept)
                if progress is not None:
                    progress(name, ep, sc, len(rows))
                summary = {}
                for pol in opts.policies:
                    summary[pol] = {}
                    for m in METRICS:
                        mean, lo, hi = ci95(np.array([r[pol][m] for r in rows], np.float64))
                        summary[pol][m] = {"mean": round(mean, 4), "ci95": [round(lo, 4), round(hi, 4)]}
                    summary[pol]["arrived"] = int(sum(r[pol]["arrived"] for r in rows))
                e_out["scenarios"][sc] = {"time": hhmm(t0), "meetings_running": [m.to_dict() for m in
                                                                                   occ.meetings_at(t0)],
                                          "summary": summary, "runs": rows}
                if first is not None:
                    e_out["scenarios"][sc]["rollout"] = {**roll.to_dict(), "futures": opts.rollout_futures}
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
        lines.append(f"| {r['building']} | {r['scenario']} | {r['policy']} | "
                     f"{r['encounters']:.2f} [{lo:.2f}, {hi:.2f}] "
                     f"| {r['exposure_person_s']:.1f} | {r['p_risk_dynamic']:.1f} | {r['travel_time_s']:.1f} | "
                     f"{r['wait_s']:.1f} | {r.get('encounters_vs_privacy-path', float('nan')):.2f} | "
                     f"{r.get('encounters_vs_shortest', float('nan')):.2f} |")
    return "\n".join(lines) + "\n"
