"""Small file-system helpers shared by every stage: atomic writes and the cache folder."""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
    path.mkdir(parents=True, exist_ok=True)
    return path


cache_max_default = 2 * 1024 ** 3  # [bytes] the cache is pruned (least recently used first) above this
CACHE_KINDS = ("s3dis", "vlm")  # the cache's sub-folders, all panav's


def cache_max_bytes() -> int:
    """The cache's size cap [bytes]: ``$PANAV_CACHE_MAX`` (e.g. ``500M``, ``2G``, bytes) or 2 GiB."""
    from .errors import InputError

    text = os.environ.get("PANAV_CACHE_MAX", "").strip()
    if not text:
        return cache_max_default
    units = {"K": 1024, "M": 1024 ** 2, "G": 1024 ** 3, "T": 1024 ** 4}
    mult = units.get(text[-1].upper(), 1)
    num = text[:-1] if text[-1].upper() in units else text
    try:
        v = float(num) * mult
    except ValueError:
        raise InputError(f"PANAV_CACHE_MAX must be a size like 500M or 2G, got {text!r}") from None
    if not (v >= 0 and v < 1e18):
        raise InputError(f"PANAV_CACHE_MAX must be a size like 500M or 2G, got {text!r}")
    return int(v)


def cache_entries() -> list[tuple[Path, int, float]]:
    """Every file of panav's cache: (path, bytes, last use as mtime [s])."""
    root = cache_dir()
    out = []
    for kind in CACHE_KINDS:
        for f in (root / kind).rglob("*"):
            try:
                st = f.stat()
            except OSError:
                continue
            if f.is_file() and not f.name.endswith(".tmp"):
                out.append((f, st.st_size, st.st_mtime))
    return out


def touch_cache_entry(path: Path) -> None:
    """Mark a cache entry as just used (the LRU order is the files' mtimes)."""
    with contextlib.suppress(OSError):
        os.utime(path)


def prune_cache(max_bytes: int | None = None) -> tuple[int, int]:
    """Delete the least recently used cache files until the cache holds at most ``max_bytes``.

    Returns (files removed, bytes freed). Only panav's cache folders are touched.
    """
    limit = cache_max_bytes() if max_bytes is None else max_bytes
    entries = cache_entries()
    total = sum(e[1] for e in entries)
    removed = freed = 0
    for f, size, _ in sorted(entries, key=lambda e: e[2]):
        if total <= limit:
            break
        with contextlib.suppress(OSError):
            f.unlink()
            total -= size
            freed += size
            removed += 1
    return removed, freed


def cache_stats() -> dict:
    """``panav cache info``: the cache's folder, its cap and size [bytes], and per kind the files and bytes."""
    root = cache_dir()
    entries = cache_entries()
    kinds = {k: [e for e in entries if e[0].is_relative_to(root / k)] for k in CACHE_KINDS}
    return {"folder": str(root), "max_bytes": cache_max_bytes(), "bytes": sum(e[1] for e in entries),
            "kinds": {k: {"files": len(v), "bytes": sum(e[1] for e in v)} for k, v in kinds.items()}}


def clear_cache(kind: str = "all") -> tuple[int, int]:
    """Delete the cache's files of ``kind`` (``all`` or one of :data:`CACHE_KINDS`; only panav's own cache
    folders); returns the files and bytes removed."""
    from .errors import InputError

    if kind != "all" and kind not in CACHE_KINDS:
        raise InputError(f"unknown cache kind '{kind}'", hint=f"all, {', '.join(CACHE_KINDS)}")
    root = cache_dir()
    n = b = 0
    for f, size, _ in cache_entries():
        if kind == "all" or f.is_relative_to(root / kind):
            f.unlink(missing_ok=True)
            n, b = n + 1, b + size
    return n, b


def file_fingerprint(path: Path) -> str:
    """Size, mtime and a hash of the first and last 64 KiB [hex]: a cache key that notices edited content."""
    import hashlib

    st = path.stat()
    h = hashlib.sha1(f"{path.resolve()}|{st.st_size}|{st.st_mtime_ns}".encode())
    with open(path, "rb") as fh:
        h.update(fh.read(65536))
        if st.st_size > 65536:
            fh.seek(max(65536, st.st_size - 65536))
            h.update(fh.read(65536))
    return h.hexdigest()


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it over ``target`` on success.

    On an exception the temporary file is removed and ``target`` is left untouched,
    so no reader ever sees a half-written file.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.exists():
            os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600: give the usual mode
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def write_bytes_atomic(target: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(target: str | os.PathLike, text: str) -> None:
    """Write UTF-8 ``text`` to ``target`` atomically."""
    write_bytes_atomic(target, text.encode("utf-8"))


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def to_json(obj: Any, *, indent: int | None = 1) -> str:
    """JSON text of ``obj`` (numpy scalars and arrays allowed)."""
    return json.dumps(obj, indent=indent, default=_json_default, allow_nan=False) + "\n"


def write_json_atomic(target: str | os.PathLike, obj: Any, *, indent: int | None = 1) -> None:
    """Write ``obj`` as JSON to ``target`` atomically."""
    write_text_atomic(target, to_json(obj, indent=indent))


MARKER = ".panav-output"  #: the file inside every folder panav writes as a whole
_LEGACY = ((("scene.json", "maps.npz"), "map bundle"), (("map.yaml", "privacy_mask.yaml"), "Nav2 export"),
           (("plan.json", "overview.png"), "plan"), (("results.json", "episodes"), "evaluation"),
           (("truth.json", "episodes.json"), "synthetic dataset"))


def panav_kind(path: str | os.PathLike) -> str | None:
    """What panav wrote at ``path`` (its marker's kind, or a panav 0.1 folder's), or None if not panav's."""
    path = Path(path)
    if not path.is_dir():
        return None
    marker = path / MARKER
    if marker.is_file():
        try:
            return str(json.loads(marker.read_text(encoding="utf-8")).get("kind", "output"))
        except (ValueError, OSError, AttributeError):
            return "output"
    for names, kind in _LEGACY:
        if all((path / n).exists() for n in names):
            return kind
    return None


def _inside(a: Path, b: Path) -> bool:
    """True when ``a`` is ``b`` or lies inside it (both resolved)."""
    return a == b or b in a.parents


def check_output_dir(target: str | os.PathLike, *, force: bool = False, sources=(), what: str = "-o") -> bool:
    """Refuse, before any work, an output folder panav must not replace; return True if it exists.

    ``target`` may be missing, an empty folder, or a folder panav wrote (its marker, or a
    panav 0.1 layout). Anything else (a file, a folder of the user's) is refused unless
    ``force``, and never when it is, holds or lies inside one of ``sources``, the current
    folder or one of its parents. The nearest existing parent must be writable.

    Raises
    ------
    InputError
    """
    from .errors import InputError

    target = Path(target)
    full = target.resolve()
    cwd = Path.cwd().resolve()
    if _inside(cwd, full):
        raise InputError(f"{what} {target} is the current folder or one of its parents; panav replaces its output "
                         "folder as a whole", hint="give a new folder, e.g. -o ./out")
    for src in sources:
        if src is None:
            continue
        s = Path(src).resolve()
        if _inside(s, full) or _inside(full, s):
            raise InputError(f"{what} {target} would replace the input {src}", hint="write the output elsewhere")
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        raise InputError(f"{what} {target} exists and is not a folder; panav will not replace it",
                         hint="give a new folder name")
    exists = target.is_dir()
    if exists and any(target.iterdir()) and panav_kind(target) is None:
        if not force:
            raise InputError(f"{what} {target} is a folder panav did not write; refusing to replace it",
                             hint="give a new or empty folder, or --force to replace it")
        import warnings

        from .errors import PanavWarning

        warnings.warn(f"--force: replacing {target}, a folder panav did not write", PanavWarning, stacklevel=2)
    parent = full.parent if not exists else full
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {target}: {parent} is not writable")
    return exists


def _renameat2_exchange():
    """libc's renameat2(RENAME_EXCHANGE), or None where it is not available."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int

    def exchange(a: Path, b: Path) -> bool:
        at_fdcwd, rename_exchange = -100, 2
        if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
            return True
        return False

    return exchange


_EXCHANGE = _renameat2_exchange() if os.name == "posix" else None


def _recover(target: Path) -> None:
    """Undo what a killed run left beside ``target``: restore ``.NAME.old`` when ``target`` is gone,
    remove finished swaps and unfinished temporary folders (callers hold the target's lock)."""
    old = target.parent / f".{target.name}.old"
    if old.is_dir() and not target.exists():
        os.replace(old, target)
    if old.exists():
        shutil.rmtree(old, ignore_errors=True)
    for stale in target.parent.glob(f".{target.name}.*.tmp"):
        if stale.is_dir():
            shutil.rmtree(stale, ignore_errors=True)


@contextlib.contextmanager
def _locked(target: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``target``'s parent folder (writers into one folder queue up; no file is left)."""
    import fcntl

    fd = os.open(target.parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def atomic_dir(target: str | os.PathLike, *, kind: str = "output") -> Iterator[Path]:
    """Yield a temporary folder beside ``target``; swap it into place, whole, on success.

    The new folder gets panav's marker (``kind``). The swap is one atomic exchange of the
    two folders where the system has it (Linux renameat2), else two renames through a
    fixed sibling ``.NAME.old`` that the next run restores if a kill fell between them.
    Writers into the same parent folder queue on a lock on it; leftovers of killed runs are
    cleaned at the next run. On an exception ``target`` is untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with _locked(target):
        _recover(target)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
        try:
            yield tmp
            (tmp / MARKER).write_text(json.dumps({"tool": "panav", "kind": kind}) + "\n", encoding="utf-8")
            os.chmod(tmp, 0o777 & ~_umask())
            if target.exists():
                if _EXCHANGE is not None and _EXCHANGE(tmp, target):
                    shutil.rmtree(tmp, ignore_errors=True)  # now holds the old content
                    return
                old = target.parent / f".{target.name}.old"
                os.replace(target, old)
                os.replace(tmp, target)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(tmp, target)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise


def load_structured(path: str | os.PathLike) -> Any:
    """Load a YAML or JSON file (chosen by suffix; YAML is a superset of JSON)."""
    from .errors import DataFormatError, InputError

    path = Path(path)
    if not path.is_file():
        raise InputError(f"file not found: {path}")
    text = path.read_text(encoding="utf-8")
    try:
        if path.suffix.lower() == ".json":
            return json.loads(text)
        import yaml

        return yaml.safe_load(text)
    except (ValueError, Exception) as exc:  # yaml.YAMLError, json.JSONDecodeError
        if isinstance(exc, InputError):
            raise
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DataFormatError(f"{path}: not valid {path.suffix.lstrip('.').upper() or 'YAML'}: {first}") from exc
