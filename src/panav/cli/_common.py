"""What every command module shares: the consoles, the run's context, progress bars, value parsers."""
from __future__ import annotations

import contextlib
import math
import sys
from dataclasses import dataclass
from typing import Iterator, Optional

from rich.console import Console
from rich.markup import escape

from ..errors import InputError, PanavWarning

out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)
FORCE_HELP = ("Replace -o even when it holds another kind of panav output (never a folder holding files panav did "
              "not write, never the input itself).")
JSON_HELP = "Print JSON instead of a summary."


@dataclass(frozen=True)
class CliContext:
    """The root options a command reads (``panav --quiet ...``), kept in click's context object (``--debug`` is
    read by :func:`panav.cli.main`, which outlives the context)."""

    quiet: bool = False


def say(text: str) -> None:
    """Print a line of user text as text (room names, paths: never read as markup)."""
    out.print(text, markup=False)


def one_line(text) -> str:
    """``text`` on one line: a newline or carriage return (in a file's name) shown as ``\\n``, ``\\r``."""
    return str(text).replace("\r", "\\r").replace("\n", "\\n")


def warn(text: str) -> None:
    """One warning line on stderr (``text`` is plain text; a newline in it, from a file's name, is shown as \\n)."""
    err.print(f"[yellow]warning:[/] {escape(one_line(text))}")


def show_warning(message, category, filename, lineno, file=None, line=None, *, seen: set | None = None) -> None:
    """``warnings.showwarning`` for a run: panav's warnings as one line, others with their class; a line
    already in ``seen`` is not shown again."""
    if seen is not None:
        if (category, str(message)) in seen:
            return
        seen.add((category, str(message)))
    if issubclass(category, PanavWarning):
        warn(str(message))
    else:
        err.print(f"warning: {category.__name__}: {message}", markup=False)


@contextlib.contextmanager
def progress_bar(ctx) -> Iterator:
    """A ``progress(stage, done, total)`` callback drawing rich bars on stderr (None with --quiet or no terminal).

    ``ctx``: the command's ``typer.Context`` (its root holds the run's :class:`CliContext`).

    On the first run in a fresh environment it first says that the kernels are being
    compiled (once; cached afterwards), so a still bar is not mistaken for a hang.
    """
    from .._warm import needs_compile

    run = ctx.find_object(CliContext) if ctx is not None else None
    quiet = run.quiet if run is not None else False
    if not quiet and needs_compile():
        err.print("compiling panav's kernels (first run only, about 15 s; `make venv` does it ahead)")
    if quiet or not err.is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    tasks: dict[str, int] = {}
    with Progress(TextColumn("{task.description:<16}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err, transient=True) as prog:
        def cb(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = prog.add_task(stage, total=total)
            prog.update(tasks[stage], completed=done, total=total)
        yield cb


def floats(text: Optional[str], n: int, what: str) -> Optional[tuple]:
    """``n`` comma-separated numbers, or None for None (InputError naming ``what`` otherwise)."""
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{what} must be {n} comma-separated numbers, got '{text}'") from None
    if len(vals) != n:
        raise InputError(f"{what} must be {n} comma-separated numbers, got '{text}'")
    return vals


def float_list(text: str, option: str) -> tuple[float, ...]:
    """A comma list of numbers >= 0."""
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(f"{option} takes a comma list of numbers, got {text!r}") from None
    if not vals or not all(math.isfinite(v) and v >= 0 for v in vals):
        raise InputError(f"{option} takes numbers >= 0, got {text!r}")
    return vals


def print_json(obj) -> None:
    from .._io import to_json

    sys.stdout.write(to_json(obj))


def table(title: str, columns: tuple[str, ...], rows) -> None:
    """A rich table of plain-text cells (user text is never read as markup)."""
    from rich.table import Table
    from rich.text import Text

    t = Table(title=Text(title))
    for c in columns:
        t.add_column(Text(c))
    for r in rows:
        t.add_row(*[c if isinstance(c, Text) else Text(str(c)) for c in r])
    out.print(t)
