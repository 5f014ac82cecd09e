"""Shared fixtures: an isolated cache and one small synthetic building per session."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path_factory, monkeypatch):
    """Every test gets a cache folder of its own session (never ~/.cache)."""
    monkeypatch.setenv("PANAV_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


@pytest.fixture(autouse=True)
def _quick_backoff(monkeypatch):
    """Transport retries back off from 20 ms instead of 0.5 s: the tries, their count and Retry-After are the
    same, the suite sleeps less (the real backoff is what a user gets)."""
    import panav.selection.vlm as vlm

    monkeypatch.setattr(vlm, "backoff_base", 0.02)


@pytest.fixture
def cli(capsys):
    """Run ``panav ARGS`` in process: ``cli(*args)`` -> (exit code, stdout, stderr); arguments may be paths."""
    from panav.cli import main

    def run(*args):
        code = main([str(a) for a in args])
        cap = capsys.readouterr()
        return code, cap.out, cap.err

    return run


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory) -> dict:
    """The 'small' preset (seed 7) in all three formats; returns synthesize()'s dict."""
    from panav.synth import synthesize

    os.environ.setdefault("PANAV_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))
    out = tmp_path_factory.mktemp("small")
    written = synthesize(out, preset="small", seed=7, formats=("s3dis", "mat", "ply"))
    written["truth_data"] = json.loads(Path(written["truth"]).read_text())
    return written


@pytest.fixture(scope="session")
def small_building():
    from panav.synth import generate_building

    return generate_building("small", seed=7)


@pytest.fixture(scope="session")
def small_built(small_dataset):
    """``panav build`` of the small building, as the library call (panav.pipeline.build_bundle)."""
    from panav.pipeline import build_bundle

    return build_bundle(small_dataset["s3dis"])


@pytest.fixture(scope="session")
def small_auto_built(small_dataset):
    """The small building's unlabelled PLY built with ``rooms="auto"`` (the library call); read-only."""
    from panav.pipeline import BuildOptions, build_bundle

    return build_bundle(small_dataset["ply"], BuildOptions(rooms="auto"))


@pytest.fixture(scope="session")
def small_auto_mapdir(small_dataset, tmp_path_factory) -> Path:
    """``panav build PLY --rooms auto -o DIR`` of the small building: the folder a scan's owner gets. Shared by the
    session: a test that changes it works on a copy (``shutil.copytree``)."""
    from panav.cli import main

    d = tmp_path_factory.mktemp("auto") / "map"
    assert main(["-q", "build", str(small_dataset["ply"]), "--rooms", "auto", "-o", str(d)]) == 0
    return d


@pytest.fixture(scope="session")
def small_maps(small_built):
    return small_built.bundle.maps


@pytest.fixture(scope="session")
def small_topology(small_built):
    from panav.topology import topomap_from_bundle

    return topomap_from_bundle(small_built.bundle.rooms, small_built.bundle.edges)


#: the cell side [m] of the shared map folder the contract tests plan on (files, exit codes, VLM transport, exports,
#: simulation): a quarter of the default 2 cm grid's cells, so a plan there costs a quarter. The default grid is
#: what ``small_built`` and the docs tests (the README's and the tutorial's commands) build and plan on.
coarse_resolution_m = 0.04


@pytest.fixture(scope="session")
def small_coarse_built(small_dataset):
    """``panav build`` of the small building on :data:`coarse_resolution_m` cells (the library call); read-only."""
    from panav.maps import MapParams
    from panav.pipeline import BuildOptions, build_bundle

    return build_bundle(small_dataset["s3dis"], BuildOptions(maps=MapParams(resolution=coarse_resolution_m)))


@pytest.fixture(scope="session")
def small_mapdir(small_coarse_built, tmp_path_factory) -> Path:
    """The small building's map folder (``small_coarse_built`` written): what a user's ``panav build -o`` gives.
    Shared by the session: a test that changes it works on a copy."""
    from panav.pipeline import write_bundle

    d = tmp_path_factory.mktemp("maps") / "small"
    write_bundle(small_coarse_built, d)
    return d


@pytest.fixture(scope="session")
def s3dis_graphs() -> dict:
    """The real S3DIS room graphs published with the paper's code (Areas 3, 4, 5a), vendored in the package."""
    from panav import data_path
    from panav.topology import load_topology

    return {a: load_topology(data_path(f"s3dis_topology/area_{a}.json")) for a in ("3", "4", "5a")}
