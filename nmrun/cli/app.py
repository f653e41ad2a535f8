"""The ``nmrun`` command line (Typer): the app and its callback.

The commands live in one module per group (``simulate``, ``validate``, ``sweep``,
``params``, ``protocols``, ``plot``, ``export``); :mod:`nmrun.cli` registers them here.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any

import typer

from nmrun import __version__
from nmrun.cli.common import (
    PlainFlagsCommand,
    PlainFlagsGroup,
    guard_commands,
    guarded,
    plain_flags_in_help,
)
from nmrun.engine import load_engine


class App(typer.Typer):
    """The nmrun app: every command it runs, its own and those of the groups added to it,
    is :func:`~nmrun.cli.common.guarded` (one-line errors and exit codes), and every help
    page shows flags as plain flags (:func:`~nmrun.cli.common.plain_flags_in_help`)."""

    def command(self, *args: Any, **kwargs: Any) -> Callable[[Callable[..., Any]], Any]:
        kwargs.setdefault("cls", PlainFlagsCommand)
        register = super().command(*args, **kwargs)

        def decorator(f: Callable[..., Any]) -> Callable[..., Any]:
            register(guarded(f))
            return f

        return decorator

    def add_typer(self, typer_instance: typer.Typer, *args: Any, **kwargs: Any) -> None:
        guard_commands(typer_instance)
        plain_flags_in_help(typer_instance)
        super().add_typer(typer_instance, *args, **kwargs)


app = App(
    name="nmrun",
    cls=PlainFlagsGroup,
    help="Simulate human neuromuscular function and fatigue (Callahan 2012 model): "
    "Young and Old parameter sets, protocols in YAML, results in HDF5.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=True,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"nmrun {__version__}")
        raise typer.Exit()


# Commands that only read or print files: they never need numba's compiler.
NO_ENGINE_COMMANDS = frozenset({"params", "protocols"})
# Commands that read results files: numba, but not the simulation engine.
RESULTS_ONLY_COMMANDS = frozenset({"plot", "export"})
# Of those, the ones that call no numba function: export reads a results file through the
# engine's layout, which imports numba; initialising numba's CPU target (~0.25 s) is left
# to the first call of a numba function, which never comes.
NO_NUMBA_CALL_COMMANDS = frozenset({"export"})


@app.callback()
def main(
    ctx: typer.Context,
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """nmrun: neuromuscular function and fatigue, young vs old."""
    command = ctx.invoked_subcommand
    if command not in NO_ENGINE_COMMANDS:
        load_engine(
            simulation=command not in RESULTS_ONLY_COMMANDS,
            initialise=command not in NO_NUMBA_CALL_COMMANDS,
        )
