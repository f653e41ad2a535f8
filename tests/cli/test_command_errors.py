"""Every command ends with its exit code and at most one ``error:`` line (issue 13, classes 5,
6 and 8): bad input exit 2, a numerical fault exit 3, Ctrl-C 130, SIGTERM 143, stdout
closed by its reader 141 (quietly), a bug 70 with a line that says so, never a traceback.
The property test samples in-bounds parameter sets: each ``nmrun simulate`` runs, or
stops cleanly naming the cause."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import typer
from cli_helpers import invoke, one_line_error
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nmrun import load_params
from nmrun.cli.common import EXIT_BUG, guarded, one_line
from nmrun.errors import InputError
from nmrun.params import paths

SHORT = """schema_version: 1
name: short
period_s: 0.01
steps:
  - target: {duration_s: 0.3, level: 110}
  - rest: {duration_s: 0.1}
"""


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("cli_errors")
    (d / "short.yaml").write_text(SHORT)
    return d


def test_one_line_escapes_control_characters_and_is_bounded():
    assert one_line("a\nb\x1b[31m") == "a b\\x1b[31m"
    assert len(one_line("x" * 10_000)) == 1000


@pytest.mark.parametrize(
    "exc, code, words",
    [
        (InputError("f.yaml: bad"), 2, ("f.yaml: bad",)),
        (RecursionError(), 2, ("nested too deeply",)),
        (MemoryError(), 2, ("out of memory",)),
        (OSError(28, "No space left on device", "x.h5"), 2, ("x.h5", "No space left")),
        (KeyboardInterrupt(), 130, ("interrupted",)),
        (
            ZeroDivisionError("float division by zero"),
            EXIT_BUG,
            ("internal error", "bug", "ZeroDivisionError"),
        ),
    ],
    ids=["input", "recursion", "memory", "disk", "ctrl-c", "bug"],
)
def test_the_guard_maps_exceptions_to_exit_codes(capsys, exc, code, words):
    import typer

    def command() -> None:
        raise exc

    with pytest.raises(typer.Exit) as ex:
        guarded(command)()
    assert ex.value.exit_code == code
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    for w in words:
        assert w in err, err


def test_nmrun_debug_shows_the_traceback_of_a_bug(monkeypatch):
    monkeypatch.setenv("NMRUN_DEBUG", "1")

    def command() -> None:
        raise ZeroDivisionError("x")

    with pytest.raises(ZeroDivisionError):
        guarded(command)()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--set", "muscle.fmax_total_N=5e-324"], ("fmax_total_N",)),
        (["--set", "muscle.mtu_length_m=0.2230001"], ("mtu_length_m", "tendon_slack_m")),
        (["--set", "muscle.fmax_total_N=true"], ("boolean",)),
        (["--set", "name=../../x"], ("name",)),
        (["--out", "n" * 300 + ".h5"], ("file name too long",)),
        (["--params", "\x1b]0;pwned\x07"], ("\\x1b]0;pwned\\x07",)),
    ],
    ids=["tiny-fmax", "mtu", "bool", "name-path", "long-name", "escape"],
)
def test_simulate_bad_input_is_one_line(work, args, words):
    res = invoke("simulate", "--protocol", work / "short.yaml", "--out", work / "o.h5", *args)
    err = one_line_error(res, 2)
    for w in words:
        assert w in err, err
    assert "\x1b" not in res.output


def test_default_output_folder_that_is_not_a_folder(work, monkeypatch):
    d = work / "results_is_a_file"
    d.mkdir()
    (d / "results").write_text("not a dir")
    monkeypatch.chdir(d)
    err = one_line_error(invoke("simulate", "--protocol", work / "short.yaml", "-q"), 2)
    assert "results" in err and "not a directory" in err


def test_keep_partial_never_overwrites_an_existing_partial_file(work):
    (work / "f.partial.h5").write_text("precious")
    res = invoke(
        "simulate", "--params", "old", "--protocol", "fatigue_6x12", "--out", work / "f.h5",
        "--keep-partial", "--set", "metabolism.efflux_rate_mM_per_s_per_pH=0",
        "--set", "metabolism.glycolysis_peak_mean_mM_per_s=8",
    )  # fmt: skip
    assert "already exists" in one_line_error(res, 2)
    assert (work / "f.partial.h5").read_text() == "precious"


def test_validate_refuses_an_out_whose_json_would_overwrite_it(work):
    err = one_line_error(invoke("validate", "--only", "H1_young_mvc_step", "--out",
                                work / "rep.json"), 2)  # fmt: skip
    assert "two outputs" in err and not (work / "rep.json").exists()


def _fields() -> list[tuple[str, float, float, bool]]:
    """Real and integer fields of Young with their bounds (lo, hi, is_int)."""
    p = load_params("young")
    out = []
    for path, value in paths.flatten(p):
        try:
            ann, ops = paths.field_bounds(p, path)
        except KeyError:
            continue
        if value is None or not (paths.is_real(ann) or ann is int):
            continue
        b = dict(ops)
        lo, hi = b.get("ge", b.get("gt")), b.get("le", b.get("lt"))
        if lo is None or hi is None:
            continue
        if "gt" in b:
            lo = lo + max(abs(lo), 1.0) * 1e-9
        if "lt" in b:
            hi = hi - max(abs(hi), 1.0) * 1e-9
        out.append((path, float(lo), float(hi), ann is int))
    return out


FIELDS = _fields()


@st.composite
def in_bounds_sets(draw) -> list[str]:
    chosen = draw(st.lists(st.sampled_from(FIELDS), min_size=1, max_size=8, unique=True))
    sets = []
    for path, lo, hi, is_int in chosen:
        if is_int:
            v: float = draw(st.integers(int(lo), min(int(hi), 300)))
        else:
            edge = st.sampled_from([lo, hi])
            v = draw(st.one_of(edge, st.floats(lo, hi, allow_nan=False, allow_infinity=False)))
        sets.append(f"{path}={v!r}")
    return sets


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(sets=in_bounds_sets())
def test_in_bounds_parameter_sets_run_or_stop_cleanly(work, sets):
    args = ["simulate", "--protocol", work / "short.yaml", "--out", work / "p.h5", "--force",
            "-q", "--set", "motor_pool.n_units=12"]  # fmt: skip
    for s in sets:
        args += ["--set", s]
    res = invoke(*args)
    assert res.exit_code in (0, 2, 3), (sets, res.exit_code, res.output)
    if res.exit_code:
        err = one_line_error(res, res.exit_code)
        assert "internal error" not in err, (sets, err)
        cause = ("numerical fault", "t = ") if res.exit_code == 3 else (":",)
        assert all(c in err for c in cause), (sets, err)


def test_sigterm_during_a_write_leaves_no_temporary_and_exits_143(work):
    """The write phase of a large result is held until SIGTERM arrives."""
    d = work / "term"
    d.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-m", "nmrun", "simulate", "--protocol", "fatigue_6x12", "--out",
         str(d / "x.h5"), "--save-units", "-q"],
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120 and proc.poll() is None:
        if any(".partial" in p.name for p in d.iterdir()):
            proc.send_signal(signal.SIGTERM)
            break
        time.sleep(0.005)
    _out, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the write finished before the signal (a fast machine)")
    assert proc.returncode == 128 + signal.SIGTERM and "Traceback" not in err
    assert err.strip().splitlines()[-1] == "error: terminated by SIGTERM"
    assert list(d.iterdir()) == []


@pytest.mark.parametrize(
    "args",
    [
        ("params", "show", "young"),
        ("params", "schema"),
        ("protocols", "list"),
        ("protocols", "show", "fatigue_6x12"),
    ],
    ids=["plain lines", "json", "plain list", "rich table"],
)
def test_stdout_closed_by_its_reader_exits_141_quietly(args):
    """``nmrun ... | head``: the reader is gone before the first write (the pipe's read end
    is closed before the command starts); exit as SIGPIPE would, with nothing on stderr."""
    import os

    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "nmrun", *args],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=60,
        )
    finally:
        os.close(write_end)
    assert (proc.returncode, proc.stderr) == (128 + signal.SIGPIPE, "")


def test_a_broken_pipe_that_is_not_stdout_is_an_error():
    @guarded
    def command() -> None:
        raise BrokenPipeError(32, "Broken pipe")

    with pytest.raises(typer.Exit) as exc:
        command()
    assert exc.value.exit_code == 2
