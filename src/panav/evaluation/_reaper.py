"""Ends the local Ray instance of a ``panav evaluate --executor ray`` run when that run dies (kill -9 included).

``python -m panav.evaluation._reaper PARENT_PID RAY_ROOT``: waits while the process PARENT_PID
lives; once it is gone, stops every process of the Ray sessions PARENT_PID started (their
folders ``RAY_ROOT/session_<date>_<time>_<PARENT_PID>``: the GCS server, the raylet, the
dashboard and runtime-env agents, the workers), first with SIGTERM, then SIGKILL. It is
started before ``ray.init``, so a kill at any moment of the run is covered. A normal run ends its instance itself
(``ray.shutdown``) and stops this watcher.
"""
from __future__ import annotations

import os
import signal
import sys
import time

poll_s = 0.5  # [s] how often the parent is looked for
grace_s = 3.0  # [s] between SIGTERM and SIGKILL


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def session_pids(session: str) -> list[int]:
    """Processes (not this one) of the Ray session ``session`` (its folder, or its folder's name): those whose
    command line names it, and those holding a file of its folder open (its agents rename themselves
    ``ray::DashboardAgent`` and the like, but keep their logs there)."""
    name = os.path.basename(session.rstrip("/"))
    out = []
    for p in os.listdir("/proc"):
        if not p.isdigit() or int(p) == os.getpid():
            continue
        try:
            with open(f"/proc/{p}/cmdline", "rb") as fh:
                if name.encode() in fh.read():
                    out.append(int(p))
                    continue
            for fd in os.listdir(f"/proc/{p}/fd"):
                if name in os.readlink(f"/proc/{p}/fd/{fd}"):
                    out.append(int(p))
                    break
        except OSError:
            continue
    return out


def sessions_of(root: str, parent: int) -> list[str]:
    """The Ray session folders under ``root`` that the process ``parent`` started (their names end in its pid)."""
    import glob

    return sorted(glob.glob(os.path.join(root, f"session_*_{parent}")))


def main(argv: list[str]) -> int:
    parent, root = int(argv[0]), argv[1]
    while alive(parent):
        time.sleep(poll_s)
    for session in sessions_of(root, parent):
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for pid in session_pids(session):
                try:
                    os.kill(pid, sig)
                except OSError:
                    pass
            deadline = time.monotonic() + grace_s
            while session_pids(session) and time.monotonic() < deadline:
                time.sleep(0.1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
