"""End-to-end tests of the command line, run as a new user would (subprocess, fresh cwd)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

NMRUN = [sys.executable, "-m", "nmrun"]


def run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, COLUMNS="200")
    return subprocess.run(
        NMRUN + args, cwd=cwd, capture_output=True, text=True, env=env, timeout=300
    )


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("user")
    proc = run(["simulate"], cwd)
    return cwd, proc


def test_simulate_defaults_writes_young_fatigue_file(default_run):
    cwd, proc = default_run
    assert proc.returncode == 0, proc.stderr
    out = cwd / "results" / "young_fatigue_6x12.h5"
    assert out.is_file()
    assert "peak torque" in proc.stdout and "fatigue" in proc.stdout
    assert "results/young_fatigue_6x12.h5" in proc.stdout
    with h5py.File(out) as f:
        for key in ("nmrun_version", "format_version", "created", "command"):
            assert key in f.attrs
        assert f.attrs["command"].startswith("nmrun simulate")
        assert "params_yaml" in f["config"] and "protocol_yaml" in f["config"]
        ts = f["timeseries"]
        for name in (
            "time_s",
            "torque_Nm",
            "target_torque_Nm",
            "excitation",
            "tendon_force_N",
            "pi_mM",
            "pcr_mM",
            "ph",
            "h2po4_mM",
            "glycolysis_mM_per_s",
        ):
            assert name in ts and "units" in ts[name].attrs, name
            assert ts[name].compression == "gzip" and ts[name].chunks is not None
        assert ts["time_s"][-1] == pytest.approx(144.0)
        sm = f["summary"]
        for name in (
            "peak_torque_Nm",
            "fatigue_tti_pct",
            "fatigue_peak_pct",
            "end_exercise_pi_mM",
            "end_exercise_ph",
            "end_exercise_h2po4_mM",
        ):
            assert np.isfinite(sm[name][()]), name
        assert sm["contractions/peak_torque_Nm"].shape == (6,)
        assert sm["contractions/tti_Nms"].shape == (6,)
        assert "units" not in f  # only with --save-units
        refs = [r.decode() for r in f["citations/reference"][()]]
        assert any("Fuglevand" in r for r in refs) and any("van Soest" in r for r in refs)


def test_results_open_with_xarray(default_run):
    xr = pytest.importorskip("xarray")
    cwd, _ = default_run
    ds = xr.open_dataset(
        cwd / "results" / "young_fatigue_6x12.h5", group="timeseries", engine="h5netcdf"
    )
    assert "torque_Nm" in ds and ds["torque_Nm"].dims == ("time_s",)
    assert ds["torque_Nm"].attrs["units"] == "N m"
    assert float(ds["time_s"][-1]) == pytest.approx(144.0)
    ds.close()


def test_refuses_to_overwrite_without_force(default_run):
    cwd, _ = default_run
    out = cwd / "results" / "young_fatigue_6x12.h5"
    before = out.stat().st_mtime_ns
    proc = run(["simulate"], cwd)
    assert proc.returncode == 2
    assert "already exists" in proc.stderr and "--force" in proc.stderr
    assert out.stat().st_mtime_ns == before


def test_json_summary_and_shipped_names_from_any_directory(tmp_path):
    proc = run(
        ["simulate", "--params", "old", "--protocol", "mvc_12s", "--json", "--out", "old.h5"],
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    payload = json.loads(proc.stdout)
    assert payload["params"] == "old" and payload["protocol"] == "mvc_12s"
    assert 39.7 - 7.9 <= payload["summary"]["peak_torque_Nm"] <= 39.7 + 7.9
    assert payload["summary"]["fatigue_tti_pct"] is None  # one contraction: no fatigue ratio
    assert (tmp_path / "old.h5").is_file()


def test_save_units_and_set(tmp_path):
    proc = run(
        [
            "simulate",
            "--protocol",
            "h1_step_5s",
            "--save-units",
            "-q",
            "--set",
            "motor_pool.n_units=30",
            "--out",
            "u.h5",
        ],
        tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""
    with h5py.File(tmp_path / "u.h5") as f:
        for name in ("activation", "firing_rate_Hz", "force_N", "pi_mM", "ph"):
            assert f["units"][name].shape == (5001, 30)
        assert "n_units: 30" in f["config/params_yaml"][()].decode()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--params", "nope"], "no such file or shipped config"),
        (["--protocol", "nope"], "no such file or shipped protocol"),
        (["--set", "motor_pool.n_units=0"], "motor_pool.n_units"),
        (["--set", "muscle.no_such_field=1"], "unknown parameter path"),
        (["--set", "activation.t_act_first_ms=-5"], "greater than 0"),
        (["--out", "missing_dir/x.h5"], "does not exist"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    proc = run(["simulate", *args], tmp_path)
    assert proc.returncode == 2
    assert needle in proc.stderr
    assert proc.stderr.strip().count("\n") == 0
    assert not list(tmp_path.rglob("*.h5"))


def test_version_and_cite(tmp_path):
    assert run(["--version"], tmp_path).stdout.startswith("nmrun ")
    cite = run(["simulate", "--cite"], tmp_path).stdout
    assert "Fuglevand" in cite and "van Soest" in cite


def test_simulate_process_does_not_load_scipy_linalg(tmp_path):
    """numba's BLAS check imports scipy.linalg (~17 MB): the cached kernels load without
    numba's registries, which make that check, and a compile installs them with
    scipy.linalg hidden; the run works and scipy.linalg still imports afterwards."""
    code = (
        "import runpy, sys\n"
        "sys.argv = ['nmrun', 'simulate', '-q', '--protocol', 'h1_step_5s', '--out', 'a.h5']\n"
        "try:\n"
        "    runpy.run_module('nmrun', run_name='__main__', alter_sys=True)\n"
        "except SystemExit as e:\n"
        "    assert not e.code, e.code\n"
        "assert 'scipy.linalg' not in sys.modules\n"
        "import scipy.linalg\n"
        "print(scipy.linalg.solve([[2.0]], [4.0])[0])\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "2.0"
    assert (tmp_path / "a.h5").exists()


def test_set_runs_are_named_and_never_land_on_the_baseline(tmp_path):
    base = ["simulate", "--protocol", "h1_step_5s", "-q"]
    assert run(base, tmp_path).returncode == 0
    baseline = tmp_path / "results" / "young_h1_step_5s.h5"
    before = (baseline.stat().st_mtime_ns, baseline.read_bytes())
    payloads = []
    for value in ("45", "55"):
        proc = run([*base[:-1], "--json", "--set", f"motor_pool.peak_rate_Hz={value}"], tmp_path)
        assert proc.returncode == 0, proc.stderr
        payloads.append(json.loads(proc.stdout))
    names = [p["params"] for p in payloads]
    assert names[0] != names[1] and all(n.startswith("young+set-") for n in names)
    files = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert files == sorted([baseline.name, *(f"{n}_h1_step_5s.h5" for n in names)])
    for payload, value in zip(payloads, ("45", "55"), strict=True):
        assert payload["params_base"] == "young"
        assert payload["overrides"] == [f"motor_pool.peak_rate_Hz={value}"]
        with h5py.File(tmp_path / payload["file"]) as f:
            cfg = f["config"].attrs
            assert cfg["params_name"] == payload["params"] and cfg["params_base"] == "young"
            assert [o.decode() if isinstance(o, bytes) else o for o in cfg["overrides"]] == [
                f"motor_pool.peak_rate_Hz={value}"
            ]
            assert f"peak_rate_Hz: {value}" in f["config/params_yaml"][()].decode()
    # a lower peak rate gives less torque on the same open-loop step
    peaks = [p["summary"]["peak_torque_Nm"] for p in payloads]
    assert peaks[0] < peaks[1]
    assert (baseline.stat().st_mtime_ns, baseline.read_bytes()) == before
    # the same overrides again (spelled otherwise) name the same file: refused without --force
    again = run([*base, "--set", "motor_pool.peak_rate_Hz = 45"], tmp_path)
    assert again.returncode == 2 and "already exists" in again.stderr
    human = run(
        ["simulate", "--protocol", "h1_step_5s", "--set", "motor_pool.peak_rate_Hz=50"], tmp_path
    )
    assert human.returncode == 0, human.stderr
    first = human.stdout.splitlines()[0]
    assert first.startswith("nmrun simulate: young+set-") and "on h1_step_5s" in first
    assert "overrides              young with motor_pool.peak_rate_Hz=50" in human.stdout


def test_loading_the_engine_pauses_the_collector_and_restores_it():
    import gc

    from nmrun.engine import load_engine

    assert gc.isenabled()
    load_engine()
    assert gc.isenabled()  # on again for the command itself
    assert "nmrun.engine.simulation" in sys.modules and "numba" in sys.modules


def test_reading_results_does_not_import_the_simulation_engine():
    """``nmrun plot`` and ``nmrun export`` read files: the engine (kernels, schemas) is not
    imported at start-up (plot initialises numba for the pathway functions; export never
    calls one, test_export_command.py)."""
    code = (
        "import sys\n"
        "from nmrun.engine import load_engine\n"
        "load_engine(simulation=False)\n"
        "print('numba' in sys.modules, 'nmrun.engine.simulation' in sys.modules)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "False"]
