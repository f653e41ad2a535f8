"""``nmrun export --csv``, and simulate -> plot -> export end to end as a user would."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from cli_helpers import invoke, one_line_error, short_result
from matplotlib.image import imread


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> Path:
    return short_result(tmp_path_factory)


def read_csv(path: Path) -> list[list[str]]:
    with path.open(newline="") as fh:
        return list(csv.reader(fh))


def test_export_csv(result, tmp_path):
    out = tmp_path / "csv"
    res = invoke("export", result, "--csv", out)
    assert res.exit_code == 0, res.output
    ts = read_csv(out / "timeseries.csv")
    header = ts[0]
    assert header[0] == "time_s [s]"
    assert "torque_Nm [N m]" in header and "pi_mM [mM]" in header and "ph [1]" in header
    with h5py.File(result) as f:
        names = set(f["timeseries"].keys())
        n = f["timeseries/time_s"].shape[0]
        torque = f["timeseries/torque_Nm"][()]
        nc = f["summary/contractions/contraction"].shape[0]
    assert {h.split(" [")[0] for h in header} == names
    assert len(ts) == n + 1
    col = header.index("torque_Nm [N m]")
    np.testing.assert_allclose([float(r[col]) for r in ts[1:]], torque, rtol=1e-9)
    # target torque is NaN in rest: empty cells
    tcol = header.index("target_torque_Nm [N m]")
    assert ts[-1][tcol] == ""
    summary = read_csv(out / "summary.csv")
    assert summary[0] == ["name", "value", "units"]
    srows = {r[0]: r for r in summary[1:]}
    assert srows["peak_torque_Nm"][2] == "N m" and float(srows["peak_torque_Nm"][1]) > 10
    contr = read_csv(out / "contractions.csv")
    assert contr[0][:4] == ["contraction", "start_s [s]", "duration_s [s]", "peak_torque_Nm [N m]"]
    assert "peak_pct_of_first [%]" in contr[0] and "tti_pct [%]" in contr[0]
    assert len(contr) == nc + 1 == 3
    assert "timeseries.csv" in res.stdout and f"{n} rows" in res.stdout
    # no overwrite without --force; then --force -q works silently
    assert "already exists" in one_line_error(invoke("export", result, "--csv", out))
    quiet = invoke("export", result, "--csv", out, "--force", "-q")
    assert quiet.exit_code == 0 and quiet.stdout == ""


def test_export_bad_files_exit_2(result, tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x00" * 100)
    one_line_error(invoke("export", bad, "--csv", tmp_path / "o"))
    sweep = tmp_path / "sweep.h5"
    with h5py.File(sweep, "w") as f:
        f.attrs["kind"] = "sweep"
    err = one_line_error(invoke("export", sweep, "--csv", tmp_path / "o"))
    assert "needs a simulation result" in err
    assert not (tmp_path / "o").exists()


def test_end_to_end_as_a_user(tmp_path):
    """simulate -> plot -> export, and params/protocols, with `python -m nmrun`."""
    (tmp_path / "short.yaml").write_text(
        "schema_version: 1\nname: short\nperiod_s: 0.01\nsteps:\n"
        "  - target: {duration_s: 3, level: 110}\n  - rest: {duration_s: 1}\n"
    )
    env = dict(os.environ, COLUMNS="200")

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "nmrun", *args],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )

    sim = run("simulate", "--protocol", "short.yaml", "--out", "r.h5", "--save-units", "-q")
    assert sim.returncode == 0, sim.stderr
    p = run("plot", "r.h5")
    assert p.returncode == 0, p.stderr
    figs = sorted(x.name for x in (tmp_path / "r_plots").iterdir())
    assert figs == [
        "activation_limit.png",
        "metabolites.png",
        "recruitment.png",
        "torque.png",
        "units.png",
    ]
    assert imread(tmp_path / "r_plots" / "torque.png").shape[:2] == (750, 1650)
    e = run("export", "r.h5", "--csv", "csv")
    assert e.returncode == 0, e.stderr
    assert (tmp_path / "csv" / "contractions.csv").read_text().count("\n") == 2
    bad = run("plot", "short.yaml")
    assert bad.returncode == 2 and bad.stderr.startswith("error: short.yaml")
    assert bad.stderr.count("\n") == 1


def test_export_never_initialises_numba(result, tmp_path):
    """Export reads and writes files only: numba's CPU target (its implementation
    registries, ~0.25 s) is never initialised, and the CSV files are written."""
    out = tmp_path / "csv"
    code = (
        "import sys\n"
        "from nmrun.cli import app\n"
        f"app(['export', {str(result)!r}, '--csv', {str(out)!r}, '-q'], prog_name='nmrun',"
        " standalone_mode=False)\n"
        "print('numba' in sys.modules, 'numba.np.arraymath' in sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "False"]
    assert (out / "timeseries.csv").stat().st_size > 0
