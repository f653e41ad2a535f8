"""A protocol's steps on the time axis: repeats expanded, start and end times, contractions.

This is the one place that interprets the step kinds and decides what a *contraction*
is: a maximal run of consecutive non-rest steps (:func:`flat_steps`). The integration
grid (:func:`nmrun.protocol.grid.compile_grid`), the torque-frequency analysis, the
figures and ``nmrun protocols`` all read the protocol through :class:`FlatStep`. No
numpy here: ``nmrun protocols list`` reads every shipped protocol through this module
and should not pay for importing it (~75 ms).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from nmrun.protocol.schema import (
    ExcitationStep,
    LeafStep,
    Protocol,
    RestStep,
    StimulateStep,
    TargetStep,
    expand_repeats,
)


@dataclass(frozen=True)
class FlatStep:
    """One step of a protocol, repeats expanded, on the time axis."""

    index: int  # 1-based, in time order
    kind: str  # rest, target, excitation or stimulate
    start_s: float
    end_s: float
    start_level: float  # drive at the start, in `unit` (0 for rest)
    end_level: float  # drive at the end (a ramp's end level)
    unit: str  # "%" (of predicted max torque), "N m", "S", "Hz" or "" for rest
    contraction: int  # 1-based, 0 for rest
    step: LeafStep  # the step as the schema holds it

    @property
    def duration_s(self) -> float:
        return self.step.duration_s

    @property
    def frequency_Hz(self) -> float | None:
        """Stimulation frequency of a ``stimulate`` step; None for the other kinds."""
        return self.step.frequency_Hz if isinstance(self.step, StimulateStep) else None

    @property
    def drive(self) -> str:
        """The drive in words: ``110 % of max``, ``0 -> 50 % of max``, ``S = 1``, ``20 Hz``."""
        v0, v1 = self.start_level, self.end_level
        if self.kind == "rest":
            return "-"
        if isinstance(self.step, StimulateStep):
            st = self.step
            what = (
                f"{st.frequency_Hz:g} Hz"
                if st.pulses_ms is None
                else "pulses at "
                + ", ".join(f"{t:g}" for t in st.pulses_ms[:8])
                + (" ..." if len(st.pulses_ms) > 8 else "")
                + " ms"
            )
            return what if st.intensity == 1.0 else f"{what}, {100 * st.intensity:g} % of units"
        if self.unit == "%":
            rng = f"{v0:g}" if v0 == v1 else f"{v0:g} -> {v1:g}"
            return f"{rng} % of max"
        if self.kind == "excitation":
            return f"S = {v0:g}" if v0 == v1 else f"S {v0:g} -> {v1:g}"
        if v0 == v1:
            return f"{v0:g} {self.unit}"
        return f"{v0:g} -> {v1:g} {self.unit}"


def _drive(step: LeafStep) -> tuple[float, float, str]:
    """(level at the start, level at the end, unit) of one step."""
    if isinstance(step, RestStep):
        return 0.0, 0.0, ""
    if isinstance(step, StimulateStep):
        if step.frequency_Hz is None:
            return 0.0, 0.0, "pulses"
        return float(step.frequency_Hz), float(step.frequency_Hz), "Hz"
    end = step.level if step.end_level is None else step.end_level
    if isinstance(step, ExcitationStep):
        return float(step.level), float(end), "S"
    assert isinstance(step, TargetStep)
    return float(step.level), float(end), "%" if step.unit == "percent_of_max" else "N m"


def flat_steps(protocol: Protocol) -> list[FlatStep]:
    """The protocol's steps (repeats expanded) with start/end times and contractions."""
    out = []
    t = 0.0
    contraction = 0
    previous_rest = True
    for i, s in enumerate(expand_repeats(protocol.steps), start=1):
        if isinstance(s, RestStep):
            previous_rest = True
        else:
            if previous_rest:
                contraction += 1
            previous_rest = False
        v0, v1, unit = _drive(s)
        end = t + float(s.duration_s)
        number = 0 if isinstance(s, RestStep) else contraction
        out.append(FlatStep(i, s.kind, t, end, v0, v1, unit, number, s))
        t = end
    return out


def n_contractions(steps: Sequence[FlatStep]) -> int:
    return max((s.contraction for s in steps), default=0)


def contraction_frequencies(steps: Sequence[FlatStep]) -> list[float | None]:
    """Per contraction: its stimulation frequency in Hz if the contraction consists of
    ``stimulate`` steps at one frequency, else ``None``."""
    by: dict[int, list[FlatStep]] = {}
    for s in steps:
        if s.contraction:
            by.setdefault(s.contraction, []).append(s)
    out: list[float | None] = []
    for k in sorted(by):
        freqs = {s.frequency_Hz for s in by[k]}
        hz = next(iter(freqs)) if len(freqs) == 1 else None
        out.append(
            float(hz) if hz is not None and all(s.kind == "stimulate" for s in by[k]) else None
        )
    return out
