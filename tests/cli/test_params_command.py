"""``nmrun params show|diff|schema``: values, units, sources along the extends: chain."""

from __future__ import annotations

import json
import re

import pytest
from cli_helpers import invoke, one_line_error

from nmrun import load_params
from nmrun.params.loading import data_dir


def params_json(*args: str) -> dict:
    res = invoke("params", *args, "--json")
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def line_comment(config: str, key: str) -> tuple[str, list[str]]:
    """The comment on the one ``key:`` line of a shipped config, and the comment-only
    lines that follow it (indented deeper): read straight from the file."""
    lines = (data_dir("configs") / config).read_text().splitlines()
    hits = [i for i, ln in enumerate(lines) if re.match(rf"^\s*{key}\s*:", ln)]
    assert len(hits) == 1, (config, key)
    i = hits[0]
    indent = len(lines[i]) - len(lines[i].lstrip())
    comment = lines[i].split(" #", 1)[1].strip() if " #" in lines[i] else ""
    more = []
    for ln in lines[i + 1 :]:
        if ln.strip().startswith("#") and ln.index("#") > indent:
            more.append(ln.strip().lstrip("#").strip())
        else:
            break
    return comment, more


def test_params_show_young_table():
    res = invoke("params", "show")
    assert res.exit_code == 0, res.output
    comment, _ = line_comment("young.yaml", "n_units")
    line = next(ln for ln in res.stdout.splitlines() if ln.startswith("motor_pool.n_units"))
    assert "120" in line and comment[:40] in line
    line = next(
        ln
        for ln in res.stdout.splitlines()
        if ln.startswith("metabolism.efflux_rate_mM_per_s_per_pH")
    )
    assert "mM/s/pH" in line
    # a comment continued on the next lines is joined
    rows = {r["path"]: r for r in params_json("show", "young")["parameters"]}
    for key, path in (
        ("efflux_rate_mM_per_s_per_pH", "metabolism.efflux_rate_mM_per_s_per_pH"),
        ("mtu_length_m", "muscle.mtu_length_m"),
        ("ph_rest", "metabolism.ph_rest"),
    ):
        comment, more = line_comment("young.yaml", key)
        assert rows[path]["source"] == " ".join([comment, *more]), path
    assert rows["motor_pool.n_units"]["value"] == 120
    # rich markup in comments ("[choice]") is printed literally
    old = invoke("params", "show", "old")
    assert old.exit_code == 0
    tokens = [
        t
        for r in params_json("show", "old")["parameters"]
        for t in re.findall(r"\[[^\]\s]+\]", r["source"])
    ]
    for tok in tokens:
        assert tok in old.stdout


def test_params_show_sources_follow_extends_chain():
    rows = {r["path"]: r for r in params_json("show", "old")["parameters"]}
    pfr = rows["motor_pool.peak_rate_Hz"]
    assert pfr["value"] == load_params("old").motor_pool.peak_rate_Hz and pfr["unit"] == "Hz"
    assert pfr["file"] == "old.yaml"
    assert pfr["source"] == line_comment("old.yaml", "peak_rate_Hz")[0]
    n = rows["motor_pool.n_units"]  # not in old.yaml: from the parent
    assert n["file"] == "young.yaml" and n["source"] == line_comment("young.yaml", "n_units")[0]
    # a flow mapping replaced whole in old.yaml: every coefficient comes from old.yaml, and
    # one without its own comment takes the comment of its section there
    c1 = rows["metabolism.drive.curve.c1"]
    assert c1["file"] == "old.yaml"
    assert c1["source"] == line_comment("old.yaml", "drive")[0]
    rise = rows["metabolism.pi_rise.rate_per_s"]
    assert rise["file"] == "old.yaml" and rise["unit"] == "1/s"
    assert rows["muscle.fiber_types.type_I_fraction"]["source"] == "schema default"
    # every value set in old.yaml is attributed to old.yaml, every other one to young.yaml
    import yaml

    own = yaml.safe_load((data_dir("configs") / "old.yaml").read_text())
    own.pop("extends")
    for path, r in rows.items():
        head = path.split(".")
        node = own
        for k in head:
            if not isinstance(node, dict) or k not in node:
                node = None
                break
            node = node[k]
            if isinstance(node, dict) and "form" in node:
                break
        expected = "old.yaml" if node is not None else ("young.yaml", "")
        if node is not None:
            assert r["file"] == expected, path
        else:
            assert r["file"] in expected, path


def test_params_show_set_override():
    rows = {
        r["path"]: r
        for r in params_json("show", "young", "--set", "motor_pool.peak_rate_Hz=50")["parameters"]
    }
    assert rows["motor_pool.peak_rate_Hz"]["value"] == 50
    assert rows["motor_pool.peak_rate_Hz"]["file"] == "--set"


def test_params_show_derived_matches_table_6_1():
    for name, fmax, vmax, tact, tdeact in (
        ("young", 28.06, 16.43, 43.4, 70.2),
        ("old", 26.11, 14.84, 48.2, 91.6),
    ):
        d = params_json("show", name, "--derived")["derived"]
        m = d["force_weighted_means"]
        assert m["fmax_N"]["model"] == pytest.approx(fmax, abs=0.01)
        assert m["vmax_lceopt_per_s"]["model"] == pytest.approx(vmax, rel=0.01)
        assert m["t_act_ms"]["model"] == pytest.approx(tact, abs=0.2)
        assert m["t_deact_ms"]["model"] == pytest.approx(tdeact, abs=0.1)
        units = [r["unit"] for r in d["units"]]
        assert units == [1, 10, 20, 30, 40, 50, 60, 70, 80, 90, 100, 110, 120]
        assert d["units"][-1]["fmax_N"] > d["units"][0]["fmax_N"]
    res = invoke("params", "show", "young", "--derived")
    assert "Table 6.1 Young" in res.stdout and "28.06" in res.stdout
    assert "Vmax lce_opt/s" in res.stdout and "L0 mM/s" in res.stdout
    two = params_json("show", "young_two_type", "--derived")["derived"]["units"]
    assert two[0]["fiber_type"] == "I" and two[-1]["fiber_type"] == "II"


def test_params_diff():
    d = params_json("diff", "young", "old")
    rows = {r["path"]: r for r in d["differences"]}
    assert rows["motor_pool.peak_rate_Hz"] == {
        "path": "motor_pool.peak_rate_Hz",
        "a": 56.0,
        "b": 45.0,
        "unit": "Hz",
        "in_a": True,
        "in_b": True,
    }
    assert rows["metabolism.pi_rise.rate_per_s"]["in_a"] is False
    assert "motor_pool.n_units" not in rows
    res = invoke("params", "diff", "young", "old")
    assert res.exit_code == 0 and "motor_pool.peak_rate_Hz" in res.stdout
    assert "(absent)" in res.stdout
    same = invoke("params", "diff", "young", "young")
    assert "no differences" in same.stdout
    one_line_error(invoke("params", "diff", "young", "nonexistent"))


def test_params_schema_is_json_schema():
    res = invoke("params", "schema")
    schema = json.loads(res.stdout)
    assert schema["title"] == "Params"
    assert {"motor_pool", "metabolism", "joint"} <= set(schema["properties"])


def test_params_show_unknown_exit_2():
    err = one_line_error(invoke("params", "show", "nonexistent"))
    assert "shipped" in err


def show_at(width: str | None, name: str = "young") -> list[str]:
    """``params show`` at COLUMNS=width (None: stdout piped, COLUMNS unset)."""
    from typer.testing import CliRunner

    from nmrun.cli.app import app

    res = CliRunner(env={"COLUMNS": width}).invoke(app, ["params", "show", name])
    assert res.exit_code == 0, res.output
    return res.stdout.splitlines()


@pytest.mark.parametrize("name", ["young", "old"])
def test_params_show_piped_prints_whole_lines(name):
    """A pipe or a file gets one line per parameter with its whole source (for grep)."""
    lines = show_at(None, name)
    rows = params_json("show", name)["parameters"]
    shown = [r for r in rows if r["path"] != "description"]
    assert len(lines) == 2 + len(shown)  # the title, the header
    for r, line in zip(shown, lines[2:], strict=True):
        assert line.startswith(r["path"] + " ") or line == r["path"], line
        assert line.endswith(r["source"]), (line, r["source"])


@pytest.mark.parametrize("name", ["young", "old"])
def test_params_show_in_80_columns_puts_each_source_below_its_parameter(name):
    """A terminal too narrow for a source column (80 columns: the paths and values take
    77) gets the path, value and unit on a line, and the file and source, indented and cut
    to the width, on the next; nothing but the title is wider than the terminal."""
    lines = show_at("80", name)
    shown = [r for r in params_json("show", name)["parameters"] if r["path"] != "description"]
    assert all(len(ln) <= 80 for ln in lines[1:]), max(lines[1:], key=len)
    body = iter(lines[3:])  # the title, two header lines
    for r in shown:
        first = next(body)
        assert (
            first.split()
            == [r["path"], json.dumps(r["value"]).strip('"'), r["unit"]][: len(first.split())]
        ), first
        note = ": ".join(x for x in (r["file"] if name == "old" else "", r["source"]) if x)
        if note:
            second = next(body)
            assert second.startswith("    ")
            text = second[4:]
            assert text == note or (text.endswith("…") and note.startswith(text[:-1])), second
    assert next(body, None) is None


def test_parameter_lines_one_line_while_the_source_has_room():
    from nmrun.cli.params import MIN_SOURCE_CHARS, parameter_lines

    heads = ["path", "value", "unit", "source"]
    cells = [["a.b", "1.5", "Hz", "Callahan 2012 App. D"], ["a.long_name", "10", "", ""]]
    fixed = len("a.long_name") + 7 + 7 + 3 * 2  # value and unit are at least 7 wide
    header, body = parameter_lines(heads, cells, fixed + MIN_SOURCE_CHARS)
    # columns 11, 7 (values right-aligned) and 7 wide, two spaces apart
    head = "path" + " " * 11 + "value" + " " * 2 + "unit"
    row = "a.b" + " " * 14 + "1.5" + " " * 2 + "Hz"
    assert header == [head + " " * 5 + "source"]
    assert body == [row + " " * 7 + "Callahan 2012 App. D", "a.long_name" + " " * 7 + "10"]
    _, body = parameter_lines(heads, [["a", "1", "", "x" * 100]], fixed + MIN_SOURCE_CHARS)
    assert body[0].endswith("x" * (MIN_SOURCE_CHARS - 1) + "…")
    assert len(body[0]) == fixed + MIN_SOURCE_CHARS
    header, body = parameter_lines(heads, cells, fixed + MIN_SOURCE_CHARS - 1)
    assert header == [head, "    source"]
    assert body == [row, "    Callahan 2012 App. D", "a.long_name" + " " * 7 + "10"]
