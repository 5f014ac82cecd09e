"""The fuzz harness's child process: runs ``panav ARGS`` in process, case after case, under a memory limit.

Started by :mod:`tests.promises.fuzzing` as ``python _fuzz_worker.py LIMIT_BYTES``. Its address space is capped
at what it has mapped after importing panav plus ``LIMIT_BYTES`` (RLIMIT_AS), so an allocation a header merely
claims fails here, not on the machine. Each line on stdin is a case, ``{"args": [...], "timeout_s": T}``; each line
on stdout its outcome, ``{"id", "code", "err", "seconds", "timeout"}`` (the case's ``id`` echoed). A case past its time raises an alarm in the run.
"""
from __future__ import annotations

import contextlib
import io
import json
import resource
import signal
import sys
import time


class CaseTimeout(BaseException):
    """The case ran past its time (a BaseException: panav's handlers do not swallow it)."""


def _mapped() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def main() -> None:
    limit = int(sys.argv[1])
    import importlib

    import panav.cli  # noqa: F401 (imported, its readers loaded and its kernels compiled before the limit is set)
    from panav._warm import warm

    for mod in ("pyarrow.csv", "pyarrow.compute", "PIL.Image", "scipy.ndimage", "scipy.spatial", "yaml", "plyfile",
                "trimesh", "laspy", "pye57", "lzf", "openai", "matplotlib.pyplot", "panav.pipeline", "panav.report",
                "panav.cli.maps", "panav.cli.routes", "panav.cli.robot", "panav.export.register"):
        with contextlib.suppress(ImportError):
            importlib.import_module(mod)
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        warm()
    cap = _mapped() + limit
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

    def alarm(*_):
        raise CaseTimeout

    signal.signal(signal.SIGALRM, alarm)
    out = sys.stdout
    print(json.dumps({"ready": True}), file=out, flush=True)
    for line in sys.stdin:
        case = json.loads(line)
        err, t0, timed_out, code = io.StringIO(), time.monotonic(), False, None
        signal.alarm(int(case.get("timeout_s", 30)))
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = int(panav.cli.main(case["args"]))
        except CaseTimeout:
            timed_out = True
        except BaseException as exc:  # what main() let through: a failure of the promise
            err.write(f"escaped main(): {type(exc).__name__}: {exc}\n")
            code = -1
        finally:
            signal.alarm(0)
        print(json.dumps({"id": case.get("id"), "code": code, "err": err.getvalue()[-4000:],
                          "seconds": time.monotonic() - t0, "timeout": timed_out}), file=out, flush=True)


if __name__ == "__main__":
    main()
