"""Alternating A/B of two nmrun checkouts' command-line start-up, in fresh processes.

    python bench/startup_ab.py BEFORE_CHECKOUT AFTER_CHECKOUT [--rounds 16]

Start-up is a whole process (interpreter, imports, numba's set-up, the cached kernel's
load, the run, the HDF5 file), so it cannot be interleaved in one process as
``bench/ab.py`` does for the kernel. Instead every round runs each command once with each
checkout, in fresh processes, alternating which goes first; the machine's drift then hits
both alike, and the median of the per-round ratios (after / before) is the figure for the
code. A checkout with its own virtual environment (``CHECKOUT/.venv``, as a clean install
has) runs that environment's ``nmrun``; otherwise this interpreter runs ``-m nmrun`` with
the checkout on ``PYTHONPATH``. Every process runs with stdout piped (as the benchmark's
start-up rows), COLUMNS unset, bytecode caching on, in one temporary folder; each command
runs once per checkout before the timed rounds (bytecode and compile caches warm). Prints
one JSON object: per command, each checkout's median and best wall time and the median
per-round ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "simulate": ["simulate", "-q", "--out", "x.h5", "--force"],
    "--version": ["--version"],
    "params show young": ["params", "show", "young"],
    "protocols list": ["protocols", "list"],
}


def command_of(checkout: Path) -> tuple[list[str], dict[str, str]]:
    """How to run ``nmrun`` from ``checkout``: its venv's script, or ``-m nmrun``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "COLUMNS")}
    script = checkout / ".venv" / "bin" / "nmrun"
    if script.is_file():
        return [str(script)], env
    if not (checkout / "nmrun" / "__init__.py").is_file():
        raise SystemExit(f"{checkout}: no nmrun package there and no .venv/bin/nmrun")
    return [sys.executable, "-m", "nmrun"], {**env, "PYTHONPATH": str(checkout)}


def wall_s(cmd: list[str], env: dict[str, str], cwd: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--rounds", type=int, default=16)
    args = ap.parse_args()
    sides = {"before": command_of(args.before.resolve()), "after": command_of(args.after.resolve())}
    times: dict[str, dict[str, list[float]]] = {c: {"before": [], "after": []} for c in COMMANDS}
    with tempfile.TemporaryDirectory() as cwd:
        for argv in COMMANDS.values():
            for cmd, env in sides.values():
                wall_s([*cmd, *argv], env, cwd)
        for i in range(args.rounds):
            order = ("before", "after") if i % 2 == 0 else ("after", "before")
            for name, argv in COMMANDS.items():
                for side in order:
                    cmd, env = sides[side]
                    times[name][side].append(wall_s([*cmd, *argv], env, cwd))
    out = {}
    for name, t in times.items():
        out[name] = {
            **{
                f"{side}_{stat}_s": round(f(t[side]), 4)
                for side in ("before", "after")
                for stat, f in (("median", statistics.median), ("best", min))
            },
            "ratio_median": round(
                statistics.median(a / b for a, b in zip(t["after"], t["before"], strict=True)), 3
            ),
        }
    print(json.dumps({"rounds": args.rounds, "commands": out}, indent=2))


if __name__ == "__main__":
    main()
