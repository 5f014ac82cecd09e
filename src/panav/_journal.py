"""The journal of what panav is writing: how a killed run's leftovers are told from a user's files.

Every temporary file or folder panav makes beside an output (``.NAME.XXXX.tmp``), and every old output it moves
aside while swapping a new one in (``.NAME.old``), is written down as soon as it is made (before a rename, what
the rename will put there) in a journal entry of its own: a small JSON
file in panav's state folder (``$PANAV_CACHE_DIR/journal``, see :func:`panav._io.cache_dir`) naming the process
(its pid and start time) and, for each path, its device and inode. When that process ends normally the entry goes
with it. An entry whose process is gone (killed, the machine restarted) is a leftover, and :func:`recover` undoes it:

- a temporary file is removed when the path still holds the very file (same device and inode) panav made;
- a temporary folder likewise, and only when nothing in it is older than the folder (a file moved in keeps its
  modification time and keeps the folder);
- an old output moved aside is put back when its new version never arrived, else removed file by file from its
  own manifest (a file panav did not write stays, and so does the folder holding it).

No name is trusted: a user's ``.results.old`` or ``.draft.tmp`` is not in any journal, so it is never touched.
Without a writable state folder panav journals nothing and removes nothing (leftovers stay, named by
``check_output_dir``).
"""
from __future__ import annotations

import contextlib
import json
import os
import secrets
import threading
from pathlib import Path
from typing import Iterator

_active: set[Path] = set()  # temporary folders of this process: writes inside them need no entry of their own
_lock = threading.Lock()


def _start_time(pid: int) -> str | None:
    """The process's start time (clock ticks since boot, /proc/PID/stat field 22), or None when unknown."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read().decode("ascii", "replace")
    except OSError:
        return None
    return stat.rsplit(")", 1)[-1].split()[19] if ")" in stat else None


_ME = (os.getpid(), _start_time(os.getpid()))


def _me() -> tuple[int, str | None]:
    global _ME
    if _ME[0] != os.getpid():  # a forked worker
        _ME = (os.getpid(), _start_time(os.getpid()))
    return _ME


def _alive(pid: int, started: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    now = _start_time(pid)
    return started is None or now is None or now == started  # a reused pid is another process


def journal_dir() -> Path | None:
    """The journal's folder, or None when panav has no writable state folder."""
    from ._state import cache_dir

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = cache_dir("journal")
    return d if d.is_dir() and os.access(d, os.W_OK | os.X_OK) else None


class Entry:
    """One operation's journal entry: the paths it made, each written down as soon as it is made (see the
    module)."""

    def __init__(self) -> None:
        pid, started = _me()
        d = journal_dir()
        self.file = None if d is None else d / f"{pid}-{secrets.token_hex(6)}.json"
        self.record = {"pid": pid, "started": started, "paths": []}

    def _write(self) -> None:
        if self.file is None:
            return
        tmp = self.file.with_suffix(".part")
        try:
            tmp.write_text(json.dumps(self.record))
            os.replace(tmp, self.file)
        except OSError:
            with contextlib.suppress(OSError):
                tmp.unlink()

    def add(self, kind: str, path: Path, *, stat_of: Path | None = None, **extra) -> None:
        """Record ``path`` as a ``kind`` of this operation, with the device and inode of what is there now (or at
        ``stat_of``: what will be at ``path`` after a rename)."""
        try:
            st = os.lstat(path if stat_of is None else stat_of)
        except OSError:
            return
        self.record["paths"].append({"kind": kind, "path": str(Path(path).absolute()), "dev": st.st_dev,
                                     "ino": st.st_ino, "made": st.st_mtime, **extra})
        self._write()

    def close(self) -> None:
        """The operation is over (done or undone by itself): its entry goes."""
        if self.file is not None:
            with contextlib.suppress(OSError):
                self.file.unlink()


def _same(path: Path, item: dict) -> bool:
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return st.st_dev == item["dev"] and st.st_ino == item["ino"]


def _only_new(folder: Path, since: float) -> bool:
    """True when nothing below ``folder`` is older than ``since`` [s] or a link (all of it made since)."""
    for p in folder.rglob("*"):
        try:
            st = os.lstat(p)
        except OSError:
            return False
        if p.is_symlink() or st.st_mtime < since - 1.0:
            return False
    return True


def remove_owned(folder: Path) -> bool:
    """Remove a panav output folder file by file from its own manifest (its marker), then the folders they were in
    once empty; returns True when the folder went. A file not in the manifest stays, and so does its folder; a manifest entry
    that leads out of the folder (``..``, an absolute path, a link to a folder elsewhere) is never followed."""
    from ._state import MARKER, read_marker

    m = read_marker(folder)
    if m is None or m.get("files") is None:
        return False
    root = folder.resolve()
    parents = set()
    for rel in m["files"]:
        p = folder / rel
        if Path(rel).is_absolute() or ".." in Path(rel).parts or p.parent.resolve() != root / Path(rel).parent:
            continue  # not a file of this folder's own
        if p.is_symlink() or p.is_file():
            with contextlib.suppress(OSError):
                p.unlink()
        elif p.is_dir():  # an empty folder the manifest lists
            parents.add(Path(rel))
        parents.update(q for q in Path(rel).parents if q != Path("."))
    with contextlib.suppress(OSError):
        (folder / MARKER).unlink()
    for d in sorted(parents, key=lambda q: len(q.parts), reverse=True):  # the folders its files were in, if empty
        with contextlib.suppress(OSError):
            (folder / d).rmdir()
    with contextlib.suppress(OSError):
        folder.rmdir()
    return not folder.exists()


def _rmtree_new(folder: Path, since: float) -> None:
    import shutil

    if _only_new(folder, since):
        shutil.rmtree(folder, ignore_errors=True)


def _undo(item: dict) -> None:
    path = Path(item["path"])
    kind = item["kind"]
    if kind == "tmpfile":
        if _same(path, item) and path.is_file():
            path.unlink()
    elif kind == "tmpdir":
        if _same(path, item) and path.is_dir():
            _rmtree_new(path, item["made"])
    elif kind == "old":  # the old output, moved aside to .NAME.old (or swapped into the temporary folder)
        target = Path(item["target"])
        if not _same(path, item):
            return
        if not target.exists() and not target.is_symlink():
            os.replace(path, target)  # the new one never arrived: the old one is put back
        else:
            remove_owned(path)


def recover() -> int:
    """Undo what killed panav runs left (see the module); returns how many of their paths were handled."""
    d = journal_dir()
    if d is None:
        return 0
    n = 0
    for f in sorted(d.glob("*.json")):
        try:
            rec = json.loads(f.read_text())
            pid, started, paths = int(rec["pid"]), rec.get("started"), list(rec["paths"])
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if _alive(pid, started):
            continue
        for item in reversed(paths):
            with contextlib.suppress(OSError, KeyError, TypeError, ValueError):
                _undo(item)
                n += 1
        with contextlib.suppress(OSError):
            f.unlink()
    for f in d.glob("*.part"):  # an entry whose own write was cut short
        with contextlib.suppress(OSError, ValueError):
            if not _alive(int(f.name.split("-", 1)[0]), None):
                f.unlink()
    return n


@contextlib.contextmanager
def active(folder: Path) -> Iterator[None]:
    """While inside, ``folder`` (a journalled temporary folder) covers the temporaries made inside it."""
    folder = Path(folder).absolute()
    with _lock:
        _active.add(folder)
    try:
        yield
    finally:
        with _lock:
            _active.discard(folder)


def covered(path: Path) -> bool:
    """True when ``path`` lies inside a temporary folder this process journals already."""
    p = Path(path).absolute()
    with _lock:
        return any(a == q for a in _active for q in p.parents)
