"""``nmrun protocols``: list the shipped protocols, show one (steps, timing, a preview)."""

from __future__ import annotations

import json
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from nmrun.cli.common import (
    GAP,
    INDENT,
    ForceOpt,
    JsonOpt,
    aligned,
    column_widths,
    console,
    echo_lines,
    fail,
    table,
    terminal_width,
)
from nmrun.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from nmrun.protocol.steps import FlatStep

protocols_app = typer.Typer(
    help="The shipped protocols: list them, show one (steps, timing, preview).",
    no_args_is_help=True,
)


UNIT_LABELS = {
    "%": "% of predicted max torque",
    "N m": "N m (target torque)",
    "S": "excitation S (0-1)",
    "Hz": "stimulation frequency (Hz)",
}


def drive_scale(steps: Sequence[FlatStep]) -> tuple[str, dict[str, float]]:
    """(y label, per-unit divisor): one drive unit is shown as is, mixed ones relative."""
    units = {s.unit for s in steps if s.kind != "rest"}
    if len(units) <= 1:
        unit = next(iter(units), "")
        return UNIT_LABELS.get(unit, "drive"), {unit: 1.0}
    tops = {
        u: max(max(s.start_level, s.end_level) for s in steps if s.unit == u) or 1.0 for u in units
    }
    return "relative drive (each kind scaled to its maximum)", tops


def drive_curve(steps: Sequence[FlatStep]) -> tuple[list[float], list[float], str]:
    """(times, values, y label) of the drive: a polyline through every step's ends."""
    label, scale = drive_scale(steps)
    ts: list[float] = []
    vs: list[float] = []
    for s in steps:
        d = scale.get(s.unit, 1.0) if s.kind != "rest" else 1.0
        ts += [s.start_s, s.end_s]
        vs += [s.start_level / d, s.end_level / d]
    return ts, vs, label


def ascii_preview(steps: Sequence[FlatStep], width: int = 60, height: int = 8) -> list[str]:
    """A small bar chart of the drive over time: one column per 1/width of the duration,
    each the highest drive in its time bin."""
    label, scale = drive_scale(steps)
    total = steps[-1].end_s if steps else 0.0
    cols = [0.0] * width
    for c in range(width):
        a, b = total * c / width, total * (c + 1) / width
        best = 0.0
        for s in steps:
            if s.kind == "rest" or s.end_s <= a or s.start_s >= b:
                continue
            d = scale.get(s.unit, 1.0)
            span = s.end_s - s.start_s

            def at(t: float, s: FlatStep = s, span: float = span) -> float:
                if span <= 0:
                    return s.start_level
                return s.start_level + (s.end_level - s.start_level) * (t - s.start_s) / span

            best = max(best, at(max(a, s.start_s)) / d, at(min(b, s.end_s)) / d)
        cols[c] = best
    vmax = max(cols) if cols else 0.0
    relative = len(scale) > 1
    top = f"{vmax:g}" if not relative else f"{vmax:.2g}"
    mid = f"{vmax / 2:g}" if not relative else f"{vmax / 2:.2g}"
    lw = max(len(top), len(mid), 1)
    lines = [f"{'':>{lw}}  {label}"]
    for r in range(height, 0, -1):
        thr = (r - 0.5) / height * vmax
        row = "".join(
            "#" if vmax > 0 and v >= thr else ("." if r == 1 and v > 0 else " ") for v in cols
        )
        ylab = top if r == height else (mid if r == (height + 1) // 2 else "")
        lines.append(f"{ylab:>{lw}} |{row}")
    lines.append(f"{'0':>{lw}} +{'-' * width}")
    left, right = "0", f"{total:g} s"
    lines.append(f"{'':>{lw}}  {left}{right:>{width - len(left)}}")
    return lines


MIN_DESCRIPTION_CHARS = 30  # less room than this puts each description below its row
RIGHT = frozenset({1, 2})  # duration and contractions are right-aligned


def listing_lines(
    heads: Sequence[str], cells: Sequence[Sequence[str]], width: int | None
) -> tuple[list[str], list[str]]:
    """The header and body lines of ``protocols list``: name, duration and count, then the
    description wrapped in the room left (``width`` None, a pipe: one whole line each).

    Names are never cut or wrapped (they are what one types). With less than
    ``MIN_DESCRIPTION_CHARS`` of room a description goes on the lines below its row,
    indented.
    """
    widths = column_widths(heads[:-1], cells)
    lead = sum(widths) + len(GAP) * len(widths)

    def lines(c: Sequence[str]) -> list[str]:
        first = aligned(c[:-1], widths, RIGHT)
        if width is None:
            return [(first + GAP + c[-1]).rstrip()]
        if width - lead >= MIN_DESCRIPTION_CHARS:
            parts = textwrap.wrap(c[-1], width - lead) or [""]
            return [(first + GAP + parts[0]).rstrip(), *(" " * lead + p for p in parts[1:])]
        below = textwrap.wrap(c[-1], max(width - len(INDENT), 1))
        return [first.rstrip(), *(INDENT + p for p in below)]

    return lines(heads), [ln for c in cells for ln in lines(c)]


def _protocol_or_fail(name: str) -> tuple[Any, Path]:
    from nmrun.params.loading import resolve
    from nmrun.protocol.schema import load_protocol

    try:
        return load_protocol(name), resolve(name, "protocols")
    except InputError as exc:
        fail(str(exc))
        raise


@protocols_app.command("list")
def protocols_list(as_json: JsonOpt = False) -> None:
    """List the shipped protocols: name, duration (s), contractions, description."""
    from nmrun.params.loading import data_dir
    from nmrun.protocol.steps import flat_steps, n_contractions

    rows = []
    for path in sorted(data_dir("protocols").glob("*.yaml")):
        pr, _ = _protocol_or_fail(str(path))
        steps = flat_steps(pr)
        rows.append(
            {
                "name": pr.name,
                "duration_s": steps[-1].end_s if steps else 0.0,
                "n_contractions": n_contractions(steps),
                "description": pr.description,
                "file": path.name,
            }
        )
    if as_json:
        typer.echo(json.dumps(rows))
        return
    heads = ["name", "duration s", "contractions", "description"]
    cells = [
        [r["name"], f"{r['duration_s']:g}", str(r["n_contractions"]), r["description"]]
        for r in rows
    ]
    header, body = listing_lines(heads, cells, terminal_width())
    echo_lines(f"shipped protocols ({data_dir('protocols')})", header, body)


@protocols_app.command("show")
def protocols_show(
    name: Annotated[str, typer.Argument(help="Protocol: a shipped name or a YAML path.")],
    png: Annotated[
        Path | None,
        typer.Option(
            "--png",
            help="Also write a PNG preview of the drive over time (150 dpi).",
            show_default=False,
        ),
    ] = None,
    width: Annotated[
        int, typer.Option("--width", min=10, max=400, help="Columns of the ASCII preview.")
    ] = 60,
    max_rows: Annotated[
        int, typer.Option("--max-rows", min=1, help="Print at most this many flattened steps.")
    ] = 200,
    force: ForceOpt = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="Print nothing (use with --png).")
    ] = False,
    as_json: JsonOpt = False,
) -> None:
    """Show a protocol: its steps flattened with start/end times (s), the total duration,
    and an ASCII preview of the target/drive over time."""
    from nmrun.protocol.steps import flat_steps, n_contractions

    pr, path = _protocol_or_fail(name)
    steps = flat_steps(pr)
    total = steps[-1].end_s if steps else 0.0
    n_contr = n_contractions(steps)
    if png is not None:
        from nmrun.errors import InputError
        from nmrun.io.atomic import check_writable

        try:
            check_writable(png, force)
        except InputError as exc:
            fail(str(exc))
        from nmrun.plotting.base import save_figure
        from nmrun.plotting.protocol import protocol_figure

        ts, vs, label = drive_curve(steps)
        spans = [(s.start_s, s.end_s) for s in steps if s.kind != "rest"]
        title = f"protocol {pr.name}: {pr.description}" if pr.description else pr.name
        import numpy as np

        save_figure(protocol_figure(np.array(ts), np.array(vs), label, title, spans), png, force)
    if quiet:
        return
    if as_json:
        payload = {
            "name": pr.name,
            "file": str(path),
            "description": pr.description,
            "duration_s": total,
            "n_contractions": n_contr,
            "dt_s": pr.dt_s,
            "period_s": pr.period_s,
            "steps": [
                {
                    "step": s.index,
                    "kind": s.kind,
                    "start_s": s.start_s,
                    "end_s": s.end_s,
                    "drive": s.drive,
                    "contraction": s.contraction or None,
                }
                for s in steps
            ],
        }
        if png is not None:
            payload["png"] = str(png)
        typer.echo(json.dumps(payload))
        return
    con = console()
    typer.echo(f"protocol {pr.name} ({path.name}): {pr.description}")
    typer.echo(
        f"  total {total:g} s, {len(steps)} steps, {n_contr} contraction"
        f"{'s' if n_contr != 1 else ''}; dt {pr.dt_s * 1e3:g} ms, output every "
        f"{pr.period_s * 1e3:g} ms"
    )
    t = table(
        None,
        [
            ("#", "right"),
            ("step", "left"),
            ("start s", "right"),
            ("end s", "right"),
            ("duration s", "right"),
            ("drive", "left"),
            ("contraction", "right"),
        ],
    )
    for s in steps[:max_rows]:
        t.add_row(
            str(s.index),
            s.kind,
            f"{s.start_s:g}",
            f"{s.end_s:g}",
            f"{s.end_s - s.start_s:g}",
            s.drive,
            str(s.contraction or ""),
        )
    con.print(t)
    if len(steps) > max_rows:
        typer.echo(f"  ... {len(steps) - max_rows} more steps (--max-rows)")
    typer.echo("\n".join(ascii_preview(steps, width=width)))
    if png is not None:
        typer.echo(f"  written {png}")
