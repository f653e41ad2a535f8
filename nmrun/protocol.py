"""Protocols: a YAML list of steps -> a time grid of drive modes and values.

Step kinds (one key per list item)::

    - rest:       {duration_s: 12}                         # no drive (S = 0)
    - target:     {duration_s: 12, level: 110}             # closed loop, % of predicted max
    - target:     {duration_s: 5, level: 0, end_level: 50} # ramp
    - target:     {duration_s: 5, level: 10, unit: Nm}     # absolute torque
    - excitation: {duration_s: 4, level: 1.0}              # open-loop S in [0, 1]
    - stimulate:  {duration_s: 1, frequency_Hz: 20}        # pulse train to every unit
    - repeat:     {count: 6, steps: [...]}

Consecutive non-rest steps form one *contraction*; summaries (peaks, TTIs) are
per contraction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from nmrun.config import InputError, load_raw, resolve, validate

MODE_REST = 0
MODE_TARGET_FRACTION = 1
MODE_TARGET_NM = 2
MODE_EXCITATION = 3
MODE_STIMULATE = 4


class _Step(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    duration_s: float = Field(gt=0, le=1e5)


class RestStep(_Step):
    pass


class TargetStep(_Step):
    level: float = Field(ge=0, le=1000, description="target torque (unit below)")
    end_level: float | None = Field(default=None, ge=0, le=1000, description="ramp end level")
    unit: Literal["percent_of_max", "Nm"] = "percent_of_max"


class ExcitationStep(_Step):
    level: float = Field(ge=0, le=1, description="open-loop excitation S")
    end_level: float | None = Field(default=None, ge=0, le=1)


class StimulateStep(_Step):
    frequency_Hz: float = Field(gt=0, le=500)


class Step(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    rest: RestStep | None = None
    target: TargetStep | None = None
    excitation: ExcitationStep | None = None
    stimulate: StimulateStep | None = None
    repeat: RepeatStep | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Step:
        kinds = [
            k for k in ("rest", "target", "excitation", "stimulate", "repeat") if getattr(self, k)
        ]
        if len(kinds) != 1:
            raise ValueError(
                "each step needs exactly one of rest, target, excitation, stimulate, repeat"
                f" (got {kinds or 'none'})"
            )
        return self


class RepeatStep(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    count: int = Field(ge=1, le=100000)
    steps: list[Step] = Field(min_length=1)


Step.model_rebuild()


class Protocol(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    schema_version: Literal[1]
    name: str = Field(min_length=1, max_length=100)
    description: str = ""
    dt_s: float = Field(default=0.001, gt=0, le=0.005, description="integration step")
    period_s: float = Field(default=0.01, gt=0, le=10, description="output sampling period")
    metabolic_dt_s: float = Field(
        default=0.02,
        gt=0,
        le=0.1,
        description="sub-step of Pi/pH (slow states); a multiple of dt_s; dt_s = every step",
    )
    steps: list[Step] = Field(min_length=1)

    @model_validator(mode="after")
    def _period(self) -> Protocol:
        ratio = self.period_s / self.dt_s
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"period_s must be a positive multiple of dt_s ({self.dt_s})")
        ratio = self.metabolic_dt_s / self.dt_s
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"metabolic_dt_s must be a positive multiple of dt_s ({self.dt_s})")
        for i, step in enumerate(_flatten(self.steps)):
            n = step.duration_s / self.dt_s
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise ValueError(
                    f"step {i + 1} (flattened): duration_s {step.duration_s} is not a multiple "
                    f"of dt_s {self.dt_s}"
                )
        return self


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


def _flatten(steps: list[Step]) -> list[RestStep | TargetStep | ExcitationStep | StimulateStep]:
    out: list = []
    for s in steps:
        if s.repeat is not None:
            inner = _flatten(s.repeat.steps)
            out.extend(inner * s.repeat.count)
        else:
            out.append(s.rest or s.target or s.excitation or s.stimulate)
    return out


def n_steps_of(duration_s: float, dt_s: float) -> int:
    n = duration_s / dt_s
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise InputError(f"step duration {duration_s} s is not a multiple of dt_s = {dt_s} s")
    return int(round(n))


def compile_grid(protocol: Protocol, max_steps: int = 50_000_000) -> Grid:
    """Lay the protocol's steps on the dt grid."""
    flat = _flatten(protocol.steps)
    dt = protocol.dt_s
    counts = [n_steps_of(s.duration_s, dt) for s in flat]
    total = sum(counts)
    if total > max_steps:
        raise InputError(f"protocol {protocol.name}: {total} steps exceeds the limit {max_steps}")
    mode = np.zeros(total, dtype=np.int8)
    value = np.zeros(total, dtype=np.float64)
    i = 0
    for s, n in zip(flat, counts, strict=True):
        sl = slice(i, i + n)
        frac = (np.arange(n) + 0.5) / n
        if isinstance(s, TargetStep):
            end = s.level if s.end_level is None else s.end_level
            lev = s.level + (end - s.level) * frac
            if s.unit == "percent_of_max":
                mode[sl], value[sl] = MODE_TARGET_FRACTION, lev / 100.0
            else:
                mode[sl], value[sl] = MODE_TARGET_NM, lev
        elif isinstance(s, ExcitationStep):
            end = s.level if s.end_level is None else s.end_level
            mode[sl], value[sl] = MODE_EXCITATION, s.level + (end - s.level) * frac
        elif isinstance(s, StimulateStep):
            mode[sl], value[sl] = MODE_STIMULATE, s.frequency_Hz
        i += n
    active = mode != MODE_REST
    edges = np.diff(np.concatenate(([0], active.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    contraction = np.full(total, -1, dtype=np.int32)
    for k, (a, b) in enumerate(zip(starts, stops, strict=True)):
        contraction[a:b] = k
    return Grid(
        dt_s=dt,
        stride=int(round(protocol.period_s / dt)),
        metabolic_substeps=int(round(protocol.metabolic_dt_s / dt)),
        mode=mode,
        value=value,
        contraction=contraction,
        contraction_start_s=starts * dt,
        contraction_duration_s=(stops - starts) * dt,
    )


def load_protocol(name_or_path: str, sets: tuple[str, ...] = ()) -> Protocol:
    """Load and validate a protocol by path or shipped name (``fatigue_6x12``)."""
    from nmrun.config import apply_sets

    path = resolve(name_or_path, "protocols")
    data = apply_sets(load_raw(path), sets, Protocol, path)
    return validate(Protocol, data, path)
