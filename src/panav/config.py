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

    [vlm.gpt4]            # a profile: evaluate it with --selectors vlm:gpt4
    model = "gpt-4-turbo"
    api_key_env = "OPENAI_API_KEY"          # the NAME of the variable that holds its key, never a key
    max_concurrency = 4                     # requests in flight at once
    requests_per_minute = 60
    price_per_1k_input_tokens = 0.01        # optional, for the leaderboard's cost column
    price_per_1k_output_tokens = 0.03

    [vlm.qwen]
    model = "Qwen/Qwen2-VL-7B-Instruct"
    base_url = "http://localhost:8000/v1"

Environment: ``PANAV_VLM_MODEL``, ``PANAV_VLM_BASE_URL``. API keys come from the
environment only (``OPENAI_API_KEY`` or ``PANAV_API_KEY``, or a profile's ``api_key_env``),
never from this file.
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
PROFILE_KEYS = {**{k: t for k, t in KEYS.items() if k not in ("max_image_px", "image_format", "on_failure")},
                "api_key_env": str, "max_concurrency": int, "requests_per_minute": float,
                "price_per_1k_input_tokens": float, "price_per_1k_output_tokens": float}
_ENV_NAME = __import__("re").compile(r"^[A-Za-z_][A-Za-z0-9_]{0,127}$")


_KEY_PREFIXES = ("sk-", "sk_", "ghp_", "gho_", "ghu_", "ghs_", "ghr_", "github_pat_", "glpat-", "xoxa-", "xoxb-",
                 "xoxp-", "xoxr-", "xoxs-", "akia", "asia", "hf_", "pk_", "rk_", "aiza")


def looks_like_a_key(name: str) -> bool:
    """True when a would-be variable name looks like a secret: a known key prefix, or long and random-looking
    (lower-case letters and digits mixed, as tokens are; variable names are UPPER_CASE words)."""
    low = name.lower()
    if low.startswith(_KEY_PREFIXES):
        return True
    return len(name) >= 24 and any(c.islower() for c in name) and sum(c.isdigit() for c in name) >= 4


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


def _vlm_table(explicit) -> tuple[Path | None, dict]:
    p = config_path(explicit)
    if p is None:
        return None, {}
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"{p}: not valid TOML: {exc}") from exc
    vlm = data.get("vlm", {})
    if not isinstance(vlm, dict):
        raise DataFormatError(f"{p}: [vlm] must be a table")
    return p, vlm


def _typed(p: Path, table: str, items: dict, keys: dict) -> dict:
    out = {}
    for k, v in items.items():
        if k not in keys:
            if "key" in k.lower():
                raise DataFormatError(f"{p}: API keys are not read from files",
                                      hint="set OPENAI_API_KEY or PANAV_API_KEY (or a profile's api_key_env) in "
                                           "the environment")
            raise DataFormatError(f"{p}: unknown [{table}] setting '{k}'", hint=f"known: {', '.join(keys)}")
        want = keys[k]
        ok = (isinstance(v, str) if want is str else
              isinstance(v, int) and not isinstance(v, bool) if want is int else
              isinstance(v, (int, float)) and not isinstance(v, bool))  # 1.9 or true is no vote count
        if not ok:
            raise DataFormatError(f"{p}: [{table}] {k} must be {'a whole number' if want is int else 'a ' + want.__name__}"
                                  f", got {type(v).__name__} {v!r}"[:200])
        out[k] = want(v)
    return out


def load_vlm_config(explicit: str | os.PathLike | None = None) -> dict:
    """The ``[vlm]`` table of the config file, without its profiles (empty when there is none)."""
    p, vlm = _vlm_table(explicit)
    return _typed(p, "vlm", {k: v for k, v in vlm.items() if not isinstance(v, dict)}, KEYS) if p else {}


def load_profiles(explicit: str | os.PathLike | None = None) -> dict[str, dict]:
    """The ``[vlm.NAME]`` profiles of the config file: name -> settings (``api_key_env`` is a variable's name)."""
    p, vlm = _vlm_table(explicit)
    out = {}
    for name, table in vlm.items():
        if not isinstance(table, dict):
            continue
        st = _typed(p, f"vlm.{name}", table, PROFILE_KEYS)
        if not st.get("model"):
            raise DataFormatError(f"{p}: [vlm.{name}] needs a model")
        env = st.get("api_key_env")
        if env is not None and (not _ENV_NAME.match(env) or looks_like_a_key(env)):
            raise DataFormatError(f"{p}: [vlm.{name}] api_key_env must name an environment variable "
                                  f"(like OPENAI_API_KEY), not hold a key")
        out[name] = st
    return out


def merge(record, **given):
    """``record`` (an options dataclass) with the ``given`` values that are not None.

    The command line declares every option with the default None, so that each default is
    defined once, in its options record; this is where the two meet.
    """
    import dataclasses

    return dataclasses.replace(record, **{k: v for k, v in given.items() if v is not None})


def resolve(cli: dict, *, config_file: str | os.PathLike | None = None) -> dict:
    """Merge settings: ``cli`` values that are not None win, then the environment, the file."""
    merged = load_vlm_config(config_file)
    for k, var in ENV.items():
        if os.environ.get(var):
            merged[k] = os.environ[var]
    merged.update({k: v for k, v in cli.items() if v is not None})
    return merged
