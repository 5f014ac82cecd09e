"""Small file-system helpers shared by every stage: atomic writes and the cache folder."""
from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np


from ._state import MARKER, cache_dir, read_marker  # noqa: F401  (re-exported: panav._io.cache_dir ...)

def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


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
    so no reader ever sees a half-written file. The temporary is journalled (:mod:`panav._journal`): when the
    process is killed, the next panav run removes it (and only it).
    """
    from . import _journal

    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    entry = None if _journal.covered(tmp_path) else _journal.Entry()
    if entry is not None:
        entry.add("tmpfile", tmp_path)
    try:
        yield tmp_path
        if tmp_path.exists():
            os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp makes 0600: give the usual mode
        os.replace(tmp_path, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        _name_the_file(exc, tmp_path)
        raise
    finally:
        if entry is not None:
            entry.close()


def _name_the_file(exc: BaseException, path: Path) -> None:
    """Give a disk-full or read-only error the file it happened on (a write()'s error names none), so that the
    message names the output's file system, not the current folder."""
    import errno

    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS) and not exc.filename:
        exc.filename = str(path)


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


MARKER_VERSION = 2  #: 2: the marker lists the files panav wrote (0.1's named the kind only)
TEMPORARY = "temporary"  #: the kind of a folder panav is still writing (a leftover when a run was killed)
#: the files each kind of output holds (glob patterns, relative): what a 0.1 marker (no manifest) vouches for, and
#: the names an evaluation writes into a folder it shares with a user's files (``--force``: such a name of the
#: user's is refused, never overwritten). A marker with a manifest owns exactly the files it lists.
KIND_FILES = {
    "plan": ("plan.json", "overview.png", "candidate_*.png", "report.html"),
    "map bundle": ("maps.npz", "scene.json", "top_view.png", "traversable.png", "rooms.png", "rooms.yaml",
                   "labels.json"),
    "evaluation": ("results.json", "results.md", "results.csv", "leaderboard.csv", "results_bars.png", "report.html",
                   "episodes/*/episode.json", "episodes/*/plan.json", "episodes/*/*.png", "episodes/*/risk_field.npy"),
    "Nav2 export": ("map.pgm", "map.yaml", "waypoints.json", "path.json", "rooms.geojson", "route_graph.geojson",
                    "privacy_mask.pgm", "privacy_mask.yaml", "README.txt", "*.geojson", "*.yaml", "*.pgm", "*.json"),
    "synthetic dataset": ("truth.json", "episodes.json", "rooms.yaml", "Area_*/*/*.txt", "Area_*/*/Annotations/*.txt",
                          "Area_*/pointcloud.mat", "scan/*"),
}


def _files_below(folder: Path) -> list[str]:
    """Every file below ``folder`` (relative POSIX paths, sorted), the marker left out."""
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                  if ((p.is_file() or p.is_symlink()) and p.name != MARKER) or (p.is_dir() and not any(p.iterdir())))


def write_marker(folder: Path, kind: str, *, files: list[str] | None = None, target: str | None = None) -> None:
    """Mark ``folder`` as panav's output of ``kind``; ``files``: the files panav wrote in it (default: all)."""
    from . import __version__

    d = {"tool": "panav", "kind": kind, "marker_version": MARKER_VERSION, "panav": __version__,
         "files": _files_below(folder) if files is None else sorted(files)}
    if target is not None:
        d["target"] = target
    write_text_atomic(folder / MARKER, json.dumps(d) + "\n")


def panav_kind(path: str | os.PathLike) -> str | None:
    """What panav wrote at ``path`` (its marker's kind), or None if it is not a folder panav wrote."""
    path = Path(path)
    if not path.is_dir():
        return None
    m = read_marker(path)
    return None if m is None else m["kind"]


def foreign_files(path: str | os.PathLike, marker: dict | None = None) -> list[str]:
    """The files below ``path`` that panav did not write: not in its marker's manifest (for a 0.1 marker, which
    has none, not of the names its kind writes). Every file when the folder has no marker."""
    import fnmatch

    path = Path(path)
    marker = read_marker(path) if marker is None else marker
    files = _files_below(path)
    if marker is None:
        return files
    if marker.get("files") is None:  # panav 0.1: the kind's names
        patterns = KIND_FILES.get(marker["kind"], ())
        return [f for f in files if not any(fnmatch.fnmatchcase(f, p) for p in patterns)]
    listed = set(marker["files"])
    return [f for f in files if f not in listed]


def check_can_write(folder: str | os.PathLike, names: list[str], *, what: str) -> None:
    """Refuse to write ``names`` into a panav folder when a file of that name is there and panav's manifest does
    not list it (the user's: never overwritten). ``what``: the command, for the message.

    Raises
    ------
    InputError
    """
    from .errors import InputError

    folder = Path(folder)
    m = read_marker(folder)
    listed = set((m or {}).get("files") or ())
    theirs = [n for n in names if ((folder / n).exists() or (folder / n).is_symlink()) and n not in listed]
    if theirs:
        raise InputError(f"{folder} holds {_named(theirs)}, which panav did not write; {what} would overwrite it",
                         hint="move or rename that file, then run it again")


def add_to_manifest(folder: str | os.PathLike, names: list[str]) -> None:
    """Record in a panav folder's marker files a later command of panav wrote into it (``panav label``)."""
    folder = Path(folder)
    m = read_marker(folder)
    if m is None or m.get("files") is None:
        return
    write_marker(folder, m["kind"], files=sorted(set(m["files"]) | set(names)), target=m.get("target"))


def remove_panav_output(path: str | os.PathLike, kind: str) -> bool:
    """Delete ``path`` when panav's marker says it is a ``kind`` it wrote and it holds nothing else; return whether
    it did. Anything of the user's in it, or no marker, and it is left as it is. Only the files its manifest lists
    are removed, one by one."""
    from ._journal import remove_owned

    path = Path(path)
    if not path.is_dir() or path.is_symlink():
        return False
    m = read_marker(path)
    if m is None or m["kind"] != kind or m.get("files") is None or foreign_files(path, m):
        return False
    return remove_owned(path)


def _named(files: list[str], n: int = 5) -> str:
    return ", ".join(files[:n]) + (f" and {len(files) - n} more" if len(files) > n else "")


def _inside(a: Path, b: Path) -> bool:
    """True when ``a`` is ``b`` or lies inside it (both resolved)."""
    return a == b or b in a.parents


def _content_problem(target: Path, kind: str | None, what: str) -> tuple[str | None, dict | None, list[str]]:
    """What stands against replacing the existing folder ``target`` with a panav ``kind``: (the problem or None,
    its marker, the files panav did not write in it)."""
    if not target.is_dir() or not any(target.iterdir()):
        return None, None, []
    marker = read_marker(target)
    foreign = foreign_files(target, marker) if marker is not None else []
    if marker is None:
        return f"{what} {target} is a folder panav did not write (it holds {_named(_files_below(target))})", None, []
    if kind is not None and marker["kind"] != kind:
        article = "an" if kind[:1].lower() in "aeiou" else "a"
        return (f"{what} {target} holds a panav {marker['kind']}, not {article} {kind}" + (
            f", and files panav did not write: {_named(foreign)}" if foreign else ""), marker, foreign)
    if foreign:
        return f"{what} {target} holds files panav did not write: {_named(foreign)}", marker, foreign
    return None, marker, foreign


def _journal_recover() -> None:
    from ._journal import recover

    with contextlib.suppress(OSError):
        recover()


def check_output_dir(target: str | os.PathLike, *, kind: str | None = None, force: bool = False, sources=(),
                     what: str = "-o", replaces: bool = True) -> bool:
    """Refuse, before any work, an output folder panav must not replace; return True if it exists.

    ``target`` may be missing, an empty folder, or a folder panav wrote as ``kind`` (its
    marker) that holds nothing but the files panav wrote. Anything else (a file, a folder of
    the user's, a folder with files panav did not write, another kind of panav output) is
    refused naming what is there, unless ``force``; never when it is, holds or lies inside one
    of ``sources`` (every file the command reads), the current folder or one of its parents,
    nor, for a command that replaces the folder whole, when it holds files panav did not write
    (``force`` then only lets one kind of panav output replace another).
    ``replaces``: the command replaces the folder whole (else it writes into it and keeps the
    user's files: ``evaluate``). The nearest existing parent must be writable.

    Raises
    ------
    InputError
    """
    import warnings

    from .errors import InputError, PanavWarning

    target = Path(target)
    try:
        full = target.resolve(strict=False)
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise InputError(f"{what} {target} cannot be resolved ({exc})", hint="give a new folder name") from None
    cwd = Path.cwd().resolve()
    if _inside(cwd, full):
        raise InputError(f"{what} {target} is the current folder or one of its parents; panav replaces its output "
                         "folder as a whole", hint="give a new folder, e.g. -o ./out")
    for src in sources:
        if src is None or str(src) == "":
            continue
        s = Path(src).resolve()
        if _inside(s, full) or _inside(full, s):
            raise InputError(f"{what} {target} would replace the input {src}", hint="write the output elsewhere")
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        raise InputError(f"{what} {target} exists and is not a folder; panav will not replace it",
                         hint="give a new folder name")
    exists = target.is_dir()
    if exists and replaces and os.path.ismount(full):
        raise InputError(f"{what} {target} is a mount point; panav replaces its output folder as a whole",
                         hint="give a folder inside it")
    _journal_recover()  # a killed run's own temporaries are not the user's files
    try:
        with folder_lock(target) if exists else contextlib.nullcontext():  # a panav run writing into it holds this
            problem, marker, foreign = _content_problem(target, kind, what)  # lock: what it writes is seen whole
    except OSError as exc:
        raise InputError(f"{what} {target} cannot be read ({exc.strerror or exc})", hint="give a folder you can read") from None
    if problem is not None:
        if replaces and (marker is None or foreign):  # the folder is swapped as a whole: they would be lost
            raise InputError(f"{problem}; refusing to replace it (replacing it would delete files panav did not "
                             "write, even with --force)", hint="give a new or empty folder, or move those files")
        if not force:
            raise InputError(f"{problem}; refusing to {'replace' if replaces else 'write into'} it",
                             hint="give a new or empty folder (or move those files), or --force")
        warnings.warn(f"--force: {'replacing' if replaces else 'writing into'} {target} ({problem.split(' is ')[-1]}"
                      f"{'' if replaces else '; the files panav did not write stay and stay yours'})",
                      PanavWarning, stacklevel=2)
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


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (writers queue up on it; no lock file is left)."""
    import fcntl

    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def atomic_dir(target: str | os.PathLike, *, kind: str = "output", force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``target``; swap it into place, whole, on success.

    The new folder gets panav's marker (``kind`` and the files written). At the swap, under the lock, ``target``
    is checked again as :func:`check_output_dir` checks it before the work: a folder that appeared meanwhile, one
    holding files panav did not write, or (without ``force``) another kind of panav output is refused
    (InputError), and the new folder is dropped. The swap is one atomic exchange of the two folders where the
    system has it (Linux renameat2), else two renames through a sibling ``.NAME.<token>.old``; either way the old
    output is then removed file by file from its own manifest. Every temporary is journalled
    (:mod:`panav._journal`), so a killed run's leftovers, and only they, are undone by the next run. Writers into
    the same parent folder queue on a lock on it. On an exception ``target`` is untouched.
    """
    from . import _journal
    from .errors import InputError

    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with folder_lock(target.parent):  # writers into one parent folder queue up
        _journal_recover()
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
        tmp_ino = os.lstat(tmp).st_ino
        entry = _journal.Entry()
        entry.add("tmpdir", tmp)
        try:
            with _journal.active(tmp):
                write_marker(tmp, TEMPORARY, files=[], target=target.name)
                yield tmp
            write_marker(tmp, kind, target=target.name)  # the manifest: every file written
            os.chmod(tmp, 0o777 & ~_umask())
            if target.exists() or target.is_symlink():
                if target.is_symlink() or not target.is_dir():
                    raise InputError(f"{target} appeared while panav was working and is not a folder; it was left "
                                     "as it is", hint="give a new folder name")
                problem, marker, foreign = _content_problem(target, kind, "the output")
                if problem is not None and (marker is None or foreign or not force):
                    raise InputError(f"{problem} (it changed while panav was working); it was left as it is and "
                                     "nothing was written", hint="give a new folder, or run it again"
                                     + ("" if marker is None or foreign else " with --force"))
                if _EXCHANGE is not None:
                    entry.add("old", tmp, stat_of=target, target=str(target.absolute()))
                    if _EXCHANGE(tmp, target):
                        _drop_old(tmp)  # it now holds the old content
                        return
                    entry.record["paths"].pop()
                old = target.parent / f".{target.name}.{secrets.token_hex(4)}.old"
                entry.add("old", old, stat_of=target, target=str(target.absolute()))
                os.replace(target, old)
                os.replace(tmp, target)
                _drop_old(old)
            else:
                os.replace(tmp, target)
        except BaseException as exc:
            _name_the_file(exc, tmp)
            with contextlib.suppress(OSError):
                if os.lstat(tmp).st_ino == tmp_ino:  # still the new folder: the swap did not happen
                    shutil.rmtree(tmp, ignore_errors=True)
            raise
        finally:
            entry.close()


def _drop_old(folder: Path) -> None:
    """Remove a replaced output file by file from its manifest; what is left (not panav's) is said."""
    import warnings

    from ._journal import remove_owned
    from .errors import PanavWarning

    if not any(folder.iterdir()):  # the empty folder it replaced
        folder.rmdir()
        return
    if not remove_owned(folder) and folder.exists():
        warnings.warn(f"the replaced output's files that panav did not write were kept in {folder}", PanavWarning,
                      stacklevel=3)


max_structured_bytes = 4 * 1024 * 1024  # [bytes] a rooms, episodes, topology or config file larger than this is
# refused: 4 MB of YAML is about 200,000 polygon vertices (a building's rooms need thousands), read in under 10 s


def _yaml_loader():
    """PyYAML's safe loader without aliases: ``*name`` references (how a 500-byte file expands to gigabytes,
    the "billion laughs") are refused; panav's files never need them."""
    import yaml

    class NoAliases(yaml.SafeLoader):
        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                event = self.peek_event()
                raise yaml.composer.ComposerError(None, None, "aliases (*name) are not allowed in panav's files",
                                                  event.start_mark)
            return super().compose_node(parent, index)

    return NoAliases


def load_structured(path: str | os.PathLike, *, max_bytes: int | None = None) -> Any:
    """Load a YAML or JSON file (chosen by suffix; YAML is a superset of JSON).

    UTF-8 text only, at most ``max_bytes`` (default :data:`max_structured_bytes`); YAML aliases and nesting deeper
    than Python can follow are refused (DataFormatError): a file cannot make panav do unbounded work. YAML is
    parsed by libyaml (PyYAML's C loader) when the file defines no anchor, else by the pure-Python loader that
    refuses the first alias.
    """
    from .errors import DataFormatError, InputError

    path = Path(path)
    if not path.is_file():
        if path.exists():
            raise InputError(f"{path} is not a regular file")
        raise InputError(f"file not found: {path}")
    limit = max_structured_bytes if max_bytes is None else max_bytes
    if path.stat().st_size > limit:
        size = path.stat().st_size
        raise DataFormatError(f"{path}: {size / 1e6:.1f} MB; a file of this kind is at most "
                              f"{limit / 1e6:.2g} MB" if size >= 1e5 else f"{path}: {size:,} bytes; a file of this kind "
                              f"is at most {limit:,} bytes")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DataFormatError(f"{path}: not UTF-8 text (byte {exc.start})", hint="save it as UTF-8") from None
    try:
        if path.suffix.lower() == ".json":
            return json.loads(text)
        import re

        import yaml

        if not re.search(r"(^|[\s\[{,:-])&[^\s,\[\]{}]", text) and hasattr(yaml, "CSafeLoader"):
            return yaml.load(text, Loader=yaml.CSafeLoader)  # noqa: S506 (no anchor, so no alias can resolve)
        return yaml.load(text, Loader=_yaml_loader())  # noqa: S506 (a safe loader, aliases refused)
    except (ValueError, RecursionError, Exception) as exc:  # yaml.YAMLError, json.JSONDecodeError
        if isinstance(exc, InputError):
            raise
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if isinstance(exc, RecursionError):
            first = "nested too deeply"
        elif "aliases" in str(exc):
            first = "aliases (*name) are not allowed in panav's files"
        raise DataFormatError(f"{path}: not valid {path.suffix.lstrip('.').upper() or 'YAML'}: {first}") from None
