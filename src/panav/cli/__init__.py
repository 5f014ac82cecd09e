"""The ``panav`` command. It only parses, calls the library and prints.

Each command group lives in its own module, imported only when that command runs (or its
``--help`` is asked), so ``panav --help`` and ``panav info`` start without numba, scipy or
the readers. Each :class:`~panav.errors.PanavError` becomes one line on stderr and its
:class:`~panav.errors.ExitStatus`; tracebacks only with ``--debug``.
"""
from __future__ import annotations

import errno
import functools
import importlib
import shutil
import sys
from pathlib import Path
import warnings
from typing import List, Optional

import typer
from typer.core import TyperGroup

from .. import __version__
from ..errors import ExitStatus, PanavError
from ._common import CliContext, err, one_line, show_warning

_TABLE = """
synth     maps     Generate a synthetic building in the S3DIS on-disk layout (plus truth.json).
build     maps     Build the map bundle (maps, room graph, pictures) of a point cloud.
label     label    Ask a VLM for the type of every room --rooms auto found.
info      inspect  Summarise a map bundle.
rooms     inspect  List the rooms with their type, centre and neighbours.
routes    routes   List candidate room sequences between two rooms.
plan      routes   Candidate routes as metric paths, their pictures, and the chosen one.
evaluate  routes   Every episode with the A* baseline, the selectors and the oracle (Table II).
simulate  simulate Judge the policies among moving people (JuPedSim): encounters, exposure, travel time.
report    routes   (Re)write report.html of a plan or an evaluation.
export    robot    Export a map and a plan for a robot (Nav2).
align     robot    Estimate the scan -> robot map transform and store it in the bundle.
cache     robot    panav's cache of parsed point clouds and VLM answers.
"""
#: command -> (module of panav.cli, one line of help): the top-level listing imports no command module
COMMANDS = {name: (module, text) for name, module, text in (row.split(None, 2) for row in _TABLE.strip().splitlines())}


@functools.lru_cache(maxsize=None)
def _module_command(module: str):
    """The click command of a command module's Typer app, made once per process (typer rebuilds it on every call)."""
    return typer.main.get_command(importlib.import_module(f"{__name__}.{module}").app)


class LazyGroup(TyperGroup):
    """The root group: its commands are imported on first use (see :data:`COMMANDS`)."""

    def list_commands(self, ctx) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx, name: str):
        if name not in COMMANDS:
            return None
        cmd = _module_command(COMMANDS[name][0])
        return cmd.commands.get(name) if hasattr(cmd, "commands") else cmd  # a module of one command: itself

    def format_commands(self, ctx, formatter) -> None:
        with formatter.section("Commands"):
            formatter.write_dl([(name, text) for name, (_, text) in COMMANDS.items()])


app = typer.Typer(cls=LazyGroup, add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,  # help texts hold units in brackets: [m], [s], [px]
                  help="panav: privacy-aware robot navigation (point clouds -> maps -> routes -> VLM choice -> robot).",
                  context_settings={"help_option_names": ["-h", "--help"]})


def _version(value: bool) -> None:
    if value:
        print(f"panav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(ctx: typer.Context, debug: bool = typer.Option(False, "--debug", help="Show tracebacks on errors."),
          quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bars."),
          version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    ctx.obj = CliContext(quiet=quiet)  # --debug: read from the arguments by main()


def command_tree():
    """The root command with every command loaded (for the CLI reference and its tests): a click group
    whose ``commands`` are all of panav's."""
    root = typer.main.get_command(app)
    for name in COMMANDS:
        root.add_command(root.get_command(None, name), name)
    return root


def main(argv: Optional[List[str]] = None) -> int:
    """Run the CLI; returns the exit status (see :class:`~panav.errors.ExitStatus`)."""
    args = list(sys.argv[1:] if argv is None else argv)
    head = []
    for a in args:  # the root options, before the command's name
        if not a.startswith("-"):
            break
        head.append(a)
    debug = "--debug" in head
    with warnings.catch_warnings():  # panav's warnings as one line each, for this run only
        warnings.simplefilter("default")
        seen: set = set()  # each warning line once per run, whichever thread or call site raised it
        warnings.showwarning = lambda *a, **k: show_warning(*a, seen=seen, **k)
        try:
            app(args=args, prog_name="panav", standalone_mode=True)
            return ExitStatus.OK
        except SystemExit as e:  # typer's own exits: --help, usage errors (2), Ctrl-C (130)
            code = e.code
            if code == ExitStatus.INTERRUPTED:
                err.print("interrupted: nothing half-written was left behind")
            return code if isinstance(code, int) else (ExitStatus.OK if code is None else ExitStatus.ERROR)
        except KeyboardInterrupt:
            err.print("interrupted: nothing half-written was left behind")
            return ExitStatus.INTERRUPTED
        except PanavError as e:
            if debug:
                err.print_exception()
            err.print(f"[red]error:[/] {_escape(one_line(e.message))}" +
                      (f"\n  hint: {_escape(one_line(e.hint))}" if e.hint else ""), markup=True, highlight=False)
            return e.exit_status
        except MemoryError:  # a bound that a reader missed: still one line, and no traceback
            if debug:
                err.print_exception()
            err.print("error: panav ran out of memory (the input needs more than this machine or the process's limit "
                      "allows)", markup=False, highlight=False)
            err.print("  hint: a coarser --resolution, a smaller input, or more memory", markup=False)
            return ExitStatus.BAD_INPUT
        except OSError as e:
            if e.errno not in _NO_ROOM:
                return _internal(e, debug)
            if debug:
                err.print_exception()
            where = Path(e.filename).parent if e.filename else Path.cwd()
            while not where.exists() and where != where.parent:
                where = where.parent
            try:
                free = "" if e.errno == errno.EROFS else f"; {shutil.disk_usage(where).free / 1e6:,.0f} MB free there"
            except OSError:
                free = ""
            err.print(f"error: cannot write in {one_line(str(where))}: {e.strerror or e}{free}; nothing half-written "
                      "was left", markup=False, highlight=False)
            hint = ("the file system is read-only: write elsewhere (-o), or copy the map folder to a writable place"
                    if e.errno == errno.EROFS else "free some space (or write elsewhere with -o) and run it again")
            err.print(f"  hint: {hint}", markup=False)
            return ExitStatus.BAD_INPUT
        except Exception as e:  # a bug: one line, the traceback with --debug
            return _internal(e, debug)


def entry() -> None:
    """The console script (and ``python -m panav``): :func:`main`, then :func:`_leave`."""
    _leave(int(main()))


def _leave(code: int) -> None:
    """Exit with ``code`` without the interpreter's teardown.

    Once numba's kernels are loaded, Python's own finalisation (freeing numba's type registries and its JIT's
    code) takes about 0.5 s, a fifth of a 9 M-point build. Every file panav writes is closed and renamed before
    :func:`main` returns, so this only flushes the two streams and runs the ``atexit`` handlers (logging, Ray,
    multiprocessing, ``weakref.finalize``) before ``os._exit``. With another thread still running it exits the
    usual way, which waits for it.
    """
    import atexit
    import os
    import threading

    if threading.active_count() > 1:
        sys.exit(code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (`panav rooms M | head`) or stream: nothing left to say
            pass
    atexit._run_exitfuncs()
    os._exit(code)


_NO_ROOM = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)  # the disk is full or read-only: not a bug


def _internal(e: BaseException, debug: bool) -> int:
    if debug:
        err.print_exception()
    err.print(f"[red]internal error:[/] {type(e).__name__}: {_escape(one_line(str(e)))} (run with --debug for the "
              "traceback)",
              markup=True, highlight=False)
    return ExitStatus.ERROR


def _escape(text: str) -> str:
    from rich.markup import escape

    return escape(text)
