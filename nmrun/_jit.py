"""The numba decorator used by every pathway step.

* ``error_model="numpy"``: float division by zero gives inf/nan (caught by the
  kernel's range checks) instead of a per-division zero test; this alone makes the
  muscle step 2.4x faster and lets LLVM vectorise.
* ``cache=True`` into a directory keyed by a hash of nmrun's own source files.
  Numba checks only the timestamp of the file that defines a function, not of the
  functions it calls, so after an edit of, say, ``muscle.py`` the cached kernel would
  silently run the old muscle. Keying the cache on the sources of every module with
  jitted code (``JIT_MODULES``) rules that out.
  The directory is ``$NUMBA_CACHE_DIR`` (or ``~/.cache/nmrun/numba``) / ``<hash>``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_PKG = Path(__file__).resolve().parent


# The modules whose numba functions end up inside the kernels (or define their constants).
JIT_MODULES = (
    "_jit.py", "activation.py", "controller.py", "fatigue.py", "joint.py", "kernel.py",
    "metabolism.py", "motor_pool.py", "muscle.py", "protocol.py", "reference.py",
)


def source_hash() -> str:
    """Hash of the source of every module with jitted code (16 hex digits)."""
    h = hashlib.sha256()
    for path in (_PKG / name for name in JIT_MODULES):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "nmrun", "numba"
    )
    return Path(base) / source_hash()


# Set for the whole process: numba picks the directory when a function is decorated, and
# nmrun's modules (reference.py among them) may be imported at any time. Other libraries'
# cached functions decorated later in the same process cache there too (harmlessly: numba
# keys every entry by its source path).
numba.config.CACHE_DIR = str(cache_dir())


jit = numba.njit(cache=True, nogil=True, error_model="numpy")
# For small branch-free per-unit functions in the kernel's hot loop: inlined at numba's IR
# level, so LLVM sees one loop body and can vectorise it across units (AVX).
jit_inline = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
