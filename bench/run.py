"""nmrun benchmark: speed, memory, accuracy and scaling of the engine.

    python bench/run.py            # full run (several minutes on 2 cores)
    python bench/run.py --quick    # smaller batches and fewer repeats

Prints a table and writes bench/results.json. Plain Python timing
(time.perf_counter); memory as the peak RSS (VmHWM) of fresh child processes.
Targets (issues 5 and 16) are reported next to each number; nothing here is a test.
``--sobol`` adds a Sobol screen of 20 parameters (N = 64, 1408 runs, a few minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from nmrun import BatchSimulation, Simulation, __version__, load_params, load_protocol  # noqa: E402
from nmrun.engine.reference import run_reference  # noqa: E402
from nmrun.protocol.schema import Protocol  # noqa: E402

BATCH_REPEATS = 3  # timed batches per size, up to 64 runs


def machine() -> dict[str, object]:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": model,
        "cores": os.cpu_count(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "numba_threads": numba.get_num_threads(),
        "vectors_512_bit": bool(
            numba.config.CPU_FEATURES and "-prefer-256-bit" in numba.config.CPU_FEATURES
        ),
        "nmrun": __version__,
        "commit": checkout_commit(),
    }


def checkout_commit() -> str:
    """The checkout's commit (``+dirty`` with uncommitted changes), or "" outside git:
    which code a results file measured, for before/after comparisons."""

    def git(*args: str) -> str:
        cmd = ["git", "-C", str(HERE.parent), *args]
        return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout.strip()

    try:
        rev = git("rev-parse", "--short", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError):
        return ""
    return rev + ("+dirty" if dirty else "")


def child_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of the fresh processes: this one's, with bytecode caching on.

    ``pip install`` compiles every module's bytecode, so a user's ``nmrun`` never
    compiles its sources at start-up; a development shell that sets
    PYTHONDONTWRITEBYTECODE (as some containers do) would add ~0.1 s to every start-up
    row and measure something no user runs. The children import the nmrun of this
    checkout, like this process."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    # the nmrun of this checkout, as in this process (not whichever one is installed)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE.parent), env.get("PYTHONPATH")]))
    return env | (extra or {})


def child(code: str, env: dict[str, str] | None = None) -> tuple[float, str]:
    """Run python code in a fresh process; (wall s, stdout)."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=child_env(env),
        check=True,
    )
    return time.perf_counter() - t0, proc.stdout


def rss_of_command(args: list[str], cwd: Path) -> tuple[float, float, float, float]:
    """Wall time, peak RSS, and anonymous and file-backed RSS at exit (MB) of
    ``python -m nmrun ARGS`` in a fresh process.

    The peak is the child's own VmHWM, read at its exit: getrusage/wait4 would report
    the larger of the child and of this (forked) benchmark process. The file-backed part
    is mostly shared-library code (libllvmlite.so); how much of it is resident depends on
    the page cache (the kernel maps cached neighbours of each page it faults in), so the
    same program shows a different RSS on a freshly installed copy of the same library.
    """
    code = (
        "import runpy, sys\n"
        f"sys.argv = ['nmrun', *{args!r}]\n"
        "try:\n"
        "    runpy.run_module('nmrun', run_name='__main__', alter_sys=True)\n"
        "except SystemExit as e:\n"
        "    assert not e.code, e.code\n"
        "st = dict(l.split()[:2] for l in open('/proc/self/status') if len(l.split()) > 1)\n"
        "print('MEM', st['VmHWM:'], st['RssAnon:'], st['RssFile:'])\n"
    )
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, env=child_env()
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{args} failed: {proc.stderr}")
    hwm, anon, file = (int(v) / 1024.0 for v in proc.stdout.split("MEM")[-1].split()[:3])
    return wall, hwm, anon, file


def speed_check() -> float:
    """Seconds for a fixed numpy workload (exp and sum of 100 k floats, 400 times, best of 3).

    Measured at the start and the end of the benchmark: a virtual machine's speed can
    drift by more than the differences being measured, and this shows by how much."""
    x = np.linspace(0.0, 1.0, 100_000)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(400):
            float(np.exp(x).sum())
        best = min(best, time.perf_counter() - t0)
    return best


def bench_jit() -> dict[str, float]:
    code = (
        "import time; t=time.perf_counter(); import nmrun; "
        "from nmrun.protocol.schema import Protocol; "
        "p=Protocol(schema_version=1,name='b',steps=[{'target':{'duration_s':0.05,'level':50}}]); "
        "nmrun.Simulation(nmrun.load_params('young'),p).run(); "
        "print(time.perf_counter()-t)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache}
        _w, cold = child(code, env)
        _w, warm = child(code, env)
    return {"cold_compile_s": float(cold), "warm_cache_load_s": float(warm)}


def bench_single(repeats: int) -> dict[str, object]:
    p, pr = load_params("young"), load_protocol("fatigue_6x12")
    Simulation(p, pr).run()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        Simulation(p, pr).run()
        times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "all_s": times}


def bench_batch(sizes: list[int]) -> list[dict[str, object]]:
    """Throughput per batch size: the median of ``BATCH_REPEATS`` batches of up to 64 runs,
    one batch of more (the machine's speed drifts within minutes, and one batch timed per
    size moved these rows by up to a third between back-to-back runs)."""
    pr = load_protocol("fatigue_6x12")
    base = load_params("young")
    out: list[dict[str, object]] = []
    BatchSimulation([base, base], pr).run(parallel=True)  # compile the parallel kernel
    for b in sizes:
        sets = [
            load_params("young", [f"motor_pool.peak_rate_Hz={50 + (i % 7):.4f}"]) for i in range(b)
        ]
        rates = []
        for _ in range(BATCH_REPEATS if b <= 64 else 1):
            t0 = time.perf_counter()
            BatchSimulation(sets, pr).run(parallel=b > 1)
            rates.append(b / (time.perf_counter() - t0))
        out.append({"batch": b, "runs_per_s": statistics.median(rates), "all_runs_per_s": rates})
    return out


PRINT_HWM = """
hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]
print(int(hwm.split()[1]))
"""
# The floor under any numba-based simulate: numba imported and its runtime (NRT) initialised,
# as a load of nmrun's cached kernels does it (nmrun._jit._QuickLoadCache), with the
# collector paused as the command line loads numba (nmrun.engine.load_engine).
NUMBA_FLOOR = """
import gc
gc.disable()
import numpy, numba
from numba.core.registry import cpu_target
from numba.core.runtime import rtsys
rtsys.initialize(cpu_target.target_context)
"""
# What numba itself does before every cache load, and nmrun skips: its CPU target refreshed
# (every lowering registry imported and installed; scipy.linalg hidden, as nmrun does when
# it compiles).
NUMBA_REFRESHED = """
import gc, importlib.abc, sys
gc.disable()
import numpy, numba
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy.linalg":
            raise ModuleNotFoundError(name)
hook = Hide(); sys.meta_path.insert(0, hook)
from numba.core.registry import cpu_target
cpu_target.target_context.refresh()
sys.meta_path.remove(hook)
"""


# typer's own start-up, under the params and protocols commands: an app of two commands
# with one option each (typer >= 0.26 coerces parameters through pydantic).
TYPER_FLOOR = """
import typer
app = typer.Typer()
@app.command()
def show(name: str, json: bool = typer.Option(False, "--json")):
    print(name)
@app.command()
def other(x: int = 1):
    pass
app(["show", "young"])
"""
# The libraries a whole-process `nmrun simulate` loads before nmrun's own work: numba as in
# NUMBA_FLOOR, h5py and yaml, and the typer app above (typer, and pydantic for its
# coercion). A lower bound on that row with this stack, whatever nmrun does.
LIBRARIES_FLOOR = NUMBA_FLOOR + "import h5py, yaml\n" + TYPER_FLOOR


def bench_memory() -> dict[str, float]:
    child(NUMBA_FLOOR + PRINT_HWM)  # bytecode written
    child(TYPER_FLOOR)
    typer_wall = min(child(TYPER_FLOOR)[0] for _ in range(3))
    libraries_wall = min(child(LIBRARIES_FLOOR)[0] for _ in range(3))
    numba_wall, out = min(child(NUMBA_FLOOR + PRINT_HWM) for _ in range(3))
    numba_floor = int(out.split()[-1]) / 1024.0
    refreshed_wall, out = min(child(NUMBA_REFRESHED + PRINT_HWM) for _ in range(3))
    refreshed_rss = int(out.split()[-1]) / 1024.0
    numpy_wall, out = min(child("import numpy\n" + PRINT_HWM) for _ in range(3))
    numpy_floor = int(out.split()[-1]) / 1024.0
    with tempfile.TemporaryDirectory() as d:
        cwd = Path(d)
        base = ["simulate", "-q"]
        rss_of_command([*base, "--out", "warm.h5"], cwd)  # make sure the cache is warm
        wall, rss, anon, file = rss_of_command([*base, "--out", "a.h5"], cwd)
        wall_u, rss_u, _anon, _file = rss_of_command([*base, "--save-units", "--out", "b.h5"], cwd)
        wall_h, rss_h, _anon, _file = rss_of_command(["--version"], cwd)
        walls = {
            name: min(rss_of_command(args, cwd)[0] for _ in range(3))
            for name, args in (
                ("cli_version_wall_s", ["--version"]),
                ("cli_params_show_wall_s", ["params", "show", "young"]),
                ("cli_protocols_list_wall_s", ["protocols", "list"]),
                ("simulate_wall_best_s", [*base, "--out", "c.h5", "--force"]),
            )
        }
    return walls | {
        "cli_version_rss_MB": rss_h,
        "simulate_rss_MB": rss,
        "simulate_wall_s": wall,
        "simulate_rss_anon_at_exit_MB": anon,
        "simulate_rss_file_at_exit_MB": file,
        "simulate_save_units_rss_MB": rss_u,
        "simulate_save_units_wall_s": wall_u,
        "cli_startup_wall_s": wall_h,
        "python_numpy_rss_MB": numpy_floor,
        "python_numpy_numba_rss_MB": numba_floor,
        "python_numpy_wall_s": numpy_wall,
        "python_numpy_numba_wall_s": numba_wall,
        "numba_refreshed_wall_s": refreshed_wall,
        "numba_refreshed_rss_MB": refreshed_rss,
        "typer_app_wall_s": typer_wall,
        "simulate_libraries_wall_s": libraries_wall,
    }


def _mvc(dt: float, period: float, n_units: int = 120) -> tuple[object, Protocol]:
    pr = Protocol(
        schema_version=1,
        name="mvc_acc",
        dt_s=dt,
        period_s=period,
        metabolic_dt_s=0.01,
        steps=[
            {"rest": {"duration_s": 0.5}},
            {"target": {"duration_s": 12, "level": 110}},
            {"rest": {"duration_s": 1.0}},
        ],
    )
    return load_params("young", [f"motor_pool.n_units={n_units}"]), pr


def bench_accuracy() -> dict[str, float]:
    # fast kernel vs solve_ivp Radau reference (MVC onset, hold, relaxation), 120 units
    params = load_params("young")
    pr = Protocol(
        schema_version=1,
        name="acc",
        period_s=0.001,
        steps=[
            {"rest": {"duration_s": 0.05}},
            {"target": {"duration_s": 0.6, "level": 110}},
            {"rest": {"duration_s": 0.35}},
        ],
    )
    t0 = time.perf_counter()
    _t, ref = run_reference(params, pr)
    ref_wall = time.perf_counter() - t0
    fast = Simulation(params, pr).run()["torque_Nm"][1:]
    mvc = float(ref.max())
    # dt = 1 ms vs 0.1 ms over a full 12 s MVC, compared every 1 ms
    p1, pr1 = _mvc(0.001, 0.001)
    p2, pr2 = _mvc(0.0001, 0.001)
    a = Simulation(p1, pr1).run()["torque_Nm"]
    b = Simulation(p2, pr2).run()["torque_Nm"]
    mvc12 = float(b.max())
    return {
        "fast_vs_reference_max_pct_mvc": float(100 * np.max(np.abs(fast - ref)) / mvc),
        "reference_wall_s_per_simulated_s": ref_wall / 1.0,
        "dt1ms_vs_dt0p1ms_max_pct_mvc": float(100 * np.max(np.abs(a - b)) / mvc12),
        "dt1ms_vs_dt0p1ms_peak_diff_pct": float(100 * abs(a.max() - b.max()) / mvc12),
    }


def bench_scaling() -> dict[str, list[dict[str, float]]]:
    def fatigue(count: float) -> Protocol:
        steps = [{"target": {"duration_s": 12, "level": 110}}, {"rest": {"duration_s": 12}}]
        if count < 1:
            return Protocol(schema_version=1, name="s", steps=steps[:1])
        return Protocol(
            schema_version=1, name="s", steps=[{"repeat": {"count": int(count), "steps": steps}}]
        )

    p = load_params("young")
    Simulation(p, fatigue(0.5)).run()
    dur = []
    for count, seconds in ((0.5, 12), (3, 72), (6, 144), (12, 288)):
        t0 = time.perf_counter()
        Simulation(p, fatigue(count)).run()
        w = time.perf_counter() - t0
        dur.append({"simulated_s": seconds, "wall_s": w, "wall_per_simulated_s": w / seconds})
    units = []
    for n in (60, 120, 240):
        pn = load_params("young", [f"motor_pool.n_units={n}"])
        Simulation(pn, fatigue(0.5)).run()
        t0 = time.perf_counter()
        Simulation(pn, fatigue(6)).run()
        w = time.perf_counter() - t0
        units.append({"n_units": n, "wall_s": w, "wall_per_unit_s": w / n})
    return {"duration": dur, "units": units}


SWEEP_GRID = "young_pfr_glycolysis_grid"  # 32 runs of fatigue_6x12 in batches of 8


def _sweep_cmd(cwd: Path, args: list[str]) -> tuple[float, float]:
    """Wall time and the parent's peak RSS (MB) of ``nmrun sweep ARGS`` in a fresh process."""
    wall, hwm, _anon, _file = rss_of_command(["sweep", *args], cwd)
    return wall, hwm


WORKER_RSS = """
import nmrun
from nmrun import BatchSimulation, load_params, load_protocol
sets = [load_params("young", [f"motor_pool.peak_rate_Hz={50 + i % 7}"]) for i in range(256)]
BatchSimulation(sets, load_protocol("fatigue_6x12")).run(parallel=False)
"""


def bench_sweeps(sobol: bool) -> dict[str, float]:
    """Sweep throughput on local worker processes and on a dask LocalCluster (2 workers x 1
    thread), the per-task overhead of dask, a worker's peak RSS for a batch of 256 runs,
    and (``--sobol``) the Sobol screen of 20 parameters at N = 64 with the parent's peak RSS
    against the Morris screen's (memory flat as the run count grows)."""
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as d:
        cwd = Path(d)
        _sweep_cmd(cwd, ["grid", "--spec", SWEEP_GRID, "--out", "warm.h5", "--workers", "2"])
        wall, _hwm = _sweep_cmd(
            cwd, ["grid", "--spec", SWEEP_GRID, "--out", "local.h5", "--workers", "2"]
        )
        out |= {"grid_runs": 32, "local_wall_s": wall, "local_runs_per_s": 32 / wall}
        try:
            from dask.distributed import LocalCluster
        except ImportError:  # the dask extra is not installed
            out["dask"] = float("nan")
        else:
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster:
                addr = cluster.scheduler_address
                _sweep_cmd(
                    cwd, ["grid", "--spec", SWEEP_GRID, "--out", "dw.h5", "--scheduler", addr]
                )
                wall_d, _h = _sweep_cmd(
                    cwd, ["grid", "--spec", SWEEP_GRID, "--out", "dask.h5", "--scheduler", addr]
                )
            out |= {
                "dask_wall_s": wall_d,
                "dask_runs_per_s": 32 / wall_d,
                "dask_vs_local": wall / wall_d,
                "dask_overhead_per_task_s": (wall_d - wall) / 4,  # 4 batches of 8
            }
        _w, stdout = child(WORKER_RSS + PRINT_HWM)
        out["worker_rss_batch256_MB"] = int(stdout.split()[-1]) / 1024.0
        if sobol:
            spec = ["sensitivity", "--spec", "young_fatigue_morris", "--workers", "2"]
            wall_m, hwm_m = _sweep_cmd(cwd, [*spec, "--out", "morris.h5"])
            wall_s, hwm_s = _sweep_cmd(cwd, [*spec, "--method", "sobol", "--out", "sobol.h5"])
            out |= {
                "morris_runs": 294,
                "morris_wall_s": wall_m,
                "morris_parent_rss_MB": hwm_m,
                "sobol_N64_runs": 1408,
                "sobol_N64_wall_s": wall_s,
                "sobol_N64_parent_rss_MB": hwm_s,
                "sobol_N1024_extrapolated_min": wall_s * 16 / 60.0,
            }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="batches 1/8/32, 3 repeats")
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    ap.add_argument(
        "--sobol", action="store_true", help="also time a Sobol screen of 20 parameters (N = 64)"
    )
    args = ap.parse_args()
    sizes = [1, 8, 32] if args.quick else [1, 8, 64, 256]
    res: dict[str, object] = {"machine": machine(), "quick": args.quick}
    speed_start = speed_check()
    steps = [
        ("jit", bench_jit),
        ("single_run", lambda: bench_single(3 if args.quick else 5)),
        ("batch", lambda: bench_batch(sizes)),
        ("memory", bench_memory),
        ("accuracy", bench_accuracy),
        ("scaling", bench_scaling),
        ("sweeps", lambda: bench_sweeps(args.sobol)),
    ]
    for name, fn in steps:
        t0 = time.perf_counter()
        res[name] = fn()
        print(f"[{name} done in {time.perf_counter() - t0:.1f} s]", file=sys.stderr)
    res["speed_check_s"] = {"start": speed_start, "end": speed_check()}
    args.out.write_text(json.dumps(res, indent=2) + "\n")
    print_table(res)
    print(f"\nwritten {args.out}")


def print_table(r: dict) -> None:
    m = r["machine"]
    print(
        f"nmrun {m['nmrun']} benchmark on {m['cpu']} ({m['cores']} cores), "
        f"Python {m['python']}, numba {m['numba']}"
    )
    rows = [
        (
            "machine speed check (fixed numpy work), start / end",
            f"{r['speed_check_s']['start']:.3f} / {r['speed_check_s']['end']:.3f} s",
            "",
        ),
        (
            "JIT compile, cold (import + compile + tiny run)",
            f"{r['jit']['cold_compile_s']:.2f} s",
            "",
        ),
        (
            "cache load, warm (import + cached kernel + tiny run)",
            f"{r['jit']['warm_cache_load_s']:.2f} s",
            "<= 2 s",
        ),
        (
            "Young fatigue_6x12, 120 units, 1 ms, single thread (median)",
            f"{r['single_run']['median_s']:.3f} s",
            "<= 0.08 s (issue 16)",
        ),
    ]
    for b in r["batch"]:
        serial = b["batch"] == 1  # a batch of one runs on the calling thread
        rows.append(
            (
                f"batched throughput, batch {b['batch']}, "
                + ("one thread" if serial else "all cores")
                + f" (median of {len(b['all_runs_per_s'])})",
                f"{b['runs_per_s']:.2f} runs/s",
                "" if serial else ">= 30 runs/s (issue 16)",
            )
        )
    mem = r["memory"]
    rows += [
        ("peak RSS, default nmrun simulate", f"{mem['simulate_rss_MB']:.0f} MB", "<= 150 MB"),
        (
            "  at exit: anonymous / file-backed (shared libraries)",
            f"{mem['simulate_rss_anon_at_exit_MB']:.0f} / "
            f"{mem['simulate_rss_file_at_exit_MB']:.0f} MB",
            "",
        ),
        (
            "peak RSS, nmrun simulate --save-units",
            f"{mem['simulate_save_units_rss_MB']:.0f} MB",
            "",
        ),
        (
            "whole-process nmrun simulate, warm cache, HDF5 written (best of 3)",
            f"{mem['simulate_wall_best_s']:.2f} s",
            "<= 0.5 s",
        ),
        ("nmrun --version wall (best of 3)", f"{mem['cli_version_wall_s']:.2f} s", "<= 0.3 s"),
        ("nmrun params show young wall", f"{mem['cli_params_show_wall_s']:.2f} s", "<= 0.3 s"),
        ("nmrun protocols list wall", f"{mem['cli_protocols_list_wall_s']:.2f} s", "<= 0.3 s"),
        (
            "  floor: python + numpy; + numba, its runtime initialised (best of 3)",
            f"{mem['python_numpy_wall_s']:.2f} / {mem['python_numpy_numba_wall_s']:.2f} s",
            "",
        ),
        (
            "  numba's CPU target refreshed instead (numba's own load; nmrun skips it)",
            f"{mem['numba_refreshed_wall_s']:.2f} s, {mem['numba_refreshed_rss_MB']:.0f} MB",
            "",
        ),
        (
            "  floor: a two-command typer app (typer's own start-up, best of 3)",
            f"{mem['typer_app_wall_s']:.2f} s",
            "",
        ),
        (
            "  floor: simulate's libraries (numba as above, h5py, yaml, the typer app)",
            f"{mem['simulate_libraries_wall_s']:.2f} s",
            "",
        ),
        ("peak RSS, nmrun --version (imports only)", f"{mem['cli_version_rss_MB']:.0f} MB", ""),
        ("  of which python + numpy", f"{mem['python_numpy_rss_MB']:.0f} MB", ""),
        (
            "  python + numpy + numba, its runtime initialised (floor)",
            f"{mem['python_numpy_numba_rss_MB']:.0f} MB",
            "",
        ),
        (
            "fast kernel vs Radau reference, max |dT|",
            f"{r['accuracy']['fast_vs_reference_max_pct_mvc']:.3f} % MVC",
            "<= 1 %",
        ),
        (
            "dt 1 ms vs 0.1 ms (12 s MVC), max |dT|",
            f"{r['accuracy']['dt1ms_vs_dt0p1ms_max_pct_mvc']:.3f} % MVC",
            "",
        ),
    ]
    for d in r["scaling"]["duration"]:
        rows.append(
            (
                f"scaling: {d['simulated_s']} s simulated",
                f"{d['wall_s']:.2f} s ({1e3 * d['wall_per_simulated_s']:.2f} ms/s)",
                "linear",
            )
        )
    for u in r["scaling"]["units"]:
        rows.append(
            (
                f"scaling: {u['n_units']} units, 144 s",
                f"{u['wall_s']:.2f} s ({1e3 * u['wall_per_unit_s']:.2f} ms/unit)",
                "linear",
            )
        )
    sw = r.get("sweeps", {})
    if sw:
        rows.append(
            (
                "sweep grid, 32 runs, 2 local workers",
                f"{sw['local_runs_per_s']:.2f} runs/s ({sw['local_wall_s']:.1f} s)",
                "",
            )
        )
        if "dask_wall_s" in sw:
            rows += [
                (
                    "sweep grid, dask LocalCluster 2 workers x 1 thread",
                    f"{sw['dask_runs_per_s']:.2f} runs/s ({sw['dask_wall_s']:.1f} s)",
                    f"{100 * sw['dask_vs_local']:.0f} % of local (>= 90 %)",
                ),
                (
                    "  dask overhead per task (batch of 8)",
                    f"{sw['dask_overhead_per_task_s']:.2f} s",
                    "",
                ),
            ]
        rows.append(
            ("peak RSS of one worker, batch of 256", f"{sw['worker_rss_batch256_MB']:.0f} MB", "")
        )
        if "sobol_N64_wall_s" in sw:
            rows += [
                (
                    "Sobol, 20 parameters, N = 64 (1408 runs), 2 workers",
                    f"{sw['sobol_N64_wall_s']:.0f} s",
                    f"N = 1024 extrapolated {sw['sobol_N1024_extrapolated_min']:.0f} min (<= 15)",
                ),
                (
                    "sweep parent peak RSS, Morris 294 runs / Sobol 1408 runs",
                    f"{sw['morris_parent_rss_MB']:.0f} / {sw['sobol_N64_parent_rss_MB']:.0f} MB",
                    "flat",
                ),
            ]
    w = max(len(a) for a, _b, _c in rows)
    for a, b, c in rows:
        print(f"  {a:<{w}}  {b:>24}  {c}")


if __name__ == "__main__":
    main()
