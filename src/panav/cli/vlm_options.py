"""The options ``plan``, ``evaluate`` and ``label`` share, declared once: the VLM client's and the planning ones.

Every option is declared with the default None, so that the default that applies is the
one of its options record (:class:`~panav.pipeline.PlanOptions`,
:class:`~panav.selection.VLMOptions`); the help text names it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..errors import InputError
from ..pipeline.plan import PlanOptions
from ..selection import VLMOptions, fallback_names, selectors_help

P, V = PlanOptions, VLMOptions
SELECTOR_HELP = "One of: " + selectors_help() + "."


def _opt(flag: str, text: str, default=None):
    return typer.Option(None, flag, help=text + ("" if default is None else f" (default {default})") + ".")


#: the plain VLM settings, by their config-file key
VLM_SETTINGS = {
    "model": _opt("--vlm-model", "Model name (env PANAV_VLM_MODEL)"),
    "base_url": _opt("--vlm-base-url", "OpenAI-compatible server, e.g. http://localhost:11434/v1 "
                                       "(env PANAV_VLM_BASE_URL; default: OpenAI)"),
    "votes": _opt("--votes", "Independent samples", V.votes),
    "temperature": _opt("--temperature", "Sampling temperature", V.temperature),
    "timeout": _opt("--vlm-timeout", "Per-request timeout [s]", V.timeout_s),
    "quorum": _opt("--quorum", "Valid votes needed", "a majority"),
    "retries": _opt("--vlm-retries", "Re-asks after an invalid answer", V.retries),
}
#: the planning options plan and evaluate both take
PLANNING = {
    "k": _opt("--k", "Number of candidate routes", P.k),
    "transit": _opt("--transit", "Room types a route may pass through (comma list)", ",".join(P.transit)),
    "detour_rule": _opt("--detour-rule", "combined | paper | overlap", P.detour_rule),
    "overlap": _opt("--overlap", "Overlap fraction that makes a route a detour", P.overlap),
    "robot_radius_m": _opt("--robot-radius", "Obstacles are inflated by this [m]", P.robot_radius_m),
    "centre_weight": _opt("--centre-weight", "Extra cost near walls (0: no preference for the middle)",
                          P.centre_weight),
    "centre_range_m": _opt("--centre-range", "Reach of that extra cost [m]", P.centre_range_m),
    "privacy_weight": _opt("--privacy-weight", "privacy-path's lambda: metres of detour accepted to avoid walking "
                                               "1 m at exposure 1", P.privacy_weight),
    "exposure_range_m": _opt("--exposure-range", "Walking distance [m] at which an occupied room's exposure "
                                                 "falls to 0", P.exposure_range_m),
    "max_image_px": _opt("--max-image-px", "Long side of the pictures [px]", P.max_image_px),
    "image_format": _opt("--image-format", "jpeg | png: what the VLM is sent (the files on disk are PNG)",
                         P.image_format),
    "prompt": typer.Option(None, "--prompt", help="Your own system prompt (text file)."),
    "on_vlm_failure": _opt("--on-vlm-failure", "What to do when the VLM fails: " + " | ".join(fallback_names()),
                           P.on_vlm_failure),
    "room_labels": typer.Option(None, "--room-labels/--no-room-labels",
                                help="Room names on the candidate pictures (--no-room-labels: the paper's pictures; "
                                     "default on)."),
    "no_cache": typer.Option(False, "--no-cache", help="Do not reuse cached VLM answers."),
    "config": typer.Option(None, "--config", help="TOML config file ([vlm] table; [vlm.NAME] profiles for "
                                                  "the selectors vlm:NAME)."),
}


def vlm_options(settings: dict, *, profile: Optional[str], config: Optional[Path], no_cache: bool,
                what: str) -> VLMOptions:
    """The VLM options of a command: a ``[vlm.NAME]`` profile's own, or the plain settings merged with the
    environment and the config file. InputError when there is no model."""
    from ..config import load_profiles, resolve

    if profile is not None:  # a profile's settings are its own, as in evaluate
        profiles = load_profiles(config)
        if profile not in profiles:
            raise InputError(f"no VLM profile '{profile}' in the config file "
                             f"(profiles: {', '.join(sorted(profiles)) or 'none'})", hint="see the docs, VLM servers")
        opts = VLMOptions.from_settings(profiles[profile], name=profile, use_cache=not no_cache)
    else:
        st = resolve(settings, config_file=config)
        if not st.get("model"):
            raise InputError(f"{what} needs a model", hint="use --vlm-model NAME, --profile NAME or set PANAV_VLM_MODEL")
        opts = VLMOptions.from_settings(st, use_cache=not no_cache)
    opts.validate()
    return opts


def plan_options(values: dict, vlm: dict, *, selector: Optional[str], no_cache: bool, config: Optional[Path],
                 prompt: Optional[Path], on_vlm_failure: Optional[str], max_image_px: Optional[int],
                 image_format: Optional[str]) -> PlanOptions:
    """PlanOptions of a command's planning values (None: not given) and VLM settings."""
    from ..cli._common import names
    from ..pipeline.plan import plan_options as build

    values = dict(values, selector=selector, transit=names(values.get("transit"), "--transit"))
    vlm = dict(vlm, prompt=str(prompt) if prompt else None, on_failure=on_vlm_failure, max_image_px=max_image_px,
               image_format=image_format)
    return build(values, vlm=vlm, config_file=config, use_cache=not no_cache)
