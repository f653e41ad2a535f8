"""A protocol laid on the integration grid: the per-step drive the kernel steps.

The steps themselves, on the time axis, and what a *contraction* is come from
:mod:`nmrun.protocol.steps` (:func:`~nmrun.protocol.steps.flat_steps`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmrun import limits
from nmrun.engine.modes import (
    D_INTENSITY,
    D_UNTIL_FRACTION,
    D_UNTIL_STEPS,
    DRIVE_SPACE,
    MODE_EXCITATION,
    MODE_PULSES,
    MODE_REST,
    MODE_STIMULATE,
    MODE_TARGET_FRACTION,
    MODE_TARGET_NM,
)
from nmrun.errors import InputError
from nmrun.protocol.schema import Protocol, StimulateStep, TargetStep
from nmrun.protocol.steps import flat_steps


@dataclass(frozen=True)
class Grid:
    """A protocol on the integration grid: one entry per time step."""

    dt_s: float
    stride: int  # output sample every `stride` steps
    metabolic_substeps: int  # Pi/pH updated every this many steps
    mode: np.ndarray  # int8 [n_steps]
    value: np.ndarray  # float64 [n_steps]: fraction of max, N m, S or Hz by mode
    contraction: np.ndarray  # int32 [n_steps]: contraction index, -1 in rest
    contraction_start_s: np.ndarray  # float64 [n_contractions]
    contraction_duration_s: np.ndarray  # float64 [n_contractions]
    # float64 [3, n_steps], the rows of DRIVE_SPACE: the fraction of the units a stimulate
    # step reaches (1 otherwise), the task-failure threshold (fraction of the target; NaN:
    # none) and the number of steps below it that end the run (:func:`empty_drive`). One
    # array, so that the kernel takes it as it is.
    drive: np.ndarray

    @property
    def intensity(self) -> np.ndarray:
        return self.drive[D_INTENSITY]

    @property
    def until_fraction(self) -> np.ndarray:
        return self.drive[D_UNTIL_FRACTION]

    @property
    def until_steps(self) -> np.ndarray:
        return self.drive[D_UNTIL_STEPS]

    @property
    def n_steps(self) -> int:
        return int(self.mode.size)

    @property
    def n_samples(self) -> int:
        return self.n_steps // self.stride + 1

    @property
    def duration_s(self) -> float:
        return self.n_steps * self.dt_s

    @property
    def n_contractions(self) -> int:
        return int(self.contraction_start_s.size)


def empty_drive(n_steps: int) -> np.ndarray:
    """A grid's drive rows with nothing in them: every unit reachable, no task failure."""
    drive = np.empty((len(DRIVE_SPACE), n_steps))
    drive[D_INTENSITY] = 1.0
    drive[D_UNTIL_FRACTION] = np.nan
    drive[D_UNTIL_STEPS] = np.nan
    return drive


def n_steps_of_rounded(duration_s: float, dt_s: float) -> int:
    """The nearest number of steps to ``duration_s`` (for durations that need not be steps)."""
    return int(round(duration_s / dt_s))


def n_steps_of(duration_s: float, dt_s: float) -> int:
    n = duration_s / dt_s
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise InputError(f"step duration {duration_s} s is not a multiple of dt_s = {dt_s} s")
    return int(round(n))


def compile_grid(protocol: Protocol, max_steps: int = limits.MAX_TIME_STEPS) -> Grid:
    """Lay the protocol's steps on the dt grid."""
    flat = flat_steps(protocol)
    dt = protocol.dt_s
    counts = [n_steps_of(s.duration_s, dt) for s in flat]
    total = sum(counts)
    if total > max_steps:
        raise InputError(
            f"protocol {protocol.name}: {total} steps exceeds the limit "
            f"MAX_TIME_STEPS = {max_steps}"
        )
    mode = np.full(total, MODE_REST, dtype=np.int8)
    value = np.zeros(total, dtype=np.float64)
    contraction = np.full(total, -1, dtype=np.int32)
    drive = empty_drive(total)
    intensity = drive[D_INTENSITY]
    until_fraction = drive[D_UNTIL_FRACTION]
    until_steps = drive[D_UNTIL_STEPS]
    starts: list[int] = []
    stops: list[int] = []
    i = 0
    for s, n in zip(flat, counts, strict=True):
        sl = slice(i, i + n)
        frac = (np.arange(n) + 0.5) / n
        lev = s.start_level + (s.end_level - s.start_level) * frac
        if s.unit == "%":
            mode[sl], value[sl] = MODE_TARGET_FRACTION, lev / 100.0
        elif s.unit == "N m":
            mode[sl], value[sl] = MODE_TARGET_NM, lev
        elif s.unit == "S":
            mode[sl], value[sl] = MODE_EXCITATION, lev
        elif s.unit == "Hz":
            mode[sl], value[sl] = MODE_STIMULATE, s.start_level
        elif s.unit == "pulses":
            mode[sl] = MODE_PULSES
            assert isinstance(s.step, StimulateStep) and s.step.pulses_ms is not None
            onsets = np.round(np.asarray(s.step.pulses_ms) * 1e-3 / dt).astype(np.int64)
            value[i + onsets] = 1.0  # 1 at the step of a pulse onset, 0 between
        if isinstance(s.step, StimulateStep):
            intensity[sl] = s.step.intensity
        if isinstance(s.step, TargetStep) and s.step.until is not None:
            until_fraction[sl] = s.step.until.below_fraction
            until_steps[sl] = max(1, n_steps_of_rounded(s.step.until.for_s, dt))
        if s.contraction:
            if s.contraction > len(starts):
                starts.append(i)
                stops.append(i)
            contraction[sl] = s.contraction - 1
            stops[-1] = i + n
        i += n
    first, last = np.array(starts, dtype=np.int64), np.array(stops, dtype=np.int64)
    return Grid(
        dt_s=dt,
        stride=int(round(protocol.period_s / dt)),
        metabolic_substeps=int(round(protocol.metabolic_dt_s / dt)),
        mode=mode,
        value=value,
        contraction=contraction,
        contraction_start_s=first * dt,
        contraction_duration_s=(last - first) * dt,
        drive=drive,
    )
