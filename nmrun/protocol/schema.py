"""Protocols: a YAML list of steps -> a time grid of drive modes and values.

Step kinds (one key per list item)::

    - rest:       {duration_s: 12}                         # no drive (S = 0)
    - target:     {duration_s: 12, level: 110}             # closed loop, % of predicted max
    - target:     {duration_s: 5, level: 0, end_level: 50} # ramp
    - target:     {duration_s: 5, level: 10, unit: Nm}     # absolute torque
    - excitation: {duration_s: 4, level: 1.0}              # open-loop S in [0, 1]
    - stimulate:  {duration_s: 1, frequency_Hz: 20}        # pulse train to every unit
    - stimulate:  {duration_s: 0.5, pulses_ms: [0, 10]}    # a doublet (pulse times)
    - stimulate:  {duration_s: 1, frequency_Hz: 20, intensity: 0.5}  # half the units
    - target:     {duration_s: 600, level: 30, until: {below_fraction: 0.9, for_s: 1}}
    - repeat:     {count: 6, steps: [...]}

A step is one model per kind (:data:`Step`, a union discriminated by the key that names
the kind); ``Protocol.steps`` holds those models. Files keep the keyed form above, and
that form is also what a protocol dumps to (every kind key, null but the step's own: the
layout stored in results files since format version 1).

Consecutive non-rest steps form one *contraction*; :func:`nmrun.protocol.steps.flat_steps`
lays the steps on the time axis and numbers the contractions.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    WrapSerializer,
    model_validator,
)
from pydantic_core import PydanticKnownError

from nmrun import limits
from nmrun.params.loading import apply_sets, load_raw, resolve, validate
from nmrun.params.names import Name

KINDS = ("rest", "target", "excitation", "stimulate", "repeat")


class _Kind(BaseModel):
    """One kind of step; written in a protocol as ``- <kind>: {fields}``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    kind: ClassVar[str]

    @model_validator(mode="before")
    @classmethod
    def _unwrap(cls, data: Any) -> Any:
        """``{kind: {fields}}`` as written in a protocol -> ``{fields}``; an unknown key
        is named with the keys this kind allows (a typo ``levle:`` is not reported as
        ``level`` missing)."""
        if isinstance(data, dict) and len(data) == 1 and cls.kind in data:
            data = data[cls.kind]
        if isinstance(data, dict):
            unknown = [str(k) for k in data if k not in cls.model_fields]
            if unknown:
                raise ValueError(
                    f"unknown key {unknown[0]!r} in a {cls.kind} step (allowed: "
                    f"{', '.join(cls.model_fields)})"
                )
        return data


class _Timed(_Kind):
    duration_s: float = Field(gt=0, le=1e5)


class RestStep(_Timed):
    kind: ClassVar[str] = "rest"


class UntilFailure(BaseModel):
    """Task failure: the run ends when the torque stays below ``below_fraction`` of the
    target for ``for_s`` seconds (the step's ``duration_s`` is then its longest length)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    below_fraction: float = Field(gt=0, le=1, description="failure threshold, fraction of target")
    for_s: float = Field(gt=0, le=1e4, description="how long the torque stays below it")


class TargetStep(_Timed):
    kind: ClassVar[str] = "target"
    level: float = Field(ge=0, le=1000, description="target torque (unit below)")
    end_level: float | None = Field(default=None, ge=0, le=1000, description="ramp end level")
    unit: Literal["percent_of_max", "Nm"] = "percent_of_max"
    until: UntilFailure | None = Field(
        default=None, description="end the run at task failure (endurance time in the summary)"
    )


class ExcitationStep(_Timed):
    kind: ClassVar[str] = "excitation"
    level: float = Field(ge=0, le=1, description="open-loop excitation S")
    end_level: float | None = Field(default=None, ge=0, le=1)


MAX_PULSES_PER_STEP = 10_000


class StimulateStep(_Timed):
    """Electrical stimulation: a train at ``frequency_Hz``, or pulses at the times
    ``pulses_ms`` after the step's start (a twitch ``[0]``, a doublet ``[0, 10]``, a
    variable-frequency train), to the fraction ``intensity`` of the units (the largest
    axons first: surface stimulation reaches large motor axons at lower currents)."""

    kind: ClassVar[str] = "stimulate"
    frequency_Hz: float | None = Field(default=None, gt=0, le=500)
    pulses_ms: list[float] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_PULSES_PER_STEP,
        description="pulse onsets after the step's start, ms",
    )
    intensity: float = Field(default=1.0, gt=0, le=1, description="fraction of units stimulated")

    @model_validator(mode="after")
    def _one_pattern(self) -> StimulateStep:
        if (self.frequency_Hz is None) == (self.pulses_ms is None):
            raise ValueError("give frequency_Hz (a train) or pulses_ms (pulse times), not both")
        if self.pulses_ms is not None:
            p = self.pulses_ms
            if any(b <= a for a, b in zip(p, p[1:], strict=False)):
                raise ValueError("pulses_ms must increase strictly")
            if p[0] < 0 or p[-1] >= 1e3 * self.duration_s:
                raise ValueError(
                    f"pulses_ms must lie in [0, {1e3 * self.duration_s:g}) ms, the step's length"
                )
        return self


class RepeatStep(_Kind):
    kind: ClassVar[str] = "repeat"
    count: int = Field(ge=1, le=100000)
    steps: list[Step] = Field(min_length=1)


#: a step that lasts (every kind but ``repeat``)
LeafStep = RestStep | TargetStep | ExcitationStep | StimulateStep


class _StepForm(BaseModel):
    """A step as the keyed YAML form checks it: a malformed item (no kind, two kinds, an
    unknown key) is reported through this model, with the messages protocols have always
    given."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    rest: RestStep | None = None
    target: TargetStep | None = None
    excitation: ExcitationStep | None = None
    stimulate: StimulateStep | None = None
    repeat: RepeatStep | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> _StepForm:
        kinds = [k for k in KINDS if getattr(self, k)]
        if len(kinds) != 1:
            raise ValueError(
                "each step needs exactly one of rest, target, excitation, stimulate, repeat"
                f" (got {kinds or 'none'})"
            )
        return self


def _one_kind(item: Any) -> Any:
    """A list item names exactly one kind: ``{kind: fields}`` (other kinds' keys may be null)."""
    if isinstance(item, _Kind):
        return item
    if not isinstance(item, dict):
        raise PydanticKnownError("model_type", {"class_name": "Step"})
    unknown = [str(k) for k in item if k not in KINDS]
    if unknown:
        raise ValueError(f"unknown step kind {unknown[0]!r} (allowed: {', '.join(KINDS)})")
    kinds = [k for k in KINDS if item.get(k) is not None]
    if len(kinds) != 1:
        _StepForm.model_validate(item)  # reports the malformed item (always raises)
    return {kinds[0]: item[kinds[0]]}


def _kind_of(item: dict[str, Any] | _Kind) -> str:
    return next(iter(item)) if isinstance(item, dict) else item.kind


def _keyed(step: _Kind, serialize: Any) -> dict[str, Any]:
    """A step dumped in the keyed form: every kind key, null but its own."""
    return {k: serialize(step) if k == step.kind else None for k in KINDS}


#: one step of a protocol: a model per kind, discriminated by the key naming the kind
Step = Annotated[
    Annotated[RestStep, Tag("rest")]
    | Annotated[TargetStep, Tag("target")]
    | Annotated[ExcitationStep, Tag("excitation")]
    | Annotated[StimulateStep, Tag("stimulate")]
    | Annotated[RepeatStep, Tag("repeat")],
    Discriminator(_kind_of),
    BeforeValidator(_one_kind),
    WrapSerializer(_keyed),
]

RepeatStep.model_rebuild()
_StepForm.model_rebuild()


def expand_repeats(steps: Sequence[Step]) -> list[LeafStep]:
    """The steps in time order with every ``repeat`` expanded (``grid.flat_steps`` adds
    their times and contraction numbers)."""
    out: list[LeafStep] = []
    for s in steps:
        if isinstance(s, RepeatStep):
            out.extend(expand_repeats(s.steps) * s.count)
        else:
            out.append(s)
    return out


def extent(steps: Sequence[Step]) -> tuple[int, float]:
    """(steps, seconds) of ``steps`` with every ``repeat`` expanded, without expanding them
    (so that a protocol's size is known before :func:`expand_repeats` builds it)."""
    n, dur = 0, 0.0
    for s in steps:
        if isinstance(s, RepeatStep):
            k, d = extent(s.steps)
            n, dur = n + s.count * k, dur + s.count * d
        else:
            n, dur = n + 1, dur + s.duration_s
    return n, dur


class Protocol(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    schema_version: Literal[1]
    name: Name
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
        n_flat, duration = extent(self.steps)
        if n_flat > limits.MAX_PROTOCOL_STEPS:
            raise ValueError(
                f"{n_flat:.4g} steps with every repeat expanded, above the limit "
                f"MAX_PROTOCOL_STEPS = {limits.MAX_PROTOCOL_STEPS}"
            )
        if duration / self.dt_s > limits.MAX_TIME_STEPS:
            raise ValueError(
                f"{duration:g} s at dt_s {self.dt_s:g} s is {duration / self.dt_s:.4g} time "
                f"steps, above the limit MAX_TIME_STEPS = {limits.MAX_TIME_STEPS}"
            )
        if self.period_s > duration * (1 + 1e-9):
            raise ValueError(
                f"period_s ({self.period_s:g} s) is longer than the protocol ({duration:g} s): "
                "the run would keep only its initial sample"
            )
        ratio = self.period_s / self.dt_s
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"period_s must be a positive multiple of dt_s ({self.dt_s})")
        ratio = self.metabolic_dt_s / self.dt_s
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"metabolic_dt_s must be a positive multiple of dt_s ({self.dt_s})")
        for i, step in enumerate(expand_repeats(self.steps)):
            hz = getattr(step, "frequency_Hz", None)
            if hz is not None and hz * self.dt_s > 1 + 1e-9:
                raise ValueError(
                    f"step {i + 1} (flattened): stimulate frequency_Hz {hz:g} needs dt_s <= "
                    f"{1 / hz:.4g} s (at most one pulse per time step; dt_s is {self.dt_s:g} s)"
                )
            n = step.duration_s / self.dt_s
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise ValueError(
                    f"step {i + 1} (flattened): duration_s {step.duration_s} is not a multiple "
                    f"of dt_s {self.dt_s}"
                )
        return self


def load_protocol(name_or_path: str, sets: tuple[str, ...] = ()) -> Protocol:
    """Load and validate a protocol by path or shipped name (``fatigue_6x12``)."""
    path = resolve(name_or_path, "protocols")
    data = apply_sets(load_raw(path), sets, Protocol, path)
    return validate(Protocol, data, path)
