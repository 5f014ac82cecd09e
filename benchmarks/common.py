"""Benchmark helpers: timing, the result record, the shared 10-million-point building."""
from __future__ import annotations

import functools
import time
from dataclasses import asdict, dataclass, field


@dataclass
class Result:
    """One benchmark figure against its target.

    ``ratio`` is always measured against a baseline run in the same process, so that a
    noisy machine moves both sides together.
    """

    issue: int
    name: str
    value: float
    unit: str
    target: str
    ok: bool
    baseline: str = ""
    ratio: float | None = None
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


def best_of(fn, repeat: int = 3) -> float:
    """Best wall time of ``repeat`` calls [s]."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


#: the speed benchmarks' floor plan: the ring archetype (corridors along the facades, blocks of rooms between them),
#: so that their figures stay comparable across releases
#: (grid cells per point depend on the plan; the privacy benchmark covers every archetype)
SPEED_ARCHETYPE = "ring"


@functools.lru_cache(maxsize=4)
def building(preset: str, spacing_m: float, seed: int = 11):
    from panav.synth import generate_building

    return generate_building(preset, archetype=SPEED_ARCHETYPE, seed=seed, spacing_m=spacing_m)


@functools.lru_cache(maxsize=4)
def scene(preset: str, spacing_m: float, seed: int = 11):
    return building(preset, spacing_m, seed).scene()


#: where ipa_room_segmentation's test maps live publicly (their licence keeps them out of this repository)
IPA_PUBLIC_SUITE = "github.com/ipa320/ipa_coverage_planning, ipa_room_segmentation/common/files/test_maps"


def ipa_folder():
    """The folder of ipa's test maps: ``PANAV_IPA_MAPS``, else ``../shared/data/ipa_maps`` beside the checkout;
    None when neither exists."""
    import os
    from pathlib import Path

    env = os.environ.get("PANAV_IPA_MAPS")
    cand = Path(env) if env else Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "ipa_maps"
    return cand if cand.is_dir() else None


def ipa_map_yaml(png, folder):
    """A map_server map (``NAME.yaml`` + ``NAME.pgm`` in ``folder``) of one of ipa's test maps, as map_saver
    would have saved it: its grey channel only, 0.05 m per pixel, origin 0.

    ipa's PNGs carry an opaque alpha channel; map_server averages alpha in as a fourth channel in trinary
    mode, which reads their grey unknown (205) as free (see :class:`panav.ingest.gridmap.MapAlphaWarning`).
    ipa's own evaluation reads pixels >= 250 as free, and a robot's map.pgm has no alpha: the grey channel is
    the map, with ipa's reading of it: pixels >= 250 are free (254), the light greys under 250 (the fill of
    drawn walls and furniture, which map_server's default ``free_thresh`` would read as floor) occupied (0),
    darker ones as they are (black walls occupied, the grey outside unknown)."""
    from pathlib import Path

    import numpy as np
    from PIL import Image

    png, folder = Path(png), Path(folder)
    with Image.open(png) as im:
        grey = im.convert("LA").getchannel("L") if im.mode in ("LA", "RGBA", "PA", "P") else im.convert("L")
    v = np.asarray(grey)
    # ipa's evaluation and segmentations read pixels < 250 as obstacles; map_server's default
    # free_thresh (0.196) would read their light grey fills of walls and furniture (206-249) as floor
    v = np.where(v >= 250, 254, np.where(v > 205, 0, v)).astype(np.uint8)
    pgm = folder / f"{png.stem}.pgm"
    Image.fromarray(v).save(pgm)
    yaml = folder / f"{png.stem}.yaml"
    yaml.write_text(f"image: {pgm.name}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return yaml
