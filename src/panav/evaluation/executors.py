"""Where the episodes of ``panav evaluate`` run: threads of this process, or Ray tasks.

``local`` (the default) needs nothing; ``ray`` (``pip install 'panav[ray]'``) runs each
episode (planning, risk field, pictures, selection) as a Ray task on a local Ray instance
or an existing cluster (``--ray-address``). The output folder and the map folders must be
on a file system every Ray node sees (a local instance always does). Results are the same
as the local executor's, and resumable the same way.

VLM requests keep to each profile's limits across all tasks: the limits live in one named
Ray actor per profile, which every task's requests ask before they start.
"""
from __future__ import annotations

import contextlib
import os
import time

from ..errors import InputError

EXECUTORS = ("local", "ray")


def _ray():
    try:
        import ray
    except ImportError:
        raise InputError("--executor ray needs Ray", hint="pip install 'panav[ray]'") from None
    return ray


class _Limits:
    """The actor's state: in-flight requests and the next allowed start, on the actor's own clock."""

    def __init__(self, max_concurrency, requests_per_minute):
        self.max = max_concurrency or 0
        self.interval = 60.0 / requests_per_minute if requests_per_minute else 0.0
        self.inflight = 0
        self.next = 0.0

    def try_acquire(self) -> float:
        """0.0 when a request may start now (and counts it), else the seconds to wait before asking again."""
        now = time.monotonic()
        if self.max and self.inflight >= self.max:
            return 0.02
        if now < self.next:
            return self.next - now
        self.inflight += 1
        self.next = max(now, self.next) + self.interval
        return 0.0

    def release(self) -> None:
        self.inflight = max(0, self.inflight - 1)

    def pause(self, seconds: float) -> None:
        self.next = max(self.next, time.monotonic() + seconds)


class _ActorLimiter:
    """A :class:`~panav.selection.RateLimiter` look-alike that asks the profile's Ray actor."""

    def __init__(self, actor):
        self.actor = actor
        self.waited_s = 0.0

    def acquire(self, until: float) -> bool:
        ray = _ray()
        while True:
            wait = ray.get(self.actor.try_acquire.remote())
            if wait <= 0:
                return True
            if time.monotonic() + wait > until:
                return False
            time.sleep(min(wait, 0.25))
            self.waited_s += min(wait, 0.25)

    def release(self) -> None:
        self.actor.release.remote()

    def pause(self, seconds: float) -> None:
        self.actor.pause.remote(seconds)


class ActorLimiters:
    """A :class:`~panav.selection.RateLimiters` whose limits live in one named Ray actor per profile,
    so that every task of a run keeps to them together."""

    def for_options(self, opts) -> _ActorLimiter:
        return _ActorLimiter(_ray().get_actor(_actor_name(opts), namespace="panav"))


def _actor_name(opts) -> str:
    import hashlib

    from ..selection import RateLimiters

    return "panav-vlm-limits-" + hashlib.sha1(repr(RateLimiters.key(opts)).encode()).hexdigest()[:12]


def _episode_task(job: dict) -> dict:
    """One episode in a Ray worker: the same :func:`run_episode` the local executor calls."""
    from ..maps import load_bundle
    from ..pipeline import costmap_for
    from .episode import run_episode

    bundle = load_bundle(job["area"])
    row = run_episode(job["episode"], bundle, selectors=job["selectors"], opts=job["opts"], outdir=job["folder"],
                      sensitive_types=job["sensitive_types"], sigma_d=job["sigma_d"], save_field=job["save_field"],
                      costmap=costmap_for(bundle, job["opts"]), privacy_weights=job["privacy_weights"],
                      limiters=ActorLimiters())
    return row.to_dict()


@contextlib.contextmanager
def ray_session(address: str | None = None):
    """Ray, started for the block (a local instance that dies with this run, unless ``address`` names a cluster)
    and shut down after it; nothing is started when Ray is already up."""
    ray = _ray()
    started = not ray.is_initialized()
    reaper = _start_reaper() if started and not address else None
    if started:
        ray.init(address=address or None, namespace="panav", include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()
        if reaper is not None:
            reaper.terminate()


def map_on_ray(fn, items: list, *, progress=None) -> list:
    """``fn(item)`` for every item as Ray tasks (inside :func:`ray_session`), the results in order. ``fn`` must
    pickle (a module-level function, or a functools.partial of one); ``progress(what, done, total)``."""
    ray = _ray()
    task = ray.remote(_call)
    refs = [task.remote(fn, it) for it in items]
    index = {r: i for i, r in enumerate(refs)}
    out: list = [None] * len(refs)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for r in done:
            out[index[r]] = ray.get(r)
        if progress:
            progress("tasks", len(refs) - len(pending), len(refs))
    return out


def _call(fn, item):
    return fn(item)


def run_on_ray(jobs: list[dict], *, address: str | None = None, progress=None) -> list[dict]:
    """Run the episode ``jobs`` as Ray tasks (starting a local Ray instance unless ``address`` names one);
    returns their rows in order."""
    with ray_session(address) as ray:
        profiles = {}
        for job in jobs:
            opts = job["opts"]
            for p in [opts.vlm, *dict(opts.profiles).values()]:
                if p is not None:
                    profiles[_actor_name(p)] = p
        actor_cls = ray.remote(_Limits)
        actors = [actor_cls.options(name=name, namespace="panav", get_if_exists=True, lifetime=None)
                  .remote(p.max_concurrency, p.requests_per_minute) for name, p in profiles.items()]
        out = map_on_ray(_episode_task, jobs, progress=(lambda _, n, m: progress("episodes", n, m)) if progress
                         else None)
        del actors
        return out


def _start_reaper():
    """The watcher that ends this run's local Ray instance if the run dies, even by kill -9 (see :mod:`._reaper`)."""
    import subprocess
    import sys
    import tempfile

    base = os.environ.get("RAY_TMPDIR") or ("/tmp" if sys.platform.startswith("linux") else tempfile.gettempdir())
    root = os.path.join(base, "ray")  # where Ray puts its session folders
    return subprocess.Popen([sys.executable, "-m", "panav.evaluation._reaper", str(os.getpid()), root],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
