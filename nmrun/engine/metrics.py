"""Measures of a run that are compared with in vivo data, as the data were measured.

Pure functions of time series (numpy arrays), so that the summary, the validation
checks and the tests compute each quantity in one way:

* ``initial_pcr_depletion_mM_per_s``: PCr fall over the first 4 s of a contraction,
  the first ³¹P-MRS spectrum at the seed's 4 s time resolution (Ch. 5-6), compared
  with the printed maximum initial depletion rates Dep_max (App. E 1.189, App. F
  0.9944 mM/s).
* ``kpcr_per_s``: the rate constant of a three-parameter monoexponential fitted to
  PCr recovery averaged over 4 s bins, as kPCr is measured in vivo (Ch. 4-6;
  Lanza et al. 0.036 /s, the seed's model 0.044 /s).
* ``half_max_frequency_Hz`` (f50) and ``min_unfused_step_Nm`` of a torque-frequency
  curve (Ch. 4 Fig. 4.4, Ch. 6 Fig. 6.2).
* ``fatigue_by_contraction_pct``: TTI and peak fatigue of every contraction
  (Ch. 3 defines H2/H3 with the TTI; Ch. 5-6 report peak torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SummaryKey:
    """One scalar of ``Result.summary``: its unit, meaning, and the contractions it needs
    (NaN when the protocol has fewer)."""

    name: str
    unit: str
    description: str
    min_contractions: int = 0


#: Every key of ``Result.summary``, in order (the summary has exactly these).
SUMMARY: tuple[SummaryKey, ...] = (
    SummaryKey("duration_s", "s", "simulated duration"),
    SummaryKey("n_contractions", "1", "number of contractions (runs of non-rest steps)"),
    SummaryKey("peak_torque_Nm", "N m", "largest contraction peak (whole run if none)"),
    SummaryKey(
        "fatigue_tti_pct",
        "%",
        "TTI of the last contraction driven like the first / (first peak x its duration), "
        "seed Ch. 3 H2/H3; NaN unless >= 2 such repeats",
        2,
    ),
    SummaryKey(
        "fatigue_peak_pct",
        "%",
        "peak of the last contraction driven like the first / first peak, seed Ch. 5-6",
        2,
    ),
    SummaryKey("time_to_97pct_peak_s", "s", "from contraction 1's start to 97 % of its peak", 1),
    SummaryKey(
        "initial_pcr_depletion_mM_per_s",
        "mM/s",
        "PCr fall over the first 4 s of contraction 1 / 4 s",
        1,
    ),
    SummaryKey(
        "kpcr_per_s",
        "1/s",
        "monoexponential PCr recovery rate after the last "
        "contraction (4 s bins, >= 60 s of recovery)",
        1,
    ),
    SummaryKey("recovery_ph_min", "1", "lowest pH after the last contraction", 1),
    SummaryKey("end_exercise_pi_mM", "mM", "Pi at the last contraction's end", 1),
    SummaryKey("end_exercise_pcr_mM", "mM", "PCr at the last contraction's end", 1),
    SummaryKey("end_exercise_ph", "1", "pH at the last contraction's end", 1),
    SummaryKey("end_exercise_h2po4_mM", "mM", "H2PO4 at the last contraction's end", 1),
    SummaryKey(
        "task_failed",
        "1",
        "1 if a step's task-failure criterion (until:) ended the run, 0 if not; NaN without one",
    ),
    SummaryKey(
        "endurance_time_s",
        "s",
        "from the first contraction's start to the onset of task failure (NaN: no failure)",
        1,
    ),
    SummaryKey("final_pi_mM", "mM", "Pi at the end of the run"),
    SummaryKey("final_pcr_mM", "mM", "PCr at the end of the run"),
    SummaryKey("final_ph", "1", "pH at the end of the run"),
    SummaryKey("final_h2po4_mM", "mM", "H2PO4 at the end of the run"),
    SummaryKey("final_pi_above_rest_mM", "mM", "Pi at the end of the run minus Pi_rest"),
    SummaryKey(
        "recovery_acidosis_ph", "1", "pH_rest minus the lowest pH after the last contraction", 1
    ),
)
SUMMARY_KEYS: tuple[str, ...] = tuple(k.name for k in SUMMARY)
SUMMARY_UNITS: dict[str, str] = {k.name: k.unit for k in SUMMARY}
#: Other scalars stored beside the summary (``Result.meta``) and ``partial`` of a faulted run
META_UNITS: dict[str, str] = {
    "predicted_max_torque_Nm": "N m",
    "partial": "1",
    "ph_out_of_range_s": "s",
}
#: the intracellular pH a run is expected to stay within; time outside it is flagged
#: (``Result.meta["ph_out_of_range_s"]``, a warning of ``nmrun simulate``)
PH_RANGE = (6.0, 7.5)


def time_outside_s(values: np.ndarray, period_s: float, lo: float, hi: float) -> float:
    """Time a sampled series spends outside [lo, hi] (samples outside x period)."""
    v = np.asarray(values)
    return float(np.count_nonzero((v < lo) | (v > hi)) * period_s)


def run_meta(
    series: dict[str, np.ndarray], period_s: float, predicted_max_torque_Nm: float
) -> dict[str, float]:
    """What every engine attaches to a result besides its summary (the same keys in every
    engine's results file): the predicted maximum torque and the time pH left PH_RANGE."""
    return {
        "predicted_max_torque_Nm": float(predicted_max_torque_Nm),
        "ph_out_of_range_s": time_outside_s(series["ph"], period_s, *PH_RANGE),
    }


MRS_BIN_S = 4.0  # seed Ch. 5-6: 31P spectra "with 4s time resolution"
MIN_RECOVERY_FOR_KPCR_S = 60.0  # 15 spectra: fewer do not pin a monoexponential down


def initial_pcr_depletion_mM_per_s(
    time_s: np.ndarray, pcr_mM: np.ndarray, start_s: float, window_s: float = MRS_BIN_S
) -> float:
    """(PCr(start) - PCr(start + window)) / window: the initial rate of PCr depletion."""
    if window_s <= 0 or start_s + window_s > time_s[-1] + 1e-9:
        return math.nan
    p0, p1 = np.interp([start_s, start_s + window_s], time_s, pcr_mM)
    return float((p0 - p1) / window_s)


def bin_means(
    time_s: np.ndarray, values: np.ndarray, start_s: float, bin_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Means of ``values`` over consecutive bins from ``start_s`` (time-averaged spectra).

    Returns (bin centre times relative to ``start_s``, bin means); only whole bins.
    """
    n_bins = int(math.floor((time_s[-1] - start_s) / bin_s + 1e-9))
    centres = (np.arange(n_bins) + 0.5) * bin_s
    means = np.empty(n_bins)
    for j in range(n_bins):
        a, b = start_s + j * bin_s, start_s + (j + 1) * bin_s
        m = (time_s > a) & (time_s <= b)
        means[j] = (
            float(np.mean(values[m]))
            if m.any()
            else float(np.interp(a + bin_s / 2, time_s, values))
        )
    return centres, means


def monoexponential_rate_per_s(
    t_s: np.ndarray, y: np.ndarray, k_min: float = 1e-4, k_max: float = 10.0
) -> float:
    """Rate k of the least-squares fit ``y = a + b (1 - exp(-k t))`` (three parameters).

    For a given k the model is linear in (a, b), so only k is searched: a log grid,
    then golden-section refinement. NaN if the best k lies on the search bound.
    """
    t = np.asarray(t_s, dtype=float)
    yy = np.asarray(y, dtype=float)
    if t.size < 4 or not np.all(np.isfinite(yy)):
        return math.nan

    def sse(log_k: float) -> float:
        design = np.column_stack([np.ones_like(t), 1.0 - np.exp(-math.exp(log_k) * t)])
        coef, *_ = np.linalg.lstsq(design, yy, rcond=None)
        r = yy - design @ coef
        return float(r @ r)

    grid = np.linspace(math.log(k_min), math.log(k_max), 241)
    values = [sse(g) for g in grid]
    i = int(np.argmin(values))
    if i in (0, grid.size - 1):
        return math.nan
    a, b = grid[i - 1], grid[i + 1]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = sse(c), sse(d)
    for _ in range(80):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = sse(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = sse(d)
    return math.exp((a + b) / 2.0)


def kpcr_per_s(
    time_s: np.ndarray, pcr_mM: np.ndarray, recovery_start_s: float, bin_s: float = MRS_BIN_S
) -> float:
    """kPCr: monoexponential rate of PCr recovery from ``recovery_start_s`` to the end of
    the run, fitted to 4 s time-averaged bins as to in vivo spectra. NaN if the
    recovery is shorter than 60 s."""
    if time_s[-1] - recovery_start_s < MIN_RECOVERY_FOR_KPCR_S:
        return math.nan
    t, y = bin_means(time_s, pcr_mM, recovery_start_s, bin_s)
    return monoexponential_rate_per_s(t, y)


def fusion_frequency_Hz(ca_on_ms: float) -> float:
    """Above 1/Ca_on every pulse train keeps Stim = 1: activation is fully fused."""
    return 1e3 / ca_on_ms


def min_unfused_step_Nm(
    frequency_Hz: np.ndarray, peak_torque_Nm: np.ndarray, fusion_Hz: float
) -> float:
    """Smallest rise of peak torque between consecutive trains below the fusion frequency
    (> 0: strictly rising over the unfused range). NaN if fewer than two unfused trains."""
    order = np.argsort(frequency_Hz)
    f, pk = np.asarray(frequency_Hz)[order], np.asarray(peak_torque_Nm)[order]
    keep = f < fusion_Hz
    if keep.sum() < 2:
        return math.nan
    return float(np.min(np.diff(pk[keep])))


def half_max_frequency_Hz(frequency_Hz: np.ndarray, peak_torque_Nm: np.ndarray) -> float:
    """f50: the frequency at which peak torque first reaches half of the curve's maximum,
    linear between trains. NaN if the lowest train already reaches it (not bracketed)."""
    order = np.argsort(frequency_Hz)
    f, pk = np.asarray(frequency_Hz, dtype=float)[order], np.asarray(peak_torque_Nm)[order]
    half = 0.5 * float(np.max(pk))
    above = np.flatnonzero(pk >= half)
    i = int(above[0])
    if i == 0:
        return math.nan
    f0, f1, p0, p1 = f[i - 1], f[i], pk[i - 1], pk[i]
    return float(f0 + (half - p0) * (f1 - f0) / (p1 - p0))


def fatigue_by_contraction_pct(
    peak_torque_Nm: np.ndarray, tti_Nms: np.ndarray, duration_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per contraction: peak as % of the first peak, and TTI as % of (first peak x duration)
    (Ch. 3's baseline TTI is the first peak times 12 s)."""
    p0 = float(peak_torque_Nm[0]) if peak_torque_Nm.size else math.nan
    if not p0 > 0:
        nan = np.full(peak_torque_Nm.shape, math.nan)
        return nan, nan.copy()
    return 100.0 * peak_torque_Nm / p0, 100.0 * tti_Nms / (p0 * duration_s)


def contraction_slices(contraction: np.ndarray) -> list[slice]:
    """Each contraction's steps as a slice of the grid. A contraction is one run of
    consecutive steps (:func:`nmrun.protocol.steps.flat_steps`), numbered 0, 1, ... in
    time; -1 marks rest."""
    if contraction.size == 0:
        return []
    edges = np.flatnonzero(np.diff(contraction)) + 1
    starts = np.concatenate(([0], edges)).astype(np.int64)
    stops = np.concatenate((edges, [contraction.size])).astype(np.int64)
    driven = contraction[starts] >= 0
    starts, stops = starts[driven], stops[driven]
    if not np.array_equal(contraction[starts], np.arange(starts.size)):
        raise ValueError("contractions must be numbered 0, 1, ... in runs of consecutive steps")
    return [slice(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def same_drive_as_first(mode: np.ndarray, value: np.ndarray, contraction: np.ndarray) -> np.ndarray:
    """Per contraction: is it driven exactly like the first one (same modes and values at
    every step, same length)? Fatigue metrics compare such repeats only: the trains of a
    torque-frequency protocol, or MVC probes among submaximal contractions, are not
    repeats of one another."""
    slices = contraction_slices(contraction)
    if not slices:
        return np.zeros(0, dtype=bool)
    ref_mode, ref_value = mode[slices[0]], value[slices[0]]
    return np.array(
        [np.array_equal(mode[s], ref_mode) and np.array_equal(value[s], ref_value) for s in slices],
        dtype=bool,
    )


def lowest_after(time_s: np.ndarray, values: np.ndarray, after_s: float) -> float:
    """Minimum of a series after ``after_s`` (NaN if nothing follows)."""
    m = time_s > after_s
    return float(np.min(values[m])) if m.any() else math.nan
