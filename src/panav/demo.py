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
          "PANAV_VLM_MODEL (and PANAV_VLM_BASE_URL for a local server, OPENAI_API_KEY for OpenAI); see README.")
    return ["--selector", "privacy"]


def _far_pair(mapdir: Path) -> tuple[str, str]:
    """An office and the WC farthest from it (the paper's office-to-bathroom episode)."""
    from .maps import load_bundle

    rooms = load_bundle(mapdir).rooms
    offices = [r for r in rooms if r.type == "office"]
    wcs = [r for r in rooms if r.type == "WC"]
    s, g = max(((o, w) for o in offices for w in wcs),
               key=lambda p: (p[0].center_m[0] - p[1].center_m[0]) ** 2 + (p[0].center_m[1] - p[1].center_m[1]) ** 2)
    return s.name, g.name


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "panav-demo")
    t0 = time.perf_counter()
    data = out / "data"
    run("synth", str(data), "--preset", "area3", "--seed", "3")
    run("build", str(data / "Area_1"), "-o", str(out / "maps_area3"))
    run("rooms", str(out / "maps_area3"))
    start, goal = _far_pair(out / "maps_area3")
    run("plan", str(out / "maps_area3"), "--start", start, "--goal", goal, "--instruction",
        "send medicine from the office to the bathroom", "-o", str(out / "plan_area3"), *selector_args())
    print(f"\ndemo finished in {time.perf_counter() - t0:.1f} s; pictures:")
    for p in sorted(out.rglob("*.png")):
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
