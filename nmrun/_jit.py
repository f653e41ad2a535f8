"""The numba decorator used by every pathway step.

* ``error_model="numpy"``: float division by zero gives inf/nan (caught by the
  kernel's range checks) instead of a per-division zero test; this alone makes the
  muscle step 2.4x faster and lets LLVM vectorise.
* ``fastmath={"contract"}``, the only fast-math flag of the pathway steps: a multiply
  followed by an add may be fused into one FMA instruction (one rounding instead of
  two, so results change in the last bits only). The CE step is some fifty multiplies
  and adds per unit; fused, a Young ``fatigue_6x12`` run takes ~12 % less time
  (interleaved A/B, one thread). No reassociation, no reciprocal approximations, NaN
  and inf keep their meaning (the kernel's fault checks rely on them).
* ``cache=True`` into a directory keyed by a hash of nmrun's own source files.
  Numba checks only the timestamp of the file that defines a function, not of the
  functions it calls, so after an edit of, say, ``muscle.py`` the cached kernel would
  silently run the old muscle. Keying the cache on the sources of every module with
  jitted code (``JIT_MODULES``) rules that out.
  The directory is ``$NUMBA_CACHE_DIR`` (or ``~/.cache/nmrun/numba``) / ``<hash>``.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core.caching import FunctionCache
from numba.core.runtime import rtsys

_PKG = Path(__file__).resolve().parent


# The modules whose numba functions end up inside the kernels (or define their constants),
# relative to the package: every model step and every engine module the kernels read.
JIT_MODULES = (
    "_jit.py",
    "slots.py",
    "numerics.py",
    "model/activation.py",
    "model/controller.py",
    "model/fatigue.py",
    "model/joint.py",
    "model/metabolism.py",
    "model/motor_pool.py",
    "model/muscle.py",
    "engine/kernel.py",
    "engine/layout.py",
    "engine/modes.py",
    "engine/reference.py",
)


def source_hash() -> str:
    """Hash of the source of every module with jitted code (16 hex digits)."""
    h = hashlib.sha256()
    for name in JIT_MODULES:
        path = _PKG / name
        h.update(name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "nmrun", "numba"
    )
    return Path(base) / source_hash()


def kernel_compiled(function: str = "kernel.advance_serial") -> bool:
    """Whether the compile cache already holds ``function`` (a ``module.function`` name of
    the engine) for the current sources: if not, the next run compiles it (~10-20 s)."""
    return any(cache_dir().glob(f"*/{function}-*.nbi"))


# Set for the whole process: numba picks the directory when a function is decorated, and
# nmrun's modules (reference.py among them) may be imported at any time. Other libraries'
# cached functions decorated later in the same process cache there too (harmlessly: numba
# keys every entry by its source path).
numba.config.CACHE_DIR = str(cache_dir())


def prefer_512_bit_vectors() -> bool:
    """On a CPU with AVX-512, let LLVM vectorise with 512-bit registers.

    LLVM's tuning for recent Intel server CPUs keeps loops at 256 bits ("prefer-256-bit",
    against the clock penalty of early AVX-512 parts). nmrun's unit loops are
    compute-bound and ~27 % faster at 512 bits on the 2-core Xeon we benchmark
    (bench/run.py: fatigue_6x12 0.22 -> 0.16 s). numba reads
    ``numba.config.CPU_FEATURES`` when it first creates its code generator, so this
    applies to every numba function compiled in the process, and the compile cache keys
    entries by these features. Nothing is changed without AVX-512, or when the user has
    chosen ``NUMBA_CPU_FEATURES`` / ``NUMBA_CPU_NAME`` themselves. Returns whether the
    setting was applied.
    """
    if numba.config.CPU_FEATURES is not None or numba.config.CPU_NAME is not None:
        return False
    import llvmlite.binding as llvm

    features = llvm.get_host_cpu_features()
    if not features.get("avx512f", False):
        return False
    numba.config.CPU_FEATURES = features.flatten() + ",-prefer-256-bit"
    return True


prefer_512_bit_vectors()

# The numba versions whose cache loading nmrun has checked can skip the registries
# (_QuickLoadCache): the whole test suite, and results bit-identical to a normal load
# (tests/engine/test_cache_loads.py). Any other version loads as numba does.
QUICK_LOAD_NUMBA = ((0, 68),)


def _numba_version() -> tuple[int, int]:
    major, minor = numba.__version__.split(".")[:2]
    return int(major), int(minor)


QUICK_LOADS = _numba_version() in QUICK_LOAD_NUMBA


class _QuickLoadCache(FunctionCache):
    """numba's function cache, loading a cached function without numba's lowering registries.

    Before every load numba refreshes its CPU target "to ensure it is initialized": the first
    refresh imports and registers numba's implementation of every Python builtin and numpy
    function (some 60 modules, ~0.25-0.45 s here; the largest share of a command's start-up
    after numba's import), which only compiling uses. A cached function is machine code
    that needs numba's runtime (NRT) and nothing else, so a load initialises the runtime
    only. On a miss numba compiles next; the registries are installed first then, with
    scipy.linalg hidden (:func:`initialise_numba_without_blas`).
    """

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        rtsys.initialize(target_context)
        loaded = None  # also where the guard swallows an I/O error, as numba's load does
        with self._guard_against_spurious_io_errors():
            loaded = self._load_overload(sig, target_context)
        if loaded is None:
            initialise_numba_without_blas()
        return loaded


def quick_loads(decorator: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """``decorator`` (a caching ``numba.njit``) with its dispatchers' cache a
    :class:`_QuickLoadCache`, where this numba is one of ``QUICK_LOAD_NUMBA``."""
    if not QUICK_LOADS:
        return decorator

    def decorate(fn: Any) -> Any:
        dispatcher = decorator(fn)
        if type(getattr(dispatcher, "_cache", None)) is FunctionCache:
            dispatcher._cache.__class__ = _QuickLoadCache
        return dispatcher

    return decorate


FASTMATH = {"contract"}
jit = quick_loads(numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH))
# For small branch-free per-unit functions in the kernel's hot loop: inlined at numba's IR
# level, so LLVM sees one loop body and can vectorise it across units (AVX).
jit_inline = quick_loads(
    numba.njit(cache=True, nogil=True, error_model="numpy", inline="always", fastmath=FASTMATH)
)
# For the batch kernel: items in parallel (prange) on numba's threads.
jit_parallel = quick_loads(numba.njit(cache=True, parallel=True, nogil=True, error_model="numpy"))


def _without_refcounts() -> dict[str, bool]:
    """numba's (private) option that compiles a function without its runtime, if this
    numba has it: no reference counting of arrays, and no allocation either."""
    from numba.core.cpu import CPUTargetOptions

    return {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


# For the kernel's step loop, whose arrays all come from its caller and outlive the call
# (kernel.advance_steps). numba counts the references to an array's memory with an atomic
# add wherever an array is bound to a variable; its pruning of those counts fails in the
# loop's multi-way branches around inlined passes, which left ~20 atomic operations per
# step (~20 % of a run, counted and timed). Compiled without the runtime, the function
# has none; the numba functions it calls inherit the setting when compiled for it, so they
# must not allocate either (numba refuses to compile them if they do).
jit_no_refcounts = quick_loads(
    numba.njit(
        cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH, **_without_refcounts()
    )
)
# For sums over units (the tendon force): reassociation lets LLVM add
# in SIMD lanes; the result differs from a serial sum only in the last bits.
jit_reassoc = quick_loads(
    numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=FASTMATH | {"reassoc"})
)


class _HiddenModules(importlib.abc.MetaPathFinder):
    """An import hook under which the named modules cannot be imported."""

    def __init__(self, names: frozenset[str]):
        self.names = names

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name in self.names:
            raise ModuleNotFoundError(f"{name} is hidden while numba initialises", name=name)
        return None


def initialise_numba_without_blas() -> None:
    """Initialise numba's CPU target with scipy.linalg hidden: before numba compiles a
    function of nmrun's (:class:`_QuickLoadCache`), or, where this numba's loads are not
    quick, before the first load (:func:`nmrun.engine.load_engine`).

    The first time numba compiles or loads any function it checks for BLAS by importing
    scipy.linalg, which pulls in scipy's array-API layer, numpy.f2py, numpy.testing and
    unittest: ~17 MB of resident memory and ~0.15 s. nmrun's kernels use no BLAS
    (no np.dot, no np.linalg), so the check is made to fail; numba then only disables its
    own BLAS-backed functions in this process. scipy.linalg itself imports normally
    afterwards. A no-op when numba is already initialised.
    """
    if "numba.np.arraymath" in sys.modules:
        return
    hook = _HiddenModules(frozenset({"scipy.linalg"}))
    sys.meta_path.insert(0, hook)
    try:
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    finally:
        sys.meta_path.remove(hook)
