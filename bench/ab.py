"""Interleaved A/B of two nmrun checkouts' engines in one process.

    python bench/ab.py BEFORE_CHECKOUT AFTER_CHECKOUT [--rounds 12] [--after-first]

On a machine whose speed drifts within minutes (a shared virtual machine), two benchmark
runs one after the other compare the machine's moments more than the code. This loads
both engines into one process and alternates them: each checkout's ``nmrun`` package is
copied under its own name (``nmrun_before``, ``nmrun_after``, imports rewritten) into a
folder under the system's temporary directory (kept, so that their compile caches are
reused), each is loaded as the command line loads it (``nmrun.engine.load_engine``), and
every round runs a single Young ``fatigue_6x12`` on one thread and a batch of 16 on all
cores, first with one engine, then with the other. Prints one JSON object: medians, bests,
the median of the per-round ratios (after / before), and whether the two engines' series
are bit-identical. Import order biases such runs by ~3 % (docs/performance.md):
``--after-first`` imports the after engine first; run both orders.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import re
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

BATCH = 16
IMPORT = re.compile(r"\b(from|import)\s+nmrun\b")
DOTTED = re.compile(r"\bnmrun\.")


def copy_package(checkout: Path, name: str, root: Path) -> None:
    """``checkout/nmrun`` as ``root/name``, every import of nmrun rewritten to ``name``."""
    src = checkout / "nmrun"
    if not (src / "__init__.py").is_file():
        raise SystemExit(f"{checkout}: no nmrun package there (expected {src}/__init__.py)")
    dest = root / name
    if dest.exists():
        shutil.rmtree(dest)
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__"))
    for path in dest.rglob("*.py"):
        text = path.read_text()
        text = IMPORT.sub(lambda m: f"{m.group(1)} {name}", text)
        path.write_text(DOTTED.sub(f"{name}.", text))


def load(name: str) -> dict[str, ModuleType]:
    importlib.import_module(f"{name}.engine").load_engine()
    return {
        "simulation": importlib.import_module(f"{name}.engine.simulation"),
        "params": importlib.import_module(f"{name}.params.loading"),
        "protocol": importlib.import_module(f"{name}.protocol.schema"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path, help="checkout of the code before the change")
    ap.add_argument("after", type=Path, help="checkout of the code after the change")
    ap.add_argument("--rounds", type=int, default=12, help="alternating rounds (default 12)")
    ap.add_argument("--after-first", action="store_true", help="import the after engine first")
    args = ap.parse_args()
    checkouts = {"before": args.before.resolve(), "after": args.after.resolve()}
    key = hashlib.sha256("|".join(map(str, checkouts.values())).encode()).hexdigest()[:12]
    root = Path(tempfile.gettempdir()) / "nmrun_ab" / key
    root.mkdir(parents=True, exist_ok=True)
    sys.path.insert(0, str(root))
    order = ["after", "before"] if args.after_first else ["before", "after"]
    configs = checkouts["after"] / "configs"
    protocols = checkouts["after"] / "protocols"
    engines = {}
    for label in order:
        copy_package(checkouts[label], f"nmrun_{label}", root)
        m = load(f"nmrun_{label}")
        young = m["params"].load_params(configs / "young.yaml")
        sets = [
            m["params"].load_params(
                configs / "young.yaml", [f"motor_pool.peak_rate_Hz={50 + (i % 7):.4f}"]
            )
            for i in range(BATCH)
        ]
        fatigue = m["protocol"].load_protocol(str(protocols / "fatigue_6x12.yaml"))
        sim = m["simulation"]
        first = sim.Simulation(young, fatigue).run()  # compiles, or loads the cache
        sim.BatchSimulation(sets[:2], fatigue).run(parallel=True)
        engines[label] = (sim, young, sets, fatigue, first)
    single: dict[str, list[float]] = {label: [] for label in order}
    batch: dict[str, list[float]] = {label: [] for label in order}
    for _ in range(args.rounds):
        for label, (sim, young, sets, fatigue, _first) in engines.items():
            t0 = time.perf_counter()
            sim.Simulation(young, fatigue).run()
            single[label].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            sim.BatchSimulation(sets, fatigue).run(parallel=True)
            batch[label].append(BATCH / (time.perf_counter() - t0))
    a, b = engines["before"][4], engines["after"][4]
    identical = all(a.series[name].tobytes() == b.series[name].tobytes() for name in a.series)
    out = {
        "import_order": order,
        "rounds": args.rounds,
        "single_run_s": {
            label: {"median": statistics.median(v), "best": min(v)} for label, v in single.items()
        },
        f"batch_{BATCH}_runs_per_s": {
            label: {"median": statistics.median(v), "best": max(v)} for label, v in batch.items()
        },
        "ratio_after_over_before_median": {
            "single_run_time": statistics.median(
                y / x for x, y in zip(single["before"], single["after"], strict=True)
            ),
            "batch_throughput": statistics.median(
                y / x for x, y in zip(batch["before"], batch["after"], strict=True)
            ),
        },
        "series_bit_identical": identical,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
