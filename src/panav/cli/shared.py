"""The options several commands share, declared once, and the decorators that add them to a command.

``@vlm_settings`` adds the VLM client's options to ``label`` (the command receives them as
``vlm``, a dict by config-file key); ``@planning`` adds those and every planning option to
``plan`` and ``evaluate`` (received as ``planning``, a :class:`PlanningArgs`);
``@route_search`` adds the route search's to ``routes``. Every option is declared with the
default None, so that the default that applies is the one of its options record
(:class:`~panav.pipeline.PlanOptions`, :class:`~panav.selection.VLMOptions`); the help text
names it.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import typer

from ..errors import InputError
from ..pipeline.plan import PlanOptions
from ..planning.privacy_path import max_detour_default
from ..selection import VLMOptions, fallback_names, selectors_help
from ._params import names, with_params

P, V = PlanOptions, VLMOptions
SELECTOR_HELP = "One of: " + selectors_help() + "."


def _opt(flag: str, text: str, default=None, **kw):
    return typer.Option(None, flag, help=text + ("" if default is None else f" (default {default})") + ".", **kw)


# (name, type, option): the name is the options record's field (or the config file's key for the VLM)
VLM_PARAMS = [
    ("model", str, _opt("--vlm-model", "Model name (env PANAV_VLM_MODEL)")),
    ("base_url", str, _opt("--vlm-base-url", "OpenAI-compatible server, e.g. http://localhost:11434/v1 "
                                             "(env PANAV_VLM_BASE_URL; default: OpenAI)")),
    ("votes", int, _opt("--votes", "Independent samples", V.votes)),
    ("temperature", float, _opt("--temperature", "Sampling temperature", V.temperature)),
    ("timeout", float, _opt("--vlm-timeout", "Per-request timeout [s]", V.timeout_s)),
    ("quorum", int, _opt("--quorum", "Valid votes needed", "a majority")),
    ("retries", int, _opt("--vlm-retries", "Re-asks after an invalid answer", V.retries)),
]
SEARCH_PARAMS = [
    ("k", int, _opt("--k", "Number of candidate routes", P.k)),
    ("transit", str, _opt("--transit", "Room types a route may pass through (comma list; given, only these: no "
                                       "route through the other rooms A* crosses when none connects through them)",
                          ",".join(P.transit))),
    ("detour_rule", str, _opt("--detour-rule", "combined | paper | overlap", P.detour_rule)),
    ("overlap", float, _opt("--overlap", "Overlap fraction that makes a route a detour", P.overlap)),
]
PLANNING_PARAMS = SEARCH_PARAMS + [
    ("robot_radius_m", float, _opt("--robot-radius", "Obstacles are inflated by this [m]", P.robot_radius_m)),
    ("centre_weight", float, _opt("--centre-weight", "Extra cost near walls (0: no preference for the middle)",
                                  P.centre_weight)),
    ("centre_range_m", float, _opt("--centre-range", "Reach of that extra cost [m]", P.centre_range_m)),
    ("privacy_weight", float, _opt("--privacy-weight", "privacy-path with a fixed lambda: metres of detour accepted "
                                                       "to avoid walking 1 m at exposure 1 (instead of the detour "
                                                       "budget; e.g. 4)")),
    ("max_detour", float, _opt("--max-detour", "privacy-path: the least-exposed path at most R times as long as the "
                                               "shortest (R >= 1, e.g. 1.5: up to 50% longer; lambda searched)",
                               max_detour_default)),
    ("exposure_range_m", float, _opt("--exposure-range", "Walking distance [m] at which an occupied room's exposure "
                                                         "falls to 0", P.exposure_range_m)),
    ("frontier", int, _opt("--frontier", "Add up to N privacy-frontier paths (least-cost paths at several prices of "
                                         "privacy) to the candidates every selector chooses among", P.frontier)),
    ("room_labels", bool, typer.Option(None, "--room-labels/--no-room-labels",
                                       help="Room names on the candidate pictures (--no-room-labels: the paper's "
                                            "pictures; default on).")),
]
RUN_PARAMS = [  # how the VLM is run: config-file keys of [vlm]
    ("max_image_px", int, _opt("--max-image-px", "Long side of the pictures [px]", P.max_image_px)),
    ("image_format", str, _opt("--image-format", "jpeg | png: what the VLM is sent (the files on disk are PNG)",
                               P.image_format)),
    ("prompt", Path, typer.Option(None, "--prompt", help="Your own system prompt (text file).")),
    ("on_failure", str, _opt("--on-vlm-failure", "What to do when the VLM fails: " + " | ".join(fallback_names()),
                             P.on_vlm_failure)),
]
CACHE_PARAM = ("no_cache", bool, typer.Option(False, "--no-cache", help="Do not reuse cached VLM answers."))
CONFIG_PARAM = ("config", Path, typer.Option(None, "--config", help="TOML config file ([vlm] table; [vlm.NAME] "
                                                                    "profiles for the selectors vlm:NAME)."))


@dataclass(frozen=True)
class PlanningArgs:
    """The shared options of ``plan`` and ``evaluate`` as given (None: not given)."""

    values: dict[str, Any]

    def options(self, selector: Optional[str]) -> PlanOptions:
        """The PlanOptions they give, with ``selector`` and the VLM settings resolved."""
        from ..pipeline.plan import plan_options

        v = self.values
        given = {n: v[n] for n, _, _ in PLANNING_PARAMS}
        given["transit"] = names(v["transit"], "--transit")
        vlm = {n: v[n] for n, _, _ in VLM_PARAMS + RUN_PARAMS}
        vlm["prompt"] = str(v["prompt"]) if v["prompt"] else None
        return plan_options(dict(given, selector=selector), vlm=vlm, config_file=v["config"],
                            use_cache=not v["no_cache"])

    @property
    def inputs(self) -> tuple:
        """The files these options name (never to be overwritten by an output)."""
        return self.values["prompt"], self.values["config"]


vlm_settings = with_params(VLM_PARAMS + [CACHE_PARAM, CONFIG_PARAM], "vlm")
planning = with_params(PLANNING_PARAMS + VLM_PARAMS + RUN_PARAMS + [CACHE_PARAM, CONFIG_PARAM], "planning", PlanningArgs)
route_search = with_params(SEARCH_PARAMS, "search")


def vlm_options(vlm: dict, *, profile: Optional[str], what: str) -> VLMOptions:
    """The VLM options of ``label``: a ``[vlm.NAME]`` profile's own, or the plain settings merged with the
    environment and the config file. InputError when there is no model."""
    from ..config import load_profiles, resolve

    config, use_cache = vlm["config"], not vlm["no_cache"]
    if profile is not None:  # a profile's settings are its own, as in evaluate
        profiles = load_profiles(config)
        if profile not in profiles:
            raise InputError(f"no VLM profile '{profile}' in the config file "
                             f"(profiles: {', '.join(sorted(profiles)) or 'none'})", hint="see the docs, VLM servers")
        opts = VLMOptions.from_settings(profiles[profile], name=profile, use_cache=use_cache)
    else:
        st = resolve({n: vlm[n] for n, _, _ in VLM_PARAMS}, config_file=config)
        if not st.get("model"):
            raise InputError(f"{what} needs a model", hint="use --vlm-model NAME, --profile NAME or set PANAV_VLM_MODEL")
        opts = VLMOptions.from_settings(st, use_cache=use_cache)
    opts.validate()
    return opts
