"""``panav simulate``: the policies among moving people (JuPedSim), over scenarios and runs."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from ._common import FORCE_HELP, JSON_HELP, print_json, say
from ._params import duration_s, names

app = typer.Typer(add_completion=False, rich_markup_mode=None)


@app.command()
def simulate(episodes: Path = typer.Option(..., "--episodes", help="Episodes file (YAML/JSON: area, start, goal, "
                                                                     "instruction), as for `panav evaluate`."),
             output: Path = typer.Option(..., "-o", "--output", help="Folder for results.json, results.md, "
                                                                      "results.png."),
             policies: str = typer.Option("shortest,privacy-path,timed,replan,oracle", "--policies",
                                          help="Comma list of shortest, privacy-path, timed, replan, oracle, and "
                                               "selector:NAME (a `panav plan` selector's pick, e.g. selector:vlm)."),
             runs: int = typer.Option(20, "--runs", help="Runs (draws of the people) per episode and scenario."),
             seed: int = typer.Option(0, "--seed", help="Seed of the occupancy and of the runs."),
             scenarios: str = typer.Option("morning,meeting,lunch", "--scenarios",
                                           help="Comma list of morning (09:20), meeting (10:55, a meeting letting "
                                                "out beside the A* path), lunch (12:05), meeting-on-route (10:55, "
                                                "the meeting beside the static privacy path)."),
             occupancy: Optional[Path] = typer.Option(None, "--occupancy",
                                                      help="Occupancy file (YAML; default: the typical day)."),
             depart_within: str = typer.Option("120", "--depart-within",
                                               help="Longest wait before leaving that timed, replan and oracle may "
                                                    "choose (e.g. 120, 90s, 2m) [s]."),
             max_detour: float = typer.Option(3.0, "--max-detour", help="Detour budget R (x the shortest path)."),
             workers: int = typer.Option(2, "--workers", help="Runs simulated in parallel (threads)."),
             predictor: str = typer.Option("mean", "--predictor",
                                           help="What timed and replan expect from the schedule: mean (its walks, "
                                                "weighted), sampled (12 futures drawn and walked in JuPedSim) or "
                                                "rollout (their first choice: every route and wait walked by the "
                                                "robot among --rollout-futures futures drawn; a minute per trip "
                                                "and scenario)."),
             rollout_futures: int = typer.Option(12, "--rollout-futures",
                                                 help="With --predictor rollout: futures drawn per option."),
             executor: str = typer.Option("local", "--executor",
                                          help="Where the runs go: local (threads) or ray (panav[ray])."),
             ray_address: Optional[str] = typer.Option(None, "--ray-address",
                                                       help="With --executor ray: an existing cluster."),
             vlm_model: Optional[str] = typer.Option(None, "--vlm-model", help="For selector:vlm: the model."),
             vlm_base_url: Optional[str] = typer.Option(None, "--vlm-base-url",
                                                        help="For selector:vlm: an OpenAI-compatible server."),
             force: bool = typer.Option(False, "--force", help=FORCE_HELP),
             as_json: bool = typer.Option(False, "--json", help=JSON_HELP)) -> None:
    """Judge the policies among moving people: encounters, exposure, P_risk in time, travel time (JuPedSim)."""
    from .._io import atomic_dir, check_output_dir, to_json, write_text_atomic
    from ..evaluation.episode import load_episodes
    from ..maps import load_bundle
    from ..render import replay_image, save_png, simulation_png
    from ..report import simulation_page, simulation_report_data
    from ..simulation import SimEpisode, SimOptions, results_markdown, simulate as run

    from ..pipeline.plan import plan_options

    vlm = {k: v for k, v in (("model", vlm_model), ("base_url", vlm_base_url)) if v is not None}
    opts = SimOptions(policies=names(policies, "--policies"), runs=runs, seed=seed,
                      scenarios=names(scenarios, "--scenarios"),
                      depart_within_s=duration_s(depart_within, "--depart-within"),
                      max_detour=max_detour, workers=workers, occupancy_file=str(occupancy) if occupancy else None,
                      plan_options=plan_options(vlm=vlm), executor=executor, ray_address=ray_address,
                      predictor=predictor, rollout_futures=rollout_futures)
    opts.validate()
    eps, _ = load_episodes(episodes)
    check_output_dir(output, kind="simulation", force=force, what="-o", sources=[episodes, *{e.area for e in eps},
                                                                    *((occupancy,) if occupancy else ())])
    bundles, per = {}, {}
    for e in eps:
        name = Path(e.area).name
        if name not in bundles:
            bundles[name] = load_bundle(e.area)
        per.setdefault(name, []).append(SimEpisode(e.start, e.goal, e.instruction or "send a classified file"))
    t0 = time.perf_counter()

    def progress(building, ep, scenario, n):
        say(f"  {building}: {ep.start} -> {ep.goal}, {scenario}: {n} run(s)")

    replays: dict = {}
    results = run(bundles, per, opts, progress=None if as_json else progress, replays=replays)
    results["seconds"] = round(time.perf_counter() - t0, 2)
    with atomic_dir(output, kind="simulation", force=force) as tmp:
        write_text_atomic(tmp / "results.json", to_json(results))
        write_text_atomic(tmp / "results.md", results_markdown(results))
        (tmp / "results.png").write_bytes(simulation_png(results["table"]))
        for (building, scenario), (ep, runs) in replays.items():  # the first run of the first episode, replayed
            first = next(iter(runs.values()))
            img = replay_image(bundles[building].maps, {p: r.robot_xy for p, r in runs.items()}, first.people_xy,
                               first.seated_at(first.depart_s),  # in their rooms as the robot set off
                               title=f"{building}, {scenario}: {ep.start} -> {ep.goal}, run 1")
            save_png(img, tmp / f"replay_{building}_{scenario}.png", palette=True)
        write_text_atomic(tmp / "report.html", simulation_page(simulation_report_data(bundles, replays, results),
                                                               title="panav simulate"))
    if as_json:
        print_json({"output": str(output), "table": results["table"], "seconds": results["seconds"]})
        return
    say(results_markdown(results).rstrip())
    say(f"wrote {output}/results.json, results.md, results.png and {len(replays)} replay picture(s) in "
        f"{results['seconds']:.1f} s; open {output}/report.html")
