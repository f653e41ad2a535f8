"""``nmrun params``: show a parameter set (values, units, sources), diff two, print the schema."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import typer

from nmrun.cli.common import (
    GAP,
    INDENT,
    JsonOpt,
    aligned,
    column_widths,
    console,
    echo_lines,
    fail,
    jsonable,
    table,
    terminal_width,
)
from nmrun.errors import InputError
from nmrun.limits import clip

params_app = typer.Typer(
    help="Inspect parameter sets: show (with sources and units), diff, schema.",
    no_args_is_help=True,
)


def format_value(v: Any) -> str:
    """A parameter value as the tables print it (floats in full, YAML's null/true/false)."""
    from nmrun.params.paths import ABSENT

    if v is ABSENT:
        return "(absent)"
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


ELLIPSIS = "…"  # marks a source cut at the terminal's edge (as rich marks a cut cell)
MIN_WIDTHS = {"value": 7, "unit": 7, "file": 10}  # characters
MIN_SOURCE_CHARS = 40  # less room than this puts each source on a line of its own
RIGHT = frozenset({1})  # the value column is right-aligned


def parameter_lines(
    heads: Sequence[str], cells: Sequence[Sequence[str]], width: int | None
) -> tuple[list[str], list[str]]:
    """The header and body lines of ``params show``'s table.

    ``heads`` and each row of ``cells``: path, value, unit, [file,] source. One line per
    parameter while its source has ``MIN_SOURCE_CHARS`` of room, the source cut to
    ``width`` with "…" (``width`` None, a pipe: whole lines). A narrower terminal gets
    path, value and unit on one line and the file and source, indented and cut, on the
    next: the sources are still there to read (``--json`` has them in full).
    """
    widths = column_widths(heads[:-1], cells, MIN_WIDTHS)
    room = None if width is None else width - sum(widths) - len(GAP) * len(widths)
    one_line = room is None or room >= MIN_SOURCE_CHARS

    def lines(c: Sequence[str]) -> list[str]:
        if one_line:
            return [(aligned(c[:-1], widths, RIGHT) + GAP + clip(c[-1], room, ELLIPSIS)).rstrip()]
        note = ": ".join(x for x in c[3:] if x)  # [file: ]source
        below = [clip(INDENT + note, width, ELLIPSIS)] if note else []
        return [aligned(c[:3], widths, RIGHT).rstrip(), *below]

    return lines(heads), [ln for c in cells for ln in lines(c)]


def _load_params_or_fail(name: str, sets: Sequence[str] = ()) -> tuple[Any, Path]:
    from nmrun.params.loading import load_params, resolve

    try:
        path = resolve(name, "configs")
        return load_params(name, sets), path
    except InputError as exc:
        fail(str(exc))
        raise  # unreachable: fail raises


@params_app.command("show")
def params_show(
    name: Annotated[
        str,
        typer.Argument(help="Parameter set: a shipped name (young, old, ...) or a YAML path."),
    ] = "young",
    derived: Annotated[
        bool,
        typer.Option(
            "--derived",
            help="Also print the per-unit table (every 10th unit and the last) and the "
            "force-weighted means next to Table 6.1 of Callahan 2012.",
        ),
    ] = False,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", "-s", help="Override a parameter: dotted.path=value. Repeatable."),
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Print the resolved parameter set: dotted path, value, unit and source.

    The source is the YAML comment on the key's line in the file that sets the value,
    following the extends: chain (the child file wins). Long sources are cut to the
    terminal width; --json prints them in full.
    """
    from nmrun.params import paths
    from nmrun.params.loading import parse_set
    from nmrun.params.sources import extends_chain, parameter_sources

    sets = set_ or []
    p, path = _load_params_or_fail(name, sets)
    flat = paths.flatten(p, keep_empty=True)
    chain = extends_chain(path)
    try:
        set_paths = [".".join(parse_set(s)[0]) for s in sets]
    except InputError as exc:
        fail(str(exc))
        return
    sources = parameter_sources(chain, [k for k, _ in flat], set_paths)
    rows = [
        {
            "path": k,
            "value": v,
            "unit": paths.unit_of(k),
            "file": sources[k][0],
            "source": sources[k][1],
        }
        for k, v in flat
    ]
    extra = None
    if derived:
        from nmrun.params.derived import derived_tables

        extra = derived_tables(p)
    if as_json:
        payload: dict[str, Any] = {
            "name": p.name,
            "files": [str(c) for c in chain],
            "parameters": rows,
        }
        if extra is not None:
            payload["derived"] = extra
        typer.echo(json.dumps(jsonable(payload)))
        return
    files = " -> ".join(c.name for c in chain)
    with_file = len(chain) > 1 or bool(sets)
    heads = ["path", "value", "unit", *(["file"] if with_file else []), "source"]
    cells = [
        [
            r["path"],
            format_value(r["value"]),
            r["unit"],
            *([r["file"]] if with_file else []),
            r["source"],
        ]
        for r in rows
        if r["path"] != "description"
    ]
    header, body = parameter_lines(heads, cells, terminal_width())
    echo_lines(f"parameter set {p.name} ({files}): {p.description}", header, body)
    if extra is not None:
        _print_derived(console(), p.name, extra)


def _print_derived(con: Any, name: str, extra: dict[str, Any]) -> None:
    rows = extra["units"]
    two_type = "fiber_type" in rows[0]
    cols = [("unit", "right")]
    if two_type:
        cols.append(("type", "left"))
    cols += [
        ("RT", "right"),
        ("PFR Hz", "right"),
        ("fmax N", "right"),
        ("t_act ms", "right"),
        ("t_deact ms", "right"),
        ("Vmax lce_opt/s", "right"),
        ("L0 mM/s", "right"),
    ]
    con.print()
    t = table(f"derived per-unit properties of {name} ({extra['n_units']} units)", cols)
    for r in rows:
        cells = [str(r["unit"])]
        if two_type:
            cells.append(r["fiber_type"])
        cells += [
            f"{r['recruitment_threshold']:.2f}",
            f"{r['peak_rate_Hz']:.2f}",
            f"{r['fmax_N']:.3f}",
            f"{r['t_act_ms']:.1f}",
            f"{r['t_deact_ms']:.1f}",
            f"{r['vmax_lceopt_per_s']:.2f}",
            f"{r['glycolysis_peak_mM_per_s']:.3f}",
        ]
        t.add_row(*cells)
    con.print(t)
    con.print()
    t = table(
        "force-weighted means (Callahan 2012 Table 6.1, 'Weighted Average')",
        [
            ("quantity", "left"),
            ("unit", "left"),
            (name, "right"),
            ("Table 6.1 Young", "right"),
            ("Table 6.1 Old", "right"),
        ],
    )
    for m in extra["force_weighted_means"].values():
        t.add_row(
            m["quantity"],
            m["unit"],
            f"{m['model']:.2f}",
            f"{m['table_6_1_young']:.2f}",
            f"{m['table_6_1_old']:.2f}",
        )
    con.print(t)


@params_app.command("diff")
def params_diff(
    a: Annotated[str, typer.Argument(help="First parameter set (shipped name or YAML path).")],
    b: Annotated[str, typer.Argument(help="Second parameter set (shipped name or YAML path).")],
    as_json: JsonOpt = False,
) -> None:
    """List every value that differs between two resolved parameter sets."""
    from nmrun.params import paths
    from nmrun.params.paths import ABSENT

    pa, _ = _load_params_or_fail(a)
    pb, _ = _load_params_or_fail(b)
    diff = paths.diff(pa, pb, keep_empty=True)
    if as_json:
        payload = {
            "a": pa.name,
            "b": pb.name,
            "differences": [
                {
                    "path": k,
                    "a": None if va is ABSENT else va,
                    "b": None if vb is ABSENT else vb,
                    "unit": paths.unit_of(k),
                    "in_a": va is not ABSENT,
                    "in_b": vb is not ABSENT,
                }
                for k, va, vb in diff
            ],
        }
        typer.echo(json.dumps(jsonable(payload)))
        return
    con = console()
    if not diff:
        typer.echo(f"{pa.name} and {pb.name}: no differences")
        return

    def named(p: Any, arg: str) -> str:
        return p.name if arg == p.name else f"{p.name} ({arg})"

    t = table(
        f"{len(diff)} differences: {named(pa, a)} vs {named(pb, b)}",
        [
            ("path", "left", max(len(k) for k, _, _ in diff)),
            (pa.name, "right"),
            (pb.name, "right"),
            ("unit", "left", 7),
        ],
    )
    for k, va, vb in diff:
        t.add_row(k, format_value(va), format_value(vb), paths.unit_of(k))
    con.print(t)


@params_app.command("schema")
def params_schema() -> None:
    """Print the JSON schema of a parameter set (nmrun.params.schema.Params)."""
    from nmrun.params.schema import Params

    typer.echo(json.dumps(Params.model_json_schema(), indent=2))
