"""``make demo``: the main job end to end on the embedded default (a synthetic building).

Runs the same ``panav`` commands a user would type, prints each one, and leaves every
picture in the output folder (default ``./panav-demo``).
"""
from __future__ import annotations

import os
import shlex
import sys
import time
from pathlib import Path

from .cli import main as cli_main
from .synth import PRESETS


def run(*args: str) -> None:
    print(f"\n$ panav {' '.join(shlex.quote(a) for a in args)}", flush=True)
    code = cli_main(list(args))
    if code != 0:
        raise SystemExit(code)


def selector_args() -> list[str]:
    """``--selector vlm`` when a model is configured (env or config file), else the offline rule."""
    from .config import load_vlm_config

    model = os.environ.get("PANAV_VLM_MODEL") or load_vlm_config().get("model")
    if model:
        print(f"VLM configured ({model}): the demo lets it choose (--selector vlm)")
        return ["--selector", "vlm", "--on-vlm-failure", "privacy"]
    print("no VLM configured: the demo uses the offline rule (--selector privacy). To let a VLM choose, set "
          "PANAV_VLM_MODEL (and PANAV_VLM_BASE_URL for a local server, OPENAI_API_KEY for OpenAI); see docs/howto/vlm.md.")
    return ["--selector", "privacy"]


AREAS = (("area3", 3, "Area_3"), ("area4", 4, "Area_4"), ("area5a", 5, "Area_5a"))  # like the paper's scenes
ARCHETYPE_OF = {p: PRESETS[p].archetype for p, _, _ in AREAS}  # double-loaded, wings, core


def _clear_previous_maps(data: Path) -> None:
    """A rerun of the demo: the map bundles an earlier run built inside a dataset folder are the demo's own (panav's
    markers say so); removed, so that ``synth`` may replace the folder. Anything else there stops the demo."""
    from ._io import remove_panav_output

    maps = data / "maps"
    if maps.is_dir():
        for bundle in maps.iterdir():
            remove_panav_output(bundle, "map bundle")
        if not any(maps.iterdir()):
            maps.rmdir()


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "panav-demo")
    t0 = time.perf_counter()
    sel = selector_args()
    episodes = []
    for preset, seed, area in AREAS:
        data = out / "data" / preset
        _clear_previous_maps(data)
        run("synth", str(data), "--preset", preset, "--seed", str(seed), "--area", area,
            *(["--format", "s3dis,ply"] if preset == "area3" else []))
        run("build", str(data / area), "-o", str(data / "maps" / area))
        episodes += _episodes(data / "episodes.json")
    first = Path(episodes[0]["area"])
    run("rooms", str(first))
    ep = episodes[2]
    run("plan", ep["area"], "--start", ep["start"], "--goal", ep["goal"], "--instruction", ep["instruction"],
        "-o", str(out / "plan_area3"), *sel)
    _auto_rooms(out, ep, sel)
    from ._io import write_json_atomic

    write_json_atomic(out / "episodes.json", {"episodes": episodes})
    selectors = "shortest,privacy,privacy-path" + (",vlm" if "vlm" in sel else "")
    run("evaluate", "--episodes", str(out / "episodes.json"), "--selectors", selectors, "-o", str(out / "evaluation"),
        "--privacy-weights", "0,1,2,4,8", *(["--on-vlm-failure", "privacy"] if "vlm" in sel else []))
    from .records import read_results

    summary = read_results(out / "evaluation" / "results.json").summary
    print("\nDoes each building offer a discreet alternative to the A* route?")
    for (preset, _, _), area in zip(AREAS, summary.areas):
        print(f"  {area} ({ARCHETYPE_OF[preset]}): {summary.choice_line(area)}")
    print(f"\ndemo finished in {time.perf_counter() - t0:.1f} s. Pictures in {out}/:")
    folders: dict[Path, int] = {}
    for p in sorted(out.rglob("*.png")):
        folders[p.parent] = folders.get(p.parent, 0) + 1
    for folder, n in folders.items():
        print(f"  {folder}/ ({n} picture{'s' if n > 1 else ''})")
    print(f"The table: {out}/evaluation/results.md; the price of privacy per episode: "
          f"{out}/evaluation/episodes/*/pareto.png")
    print(f"Look at them in a browser: {out}/evaluation/report.html and {out}/plan_area3/report.html")
    print(f"Rooms panav found by itself: {out}/auto_area3/rooms.png and rooms.yaml; a plan on them: "
          f"{out}/plan_auto_area3/report.html")
    return 0


def _auto_rooms(out: Path, ep: dict, sel: list[str]) -> None:
    """The same floor as an unlabelled scan: panav finds its rooms (--rooms auto), then plans the same episode."""
    import json
    import warnings

    from .evaluation.segmentation import score_rooms
    from .maps import load_bundle

    data = out / "data" / "area3"
    run("build", str(data / "scan" / "scan.ply"), "--rooms", "auto", "-o", str(out / "auto_area3"))
    truth = json.loads((data / "truth.json").read_text())
    b = load_bundle(out / "auto_area3")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = score_rooms(b.maps.room_id, b.grid, [(r.name, r.type) for r in b.rooms],
                        [(p["a"], p["b"], p["kind"], p["center_m"]) for p in b.segmentation["passages"]],
                        truth["rooms"], truth["doors"])
    print(f"\nfound {s.rooms_found} rooms (the truth has {s.rooms_true}) and {s.hallways_found} hallway segments "
          f"with no hand-drawn room: mean room IoU of the room map {s.mean_room_iou:.2f}, door recall {s.door_recall:.2f}, "
          f"precision {s.door_precision:.2f}")
    start, goal = s.match.get(ep["start"]), s.match.get(ep["goal"])
    if start and goal:
        print(f"the same episode on the found rooms: {ep['start']} is {start}, {ep['goal']} is {goal}")
        run("plan", str(out / "auto_area3"), "--start", start, "--goal", goal, "--instruction", ep["instruction"],
            "-o", str(out / "plan_auto_area3"), *sel)


def _episodes(path: Path) -> list[dict]:
    import json

    eps = json.loads(path.read_text())["episodes"]
    for e in eps:
        e["area"] = str((path.parent / e["area"]).resolve())
    return eps


if __name__ == "__main__":
    raise SystemExit(main())
