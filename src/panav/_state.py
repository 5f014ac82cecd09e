"""panav's own state on disk that every writer shares: its cache folder and the marker of the folders it wrote.

Kept apart from :mod:`panav._io` (the writers) and :mod:`panav._journal` (the record of their temporaries), which
both read it, so that neither imports the other back.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

MARKER = ".panav-output"  #: the file inside every folder panav writes as a whole


def cache_dir(*parts: str) -> Path:
    """panav's cache folder (created on demand).

    ``$PANAV_CACHE_DIR``, else ``$XDG_CACHE_HOME/panav``, else ``~/.cache/panav``,
    with ``parts`` appended. Never inside a dataset (it may be read-only).
    """
    root = os.environ.get("PANAV_CACHE_DIR")
    if root:
        base = Path(root)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = Path(xdg) / "panav" if xdg else Path.home() / ".cache" / "panav"
    path = base.joinpath(*parts)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # the cache is an optimisation: without it panav is only slower
        import warnings

        from .errors import CacheWarning

        warnings.warn(f"panav's cache folder {base} is not a writable folder; going on without the cache "
                      "(set PANAV_CACHE_DIR to a writable folder)", CacheWarning, stacklevel=1)
    return path



def read_marker(path: str | os.PathLike) -> dict | None:
    """The marker of a folder panav wrote (a dict with ``kind`` and, since 0.2, ``files``), or None.

    Only a marker panav wrote counts: a JSON object naming panav as its tool and a kind. An empty or
    hand-made marker file does not make a folder panav's.
    """
    marker = Path(path) / MARKER
    try:
        if not marker.is_file() or marker.stat().st_size > 16 * 1024 * 1024:
            return None
        d = json.loads(marker.read_text(encoding="utf-8"))
    except (ValueError, OSError, UnicodeDecodeError, RecursionError):
        return None
    if not isinstance(d, dict) or d.get("tool") != "panav" or not isinstance(d.get("kind"), str):
        return None
    files = d.get("files")
    if files is not None and not (isinstance(files, list) and all(isinstance(f, str) for f in files)):
        return None
    return d
