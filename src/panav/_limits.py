"""How much memory panav may still take, and the one check every reader and builder makes before it allocates.

Three things bound a process's memory, and the tightest one counts:

- the machine's free memory (Linux ``MemAvailable``);
- the process's own address-space limit (``RLIMIT_AS``, ``ulimit -v``), less what it has mapped already;
- its control group's limit (cgroup v2 ``memory.max``, v1 ``memory.limit_in_bytes``, of its own group and every
  parent), less what the group uses (a container's or a systemd unit's limit).

:func:`require_memory` refuses (InputError, exit 2) work whose declared size would not fit, before any of it is
allocated, with the figure and what sets the limit.
"""
from __future__ import annotations

import resource
from pathlib import Path

headroom = 0.8  # share of the memory left that one piece of work may take (the rest: the interpreter, copies)
unknown_memory_bytes = 64e9  # [bytes] assumed when nothing says (not Linux)


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    if not text or text == "max":
        return None
    try:
        return int(text)
    except ValueError:
        return None


def _meminfo(key: str) -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _mapped_bytes() -> int:
    """The process's mapped address space now (VmSize) [bytes]."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _cgroup_left() -> int | None:
    """Bytes the process's cgroup (v2, or v1's memory controller) has left, the tightest of its ancestors."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    best = None
    root = Path("/sys/fs/cgroup")
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, rel = parts
        if controllers == "":  # v2
            base, limit_name, usage_name = root, "memory.max", "memory.current"
        elif "memory" in controllers.split(","):  # v1
            base, limit_name, usage_name = root / "memory", "memory.limit_in_bytes", "memory.usage_in_bytes"
        else:
            continue
        d = base / rel.lstrip("/")
        while True:
            limit = _read_int(d / limit_name)
            if limit is not None and limit < 1 << 60:
                used = _read_int(d / usage_name) or 0
                left = max(0, limit - used)
                best = left if best is None else min(best, left)
            if d == base or base not in d.parents:
                break
            d = d.parent
    return best


def memory_left() -> tuple[int | None, str]:
    """(bytes panav may still allocate, what sets that figure); None when nothing is known."""
    options = []
    avail = _meminfo("MemAvailable")
    if avail is not None:
        options.append((avail, "free on this machine"))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY and soft > 0:
        options.append((max(0, soft - _mapped_bytes()), "left under the process's limit (ulimit -v)"))
    cg = _cgroup_left()
    if cg is not None:
        options.append((cg, "left under the control group's limit (memory.max)"))
    if not options:
        return None, "unknown"
    return min(options, key=lambda o: o[0])


def require_memory(need_bytes: float, *, what: str, hint: str | None = None) -> None:
    """Refuse ``what`` when it needs more than :data:`headroom` of the memory left (see :func:`memory_left`).

    Parameters
    ----------
    need_bytes : float
        What the work will allocate [bytes].
    what : str
        The work, for the message ("a 10,000 x 10,000 map").
    hint : str, optional
        What would fit (a coarser resolution, a smaller file).

    Raises
    ------
    InputError
    """
    from .errors import InputError

    left, source = memory_left()
    limit = headroom * (left if left is not None else unknown_memory_bytes)
    if need_bytes > limit:
        raise InputError(f"{what} needs about {_gb(need_bytes)}; {_gb(left or 0)} are {source}",
                         hint=hint or "give a smaller input")


def _gb(n: float) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"




def fit_arrow_to_limits() -> None:
    """Make pyarrow allocate with the system allocator when the process has an address-space limit (``ulimit -v``):
    jemalloc and mimalloc reserve address space in large chunks, and under a limit such a reservation fails inside
    pyarrow, which aborts the process instead of raising. Without a limit, pyarrow's default pool stays."""
    import resource

    import pyarrow as pa

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY and pa.default_memory_pool().backend_name != "system":
        pa.set_memory_pool(pa.system_memory_pool())
