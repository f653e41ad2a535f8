"""Sweeps never mix results, never lose a failed sample, never leave workers behind
(issue 13, classes 1, 4, 6 and 8).

* class 1: a sweep file stores the fingerprint of the code, libraries, inputs, sampler and
  seed; ``--resume`` refuses, naming what changed, when any part differs or is missing;
* class 4: designs are measured before they are sampled;
* class 6: a sample that cannot run is recorded failed with its reason, the sweep goes on
  and a resume does not retry it;
* class 8: workers die with their parent, a dead worker or a cluster without workers is a
  clean error and the finished batches stay resumable.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import psutil
import pytest
from analysis_helpers import sweep_files

from nmrun import limits, provenance
from nmrun.analysis import sweep as S
from nmrun.errors import InputError
from nmrun.io.sweeps import SweepStore, partial_path, read_sweep

EXECUTE = importlib.import_module("nmrun.analysis.sweep.execute")

NMRUN = [sys.executable, "-m", "nmrun"]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    return sweep_files(tmp_path_factory)


def ishigami_plan(**kw) -> S.Plan:
    plan = S.plan_from_problem(
        ["a", "b", "c"],
        [[-np.pi, np.pi]] * 3,
        ["y"],
        method="morris",
        settings={"trajectories": 6, "num_levels": 4, "num_resamples": 10},
        batch_size=4,
        spec_yaml="spec",
    )
    return dataclasses.replace(plan, **kw)


def interrupted(tmp_path: Path, plan: S.Plan, keep: int = 8) -> Path:
    """A complete sweep turned back into one interrupted after ``keep`` samples."""
    out = tmp_path / "s.h5"
    S.run_plan(plan, S.VectorModel(S.ishigami), out)
    part = partial_path(out)
    out.rename(part)
    with h5py.File(part, "r+") as f:
        done = f["done"][()]
        done[keep:] = False
        f["done"][...] = done
        f.attrs["complete"] = False
    return out


def test_the_fingerprint_is_stored_and_an_unchanged_resume_goes_on(tmp_path):
    plan = ishigami_plan()
    out = interrupted(tmp_path, plan)
    fp = json.loads(read_sweep(partial_path(out))["attrs"]["fingerprint"])
    assert {"nmrun_version", "code", "libraries", "sampler", "seed", "spec", "samples"} <= set(fp)
    res = S.run_plan(plan, S.VectorModel(S.ishigami), out, resume=True)
    assert res.n_run == res.X.shape[0] - 8 and out.exists()


@pytest.mark.parametrize(
    "change, words",
    [
        ("code", ("engine and model code",)),
        ("version", ("nmrun version", "9.9.9")),
        ("libraries", ("numerical libraries",)),
        ("seed", ("seed",)),
        ("config", ("base parameter set",)),
        ("none", ("no fingerprint", "older nmrun")),
    ],
)
def test_resume_refuses_when_anything_that_decides_the_results_changed(
    tmp_path, monkeypatch, change, words
):
    plan = ishigami_plan(config_yaml={"params_yaml": "a: 1\n"})
    out = interrupted(tmp_path, plan)
    part = partial_path(out)
    if change == "code":
        monkeypatch.setattr(provenance, "code_hash", lambda: "0123456789abcdef")
    elif change == "version":
        monkeypatch.setattr(provenance, "__version__", "9.9.9")
    elif change == "libraries":
        monkeypatch.setattr(provenance, "library_versions", lambda: "numpy 0.0")
    elif change == "seed":
        with h5py.File(part, "r+") as f:  # as if the spec's seed had been edited
            fp = json.loads(f.attrs["fingerprint"])
            fp["seed"] = "7"
            f.attrs["fingerprint"] = json.dumps(fp)
    elif change == "config":
        plan = dataclasses.replace(plan, config_yaml={"params_yaml": "a: 2\n"})
    else:
        with h5py.File(part, "r+") as f:
            del f.attrs["fingerprint"]
    with pytest.raises(InputError) as exc:
        S.run_plan(plan, S.VectorModel(S.ishigami), out, resume=True)
    msg = str(exc.value)
    assert str(part) in msg and "--force" in msg, msg
    for w in words:
        assert w in msg, msg
    with h5py.File(part) as f:  # the file is untouched and still readable
        assert int(f["done"][()].sum()) == 8


def test_code_hash_covers_plain_python_modules_that_compute_results():
    from nmrun import _jit

    rel = {"params/units.py", "protocol/grid.py", "engine/metrics.py", "engine/simulation.py"}
    assert not rel & set(_jit.JIT_MODULES)  # not in the compile-cache key ...
    root = Path(provenance.__file__).parent
    assert all((root / r).is_file() for r in rel)
    assert "cli" in provenance.NOT_RESULTS and len(provenance.code_hash()) == 16


@pytest.mark.parametrize(
    "method, settings, words",
    [
        ("sobol", {"N": 2**20, "calc_second_order": False}, ("MAX_SWEEP_SAMPLES", "sobol")),
        (
            "morris",
            {"trajectories": 100_000, "optimal_trajectories": 10, "num_levels": 4},
            ("candidate",),
        ),
    ],
)
def test_designs_are_measured_before_sampling(method, settings, words):
    plan = S.plan_from_problem(["a", "b"], [[0, 1]] * 2, ["y"], method=method, settings=settings)
    t0 = time.perf_counter()
    with pytest.raises(InputError) as exc:
        S.make_samples(plan)
    assert time.perf_counter() - t0 < 2
    for w in words:
        assert w in str(exc.value)


def test_grid_of_1e8_points_is_refused_before_sampling(files, tmp_path):
    spec = tmp_path / "g.yaml"
    spec.write_text(
        f"name: g\nbase: {files / 'young20.yaml'}\nprotocol: {files / 'tiny.yaml'}\n"
        "metrics: [peak_torque_Nm]\ngrid:\n"
        "  motor_pool.peak_rate_Hz: {lower: 40, upper: 56, num: 10000}\n"
        "  muscle.fmax_total_N: {lower: 1000, upper: 2000, num: 10000}\n"
    )
    with pytest.raises(InputError, match="MAX_SWEEP_SAMPLES"):
        S.load_spec(spec).grid_plan()
    assert limits.MAX_SWEEP_SAMPLES < 10**8


UNRUNNABLE = """\
name: c
base: {base}
protocol: {protocol}
metrics: [peak_torque_Nm]
grid:
  muscle.mtu_length_m: [0.289, 0.2230001, 0.28]
batch_size: 3
"""


def test_a_sample_that_cannot_run_is_recorded_and_not_retried(files, tmp_path):
    spec = tmp_path / "c.yaml"
    spec.write_text(UNRUNNABLE.format(base=files / "young20.yaml", protocol=files / "mvc1.yaml"))
    ls = S.load_spec(spec)
    plan = ls.grid_plan()
    out = tmp_path / "c.h5"
    res = S.run_plan(plan, ls.evaluator(plan), out)
    assert res.failed.tolist() == [False, True, False]
    assert (
        np.isnan(res.Y["peak_torque_Nm"][1]) and np.isfinite(res.Y["peak_torque_Nm"][[0, 2]]).all()
    )
    assert "mtu_length_m" in res.messages[1]
    d = read_sweep(out)
    assert "no resting equilibrium" in d["failure"][1] and d["failure"][0] == ""
    out.rename(partial_path(out))
    with h5py.File(partial_path(out), "r+") as f:
        f.attrs["complete"] = False
    again = S.run_plan(plan, ls.evaluator(plan), out, resume=True)
    assert again.n_run == 0 and "mtu_length_m" in again.messages[1]


def _slow(X: np.ndarray) -> np.ndarray:
    time.sleep(60)
    return X[:, 0]


def test_workers_of_nmrun_runs_load_the_engine_at_start_and_others_do_not():
    """A spawned worker whose batches run nmrun loads numba and the kernels in its
    initialiser, with the collector paused (as the command line does); a worker of a plain
    function loads neither."""
    from nmrun.analysis.sweep.execute import runs_nmrun

    assert runs_nmrun(S.ModelEvaluator({}, (), None, ()))
    assert not runs_nmrun(S.VectorModel(_slow))
    code = (
        "import gc, sys\n"
        "from nmrun.analysis.sweep.execute import _init_worker\n"
        "_init_worker(1, None, engine=sys.argv[1] == 'yes')\n"
        "print('nmrun.engine.simulation' in sys.modules, gc.isenabled())\n"
    )
    for engine, loaded in (("yes", "True"), ("no", "False")):
        proc = subprocess.run(
            [sys.executable, "-c", code, engine], capture_output=True, text=True, timeout=300
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.split() == [loaded, "True"]


def test_a_dead_worker_is_a_clean_error():
    X = np.zeros((4, 3))
    gen = S.execute(S.VectorModel(_slow), X, [np.array([0, 1]), np.array([2, 3])], workers=2)
    killed: list[int] = []

    def kill_one() -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and not killed:
            for c in psutil.Process().children():
                if "spawn_main" in " ".join(c.cmdline()):
                    c.kill()
                    killed.append(c.pid)
                    return
            time.sleep(0.05)

    threading.Thread(target=kill_one, daemon=True).start()
    t0 = time.monotonic()
    with pytest.raises(S.WorkerLost, match="worker process died"):
        next(gen)
    assert killed and time.monotonic() - t0 < 50


def test_run_plan_keeps_the_finished_batches_when_a_worker_is_lost(tmp_path, monkeypatch):
    plan = ishigami_plan()
    real = S.execute

    def losing(evaluate, X, batches, workers=1, scheduler=None):
        gen = real(evaluate, X, batches)
        yield next(gen)
        raise S.WorkerLost("a worker process died while running a batch")

    monkeypatch.setattr(EXECUTE, "execute", losing)
    out = tmp_path / "w.h5"
    with pytest.raises(S.WorkerLost, match=r"4/\d+ samples done and kept in .*--resume"):
        S.run_plan(plan, S.VectorModel(S.ishigami), out)
    monkeypatch.setattr(EXECUTE, "execute", real)
    res = S.run_plan(plan, S.VectorModel(S.ishigami), out, resume=True)
    assert res.n_run == res.X.shape[0] - 4


def test_workers_die_with_a_killed_parent(files, tmp_path):
    spec = tmp_path / "k.yaml"
    spec.write_text(
        f"name: k\nbase: {files / 'young20.yaml'}\nprotocol: {files / 'tiny.yaml'}\n"
        "metrics: [peak_torque_Nm]\ngrid:\n  motor_pool.peak_rate_Hz: {lower: 40, upper: 60, "
        "num: 40}\nbatch_size: 1\n"
    )
    proc = subprocess.Popen(
        [
            *NMRUN,
            "sweep",
            "grid",
            "--spec",
            str(spec),
            "--out",
            str(tmp_path / "k.h5"),
            "-q",
            "--workers",
            "2",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    workers: list[psutil.Process] = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60 and len(workers) < 2 and proc.poll() is None:
        workers = [
            c
            for c in psutil.Process(proc.pid).children(recursive=True)
            if "spawn_main" in " ".join(c.cmdline())
        ]
        time.sleep(0.1)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert workers, "no worker processes seen"
    gone, alive = psutil.wait_procs(workers, timeout=10)
    for p in alive:  # do not leave them behind if the test fails
        p.kill()
    assert not alive


def test_a_dask_scheduler_without_workers_times_out(tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setenv("NMRUN_DASK_NO_WORKER_TIMEOUT_S", "2")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cl:
        with pytest.raises(S.WorkerLost, match="no live worker"):
            S.run_plan(
                ishigami_plan(),
                S.VectorModel(S.ishigami),
                tmp_path / "d.h5",
                scheduler=cl.scheduler_address,
            )
    assert partial_path(tmp_path / "d.h5").exists()


@pytest.mark.parametrize("address", ["foo://localhost:1", "localhost:8786"])
def test_an_unknown_scheduler_scheme_fails_at_once(tmp_path, address):
    t0 = time.perf_counter()
    with pytest.raises(InputError, match="scheme"):
        S.run_plan(ishigami_plan(), S.VectorModel(S.ishigami), tmp_path / "d.h5", scheduler=address)
    assert time.perf_counter() - t0 < 5 and not partial_path(tmp_path / "d.h5").exists()


HOLD = """
import sys, time
import dataclasses
import numpy as np
from nmrun.analysis import sweep as S
from nmrun.io.sweeps import SweepStore
plan = S.plan_from_problem(["a", "b", "c"], [[-np.pi, np.pi]] * 3, ["y"], method="morris",
    settings={"trajectories": 6, "num_levels": 4, "num_resamples": 10}, batch_size=4,
    spec_yaml="spec")
store = SweepStore.open(sys.argv[1], plan, S.make_samples(plan), "holder")
print("ready", flush=True)
time.sleep(60)
"""


def test_two_sweeps_of_one_output_do_not_share_the_partial(tmp_path):
    plan = ishigami_plan()
    out = tmp_path / "s.h5"
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "ready"
        with pytest.raises(InputError, match="interrupted run of this output"):
            SweepStore.open(out, plan, S.make_samples(plan), "second")
        with pytest.raises(InputError, match="in use by another nmrun process"):
            SweepStore.open(out, plan, S.make_samples(plan), "third", force=True)
        with pytest.raises(InputError, match="in use by another nmrun process"):
            SweepStore.open(out, plan, S.make_samples(plan), "fourth", resume=True)
    finally:
        holder.kill()
        holder.wait()
    assert partial_path(out).exists()
