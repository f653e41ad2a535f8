"""``nmrun protocols list|show``: the table, the flattened steps and the ASCII preview."""

from __future__ import annotations

import json

import pytest
from cli_helpers import invoke, one_line_error
from matplotlib.image import imread

from nmrun.cli.protocols import ascii_preview, listing_lines
from nmrun.params.loading import data_dir
from nmrun.protocol.schema import Protocol, load_protocol
from nmrun.protocol.steps import flat_steps


def test_protocols_list():
    res = invoke("protocols", "list", "--json")
    rows = {r["name"]: r for r in json.loads(res.stdout)}
    shipped = {p.stem for p in data_dir("protocols").glob("*.yaml")}
    assert set(rows) == shipped
    assert rows["fatigue_6x12"]["duration_s"] == pytest.approx(144.0)
    assert rows["fatigue_6x12"]["n_contractions"] == 6
    assert rows["torque_frequency"]["n_contractions"] == 9
    assert rows["mvc_12s"]["duration_s"] == pytest.approx(300.0)
    table = invoke("protocols", "list")
    assert table.exit_code == 0
    line = next(ln for ln in table.stdout.splitlines() if ln.startswith("fatigue_6x12"))
    assert "144" in line and " 6 " in line and "Six 12 s MVCs" in line


def test_protocols_list_in_80_columns_prints_every_name_whole():
    from typer.testing import CliRunner

    from nmrun.cli.app import app

    res = CliRunner(env={"COLUMNS": "80"}).invoke(app, ["protocols", "list"])
    assert res.exit_code == 0, res.output
    firsts = {ln.split()[0] for ln in res.stdout.splitlines() if ln and not ln.startswith(" ")}
    assert {p.stem for p in data_dir("protocols").glob("*.yaml")} <= firsts


def test_protocols_list_layouts():
    """Wide: one line a protocol; narrow: the description wrapped below, indented; piped
    (no width): whole lines. Names whole in all three, no line past the width."""
    heads = ["name", "duration s", "contractions", "description"]
    cells = [
        ["a_long_protocol_name", "144", "6", "Six 12 s MVCs, 12 s rest after each, 144 s"],
        ["b", "2.4", "2", "A twitch, then a doublet"],
    ]
    header, body = listing_lines(heads, cells, 120)
    assert header == ["name                  duration s  contractions  description"]
    assert body[0] == (
        "a_long_protocol_name         144             6  Six 12 s MVCs, 12 s rest after each, 144 s"
    )
    assert len(body) == 2
    header, body = listing_lines(heads, cells, 60)  # 48 columns before the description
    assert header == ["name                  duration s  contractions", "    description"]
    assert body[:3] == [
        "a_long_protocol_name         144             6",
        "    Six 12 s MVCs, 12 s rest after each, 144 s",
        "b                            2.4             2",
    ]
    assert all(len(ln) <= 60 for ln in body)
    header, body = listing_lines(heads, cells, 40)  # the description wraps at 36
    assert body[1:3] == ["    Six 12 s MVCs, 12 s rest after each,", "    144 s"]
    assert max(len(ln) for ln in body if ln.startswith("    ")) == 40  # names stay whole
    assert listing_lines(heads, cells, None)[1][1] == (
        "b                            2.4             2  A twitch, then a doublet"
    )
    wrapped = listing_lines(heads, cells, 48 + 30)[1]  # room for 30: beside, wrapped
    assert wrapped[:2] == [
        "a_long_protocol_name         144             6  Six 12 s MVCs, 12 s rest after",
        " " * 48 + "each, 144 s",
    ]


def test_protocols_show_table_and_preview(tmp_path):
    res = invoke("protocols", "show", "fatigue_6x12")
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "total 144 s, 12 steps, 6 contractions" in out
    assert "110 % of max" in out
    lines = out.splitlines()
    axis = next(ln for ln in lines if ln.strip().startswith("0 +"))
    assert axis.count("-") == 60
    top = next(ln for ln in lines if ln.startswith("110 |"))
    assert top[5:].count("#") == 30  # six 12 s contractions of 144 s on 60 columns
    png = tmp_path / "p.png"
    res = invoke("protocols", "show", "torque_frequency", "--png", png, "-q")
    assert res.exit_code == 0 and res.stdout == ""
    img = imread(png)
    assert img.shape[:2] == (525, 1500)
    assert "already exists" in one_line_error(
        invoke("protocols", "show", "torque_frequency", "--png", png)
    )
    one_line_error(invoke("protocols", "show", "no_such_protocol"))


def test_flat_steps_and_preview_of_a_ramp():
    steps = flat_steps(load_protocol("torque_frequency"))
    assert len(steps) == 19 and steps[1].drive == "10 Hz"
    assert steps[1].start_s == pytest.approx(0.2) and steps[1].end_s == pytest.approx(1.2)
    assert steps[-1].end_s == pytest.approx(36.2)
    pr = Protocol(
        schema_version=1,
        name="ramp",
        steps=[
            {"target": {"duration_s": 5, "level": 0, "end_level": 50}},
            {"rest": {"duration_s": 5}},
        ],
    )
    fs = flat_steps(pr)
    assert fs[0].drive == "0 -> 50 % of max" and fs[0].contraction == 1
    prev = ascii_preview(fs, width=20, height=4)
    assert prev[1].startswith("50 |")
    bars = [ln.split("|", 1)[1] for ln in prev[1:5]]
    heights = [sum(b[c] == "#" for b in bars) for c in range(10)]
    assert heights == sorted(heights) and heights[-1] == 4  # rising ramp
    assert all(b[10:].strip() == "" for b in bars)  # rest
