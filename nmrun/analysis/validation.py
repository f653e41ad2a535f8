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

import numpy as np

# the targets' names are re-exported: callers of the checks keep importing them from here
from nmrun.analysis.targets import (  # noqa: F401
    Target,
    TargetSet,
    default_targets_path,
    format_band,
    inside_band,
    load_targets,
    status_of,
)
from nmrun.engine.metrics import fusion_frequency_Hz, half_max_frequency_Hz, min_unfused_step_Nm
from nmrun.engine.simulation import BatchSimulation, Result
from nmrun.params.loading import InputError, load_params
from nmrun.params.schema import Params
from nmrun.protocol.schema import load_protocol
from nmrun.protocol.steps import flat_steps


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
    freqs = [s.frequency_Hz for s in flat_steps(res.protocol) if s.kind == "stimulate"]
    if len(freqs) != res.contractions["start_s"].size:
        raise InputError(f"protocol {res.protocol.name}: not one stimulate train per contraction")
    return np.asarray(freqs)


def tf_min_unfused_step_Nm(res: Result) -> float:
    """Smallest rise of peak torque between consecutive trains below the fusion frequency
    1/Ca_on (> 0: strictly rising where the model can rise at all)."""
    return min_unfused_step_Nm(
        stimulation_frequencies_Hz(res),
        res.contractions["peak_torque_Nm"],
        fusion_frequency_Hz(res.params.activation.ca_on_ms),
    )


def tf_f50_Hz(res: Result) -> float:
    """f50: stimulation frequency at half of the curve's maximum peak torque."""
    peaks = res.contractions["peak_torque_Nm"]
    return half_max_frequency_Hz(stimulation_frequencies_Hz(res), peaks)


def tf_low_frequency_rel_torque(res: Result) -> float:
    """Mean peak torque at <= 30 Hz as a fraction of the highest train's peak."""
    f = stimulation_frequencies_Hz(res)
    peaks = res.contractions["peak_torque_Nm"]
    return float(np.mean(peaks[f <= 30]) / np.max(peaks))


METRICS: dict[str, Callable[[Result], float]] = {
    "tracking_error_mean_pct": tracking_error_mean_pct,
    "tracking_error_max_pct": tracking_error_max_pct,
    "tf_min_unfused_step_Nm": tf_min_unfused_step_Nm,
    "tf_f50_Hz": tf_f50_Hz,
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
    status: str  # PASS, FAIL, XFAIL, XPASS, REPORT

    @property
    def z(self) -> float:
        """(predicted - mean) / SD; only for published SDs (not for tolerances)."""
        t = self.target
        if t.mean is None or t.sd is None or not math.isfinite(self.predicted):
            return math.nan
        return (self.predicted - t.mean) / t.sd

    @property
    def difference(self) -> float:
        """predicted - reference mean (NaN without a mean)."""
        t = self.target
        return math.nan if t.mean is None else self.predicted - t.mean

    @property
    def passed(self) -> bool:
        """Counts toward the exit code: PASS, XFAIL (a documented finding) and REPORT rows."""
        return self.status in ("PASS", "XFAIL", "REPORT")


RunKey = tuple[str, str]  # (params, protocol) as written in the targets file


def needed_runs(targets: Iterable[Target]) -> list[RunKey]:
    keys: list[RunKey] = []
    for t in targets:
        for p in (t.params, t.compare_to):
            if p is not None and (p, t.protocol) not in keys:
                keys.append((p, t.protocol))
    return keys


def near(base_dir: Path | None) -> Callable[[str], str]:
    """How a targets file's ``params`` and ``protocol`` names are found: a file of that
    name beside the targets file first (``base_dir``), else a path or shipped name."""

    def find(name: str) -> str:
        if base_dir is not None and (base_dir / name).is_file():
            return str(base_dir / name)
        return name

    return find


def run_all(
    keys: Sequence[RunKey],
    sets: Sequence[str] = (),
    overrides: dict[str, Params] | None = None,
    base_dir: Path | None = None,
) -> dict[RunKey, Result]:
    """Run every (params, protocol) pair once, batching parameter sets per protocol."""
    find = near(base_dir)
    by_protocol: dict[str, list[str]] = {}
    for p, pr in keys:
        by_protocol.setdefault(pr, []).append(p)
    out: dict[RunKey, Result] = {}
    for pr_name, pnames in by_protocol.items():
        protocol = load_protocol(find(pr_name))
        params = [(overrides or {}).get(n) or load_params(find(n), list(sets)) for n in pnames]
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
