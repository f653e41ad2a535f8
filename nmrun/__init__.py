"""nmrun: a simulator of human neuromuscular function and fatigue (Callahan 2012 model)."""

from __future__ import annotations

__version__ = "0.1.0"

from nmrun import reference as _reference  # noqa: E402,F401  (compile-cache keyed, see _jit)
from nmrun._jit import restore_cache_dir as _restore  # noqa: E402
from nmrun.config import InputError, load_params  # noqa: E402
from nmrun.protocol import load_protocol  # noqa: E402
from nmrun.simulation import BatchSimulation, NumericalFault, Result, Simulation  # noqa: E402

_restore()

__all__ = [
    "BatchSimulation",
    "InputError",
    "NumericalFault",
    "Result",
    "Simulation",
    "__version__",
    "load_params",
    "load_protocol",
]
