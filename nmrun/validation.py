"""Hypothesis checks: real simulations compared with published mean +/- 1 SD.

Targets live in ``validation/targets.yaml``. Each names a parameter set, a
protocol and a metric; the simulations are shared between targets and run as
batches. A target's ``role`` says whether free parameters may be tuned against
it (``calibration``) or not (``validation``, held out).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from nmrun.config import InputError, data_dir, load_params, load_raw, validate
from nmrun.params import Params
from nmrun.protocol import StimulateStep, _flatten, load_protocol
from nmrun.simulation import BatchSimulation, Result


def default_targets_path() -> Path:
    return data_dir("validation") / "targets.yaml"


class Target(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    id: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str
    params: str = Field(description="parameter set (shipped name or path)")
    protocol: str = Field(description="protocol (shipped name or path)")
    metric: str = Field(description="a Result.summary key or a derived metric (see METRICS)")
    compare_to: str | None = Field(
        default=None, description="second parameter set: the metric is params minus this"
    )
    mean: float | None = None
    sd: float | None = Field(default=None, gt=0)
    lower: float | None = Field(default=None, description="explicit bound (instead of mean +/- sd)")
    upper: float | None = None
    unit: str
    source: str
    role: Literal["calibration", "validation"]
    expected_fail: bool = False
    reason: str | None = None

    @model_validator(mode="after")
    def _band(self) -> Target:
        has_ms = self.mean is not None and self.sd is not None
        has_bound = self.lower is not None or self.upper is not None
        if has_ms == has_bound:
            raise ValueError("give either mean and sd, or an explicit lower/upper bound")
        if (self.mean is None) != (self.sd is None):
            raise ValueError("mean and sd go together")
        if self.lower is not None and self.upper is not None and self.lower >= self.upper:
            raise ValueError("lower must be below upper")
        if self.expected_fail and not self.reason:
            raise ValueError("expected_fail needs a reason (with the measured numbers)")
        return self

    @property
    def band(self) -> tuple[float, float]:
        if self.mean is not None and self.sd is not None:
            return self.mean - self.sd, self.mean + self.sd
        return (
            -math.inf if self.lower is None else self.lower,
            math.inf if self.upper is None else self.upper,
        )


class TargetSet(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    schema_version: Literal[1]
    targets: list[Target] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> TargetSet:
        ids = [t.id for t in self.targets]
        dup = {i for i in ids if ids.count(i) > 1}
        if dup:
            raise ValueError(f"duplicate target ids: {sorted(dup)}")
        return self


def load_targets(path: str | Path | None = None) -> TargetSet:
    p = Path(path) if path is not None else default_targets_path()
    if not p.is_file():
        raise InputError(f"{p}: no such targets file")
    return validate(TargetSet, load_raw(p), p)


# ---------------------------------------------------------------- derived metrics
def _first_contraction_window(res: Result, middle: float = 0.9) -> np.ndarray:
    c = res.contractions
    start, dur = c["start_s"][0], c["duration_s"][0]
    margin = (1 - middle) / 2 * dur
    t = res.time_s
    return (t > start + margin) & (t <= start + dur - margin)


def tracking_error_mean_pct(res: Result) -> float:
    """Mean |T - T_target| / T_target over the middle 90 % of the first contraction, in %."""
    m = _first_contraction_window(res)
    tq, tg = res["torque_Nm"][m], res["target_torque_Nm"][m]
    return float(100 * np.mean(np.abs(tq - tg) / tg))


def tracking_error_max_pct(res: Result) -> float:
    """Largest |T - T_target| / T_target over the middle 90 % of the first contraction, in %."""
    m = _first_contraction_window(res)
    tq, tg = res["torque_Nm"][m], res["target_torque_Nm"][m]
    return float(100 * np.max(np.abs(tq - tg) / tg))


def stimulation_frequencies_Hz(res: Result) -> np.ndarray:
    """Frequency of each contraction of a protocol made of stimulate trains."""
    freqs = [s.frequency_Hz for s in _flatten(res.protocol.steps) if isinstance(s, StimulateStep)]
    if len(freqs) != res.contractions["start_s"].size:
        raise InputError(f"protocol {res.protocol.name}: not one stimulate train per contraction")
    return np.asarray(freqs)


def tf_min_step_Nm(res: Result) -> float:
    """Smallest rise of peak torque between consecutive trains (>= 0: non-decreasing)."""
    peaks = res.contractions["peak_torque_Nm"][np.argsort(stimulation_frequencies_Hz(res))]
    return float(np.min(np.diff(peaks)))


def tf_low_frequency_rel_torque(res: Result) -> float:
    """Mean peak torque at <= 30 Hz as a fraction of the highest train's peak."""
    f = stimulation_frequencies_Hz(res)
    peaks = res.contractions["peak_torque_Nm"]
    return float(np.mean(peaks[f <= 30]) / np.max(peaks))


METRICS: dict[str, Callable[[Result], float]] = {
    "tracking_error_mean_pct": tracking_error_mean_pct,
    "tracking_error_max_pct": tracking_error_max_pct,
    "tf_min_step_Nm": tf_min_step_Nm,
    "tf_low_frequency_rel_torque": tf_low_frequency_rel_torque,
}


def metric_value(res: Result, metric: str) -> float:
    if metric in METRICS:
        return METRICS[metric](res)
    if metric in res.summary:
        return float(res.summary[metric])
    known = sorted(set(res.summary) | set(METRICS))
    raise InputError(f"unknown metric {metric!r} (known: {', '.join(known)})")


# ---------------------------------------------------------------- running checks
@dataclass
class CheckResult:
    target: Target
    predicted: float
    status: str  # PASS, FAIL, XFAIL, XPASS

    @property
    def z(self) -> float:
        t = self.target
        if t.mean is None or t.sd is None or not math.isfinite(self.predicted):
            return math.nan
        return (self.predicted - t.mean) / t.sd

    @property
    def passed(self) -> bool:
        return self.status in ("PASS", "XFAIL")


def status_of(target: Target, predicted: float) -> str:
    lo, hi = target.band
    inside = math.isfinite(predicted) and lo <= predicted <= hi
    if target.expected_fail:
        return "XPASS" if inside else "XFAIL"
    return "PASS" if inside else "FAIL"


RunKey = tuple[str, str]  # (params, protocol) as written in the targets file


def needed_runs(targets: Iterable[Target]) -> list[RunKey]:
    keys: list[RunKey] = []
    for t in targets:
        for p in (t.params, t.compare_to):
            if p is not None and (p, t.protocol) not in keys:
                keys.append((p, t.protocol))
    return keys


def run_all(
    keys: Sequence[RunKey],
    sets: Sequence[str] = (),
    overrides: dict[str, Params] | None = None,
    base_dir: Path | None = None,
) -> dict[RunKey, Result]:
    """Run every (params, protocol) pair once, batching parameter sets per protocol."""

    def find(name: str) -> str:
        if base_dir is not None and (base_dir / name).is_file():
            return str(base_dir / name)
        return name

    by_protocol: dict[str, list[str]] = {}
    for p, pr in keys:
        by_protocol.setdefault(pr, []).append(p)
    out: dict[RunKey, Result] = {}
    for pr_name, pnames in by_protocol.items():
        protocol = load_protocol(find(pr_name))
        params = [
            (overrides or {}).get(n) or load_params(find(n), list(sets)) for n in pnames
        ]
        for n, res in zip(pnames, BatchSimulation(params, protocol).run(), strict=True):
            out[(n, pr_name)] = res
    return out


def evaluate(targets: Sequence[Target], runs: dict[RunKey, Result]) -> list[CheckResult]:
    checks = []
    for t in targets:
        val = metric_value(runs[(t.params, t.protocol)], t.metric)
        if t.compare_to is not None:
            val -= metric_value(runs[(t.compare_to, t.protocol)], t.metric)
        checks.append(CheckResult(t, val, status_of(t, val)))
    return checks


def run_checks(
    target_set: TargetSet,
    only: Sequence[str] = (),
    sets: Sequence[str] = (),
    base_dir: Path | None = None,
) -> tuple[list[CheckResult], dict[RunKey, Result]]:
    targets = list(target_set.targets)
    if only:
        known = {t.id for t in targets}
        missing = [i for i in only if i not in known]
        if missing:
            raise InputError(f"--only: unknown target id(s) {missing} (known: {sorted(known)})")
        targets = [t for t in targets if t.id in only]
    runs = run_all(needed_runs(targets), sets=sets, base_dir=base_dir)
    return evaluate(targets, runs), runs


def format_band(t: Target) -> str:
    if t.mean is not None and t.sd is not None:
        return f"{t.mean:g} +/- {t.sd:g}"
    lo, hi = t.band
    if math.isinf(lo):
        return f"<= {hi:g}"
    if math.isinf(hi):
        return f">= {lo:g}"
    return f"{lo:g} .. {hi:g}"
