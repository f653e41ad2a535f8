"""The numba decorator used by every pathway step (cached to disk, no fastmath)."""

from __future__ import annotations

import numba

jit = numba.njit(cache=True, nogil=True)
