"""Settings for the VLM: command line > environment > config file > defaults.

Config file (TOML): ``--config FILE``, else ``$PANAV_CONFIG``, else
``$XDG_CONFIG_HOME/panav/config.toml`` (``~/.config/panav/config.toml``)::

    [vlm]
    model = "gpt-4-turbo"
    base_url = "http://localhost:11434/v1"   # optional: any OpenAI-compatible server
    votes = 5
    temperature = 0.5
    timeout = 60          # [s] per request
    quorum = 3
    retries = 2
    max_image_px = 2048
    image_format = "png"  # or "jpeg"
    on_failure = "error"  # or "privacy", "shortest"
    prompt = "my_prompt.txt"

Environment: ``PANAV_VLM_MODEL``, ``PANAV_VLM_BASE_URL``. API keys come from the
environment only (``OPENAI_API_KEY`` or ``PANAV_API_KEY``), never from this file.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from .errors import DataFormatError, InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

KEYS = {"model": str, "base_url": str, "votes": int, "temperature": float, "timeout": float, "quorum": int,
        "retries": int, "max_image_px": int, "image_format": str, "on_failure": str, "prompt": str}
ENV = {"model": "PANAV_VLM_MODEL", "base_url": "PANAV_VLM_BASE_URL"}


def config_path(explicit: str | os.PathLike | None = None) -> Path | None:
    if explicit:
        p = Path(explicit)
        if not p.is_file():
            raise InputError(f"config file not found: {p}")
        return p
    env = os.environ.get("PANAV_CONFIG")
    if env:
        return Path(env) if Path(env).is_file() else None
    base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    p = base / "panav" / "config.toml"
    return p if p.is_file() else None


def load_vlm_config(explicit: str | os.PathLike | None = None) -> dict:
    """The ``[vlm]`` table of the config file (empty when there is none)."""
    p = config_path(explicit)
    if p is None:
        return {}
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"{p}: not valid TOML: {exc}") from exc
    vlm = data.get("vlm", {})
    if not isinstance(vlm, dict):
        raise DataFormatError(f"{p}: [vlm] must be a table")
    if any("key" in k.lower() for k in vlm):
        raise DataFormatError(f"{p}: API keys are not read from files",
                              hint="set OPENAI_API_KEY or PANAV_API_KEY in the environment")
    out = {}
    for k, v in vlm.items():
        if k not in KEYS:
            raise DataFormatError(f"{p}: unknown [vlm] setting '{k}'", hint=f"known: {', '.join(KEYS)}")
        try:
            out[k] = KEYS[k](v)
        except (TypeError, ValueError):
            raise DataFormatError(f"{p}: [vlm] {k} must be a {KEYS[k].__name__}") from None
    return out


def resolve(cli: dict, *, config_file: str | os.PathLike | None = None) -> dict:
    """Merge settings: ``cli`` values that are not None win, then the environment, the file."""
    merged = load_vlm_config(config_file)
    for k, var in ENV.items():
        if os.environ.get(var):
            merged[k] = os.environ[var]
    merged.update({k: v for k, v in cli.items() if v is not None})
    return merged
