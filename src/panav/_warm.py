"""The compiled kernels' first run: tell the user, and warm the cache ahead (``make venv`` does).

numba compiles each kernel on first use and caches the machine code beside the module
(``__pycache__/*.nbi``, ``*.nbc``); the first run in a fresh environment pays 10-20 s for
it. :func:`needs_compile` says whether that is still ahead; :func:`warm` compiles every
kernel on tiny inputs (``python -m panav._warm``).
"""
from __future__ import annotations

from pathlib import Path

KERNEL_MODULES = ("maps/_kernels", "planning/astar", "planning/exposure", "_geometry", "topology/_kernels",
                  "synth/_lidar_kernels", "maps/_lidar_kernels")


def needs_compile() -> bool:
    """True when some kernel module has no cached machine code yet."""
    root = Path(__file__).resolve().parent
    for mod in KERNEL_MODULES:
        folder = (root / mod).parent / "__pycache__"
        stem = Path(mod).name
        if not any(folder.glob(f"{stem}.*.nbi")):
            return True
    return False


def warm() -> None:
    """Compile every kernel on tiny inputs (fills numba's cache; a few seconds to a minute)."""
    import warnings

    import numpy as np

    from .ingest.scene import Scene
    from .maps import build_maps, segment_free_space
    from .planning import PathPlanner, astar, build_costmap, exposure_layer, simplify
    from .synth import generate_building
    from .topology import build_topology

    warnings.simplefilter("ignore")  # a coarse toy building: only the compilation matters
    b = generate_building("small", seed=0, spacing_m=0.3, furniture=False)
    scene: Scene = b.scene()
    maps = build_maps(scene, resolution=0.1)
    build_topology(scene)
    cm = build_costmap(maps.traversable, maps.grid.resolution)
    free = np.argwhere(cm.free)
    astar(cm.cost, tuple(free[0]), tuple(free[-1]))
    exposure_layer(maps.room_id, cm.free, np.ones(len(maps.rooms)) * 0.5, resolution=maps.grid.resolution)
    PathPlanner(maps, cm)
    simplify(np.array([[0.0, 0.0], [1.0, 0.1], [2.0, 0.0]]))
    segment_free_space(maps.traversable, grid=maps.grid, resolution_m=0.1)  # the watershed kernel
    from .maps._lidar_kernels import carve
    from .synth._lidar_kernels import cast, trace_all

    cast(np.ones((4, 4, 4), np.uint8), np.zeros(3), 1.0, np.full((1, 3), 1.5), np.array([[1.0, 0.0, 0.0]]), np.zeros(1),
         10.0, 0.0, 1.0, 0.0, 0)  # the lidar simulator's ray caster
    trace_all(np.zeros((4, 4), np.bool_), np.ones((1, 2)), np.full((1, 2), 2.0), 1.0, 4)  # its 2-D map's rays
    carve(np.zeros((4, 4), np.bool_), np.ones(1, np.int64), np.ones(1, np.int64), 2, 8, np.zeros((4, 4), np.bool_))


if __name__ == "__main__":
    import time

    t = time.perf_counter()
    warm()
    print(f"panav: compiled kernels cached in {time.perf_counter() - t:.1f} s")
