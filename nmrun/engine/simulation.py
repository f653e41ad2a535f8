"""Python API: ``Simulation(params, protocol).run() -> Result``, and batches of parameter sets.

>>> from nmrun import Simulation, load_params, load_protocol
>>> res = Simulation(load_params("young"), load_protocol("mvc_12s")).run()
>>> res.summary["peak_torque_Nm"]

One module (about 600 lines): the set-up of the kernel's arrays, the batch runner and the
:class:`Result` it returns (with the summaries taken from the kernel's records) change
together whenever a series or a summary is added; the kernel itself, its layout and the
metrics are modules of their own.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np

from nmrun.engine import kernel as K
from nmrun.engine import layout as L
from nmrun.engine import metrics as M
from nmrun.engine.modes import MODE_TARGET_FRACTION, MODE_TARGET_NM
from nmrun.errors import InputError
from nmrun.model.controller import predicted_max_torque_Nm
from nmrun.model.fatigue import activation_limit
from nmrun.model.joint import joint_torque_Nm
from nmrun.model.metabolism import h2po4_mM, ph_power
from nmrun.model.muscle import G_LCE_REST, geometry, unit_tendon_force_N
from nmrun.params.schema import Params
from nmrun.params.units import UnitTable, derive_units
from nmrun.protocol.grid import Grid, compile_grid
from nmrun.protocol.schema import Protocol

ProgressFn = Callable[[float, float], None]

# MVC protocols ask for 110 % of the predicted maximum on purpose (seed Ch. 4-6) to keep
# excitation saturated; targets above this fraction are flagged as unreachable.
MAX_SENSIBLE_TARGET_FRACTION = 1.2


class UnreachableTargetWarning(UserWarning):
    """A protocol target the parameter set cannot produce."""


class UnrunnableParams(InputError):
    """A parameter set whose run cannot be set up: no resting CE equilibrium, derived
    constants that are not finite. Bad input (exit 2), raised before the first step;
    ``index`` is the item of the batch."""

    def __init__(self, message: str, index: int):
        super().__init__(message)
        self.index = index


def unrunnable_message(p: Params, exc: BaseException) -> str:
    """Why ``p`` cannot be run, naming the parameters (``exc`` from setting it up)."""
    m = p.muscle
    if "no CE equilibrium" in str(exc):
        return (
            f"parameter set {p.name!r}: no resting equilibrium of the contractile element: "
            f"muscle.mtu_length_m ({m.mtu_length_m:g} m) exceeds muscle.tendon_slack_m "
            f"({m.tendon_slack_m:g} m) by only {m.mtu_length_m - m.tendon_slack_m:.3g} m for "
            f"fibres of muscle.lce_opt_m = {m.lce_opt_m:g} m at {m.pennation_opt_deg:g} deg; "
            "lengthen mtu_length_m or shorten tendon_slack_m"
        )
    from nmrun.params.paths import near_bounds

    near = ", ".join(f"{k} = {v:g}" for k, v in near_bounds(p)[:4])
    hint = f"; parameters at the end of their range: {near}" if near else ""
    return f"parameter set {p.name!r}: cannot set the run up ({str(exc)[:160]}){hint}"


class NumericalFault(RuntimeError):
    """A state became NaN/inf or left its physical range during a run.

    ``partial`` holds the faulty parameter set's trace up to the last sample before
    the fault (its summary marked ``partial = 1``), for a clearly marked partial file.
    """

    def __init__(self, message: str, time_s: float, unit: int, variable: str):
        super().__init__(message)
        self.time_s = time_s
        self.unit = unit
        self.variable = variable
        self.partial: Result | None = None


def complete_samples(fault_step: int, stride: int) -> int:
    """Samples written before a fault at step ``fault_step`` (0-based; that step did not
    complete). Sample 0 is the initial state; sample j is written at the end of step
    j*stride - 1, so samples 0 .. fault_step // stride are complete."""
    return fault_step // stride + 1


def pack_scalars(p: Params, u: UnitTable, dt_s: float, metabolic_substeps: int = 1) -> np.ndarray:
    """The scalar-parameter vector P[:] for one parameter set (``layout.SCALARS``)."""
    return L.pack_scalars(L.PackContext(p, u, dt_s, metabolic_substeps))


def pack_units(p: Params, u: UnitTable, dt_s: float) -> np.ndarray:
    """The per-unit constants U[:, m] for one parameter set (``layout.UNITS``)."""
    return L.pack_units(L.PackContext(p, u, dt_s))


def initial_state(p: Params, u: UnitTable, g: tuple[float, ...], ksee: np.ndarray) -> np.ndarray:
    """Resting state: act 0, CE at its isometric equilibrium at q_min (the geometry's
    resting length, the same for every unit), metabolites at rest."""
    n = u.fmax_N.size
    x = L.UNIT_STATE.initial(width=n)
    lce0 = g[G_LCE_REST]
    x[L.X_LCE] = lce0
    x[L.X_FSEE] = [unit_tendon_force_N(lce0, k, g) for k in ksee]
    x[L.X_PI] = p.metabolism.pi_rest_mM
    x[L.X_PH] = p.metabolism.ph_rest
    x[L.X_PH_POWER] = ph_power(p.metabolism.ph_rest, p.metabolism.pk_h2po4)
    x[L.X_LIM] = activation_limit(
        h2po4_mM(p.metabolism.pi_rest_mM, p.metabolism.ph_rest, p.metabolism.pk_h2po4),
        p.fatigue.intercept,
        p.fatigue.slope_per_mM,
        1.0 if p.fatigue.enabled else 0.0,
    )
    if not np.all(np.isfinite(x)):
        raise ValueError("initial state: a state slot without an initial value")
    return x


#: what joins a parameter set's name and the hash of its ``--set`` overrides
SET_MARK = "+set-"


def sets_hash(overrides: Sequence[str]) -> str:
    """8 hex characters of the SHA-256 of the canonical overrides, one per line."""
    return hashlib.sha256("\n".join(overrides).encode("utf-8")).hexdigest()[:8]


def run_name(base: str, overrides: Sequence[str]) -> str:
    """``base`` for a run without overrides, else ``base+set-<sets_hash>`` (the canonical
    overrides: :func:`nmrun.api.canonical_sets`)."""
    return f"{base}{SET_MARK}{sets_hash(overrides)}" if overrides else base


def _same(a: Any, b: Any) -> bool:
    """Exact equality of arrays, numbers and dicts of them; NaN equals NaN."""
    if isinstance(a, dict) or isinstance(b, dict):
        return (
            isinstance(a, dict)
            and isinstance(b, dict)
            and a.keys() == b.keys()
            and all(_same(a[k], b[k]) for k in a)
        )
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        numeric = a.dtype.kind in "fc" and b.dtype.kind in "fc"
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=numeric))
    return bool(a == b)


def results_equal(a: Result, b: Result) -> bool:
    """Same parameter set, protocol, overrides and the same numbers, exactly."""
    if (a.params, a.protocol, a.overrides) != (b.params, b.protocol, b.overrides):
        return False
    for f in dataclasses.fields(a.units):
        if not _same(getattr(a.units, f.name), getattr(b.units, f.name)):
            return False
    if (a.unit_series is None) != (b.unit_series is None):
        return False
    pairs = [
        (a.time_s, b.time_s),
        (a.series, b.series),
        (a.contractions, b.contractions),
        (a.summary, b.summary),
        (a.meta, b.meta),
    ]
    if a.unit_series is not None:
        pairs.append((a.unit_series, b.unit_series))
    return all(_same(x, y) for x, y in pairs)


@dataclass(eq=False)
class Result:
    """Named time series and summaries of one run (one parameter set).

    ``overrides`` are the run's ``--set`` overrides in their canonical form (see
    :func:`nmrun.api.canonical_sets`); a run with overrides is named
    ``<params.name>+set-<8 hex>`` (:attr:`name`). ``source`` is how the run was made (the
    command line or the Python call), written as the file's ``command``. The notebook
    methods (:meth:`save`, :meth:`to_xarray`, :meth:`plot`) live in :mod:`nmrun.api`.
    """

    params: Params
    protocol: Protocol
    units: UnitTable
    time_s: np.ndarray
    series: dict[str, np.ndarray]
    contractions: dict[str, np.ndarray]
    summary: dict[str, float]
    unit_series: dict[str, np.ndarray] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    overrides: tuple[str, ...] = ()
    source: str = ""

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time_s":
            return self.time_s
        return self.series[name]

    @property
    def name(self) -> str:
        """The run's name: the parameter set's, with ``+set-<hash>`` if it has overrides."""
        return run_name(self.params.name, self.overrides)

    def __eq__(self, other: object) -> bool:
        """Same inputs and the same numbers, exactly (NaN equals NaN); ``source`` is
        provenance and not compared."""
        if not isinstance(other, Result):
            return NotImplemented
        return results_equal(self, other)

    __hash__ = None  # type: ignore[assignment]

    def save(self, path: str | Path, force: bool = False) -> Path:
        """Write the results file ``nmrun simulate`` writes (atomically, never over a file
        unless ``force``; per-unit series if the result has them); returns the path."""
        from nmrun.io.results import write_result

        command = self.source or "nmrun Python API: Result.save"
        return write_result(
            Path(path), self, command, force=force, save_units=self.unit_series is not None
        )

    def to_xarray(self) -> Any:
        """An ``xarray.Dataset`` of the run, with the results file's names and units
        (:func:`nmrun.io.results.to_xarray`; needs ``pip install "nmrun[xarray]"``)."""
        from nmrun.io.results import to_xarray

        return to_xarray(self)

    def plot(self, out_dir: str | Path, force: bool = False) -> list[tuple[Path, str]]:
        """Draw the figures ``nmrun plot`` draws for this run into ``out_dir`` (existing
        ones only with ``force``); returns (file, description) of each figure. The run is
        saved to a temporary results file and drawn from it, as ``nmrun plot`` would."""
        import tempfile

        from nmrun.plotting.figures import plot_files

        with tempfile.TemporaryDirectory(prefix="nmrun-plot-") as tmp:
            path = self.save(Path(tmp) / f"{self.name}_{self.protocol.name}.h5")
            return plot_files([path], Path(out_dir), force=force)


def truncated_grid(grid: Grid, n_steps: int) -> Grid:
    """The first ``n_steps`` of a grid: contractions started by then, the last one cut."""
    n_steps = max(0, min(n_steps, grid.n_steps))
    started = grid.contraction_start_s < n_steps * grid.dt_s - 0.5 * grid.dt_s
    start = grid.contraction_start_s[started]
    dur = np.minimum(grid.contraction_duration_s[started], n_steps * grid.dt_s - start)
    return dataclasses.replace(
        grid,
        mode=grid.mode[:n_steps],
        value=grid.value[:n_steps],
        contraction=grid.contraction[:n_steps],
        contraction_start_s=start,
        contraction_duration_s=dur,
        drive=grid.drive[:, :n_steps],
    )


def repeats_of_first(grid: Grid) -> np.ndarray:
    """Indices of the contractions driven exactly like the first (fatigue compares those)."""
    return np.flatnonzero(M.same_drive_as_first(grid.mode, grid.value, grid.contraction))


def summarize(
    grid: Grid,
    time_s: np.ndarray,
    series: dict[str, np.ndarray],
    seg: np.ndarray,
    params: Params | None = None,
    failure_time_s: float = float("nan"),
    repeats: np.ndarray | None = None,
) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """Per-contraction tables and the scalar summary (fatigue metrics of seed Ch. 3, 5, 6;
    measures as in vivo: see :mod:`nmrun.engine.metrics`). ``repeats``: the contractions
    driven like the first (:func:`repeats_of_first` of ``grid``), if already known."""
    contr = {name: seg[:, i].copy() for i, (name, _u) in enumerate(L.SEG_FIELDS)}
    contr["start_s"] = grid.contraction_start_s.copy()
    contr["duration_s"] = grid.contraction_duration_s.copy()
    contr["peak_pct_of_first"], contr["tti_pct"] = M.fatigue_by_contraction_pct(
        contr["peak_torque_Nm"], contr["tti_Nms"], contr["duration_s"]
    )
    torque = series["torque_Nm"]
    s: dict[str, float] = dict.fromkeys(M.SUMMARY_KEYS, float("nan"))
    s["duration_s"] = grid.duration_s
    s["n_contractions"] = float(grid.n_contractions)
    s["peak_torque_Nm"] = (
        float(np.max(contr["peak_torque_Nm"])) if grid.n_contractions else float(np.max(torque))
    )
    if grid.n_contractions:
        p0 = contr["peak_torque_Nm"][0]
        start0, dur0 = grid.contraction_start_s[0], grid.contraction_duration_s[0]
        in0 = (time_s > start0) & (time_s <= start0 + dur0)
        hit = np.flatnonzero(in0 & (torque >= 0.97 * p0))
        if hit.size:
            s["time_to_97pct_peak_s"] = float(time_s[hit[0]] - start0)
        like_first = repeats_of_first(grid) if repeats is None else repeats
        if like_first.size >= 2 and p0 > 0:
            # fatigue compares repeats of one contraction: the last one driven like the first
            s["fatigue_peak_pct"] = float(contr["peak_pct_of_first"][like_first[-1]])
            s["fatigue_tti_pct"] = float(contr["tti_pct"][like_first[-1]])
        if dur0 >= M.MRS_BIN_S:
            s["initial_pcr_depletion_mM_per_s"] = M.initial_pcr_depletion_mM_per_s(
                time_s, series["pcr_mM"], start0
            )
        end_last = float(grid.contraction_start_s[-1] + grid.contraction_duration_s[-1])
        s["kpcr_per_s"] = M.kpcr_per_s(time_s, series["pcr_mM"], end_last)
        s["recovery_ph_min"] = M.lowest_after(time_s, series["ph"], end_last)
        for key, col in (
            ("pi_mM", "end_pi_mM"),
            ("pcr_mM", "end_pcr_mM"),
            ("ph", "end_ph"),
            ("h2po4_mM", "end_h2po4_mM"),
        ):
            s[f"end_exercise_{key}"] = float(contr[col][-1])
    for key in ("pi_mM", "pcr_mM", "ph", "h2po4_mM"):
        s[f"final_{key}"] = float(series[key][-1])
    has_until = bool(np.isfinite(grid.until_fraction).any())
    s["task_failed"] = float(np.isfinite(failure_time_s)) if has_until else float("nan")
    if grid.n_contractions and np.isfinite(failure_time_s):
        s["endurance_time_s"] = failure_time_s - float(grid.contraction_start_s[0])
    if params is not None:
        s["final_pi_above_rest_mM"] = s["final_pi_mM"] - params.metabolism.pi_rest_mM
        s["recovery_acidosis_ph"] = params.metabolism.ph_rest - s["recovery_ph_min"]
    assert tuple(s) == M.SUMMARY_KEYS  # the registry is the summary's layout
    return contr, s


class BatchSimulation:
    """Run many parameter sets (same N) on one protocol in one kernel call."""

    def __init__(self, params: Sequence[Params], protocol: Protocol, save_units: bool = False):
        if not params:
            raise InputError("batch: no parameter sets given")
        ns = {p.motor_pool.n_units for p in params}
        if len(ns) != 1:
            raise InputError(
                f"batch: all parameter sets need the same motor_pool.n_units (got {ns})"
            )
        self.params = list(params)
        self.protocol = protocol
        self.save_units = save_units
        self.grid = compile_grid(protocol)
        self._check_memory()
        self._warn_unreachable_targets()

    def _check_memory(self) -> None:
        """The result arrays of the batch fit :data:`~nmrun.limits.MAX_ALLOC_BYTES`."""
        from nmrun import limits

        g, nb, n = self.grid, len(self.params), self.params[0].motor_pool.n_units
        per_unit = L.NUO * g.n_samples * n * 4 if self.save_units else 0
        need = nb * (L.NS * g.n_samples * 8 + per_unit)
        if need > limits.MAX_ALLOC_BYTES:
            what = f"{nb} run{'s' if nb > 1 else ''} x {g.n_samples} samples" + (
                f" x {n} units x {L.NUO} per-unit series (--save-units)" if per_unit else ""
            )
            raise limits.exceeded(
                f"protocol {self.protocol.name}",
                f"the memory for the results ({what})",
                need,
                "MAX_ALLOC_BYTES",
                "bytes",
            )

    def _warn_unreachable_targets(self) -> None:
        """A target above what the parameter set can produce is a warning, not an error."""
        g = self.grid
        frac = g.value[g.mode == MODE_TARGET_FRACTION]
        nm = g.value[g.mode == MODE_TARGET_NM]
        for p in self.params:
            tmax = predicted_max_torque_Nm(
                p.muscle.fmax_total_N, p.joint.moment_arm_rest_m, p.joint.moment_arm_gain
            )
            worst = max(
                float(frac.max()) * tmax if frac.size else 0.0, float(nm.max()) if nm.size else 0.0
            )
            if worst > MAX_SENSIBLE_TARGET_FRACTION * tmax:
                warnings.warn(
                    f"protocol {self.protocol.name}: target {worst:.1f} N m is above "
                    f"{MAX_SENSIBLE_TARGET_FRACTION:.0%} of the predicted maximum of "
                    f"{p.name} ({tmax:.1f} N m); excitation will saturate at S = 1",
                    UnreachableTargetWarning,
                    stacklevel=3,
                )

    def run(
        self,
        progress: ProgressFn | None = None,
        parallel: bool | None = None,
        chunk_s: float = 5.0,
    ) -> list[Result]:
        grid, dt = self.grid, self.grid.dt_s
        nb, n = len(self.params), self.params[0].motor_pool.n_units
        tables, P, U, G, X = self._setup(dt, grid.metabolic_substeps)
        Z = np.stack([L.ITEM_STATE.initial() for _ in range(nb)])  # torque: set below
        ns_out = grid.n_samples
        # whole-muscle series [item, variable, sample]: each series contiguous, so results are
        # views of this array (no copy)
        ts = np.zeros((nb, L.NS, ns_out))
        # per-unit series [item, variable, sample, unit]: each variable's block is contiguous, so
        # results are views (no second copy of the largest array)
        uo = np.zeros((nb, L.NUO, ns_out if self.save_units else 0, n), dtype=np.float32)
        seg = np.zeros((nb, grid.n_contractions, L.NSEG))
        mode0, value0 = int(grid.mode[0]), float(grid.value[0])
        for b in range(nb):
            f0 = np.array(
                [
                    unit_tendon_force_N(x, k, G[b])
                    for x, k in zip(X[b, L.X_LCE], U[b, L.U_KSEE], strict=True)
                ]
            )
            ft0 = float(f0.sum())
            Z[b, L.Z_TORQUE] = joint_torque_Nm(
                ft0, P[b, L.P_LMA0], P[b, L.P_LMA_GAIN], P[b, L.P_LMA_FMAX]
            )
            target0 = np.nan
            if mode0 == MODE_TARGET_FRACTION:
                target0 = value0 * P[b, L.P_TMAX_EST]
            elif mode0 == MODE_TARGET_NM:
                target0 = value0
            K.write_initial_sample(b, P, U, X, Z, ts, uo, self.save_units, target0, ft0)
            if self.save_units:
                uo[b, L.UO_FORCE, 0] = f0
        use_parallel = nb > 1 if parallel is None else parallel
        advance = K.advance_batch if use_parallel else K.advance_serial
        status = np.zeros(nb, dtype=np.int8)  # written by the kernel
        # the batch kernel makes a scratch set per item on its threads; the serial one
        # steps the items one after another in this one, and so allocates nothing (made
        # here, not by kernel.new_scratch: loading that would import numba's array module)
        kernel_args = (
            (status,) if use_parallel else (status, tuple(np.empty(n) for _ in range(K.N_SCRATCH)))
        )
        chunk = max(grid.stride, int(round(chunk_s / dt)) // grid.stride * grid.stride)
        # batch items go to threads one at a time, not in one static block per thread: a
        # thread slowed by the rest of the machine then does not hold up the others
        previous_chunksize = numba.set_parallel_chunksize(1) if use_parallel else None
        try:
            self._advance(
                advance, kernel_args, grid, dt, chunk, P, G, U, X, Z, ts, uo, seg, tables, progress
            )
        finally:
            if previous_chunksize is not None:
                numba.set_parallel_chunksize(previous_chunksize)
        return self._results(grid, tables, P, Z, ts, uo, seg, ns_out)

    def _setup(
        self, dt: float, substeps: int
    ) -> tuple[list[UnitTable], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Unit tables, packed parameters, geometry and resting state of every item; one
        that cannot be set up raises :class:`UnrunnableParams` naming its parameters."""
        tables, Ps, Us, geoms, Xs = [], [], [], [], []
        for b, p in enumerate(self.params):
            try:
                with np.errstate(all="ignore"):
                    u = derive_units(p)
                    Pb = pack_scalars(p, u, dt, substeps)
                    Ub = pack_units(p, u, dt)
                    g = geometry(p.muscle)
                    Xb = initial_state(p, u, g, Ub[L.U_KSEE])
            except (ValueError, ArithmeticError) as exc:
                raise UnrunnableParams(unrunnable_message(p, exc), b) from None
            tables.append(u)
            Ps.append(Pb)
            Us.append(Ub)
            geoms.append(g)
            Xs.append(Xb)
        return tables, np.stack(Ps), np.stack(Us), np.array(geoms, dtype=np.float64), np.stack(Xs)

    def _advance(
        self,
        advance: Any,
        kernel_args: tuple[Any, ...],
        grid: Grid,
        dt: float,
        chunk: int,
        P: np.ndarray,
        G: np.ndarray,
        U: np.ndarray,
        X: np.ndarray,
        Z: np.ndarray,
        ts: np.ndarray,
        uo: np.ndarray,
        seg: np.ndarray,
        tables: list[UnitTable],
        progress: ProgressFn | None,
    ) -> None:
        """Step the kernel over the grid in chunks (``kernel_args``: its arguments after
        the arrays, see :func:`~nmrun.engine.kernel.advance_serial`); a numerical fault
        raises with the partial trace."""
        drive = grid.drive  # [L.ND, n_steps]: the rows of DRIVE_SPACE
        k0 = 0
        while k0 < grid.n_steps:
            k1 = min(grid.n_steps, k0 + chunk)
            status = advance(
                k0,
                k1,
                dt,
                grid.mode,
                grid.value,
                grid.contraction,
                drive,
                grid.stride,
                P,
                G,
                U,
                X,
                Z,
                ts,
                uo,
                seg,
                self.save_units,
                *kernel_args,
            )
            if (status == L.STATUS_FAULT).any():
                b = int(np.flatnonzero(status == L.STATUS_FAULT)[0])
                step, unit, var = (
                    int(Z[b, i]) for i in (L.Z_FAULT_STEP, L.Z_FAULT_UNIT, L.Z_FAULT_CODE)
                )
                fault = NumericalFault(
                    f"numerical fault in parameter set {self.params[b].name!r} at t = "
                    f"{(step + 1) * dt:.3f} s, unit {unit + 1}: {L.FAULT_VARS[var]} "
                    "became non-finite or left its physical range",
                    (step + 1) * dt,
                    unit + 1,
                    L.FAULT_VARS[var],
                )
                n_ok = complete_samples(step, grid.stride)
                fault.partial = self._results(
                    grid, tables, P, Z, ts, uo, seg, n_ok, only=b, ended_after=step
                )[0]
                fault.partial.summary["partial"] = 1.0
                raise fault
            k0 = k1
            if progress is not None:
                progress(k0 * dt, grid.duration_s)
            if (status == L.STATUS_STOPPED).all():  # every item has reached task failure
                break

    def _results(
        self,
        grid: Grid,
        tables: list[UnitTable],
        P: np.ndarray,
        Z: np.ndarray,
        ts: np.ndarray,
        uo: np.ndarray,
        seg: np.ndarray,
        n_samples: int,
        only: int | None = None,
        ended_after: int | None = None,
    ) -> list[Result]:
        """Results of the batch items; a run that ended early (task failure, or a numerical
        fault: ``ended_after`` steps done) is cut where it ended."""
        results = []
        # the batch shares one grid: its repeats of the first contraction once (~1 ms a run)
        full_repeats = repeats_of_first(grid)
        for b, (p, u) in enumerate(zip(self.params, tables, strict=True)):
            if only is not None and b != only:
                continue
            stop = int(Z[b, L.Z_STOP_STEP])
            g, ns = grid, n_samples
            if stop >= 0:  # task failure: the run ended after step `stop`
                g = truncated_grid(grid, stop + 1)
                ns = min(n_samples, complete_samples(stop + 1, grid.stride))
            elif ended_after is not None:
                g = truncated_grid(grid, ended_after)
            time_s = np.arange(ns) * grid.stride * grid.dt_s
            series = {name: ts[b, i, :ns] for i, (name, _u, _d) in enumerate(L.SERIES)}
            fail_s = float(Z[b, L.Z_FAIL_TIME]) if stop >= 0 else float("nan")
            repeats = full_repeats if g is grid else None  # a cut run finds its own
            contr, summ = summarize(
                g, time_s, series, seg[b, : g.n_contractions], p, fail_s, repeats
            )
            unit_series = None
            if self.save_units:
                unit_series = {
                    name: uo[b, i, :ns] for i, (name, _u, _d) in enumerate(L.UNIT_SERIES)
                }
            results.append(
                Result(
                    params=p,
                    protocol=self.protocol,
                    units=u,
                    time_s=time_s,
                    series=series,
                    contractions=contr,
                    summary=summ,
                    unit_series=unit_series,
                    meta=M.run_meta(series, grid.stride * grid.dt_s, P[b, L.P_TMAX_EST]),
                )
            )
        return results


class Simulation:
    """One parameter set on one protocol (a batch of one, on the calling thread)."""

    def __init__(self, params: Params, protocol: Protocol, save_units: bool = False):
        self._batch = BatchSimulation([params], protocol, save_units=save_units)

    @property
    def grid(self) -> Grid:
        return self._batch.grid

    def run(self, progress: ProgressFn | None = None) -> Result:
        return self._batch.run(progress=progress, parallel=False)[0]
