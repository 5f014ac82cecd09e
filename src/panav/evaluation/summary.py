"""The evaluation's summary: Table II sums per area and method, the choice, the leaderboard, and its texts.

Paper, EXPERIMENTS, Table II: per area, P_risk and distance summed over its episodes, one
row per method. The oracle is the candidate with the lowest P_risk: the best any selector
could do with these candidates. Everything here reads and returns typed records
(:mod:`panav.records`); the ``*_markdown`` and ``*_csv`` functions give results.md,
results.csv and leaderboard.csv.
"""
from __future__ import annotations

import csv
import io

import numpy as np

from ..records import (BASELINE, ORACLE, EpisodeResult, LeaderboardRow, MethodTotals, Summary, SweepTotals,
                       choice_threshold)


def pareto_front(points: list[tuple[int, float, float]]) -> list[int]:
    """Ids of the (id, distance, P_risk) points that no other point dominates (both <=, one <).

    Sorted by distance; ties in both values keep the lower id only.
    """
    front: list[int] = []
    best = np.inf
    for cid, _, risk in sorted(points, key=lambda p: (p[1], p[2], p[0])):
        if risk < best:
            front.append(cid)
            best = risk
    return front


def choice_of(astar_risk: float, oracle_risk: float) -> float | None:
    """``1 - oracle / A*``: the share of A*'s P_risk that the best candidate avoids (None when A* has none)."""
    return round(1.0 - oracle_risk / astar_risk, 4) if astar_risk > 0 else None


def _ratio(a: float, b: float) -> float | None:
    return round(a / b, 4) if b else None


def summarise(rows: list[EpisodeResult], methods: list[str]) -> Summary:
    """Per area and method: sums of P_risk, cells and metres; ratios to A* and the oracle; choice; agreement."""
    sums: dict[str, dict[str, list]] = {}
    for r in rows:
        a = sums.setdefault(r.area, {m: [0.0, 0, 0.0, 0] for m in methods})
        for m in methods:
            v = r.methods[m]
            acc = a[m]
            acc[0] += v.p_risk
            acc[1] += v.length_cells
            acc[2] += v.length_m
            acc[3] += 1
    areas: dict[str, dict[str, MethodTotals]] = {}
    for name, a in sums.items():
        base_r, base_c, orc_r = round(a[BASELINE][0], 3), a[BASELINE][1], a[ORACLE][0]
        areas[name] = {m: MethodTotals(round(v[0], 3), v[1], round(v[2], 2), v[3], _ratio(round(v[0], 3), base_r),
                                       _ratio(v[0], orc_r), _ratio(v[1], base_c)) for m, v in a.items()}
    sweep: dict[str, dict[float, list]] = {}
    for r in rows:
        for pt in r.privacy_sweep:
            acc = sweep.setdefault(r.area, {}).setdefault(pt.privacy_weight, [0.0, 0])
            acc[0] += pt.p_risk
            acc[1] += pt.length_cells
    choice = {name: choice_of(a[BASELINE].p_risk, a[ORACLE].p_risk) for name, a in areas.items()}
    agreement = {}
    for sel in [m for m in methods if m not in (BASELINE, ORACLE)]:
        if any(r.methods[sel].kind == "privacy-path" for r in rows):
            continue  # a path of its own (privacy-path): compared by P_risk / oracle, never "agrees"
        agree = [r.methods[sel].path_id == r.methods[ORACLE].path_id for r in rows]
        agreement[sel] = round(sum(agree) / len(agree), 4) if agree else None
    return Summary(
        areas, choice, tuple(leaderboard(rows, [m for m in methods if m not in (BASELINE, ORACLE)])),
        {name: c is not None and c >= choice_threshold for name, c in choice.items()},
        {a: tuple(SweepTotals(lam, round(v[0], 3), v[1], _ratio(v[0], areas[a][BASELINE].p_risk),
                              _ratio(v[1], areas[a][BASELINE].length_cells)) for lam, v in sorted(per.items()))
         for a, per in sweep.items()},
        agreement)


def leaderboard(rows: list[EpisodeResult], selectors: list[str]) -> list[LeaderboardRow]:
    """One row per selector over every episode: P_risk and distance / A*, oracle agreement, and the VLM figures."""
    out = []
    a_r = sum(r.methods[BASELINE].p_risk for r in rows)
    a_d = sum(r.methods[BASELINE].length_cells for r in rows)
    o_r = sum(r.methods[ORACLE].p_risk for r in rows)
    for s in selectors:
        pr = sum(r.methods[s].p_risk for r in rows)
        kw: dict = {}
        stats = [r.vlm[s] for r in rows if s in r.vlm]
        if stats:
            lat = [x for st in stats for x in st.latencies_s]
            agree = [st.vote_agreement for st in stats if st.vote_agreement is not None]
            votes = sum(st.votes for st in stats)
            costs = [st.cost for st in stats if st.cost is not None]
            kw = {"vote_agreement": round(float(np.mean(agree)), 4) if agree else None,
                  "valid_votes": round(sum(st.valid for st in stats) / votes, 4) if votes else None,
                  "fallbacks": sum(st.fallback for st in stats),
                  "prompt_tokens": sum(st.prompt_tokens for st in stats),
                  "completion_tokens": sum(st.completion_tokens for st in stats),
                  "latency_p50_s": round(float(np.percentile(lat, 50)), 3) if lat else None,
                  "latency_p95_s": round(float(np.percentile(lat, 95)), 3) if lat else None,
                  "cost": round(sum(costs), 6) if costs else None}
        own_paths = any(r.methods[s].kind == "privacy-path" for r in rows)
        out.append(LeaderboardRow(
            s, len(rows), _ratio(pr, a_r), _ratio(pr, o_r),
            _ratio(sum(r.methods[s].length_cells for r in rows), a_d),
            None if own_paths else round(sum(r.methods[s].path_id == r.methods[ORACLE].path_id for r in rows)
                                         / len(rows), 4), **kw))
    return out


def _f(v, d=2) -> str:
    return "–" if v is None else (f"{v:.{d}f}" if isinstance(v, float) else str(v))


def table_markdown(summary: Summary, methods: list[str]) -> str:
    """The paper's Table II layout: one row per method; per area P_risk and Distance [m] (the paper's cells in
    brackets)."""
    areas = list(summary.areas)
    head = "| Method | " + " | ".join(f"{a} P_risk | {a} Distance [m] (cells)" for a in areas) + " |"
    sep = "|---|" + "---:|---:|" * len(areas)
    lines = ["# Results (Table II layout): P_risk and distance [m] (in cells, as the paper counts), summed over "
             "each area's episodes", "",
             head, sep]
    for m in methods:
        cells = []
        for a in areas:
            v = summary.areas[a][m]
            ratio = "" if m == BASELINE or v.p_risk_vs_astar is None else f" ({100 * v.p_risk_vs_astar:.0f}%)"
            cells.append(f"{v.p_risk:.3f}{ratio} | {v.length_m:.1f} ({v.length_cells})")
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", "Percentages: P_risk relative to the A* baseline."]
    if summary.choice:
        lines += ["", f"Choice (1 - oracle / A* P_risk: the share of A*'s exposure the best candidate avoids; "
                  f">= {choice_threshold:.2f} means the building offers a discreet alternative):", ""]
        lines += [f"- {a}: {summary.choice_line(a)}" for a in areas]
    if summary.privacy_sweep:
        lines += ["", "privacy-path along the lambda sweep (P_risk / A*, distance / A*):", ""]
        for a, pts in summary.privacy_sweep.items():
            lines.append(f"- {a}: " + "; ".join(f"λ={p.privacy_weight:g}: {p.p_risk_vs_astar:.2f}, "
                                                 f"{p.distance_vs_astar:.2f}x"
                                                 for p in pts if p.p_risk_vs_astar is not None))
    if any(r.asks_vlm for r in summary.leaderboard):
        lines += ["", "Leaderboard (all episodes):", "",
                  "| selector | P_risk / A* | / oracle | distance / A* | oracle agreement | vote agreement | valid votes | "
                  "fallbacks | prompt tokens | completion tokens | latency p50 [s] | p95 [s] | cost |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for r in summary.leaderboard:
            lines.append(f"| {r.selector} | {_f(r.p_risk_vs_astar)} | {_f(r.p_risk_vs_oracle)} | "
                         f"{_f(r.distance_vs_astar)} | {_f(r.oracle_agreement)} | {_f(r.vote_agreement)} | "
                         f"{_f(r.valid_votes)} | {_f(r.fallbacks)} | {_f(r.prompt_tokens)} | "
                         f"{_f(r.completion_tokens)} | {_f(r.latency_p50_s, 3)} | {_f(r.latency_p95_s, 3)} | "
                         f"{_f(r.cost, 4)} |")
    if summary.oracle_agreement:
        lines += ["", "Agreement with the oracle (fraction of episodes choosing the lowest-P_risk candidate): "
                  + ", ".join(f"{k} {v:.2f}" for k, v in summary.oracle_agreement.items())]
    return "\n".join(lines) + "\n"


LEADERBOARD_COLUMNS = ("selector", "episodes", "p_risk_vs_astar", "p_risk_vs_oracle", "distance_vs_astar",
                       "oracle_agreement", "vote_agreement", "valid_votes", "fallbacks", "prompt_tokens",
                       "completion_tokens", "latency_p50_s", "latency_p95_s", "cost")


def leaderboard_csv(board) -> str:
    """The leaderboard as CSV: one row per selector (VLM columns empty for the others)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(LEADERBOARD_COLUMNS)
    for r in board:
        w.writerow(["" if getattr(r, c) is None else getattr(r, c) for c in LEADERBOARD_COLUMNS])
    return buf.getvalue()


def table_csv(summary: Summary, methods: list[str]) -> str:
    """results.csv: one row per area and method."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["area", "method", "p_risk", "distance_cells", "distance_m", "p_risk_vs_astar", "distance_vs_astar",
                "episodes"])
    for a, per in summary.areas.items():
        for m in methods:
            v = per[m]
            w.writerow([a, m, v.p_risk, v.length_cells, v.length_m, v.p_risk_vs_astar, v.distance_vs_astar,
                        v.episodes])
    return buf.getvalue()
