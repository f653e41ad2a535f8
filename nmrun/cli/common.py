"""What the command modules share: option types, errors, JSON, the console, tables, progress.

Imports only typer and the standard library at module level (rich on use), so that
``nmrun --help`` and ``nmrun --version`` stay fast.

:func:`guarded` is the one place where an exception of a command becomes its exit:
bad input (:class:`~nmrun.errors.InputError`, a full disk, input nested too deeply) is
one ``error:`` line and exit 2, a numerical fault exit 3, Ctrl-C exit 130 and SIGTERM /
SIGHUP 128 + the signal (both after the command's own clean-up ran: SIGTERM and SIGHUP
are raised as :class:`Terminated`, a ``KeyboardInterrupt``), and stdout closed by its
reader (``nmrun ... | head``) 141, as SIGPIPE would, with nothing printed. Anything else is a bug in
nmrun: one line that says so, names the exception and where it was raised, exit 70
(``NMRUN_DEBUG=1`` shows the traceback instead).
"""

from __future__ import annotations

import functools
import math
import os
import re
import shlex
import shutil
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup
from typer.models import DefaultPlaceholder

ParamsOpt = Annotated[
    str,
    typer.Option(
        "--params",
        "-p",
        help="Parameter set: a YAML path or a shipped name (young, old, young_two_type, ...).",
    ),
]
ProtocolOpt = Annotated[
    str,
    typer.Option(
        "--protocol",
        "-P",
        help="Protocol: a YAML path or a shipped name (fatigue_6x12, mvc_12s, submax_50, ...).",
    ),
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        "-s",
        help="Override a parameter: dotted.path=value (YAML value), e.g. "
        "motor_pool.peak_rate_Hz=50. Repeatable.",
    ),
]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing on success.")]
ForceOpt = Annotated[bool, typer.Option("--force", help="Overwrite existing output files.")]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout instead.")]


_CONTROL = re.compile("[\x00-\x1f\x7f-\x9f]")
#: exit code of an unexpected exception (a bug): EX_SOFTWARE of sysexits.h
EXIT_BUG = 70
#: exit code when the reader of stdout went away: as SIGPIPE (13 where there is none)
EXIT_STDOUT_CLOSED = 128 + getattr(signal, "SIGPIPE", 13)


def one_line(message: object) -> str:
    """``message`` on one line: newlines as spaces, control characters (escape codes)
    written as ``\\xNN``, at most :data:`nmrun.limits.MAX_MESSAGE_CHARS` characters."""
    from nmrun.limits import MAX_MESSAGE_CHARS, clip

    text = " ".join(str(message).splitlines())
    return clip(_CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text), MAX_MESSAGE_CHARS)


def fail(message: str, code: int = 2) -> None:
    """One-line error on stderr, then exit (2 = bad input)."""
    typer.echo(f"error: {one_line(message)}", err=True)
    raise typer.Exit(code)


def results_dir() -> Path:
    """``./results``, created if missing: the folder of default output names."""
    from nmrun.errors import InputError

    path = Path("results")
    if os.path.lexists(path) and not path.is_dir():
        what = "a dangling symbolic link" if not path.exists() else "not a directory"
        raise InputError(f"{path}: is {what}; give --out or remove it")
    try:
        path.mkdir(exist_ok=True)
    except OSError as exc:
        raise InputError(f"{path}: cannot create the directory ({exc.strerror})") from None
    return path


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised in the main thread so that clean-up code runs as for
    Ctrl-C (the exit code is 128 + the signal)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _terminate(signum: int, _frame: Any) -> None:
    raise Terminated(signum)


@contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` while the block runs (main thread;
    a signal the process ignores, e.g. SIGHUP under nohup, stays ignored)."""
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for name in ("SIGTERM", "SIGHUP"):
            s = getattr(signal, name, None)
            if s is None or signal.getsignal(s) == signal.SIG_IGN:
                continue
            previous[s] = signal.signal(s, _terminate)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _numerical_fault() -> type[BaseException] | None:
    mod = sys.modules.get("nmrun.engine.simulation")
    return getattr(mod, "NumericalFault", None)


def _where(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    f = frames[-1]
    name = f.filename
    marker = f"{os.sep}nmrun{os.sep}"
    if marker in name:
        name = "nmrun" + os.sep + name.rsplit(marker, 1)[1]
    return f" [{name}:{f.lineno} in {f.name}]"


def _stdout_closed() -> bool:
    """Whether stdout's reader went away (``nmrun ... | head``): the write end of a pipe
    polls as an error then. If so, stdout is pointed at the null device, so that the
    interpreter's last flush at exit finds nothing to complain of."""
    import select

    try:
        fd = sys.stdout.fileno()
        poll = select.poll()
        poll.register(fd, select.POLLOUT)
        events = poll.poll(0)
    except (OSError, ValueError, AttributeError):  # no file descriptor (a test's runner),
        return False  # or no poll (Windows)
    if not any(ev & (select.POLLERR | select.POLLHUP) for _, ev in events):
        return False
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)
    return True


def guarded(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` (a command) with its exceptions turned into one-line errors and exit codes
    (module doc)."""
    if getattr(fn, "__nmrun_guarded__", False):
        return fn

    @functools.wraps(fn)
    def command(*args: Any, **kwargs: Any) -> Any:
        from nmrun.errors import InputError

        try:
            with terminate_as_interrupt():
                return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort, typer.exceptions.TyperException):
            raise  # typer's own exits and usage errors (BadParameter, ...) keep their codes
        except Terminated as exc:
            fail(f"terminated by {signal.Signals(exc.signum).name}", code=128 + exc.signum)
        except KeyboardInterrupt:
            fail("interrupted", code=130)
        except InputError as exc:
            fail(str(exc))
        except RecursionError:
            fail("the input is nested too deeply (MAX_YAML_DEPTH)")
        except MemoryError:
            fail("out of memory: the input asks for more than this machine has")
        except Exception as exc:
            if isinstance(exc, BrokenPipeError) and _stdout_closed():
                raise typer.Exit(EXIT_STDOUT_CLOSED) from None
            fault = _numerical_fault()
            if fault is not None and isinstance(exc, fault):
                fail(str(exc), code=3)
            if isinstance(exc, OSError) and exc.strerror:
                where = f"{exc.filename}: " if exc.filename else ""
                fail(f"{where}{exc.strerror}")
            if os.environ.get("NMRUN_DEBUG"):
                raise
            from nmrun.limits import clip

            msg = clip(str(exc), 200)
            fail(
                f"internal error, a bug in nmrun (please report it): {type(exc).__name__}: "
                f"{msg}{_where(exc)}; NMRUN_DEBUG=1 shows the traceback",
                code=EXIT_BUG,
            )

    command.__nmrun_guarded__ = True  # type: ignore[attr-defined]
    return command


def _plain_flags(params: Sequence[Any]) -> None:
    """Flags (``--force``, ``--help``) take no value: no type column in the rich help
    (typer's rich panel would print ``<bool>`` beside them)."""
    for p in params:
        if (getattr(p, "is_flag", False) or getattr(p, "count", False)) and p.metavar is None:
            p.metavar = ""


def reflowed_help(text: str | None) -> str | None:
    """A docstring's paragraphs as one line each (the terminal wraps them): typer keeps
    the single line breaks of every paragraph after the first, which wraps a docstring's
    80-column lines into ragged ones. A paragraph that starts with ``\\b`` is kept as it is."""
    if not text:
        return text
    import inspect

    paragraphs = inspect.cleandoc(text).split("\n\n")
    return "\n\n".join(
        p if p.startswith("\b") else " ".join(line.strip() for line in p.splitlines())
        for p in paragraphs
    )


class _PlainFlagsHelp:
    """Help pages that show flags as plain flags (:func:`_plain_flags`), each paragraph of
    the help text reflowed to the terminal (:func:`reflowed_help`)."""

    def format_help(self, ctx: Any, formatter: Any) -> None:
        _plain_flags(self.get_params(ctx))  # type: ignore[attr-defined]
        self.help = reflowed_help(self.help)  # type: ignore[attr-defined]
        super().format_help(ctx, formatter)  # type: ignore[misc]


class PlainFlagsCommand(_PlainFlagsHelp, TyperCommand):
    """A typer command whose help shows flags without a type."""


class PlainFlagsGroup(_PlainFlagsHelp, TyperGroup):
    """A typer group whose help shows flags without a type."""


def plain_flags_in_help(app: typer.Typer) -> None:
    """Every command and group of ``app`` shows its flags without a type (a ``cls`` of
    their own other than typer's default is kept)."""
    if app.info.cls in (None, TyperGroup) or isinstance(app.info.cls, DefaultPlaceholder):
        app.info.cls = PlainFlagsGroup
    for info in app.registered_commands:
        if info.cls in (None, TyperCommand):
            info.cls = PlainFlagsCommand
    for group in app.registered_groups:
        if group.typer_instance is not None:
            plain_flags_in_help(group.typer_instance)


def guard_commands(app: typer.Typer) -> None:
    """Wrap every command registered on ``app`` and its groups with :func:`guarded`."""
    for info in app.registered_commands:
        if info.callback is not None:
            info.callback = guarded(info.callback)
    for group in app.registered_groups:
        if group.typer_instance is not None:
            guard_commands(group.typer_instance)


def jsonable(obj: Any) -> Any:
    """``obj`` with non-finite floats as null and numpy arrays and scalars as lists/numbers."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    return obj


def command_line() -> str:
    """This invocation as a shell command (stored in every file written)."""
    return "nmrun " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def terminal_width() -> int | None:
    """The width output is fitted to: COLUMNS, else the terminal's; None (no limit) when
    stdout is not a terminal and COLUMNS is not set, so a pipe or a file gets whole lines."""
    if os.environ.get("COLUMNS") or sys.stdout.isatty():
        return shutil.get_terminal_size().columns
    return None


GAP = "  "  # between the columns of a plain table
INDENT = "    "  # a last column printed below its row's other columns


def column_widths(
    heads: Sequence[str], cells: Sequence[Sequence[str]], minimum: dict[str, int] | None = None
) -> list[int]:
    """Each column's width: its longest cell or header (or ``minimum[header]``)."""
    least = minimum or {}
    return [max(len(h), least.get(h, 0), *(len(c[i]) for c in cells)) for i, h in enumerate(heads)]


def aligned(cells: Sequence[str], widths: Sequence[int], right: frozenset[int]) -> str:
    """Cells padded to their column widths, those at the indices ``right`` right-aligned."""
    return GAP.join(
        c.rjust(w) if i in right else c.ljust(w)
        for i, (c, w) in enumerate(zip(cells, widths, strict=False))
    )


def echo_lines(title: str, header: Sequence[str], body: Sequence[str]) -> None:
    """Print a plain table: its title and header lines bold (on a terminal), then its body."""
    typer.echo(typer.style(title, bold=True))
    typer.echo(typer.style("\n".join(header), bold=True))
    typer.echo("\n".join(body))


def console(*, markup: bool = True, piped_width: int | None = None) -> Any:
    """A rich console on stdout that prints text as given (no highlighting, no soft wrap).

    ``piped_width``: the width when stdout is not a terminal and COLUMNS is not set
    (else the terminal's, or COLUMNS).
    """
    from rich.console import Console

    width = None
    if piped_width is not None and terminal_width() is None:
        width = piped_width

    class QuietOnClosedStdout(Console):
        def on_broken_pipe(self) -> None:  # rich exits 1 there; nmrun as SIGPIPE would
            try:
                super().on_broken_pipe()
            except SystemExit:
                raise SystemExit(EXIT_STDOUT_CLOSED) from None

    return QuietOnClosedStdout(width=width, highlight=False, markup=markup, soft_wrap=False)


def escape(text: str) -> str:
    """Text with rich markup escaped ("[choice]" in a YAML comment stays literal)."""
    from rich.markup import escape as _escape

    return _escape(text)


def table(title: str | None, columns: Sequence[tuple[str, str] | tuple[str, str, int]]) -> Any:
    """A rich table whose cells are taken literally; ``columns`` are ``(header, justify)``
    or ``(header, justify, min_width)`` (a column that must not wrap, e.g. dotted paths)."""
    from rich.table import Table

    class LiteralTable(Table):
        def add_row(self, *cells: Any, **kw: Any) -> None:
            super().add_row(*(escape(c) if isinstance(c, str) else c for c in cells), **kw)

    t = LiteralTable(
        title=escape(title) if title else None,
        title_justify="left",
        header_style="bold",
        box=None,
        pad_edge=False,
    )
    for header, justify, *width in columns:
        if width:
            t.add_column(
                escape(header),
                justify=justify,
                min_width=width[0],  # type: ignore[arg-type]
                no_wrap=True,
            )
        else:
            t.add_column(escape(header), justify=justify)  # type: ignore[arg-type]
    return t


class ProgressBar:
    """A transient rich progress bar on stderr, shown only when stderr is a terminal.

    Called as ``bar(done, total)``. A bar started without a total (``total=None``) takes
    its first call as the starting point (work resumed from an earlier run does not
    count as speed in the ETA).
    """

    def __init__(
        self, label: str, enabled: bool, columns: Callable[[], Sequence[Any]], total: float | None
    ):
        self.enabled = enabled and sys.stderr.isatty()
        self.label = label
        self._columns = columns
        self._total = total
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> ProgressBar:
        if self.enabled:
            from rich.console import Console
            from rich.progress import Progress

            self._bar = Progress(*self._columns(), console=Console(stderr=True), transient=True)
            self._bar.__enter__()
            self._task = self._bar.add_task(self.label, total=self._total)
        return self

    def __call__(self, done: float, total: float, label: str | None = None) -> None:
        """``done`` of ``total``; ``label`` replaces the bar's label (a new phase)."""
        if self._bar is None:
            return
        if label is not None and label != self.label:
            self.label = label
            self._bar.update(self._task, description=label)
        if self._bar.tasks[0].total is None:  # first call: resumed work is not "speed"
            self._bar.reset(self._task, total=total, completed=done)
        else:
            self._bar.update(self._task, completed=done, total=total)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)


def _simulated_seconds() -> list[Any]:
    from rich.progress import BarColumn, TextColumn, TimeRemainingColumn

    return [
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s simulated"),
        TimeRemainingColumn(),
    ]


def _runs() -> list[Any]:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return [
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    ]


def _evaluations() -> list[Any]:
    from rich.progress import BarColumn, TextColumn, TimeElapsedColumn

    return [
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:.0f} evaluations (at most {task.total:.0f})"),
        TimeElapsedColumn(),
    ]


def evaluations_progress(label: str, enabled: bool, most: int) -> ProgressBar:
    """Objective evaluations of a fit (``nmrun calibrate``), against the ``most`` allowed."""
    return ProgressBar(label, enabled, _evaluations, total=most)


def simulation_progress(label: str, enabled: bool) -> ProgressBar:
    """Seconds simulated of one run (``nmrun simulate``)."""
    return ProgressBar(label, enabled, _simulated_seconds, total=1.0)


def runs_progress(label: str, enabled: bool) -> ProgressBar:
    """Runs done of a sweep, with elapsed time and ETA."""
    return ProgressBar(label, enabled, _runs, total=None)
