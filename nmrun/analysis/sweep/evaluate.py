"""Evaluators: picklable callables ``X[n, d] -> BatchOutput`` that a sweep runs per batch.

:class:`ModelEvaluator` runs nmrun (each row of X sets dotted parameter paths on a base
parameter set; a batch is one :class:`nmrun.BatchSimulation` call, :func:`run_batch`);
:class:`VectorModel` wraps any vectorised function (the Ishigami test function,
:func:`ishigami`, is the analytic stand-in of the tests).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from nmrun.errors import InputError
from nmrun.params import paths
from nmrun.params.loading import validate_dump
from nmrun.params.schema import Params
from nmrun.protocol.schema import Protocol

if TYPE_CHECKING:  # pragma: no cover
    from nmrun.engine.simulation import Result


@dataclass
class BatchOutput:
    """Outputs of one batch: ``values[n, n_metrics]``; failed rows are NaN."""

    values: np.ndarray
    failed: np.ndarray
    messages: dict[int, str] = field(default_factory=dict)  # row in batch -> message


def ishigami(X: np.ndarray, a: float = 7.0, b: float = 0.1) -> np.ndarray:
    """The Ishigami test function on X[n, 3] in [-pi, pi]^3 (analytic Sobol indices)."""
    X = np.asarray(X, dtype=float)
    return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])


ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)


@dataclass(frozen=True)
class VectorModel:
    """Any vectorised function ``f(X[n, d]) -> y[n]`` or ``[n, n_metrics]`` as an evaluator.

    ``f`` must be picklable (a module-level function) for worker processes or dask.
    A non-finite output marks the sample as failed.
    """

    fn: Callable[[np.ndarray], np.ndarray]
    n_metrics: int = 1

    def __call__(self, X: np.ndarray) -> BatchOutput:
        y = np.asarray(self.fn(np.asarray(X, dtype=float)), dtype=float)
        y = y.reshape(len(X), self.n_metrics)
        failed = ~np.isfinite(y).all(axis=1)
        y[failed] = np.nan
        msgs = {int(i): "non-finite output" for i in np.flatnonzero(failed)}
        return BatchOutput(y, failed, msgs)


def check_rows(
    make: Callable[[np.ndarray, int], object],
    X: np.ndarray,
    names: Sequence[str],
    what: str = "sample values",
) -> None:
    """Build every row's inputs, ``make(row, index)``, before any run: an InputError
    names the row's values (``[what: name=value, ...]``)."""
    for i, row in enumerate(X):
        try:
            make(row, i)
        except InputError as exc:
            vals = ", ".join(f"{p}={v:.6g}" for p, v in zip(names, row, strict=True))
            raise InputError(f"{exc} [{what}: {vals}]") from None


@dataclass
class ModelEvaluator:
    """Runs nmrun: each row of X sets ``paths`` on the base parameter set.

    A batch is one :class:`nmrun.BatchSimulation` call (:func:`run_batch`).
    """

    # Params.model_dump() of the base set (with spec `set:`): validate_dump relies on it
    base: dict[str, Any]
    paths: tuple[str, ...]
    protocol: Protocol
    metrics: tuple[str, ...]
    source: str = "sweep"
    parallel: bool | None = None  # None: BatchSimulation's default (parallel if > 1 item)

    def make_params(self, row: Sequence[float], index: int | None = None) -> Params:
        data = paths.with_values(
            self.base, [(p, float(v)) for p, v in zip(self.paths, row, strict=True)]
        )
        where = self.source if index is None else f"{self.source}: sample {index}"
        return validate_dump(Params, data, where)

    def check(self, X: np.ndarray) -> None:
        """Validate every sample's parameter set (raises InputError before any run)."""
        check_rows(self.make_params, X, self.paths)

    def __call__(self, X: np.ndarray) -> BatchOutput:
        params = [self.make_params(row) for row in X]
        return run_batch(params, self.protocol, self.metrics, self.parallel)


def run_results(
    params: Sequence[Params], protocol: Protocol, parallel: bool | None = None
) -> tuple[list[Result | None], dict[int, str]]:
    """One :class:`nmrun.BatchSimulation` call -> its results; faults isolated per item.

    On a :class:`nmrun.NumericalFault`, or a parameter set that cannot be set up
    (:class:`~nmrun.engine.simulation.UnrunnableParams`, e.g. no resting equilibrium),
    the batch's items are re-run one at a time (an item's result does not depend on the
    rest of its batch) so that only the faulty ones are ``None``, each with its message.
    """
    from nmrun.engine.simulation import BatchSimulation, NumericalFault, UnrunnableParams

    try:
        return list(BatchSimulation(list(params), protocol).run(parallel=parallel)), {}
    except (NumericalFault, UnrunnableParams):
        pass
    results: list[Result | None] = []
    msgs: dict[int, str] = {}
    for i, p in enumerate(params):
        try:
            results.append(BatchSimulation([p], protocol).run(parallel=False)[0])
        except (NumericalFault, UnrunnableParams) as exc:
            results.append(None)
            msgs[i] = str(exc)
    return results, msgs


def run_batch(
    params: Sequence[Params],
    protocol: Protocol,
    metrics: Sequence[str],
    parallel: bool | None = None,
) -> BatchOutput:
    """One :class:`nmrun.BatchSimulation` call -> summary metrics (:func:`run_results`):
    a faulty item's metrics are NaN and ``failed``, with its message."""
    n, m = len(params), len(metrics)
    values = np.full((n, m), np.nan)
    failed = np.zeros(n, dtype=bool)
    results, msgs = run_results(params, protocol, parallel)
    for i, r in enumerate(results):
        if r is None:
            failed[i] = True
        else:
            values[i] = [r.summary[k] for k in metrics]
    return BatchOutput(values, failed, msgs)
