"""``panav routes``, ``panav plan``, ``panav evaluate`` and ``panav report``: candidates, choices, the metric."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..evaluation.harness import EvaluationOptions
from ..errors import InputError
from ._common import FORCE_HELP, JSON_HELP, float_list, print_json, progress_bar, say, table, warn
from ._params import duration_s
from .shared import SELECTOR_HELP, PlanningArgs, names, planning, route_search

app = typer.Typer(add_completion=False, rich_markup_mode=None)
E = EvaluationOptions


@app.command()
@route_search
def routes(source: Path = typer.Argument(..., metavar="TOPOLOGY_OR_MAPDIR",
                                         help="A topology file (JSON/YAML) or a map folder."),
           start: str = typer.Option(..., "--start", help="Start room."),
           goal: str = typer.Option(..., "--goal", help="Goal room."),
           as_json: bool = typer.Option(False, "--json", help=JSON_HELP), search: dict = None) -> None:
    """List candidate room sequences (ranked by metric length where known, else hops)."""
    from ..config import merge
    from ..pipeline.plan import PlanOptions, list_routes, named_transit

    opts = merge(PlanOptions(), **named_transit(dict(search, transit=names(search["transit"], "--transit"))))
    listing = list_routes(source, start, goal, opts)
    if listing.search.bound:
        warn(f"search stopped early ({listing.search.bound}); there may be more routes")
    if as_json:
        print_json({"routes": listing.rows, "examined": listing.search.examined, "bound": listing.search.bound,
                    "rule": listing.search.rule})
        return
    table(f"{len(listing.rows)} route(s) {start} -> {goal} ({listing.search.examined} examined, rule "
          f"{listing.search.rule})", ("#", "hops", "length [m]", "rooms"),
          [(i, r["hops"], "-" if r["length_m"] is None else f"{r['length_m']:.1f}", " -> ".join(r["rooms"]))
           for i, r in enumerate(listing.rows)])


@app.command()
@planning
def plan(ctx: typer.Context, mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
         start: str = typer.Option(..., "--start", help="Start room (e.g. office_3)."),
         goal: str = typer.Option(..., "--goal", help="Goal room (e.g. WC_2)."),
         instruction: str = typer.Option("", "--instruction", help="What is carried, e.g. 'send medicine ...'."),
         output: Path = typer.Option(..., "-o", "--output", help="Folder for plan.json and the pictures."),
         selector: str = typer.Option("shortest", "--selector", help=SELECTOR_HELP),
         force: bool = typer.Option(False, "--force", help=FORCE_HELP),
         as_json: bool = typer.Option(False, "--json", help="Print a JSON summary."),
         at: Optional[str] = typer.Option(None, "--at", help="Leave at this time of day (HH:MM): choose among the "
                                                            "candidates for the people expected then (panav[sim])."),
         depart_within: Optional[str] = typer.Option(None, "--depart-within",
                                                     help="With --at: also choose when to leave, within this wait "
                                                          "(e.g. 120, 90s, 5m) [s]."),
         occupancy: Optional[Path] = typer.Option(None, "--occupancy",
                                                  help="With --at: occupancy file (YAML; default the typical day)."),
         planning: PlanningArgs = None) -> None:
    """Candidate routes as metric paths, their pictures, and the chosen one (plan.json)."""
    from .._io import check_output_dir
    from ..maps.bundle import load_bundle
    from ..pipeline.plan import make_plan, write_plan

    opts = planning.options(selector)
    opts.validate()
    if (depart_within is not None or occupancy is not None) and at is None:
        raise InputError("--depart-within and --occupancy go with --at", hint="e.g. --at 10:55 --depart-within 120")
    at_s = wait_s = None
    if at is not None:
        from ..occupancy import clock

        at_s, wait_s = clock(at), duration_s(depart_within or "0", "--depart-within")
    check_output_dir(output, kind="plan", force=force, sources=(mapdir, *planning.inputs,
                                                                *((occupancy,) if occupancy else ())))
    bundle = load_bundle(mapdir)
    with progress_bar(ctx) as prog:
        if prog:
            prog("plan", 0, 1)
        if at_s is None:
            p, pics = make_plan(bundle, start, goal, instruction, opts)
        else:
            from ..live import plan_at
            from ..occupancy import bundle_rooms, load_occupancy

            occ = load_occupancy(occupancy, bundle_rooms(bundle)) if occupancy else None
            p, pics = plan_at(bundle, start, goal, instruction, opts, t_s=at_s, depart_within_s=wait_s,
                              occupancy=occ)
        write_plan(p, bundle, pics, output, opts, map_dir=mapdir, force=force)
        if prog:
            prog("plan", 1, 1)
    if p.search.bound:
        warn(f"route search stopped early ({p.search.bound})")
    fb = p.selection.get("fallback")
    if fb:
        warn(f"VLM failed ({fb['reason']}); used the {fb['selector']} selector instead")
    moved = [max(c.path.start_moved_m, c.path.goal_moved_m) for c in p.candidates]
    if moved and max(moved) > 0:
        say(f"note: start/goal moved off blocked room centres by up to {max(moved):.2f} m")
    if as_json:
        print_json({"plan": str(output / "plan.json"), "selected": p.selected, "selector": p.selector,
                    "tally": p.selection.get("tally"), "fallback": fb,
                    "candidates": [{"id": c.id, "kind": c.kind, "rooms": list(c.rooms),
                                    "length_m": round(c.path.length_m, 3)} for c in p.candidates]})
        return
    tally = {int(i): n for i, n in (p.selection.get("tally") or {}).items()}
    table(f"{len(p.candidates)} candidate(s) {start} -> {goal}",
          ("id", "length [m]", "cells", "rooms") + (("votes",) if tally else ()) + ("",),
          [(str(c.id) + ("" if c.kind == "route" else f" ({c.kind})"), f"{c.path.length_m:.1f}", c.path.length_cells,
            " -> ".join(c.rooms), *((tally.get(c.id, 0),) if tally else ()),
            f"selected ({p.selector})" if c.id == p.selected else "") for c in p.candidates])
    for rooms, why in p.search.unrealised[:3]:  # routes left out: never in silence
        say(f"  not realised: {' -> '.join(rooms)}: {why.split(': ', 1)[-1]}")
    if len(p.search.unrealised) > 3:
        say(f"  ... and {len(p.search.unrealised) - 3} more route(s) not realised (plan.json, search.routes)")
    b = p.baseline
    say(f"A* baseline: {b.length_m:.1f} m ({b.length_cells} cells); wrote {output}/plan.json, overview.png and "
        f"{len(p.candidates)} candidate picture(s) in {sum(v for k, v in p.timings.items() if k != 'total_s'):.2f} s; "
        f"open {output}/report.html")
    tm = p.params.get("time")
    if tm:
        c = next(x for x in tm["candidates"] if x["id"] == tm["selected"])
        say(f"at {tm['at']}: leave {'now' if not tm['wait_s'] else 'after ' + format(tm['wait_s'], '.0f') + ' s'} "
            f"({tm['depart']}) along candidate {tm['selected']}: {c['expected_encounters']:.2f} encounter(s), "
            f"{c['expected_exposure_person_s']:.0f} person-s of exposure expected; {tm['people_expected']:.0f} "
            f"people in the rooms" + (f", {len(tm['meetings_running'])} meeting(s) running" if tm['meetings_running']
                                      else "") + (f" (the selector chose {tm['selector_choice']})"
                                                  if tm['selector_choice'] != tm['selected'] else ""))
    if p.selector == "privacy" and not fb:
        say("selector 'privacy' is an offline rule; for the paper's VLM choice use --selector vlm "
            "--vlm-model NAME [--vlm-base-url URL] (see the docs)")


@app.command()
@planning
def evaluate(ctx: typer.Context,
             episodes: Path = typer.Option(..., "--episodes", help="Episodes file (YAML/JSON)."),
             output: Path = typer.Option(..., "-o", "--output", help="Folder for the results."),
             selectors: str = typer.Option(",".join(E.selectors), "--selectors",
                                           help="Comma list of selectors. " + SELECTOR_HELP),
             sigma_d: float = typer.Option(E.sigma_d, "--sigma-d",
                                           help="Scaling factor of the risk field (sigma = mu / sigma_d)."),
             sensitive: str = typer.Option(",".join(E.sensitive_types), "--sensitive",
                                           help="Room types of the field's sources (with office among them, a "
                                                "room not yet labelled, type room, counts as one)."),
             save_field: bool = typer.Option(False, "--save-field", help="Also write risk_field.npy per episode."),
             no_resume: bool = typer.Option(False, "--no-resume", help="Recompute finished episodes."),
             workers: int = typer.Option(E.workers, "--workers", help="Episodes evaluated in parallel."),
             privacy_weights: Optional[str] = typer.Option(
                 None, "--privacy-weights", help="Comma list of lambdas, e.g. 0,0.5,1,2,4,8: run privacy-path at each "
                                                 "and draw its P_risk-distance curve in pareto.png."),
             executor: str = typer.Option(E.executor, "--executor",
                                          help="local (threads of this process) | ray (Ray tasks; pip install "
                                               "'panav[ray]')."),
             ray_address: Optional[str] = typer.Option(None, "--ray-address",
                                                       help="An existing Ray cluster (e.g. ray://head:10001 or "
                                                            "auto); default: start a local Ray instance."),
             force: bool = typer.Option(False, "--force", help=FORCE_HELP),
             as_json: bool = typer.Option(False, "--json", help="Print results.json's summary as JSON."),
             planning: PlanningArgs = None) -> None:
    """Run every episode with the A* baseline, the selectors and the oracle; the paper's Table II."""
    from .._io import check_output_dir
    from ..evaluation import evaluate as run_eval
    from ..evaluation import load_episodes

    sels = names(selectors, "--selectors") if selectors.strip() else ()
    opts = planning.options(sels[-1] if sels else None)
    ev = EvaluationOptions(sels, names(sensitive, "--sensitive") or (), sigma_d, save_field, not no_resume, workers,
                           float_list(privacy_weights, "--privacy-weights") if privacy_weights else (), executor,
                           ray_address)
    eps, _ = load_episodes(episodes)
    check_output_dir(output, kind="evaluation", force=force, replaces=False,
                     sources=(episodes, *planning.inputs, *sorted({e.area for e in eps})))
    with progress_bar(ctx) as prog:
        results = run_eval(eps, output, ev, plan=opts, progress=prog)
    if as_json:
        print_json(results.summary.to_dict())
        return
    summary, methods = results.summary, results.methods
    areas = list(summary.areas)
    rows = []
    for m in methods:
        row = [m]
        for a in areas:
            v = summary.areas[a][m]
            pct = "" if m == "astar" or v.p_risk_vs_astar is None else f" ({100 * v.p_risk_vs_astar:.0f}%)"
            row += [f"{v.p_risk:.3f}{pct}", f"{v.length_m:.1f} ({v.length_cells})"]
        rows.append(row)
    table(f"P_risk and distance [m] (in cells, as the paper counts) over {len(eps)} episode(s), Table II layout",
          ("method", *[c for a in areas for c in (f"{a} P_risk", f"{a} distance [m] (cells)")]), rows)
    if summary.oracle_agreement:
        say("agreement with the oracle: " + ", ".join(f"{k} {v:.2f}" for k, v in summary.oracle_agreement.items()))
    for a in areas:
        say(f"{a}: {summary.choice_line(a)}")
    say(f"wrote {output}/results.json, results.md, results.csv, results_bars.png and {len(eps)} episode folder(s), "
        "each with pareto.png")


@app.command()
def report(folder: Path = typer.Argument(..., help="A folder written by `panav plan` or `panav evaluate`.")) -> None:
    """(Re)write report.html, the page to look at a plan or an evaluation in a browser."""
    from ..report import rewrite

    target = rewrite(folder)
    say(f"wrote {target} ({target.stat().st_size / 1e6:.1f} MB); open it in a browser")
