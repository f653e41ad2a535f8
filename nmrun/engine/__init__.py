"""The engine: declared layout, time-stepping kernel, reference path, simulations.

This package's ``__init__`` imports nothing heavy (the results readers import the layout
through it); :func:`load_engine` is how the command line and the sweep workers load numba
and the kernels.
"""

from __future__ import annotations


def load_engine(simulation: bool = True, initialise: bool = True) -> None:
    """Import numba and (with ``simulation``) the engine, and (with ``initialise``, where
    this numba's cache loads are not quick: ``nmrun._jit.QUICK_LOADS``) initialise numba's
    CPU target, with the cyclic garbage collector paused.

    These imports create some million objects; the collector, triggered by the
    allocations, traverses all of them again and again (measured: numba's import, its
    initialisation and the engine's ~0.6 s -> ~0.4 s without it). Everything imported is
    then frozen (``gc.freeze``: module-level objects that live as long as the process),
    so later collections skip it, and the collector runs as usual for the command itself.
    """
    import gc

    gc.disable()
    try:
        from nmrun._jit import QUICK_LOADS, initialise_numba_without_blas

        if initialise and not QUICK_LOADS:  # else the first load or compile initialises
            initialise_numba_without_blas()
        if simulation:
            import nmrun.engine.simulation  # noqa: F401  (the kernels' dispatchers, schemas)
    finally:
        gc.freeze()
        gc.enable()
