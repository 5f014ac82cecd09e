"""The stages composed: ``build_bundle`` (stages 1-3: a point cloud to a map bundle) and the planning
of one episode (stages 4-5: candidates, pictures, selection, plan.json).

The CLI, the evaluation harness, the benchmarks and the demo call these; each stage only
sees the previous one's public records.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {
    **{n: ".build" for n in ("ROOMS_AUTO", "BuildOptions", "BuildResult", "build_bundle", "write_bundle")},
    **{n: ".plan" for n in ("IMAGE_FORMATS", "CandidatePictures", "PlanOptions", "apply_selector", "candidate_pictures",
                            "costmap_for", "list_routes", "make_plan", "RouteListing", "plan_candidates", "plan_options", "selection_input",
                            "write_plan")},
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from .build import ROOMS_AUTO, BuildOptions, BuildResult, build_bundle, write_bundle
    from .plan import (IMAGE_FORMATS, CandidatePictures, PlanOptions, apply_selector, candidate_pictures, costmap_for,
                       list_routes, make_plan, RouteListing, plan_candidates, plan_options, selection_input, write_plan)
