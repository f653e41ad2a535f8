"""Loading the cached kernels without numba's lowering registries (``nmrun._jit``'s quick
loads): every nmrun function loads that way, a fresh process runs without numba's CPU
target refreshed, its results equal a normal load's bit for bit, and a function not yet
cached still compiles (with the registries installed first, scipy.linalg hidden)."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
import textwrap

import pytest

from nmrun import _jit

pytestmark = pytest.mark.skipif(not _jit.QUICK_LOADS, reason="this numba loads as numba does")

# A fresh process: count numba's refreshes of its CPU target, optionally initialise numba
# up front (the normal path: every load after a refresh), run a short simulation.
RUN = """
import json, sys
import numba.core.base as base
refreshes = []
original = base.BaseContext.refresh
def counted(self):
    refreshes.append(1)
    return original(self)
base.BaseContext.refresh = counted
from nmrun import _jit
if sys.argv[1] == "initialised":
    _jit.initialise_numba_without_blas()
from nmrun import Simulation, load_params, load_protocol
r = Simulation(load_params("old"), load_protocol("h1_step_5s")).run()
print(json.dumps({
    "refreshes": len(refreshes),
    "registries_imported": "numba.np.arraymath" in sys.modules,
    "array_module_imported": "numba.np.arrayobj" in sys.modules,
    "torque_Nm": r.series["torque_Nm"].tolist(),
    "pcr_mM": r.series["pcr_mM"].tolist(),
}))
"""


def run_fresh(code: str, *args: str, env: dict[str, str] | None = None) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, **(env or {})},
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_every_nmrun_function_loads_quickly():
    """A function decorated with plain ``numba.njit`` would refresh numba's CPU target at
    its load (0.25-0.45 s), as the batch kernel did."""
    from numba.core.dispatcher import Dispatcher

    seen = 0
    for name in _jit.JIT_MODULES:
        module = importlib.import_module("nmrun." + name.removesuffix(".py").replace("/", "."))
        for obj in vars(module).values():
            if isinstance(obj, Dispatcher) and obj.__module__ == module.__name__:
                assert type(obj._cache) is _jit._QuickLoadCache, (name, obj.__name__)
                seen += 1
    assert seen > 30


def test_a_fresh_process_runs_without_numba_refreshed_and_gets_the_same_results():
    run_fresh(RUN, "initialised")  # the kernels are in the cache
    quick = run_fresh(RUN, "quick")
    normal = run_fresh(RUN, "initialised")
    assert (quick["refreshes"], quick["registries_imported"]) == (0, False)
    # the serial kernel allocates nothing, so its load rebuilds no environment of numba's
    # array implementation (whose module would be imported for it, ~30 ms)
    assert not quick["array_module_imported"]
    assert normal["refreshes"] > 0 and normal["registries_imported"]
    assert quick["torque_Nm"] == normal["torque_Nm"] and quick["pcr_mM"] == normal["pcr_mM"]
    assert max(quick["torque_Nm"]) > 10.0  # a real contraction (N m)


def test_a_function_not_yet_cached_compiles_then_loads_quickly(tmp_path):
    (tmp_path / "tiny_module.py").write_text(
        textwrap.dedent(
            """
            import numba
            from nmrun._jit import quick_loads

            @quick_loads(numba.njit(cache=True))
            def twice(x):
                return 2.0 * x
            """
        )
    )
    code = textwrap.dedent(
        """
        import json, sys
        sys.path.insert(0, sys.argv[1])
        import tiny_module
        value = tiny_module.twice(21.0)
        print(json.dumps({
            "value": value,
            "compiled": sum(tiny_module.twice.stats.cache_misses.values()),
            "registries_imported": "numba.np.arraymath" in sys.modules,
            "scipy_linalg_imported": "scipy.linalg" in sys.modules,
        }))
        """
    )
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    first = run_fresh(code, str(tmp_path), env=env)
    second = run_fresh(code, str(tmp_path), env=env)
    assert first == {
        "value": 42.0,
        "compiled": 1,
        "registries_imported": True,
        "scipy_linalg_imported": False,
    }
    assert second == {
        "value": 42.0,
        "compiled": 0,
        "registries_imported": False,
        "scipy_linalg_imported": False,
    }
