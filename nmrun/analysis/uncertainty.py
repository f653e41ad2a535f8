"""Predictions with their uncertainty: every check over the plausible range of the free
parameters (``nmrun validate --uncertainty``).

``validation/uncertainty.yaml`` declares, once, every free parameter (a value not printed
in the seed, or fitted by ``nmrun calibrate``) with its literature range, unit and source,
the parameter sets it applies to, the ties that keep derived values consistent, and what
is deliberately not varied. The checks' protocols are run over a Saltelli design of those
ranges (SALib's Sobol' sequence) through the sweep machinery (batches on local workers or
a dask cluster, the resumable store of :mod:`nmrun.io.sweeps`); each check then gets

* the 5-50-95 % prediction interval over the independent points of the design,
* the share of those points inside the check's pass band (mean +/- 1 SD, the tolerance,
  or the bound), and
* the first-order and total Sobol' indices of the free parameters for that check.

One module (about 520 lines) because the spec, the design, the per-check summaries and
the flags are one pipeline whose pieces share the spec's parameter table; the store and
the report are in :mod:`nmrun.io.uncertainty`, the figure in :mod:`nmrun.plotting`.

Nothing here changes a parameter value, a target or a check's status: the table says
where the shipped PASS (or XFAIL) holds across the plausible range.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field, model_validator

from nmrun.analysis.jobs import RunOptions
from nmrun.analysis.sweep.evaluate import BatchOutput, check_rows
from nmrun.analysis.sweep.plan import MetricIndices, Plan, SobolSettings, SpecModel
from nmrun.analysis.validation import CheckResult, RunKey, Target, evaluate, inside_band, near
from nmrun.errors import InputError
from nmrun.params import paths
from nmrun.params.loading import (
    data_dir,
    dump_yaml,
    load_params,
    load_raw,
    validate,
    validate_dump,
)
from nmrun.params.schema import Params
from nmrun.protocol.schema import Protocol, load_protocol

SPEC_NAME = "uncertainty.yaml"
#: a PASS with fewer samples than this inside its band holds only in a narrow slice
NARROW_BELOW = 0.5
#: a PASS with at least this share inside its band holds across the plausible range
ROBUST_FROM = 0.9
TOP = 3


def repeated(items: Iterable[str]) -> list[str]:
    """The items that occur more than once, sorted."""
    seen = list(items)
    return sorted({x for x in seen if seen.count(x) > 1})


class FreeParameter(SpecModel):
    """One free parameter: its literature range, where it applies, where it comes from."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=60)
    path: str = Field(description="dotted parameter path")
    sets: list[str] = Field(min_length=1, description="parameter-set names it applies to")
    lower: float
    upper: float
    scale: Literal["linear", "log"] = "linear"
    unit: str
    how_set: Literal["calibrated", "literature", "free"] = Field(
        description="as docs/model.md 'Free parameters': fitted, a literature value, or free "
        "and unfitted"
    )
    source: str = Field(min_length=1, description="where the value comes from")
    range_source: str = Field(min_length=1, description="where the range comes from")
    assumed: bool = Field(
        default=False, description="the docs give no range: the range is nmrun's assumption"
    )

    @model_validator(mode="after")
    def _range(self) -> FreeParameter:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)):
            raise ValueError("lower and upper must be finite")
        if self.lower >= self.upper:
            raise ValueError(f"lower ({self.lower}) must be below upper ({self.upper})")
        if self.scale == "log" and self.lower <= 0:
            raise ValueError("scale log needs lower > 0")
        return self

    @property
    def salib_dist(self) -> str:
        return "logunif" if self.scale == "log" else "unif"


class Tie(SpecModel):
    """A derived value that follows the sampled ones (not sampled itself)."""

    path: Literal["muscle.mtu_length_m"]
    rule: Literal["mtu_at_optimum"] = Field(
        description="l_mt moves with lce_opt cos(pen) + l_slack (1 + strain sqrt(cos(pen))), "
        "so that lce = lce_opt at full activation stays true (docs/model.md Step 4)"
    )
    source: str


class NotVaried(SpecModel):
    path: str
    reason: str


class UncertaintySpec(SpecModel):
    schema_version: Literal[1]
    description: str = ""
    seed: int = Field(default=2012, ge=0, le=2**32 - 1)
    parameters: list[FreeParameter] = Field(min_length=1)
    ties: list[Tie] = Field(default_factory=list)
    not_varied: list[NotVaried] = Field(default_factory=list)

    @model_validator(mode="after")
    def _unique(self) -> UncertaintySpec:
        dup = repeated(p.name for p in self.parameters)
        if dup:
            raise ValueError(f"parameter name listed twice: {', '.join(dup)}")
        seen: set[tuple[str, str]] = set()
        for p in self.parameters:
            for s in p.sets:
                if (p.path, s) in seen:
                    raise ValueError(f"{p.path} is varied twice for set {s}")
                seen.add((p.path, s))
        return self


def spec_path_for(targets: Path | None) -> Path:
    """``uncertainty.yaml`` beside the targets file (the shipped one by default)."""
    if targets is not None:
        return Path(targets).parent / SPEC_NAME
    return data_dir("validation") / SPEC_NAME


def load_uncertainty_spec(path: Path) -> UncertaintySpec:
    if not Path(path).is_file():
        raise InputError(f"{path}: no such uncertainty spec (needed by --uncertainty)")
    return validate(UncertaintySpec, load_raw(Path(path)), path)


# ------------------------------------------------------------------ the parameter sets


def mtu_at_optimum_m(muscle: dict[str, Any]) -> float:
    """l_mt at which lce = lce_opt at full activation (docs/model.md Step 4, Geometry)."""
    cos_pen = math.cos(math.radians(muscle["pennation_opt_deg"]))
    slack = muscle["tendon_slack_m"]
    return (
        muscle["lce_opt_m"] * cos_pen
        + slack
        + muscle["tendon_strain_at_fmax"] * slack * math.sqrt(cos_pen)
    )


@dataclass
class ChecksEvaluator:
    """Runs the checks for each row of free-parameter values (picklable).

    ``bases`` are the resolved parameter sets by the name the targets give them; a free
    parameter applies to the sets whose resolved ``name`` it lists. A tied MTU length
    keeps its shipped offset from :func:`mtu_at_optimum_m` (so the shipped value is
    reproduced exactly at the shipped free values).
    """

    bases: dict[str, dict[str, Any]]  # Params.model_dump() of each (validate_dump relies on it)
    factors: tuple[tuple[str, str, tuple[str, ...]], ...]  # (name, path, set names)
    tie_mtu: bool
    protocols: dict[str, Protocol]
    targets: tuple[Target, ...]
    source: str = "uncertainty"
    parallel: bool | None = None

    def make_params(self, row: Sequence[float], index: int | None = None) -> dict[str, Params]:
        out = {}
        for key, base in self.bases.items():
            values = [
                (path, float(v))
                for (_n, path, sets), v in zip(self.factors, row, strict=True)
                if base["name"] in sets
            ]
            data = paths.with_values(base, values)
            if self.tie_mtu:
                m0, m1 = base["muscle"], data["muscle"]
                m1["mtu_length_m"] = m0["mtu_length_m"] + (
                    mtu_at_optimum_m(m1) - mtu_at_optimum_m(m0)
                )
            where = f"{self.source}: {key}" + ("" if index is None else f", sample {index}")
            out[key] = validate_dump(Params, data, where)
        return out

    def check(self, X: np.ndarray) -> None:
        """Every row's parameter sets validated (InputError naming the values) before runs."""
        check_rows(self.make_params, X, [f[0] for f in self.factors])

    def __call__(self, X: np.ndarray) -> BatchOutput:
        from nmrun.analysis.jobs import run_jobs

        keys = run_keys(self.targets)
        jobs = []
        for i, row in enumerate(X):
            sets = self.make_params(row)
            jobs += [((i, p, pr), sets[p], pr) for p, pr in keys]
        results, faults = run_jobs(jobs, self.protocols, self.parallel)
        n, m = len(X), len(self.targets)
        values = np.full((n, m), np.nan)
        failed = np.zeros(n, dtype=bool)
        msgs: dict[int, str] = {}
        for (i, _p, _pr), msg in faults.items():
            failed[i] = True
            msgs.setdefault(i, msg)
        for i in range(n):
            runs = {(p, pr): results[(i, p, pr)] for p, pr in keys if (i, p, pr) in results}
            for j, t in enumerate(self.targets):
                values[i, j] = check_value(t, runs)
        return BatchOutput(values, failed, msgs)


def run_keys(targets: Sequence[Target]) -> list[RunKey]:
    from nmrun.analysis.validation import needed_runs

    return needed_runs(targets)


def check_value(target: Target, runs: dict[RunKey, Any]) -> float:
    """The check's predicted value from these runs; NaN if a run is missing (a numerical
    fault) or the metric cannot be computed from it."""
    try:
        v = evaluate([target], runs)[0].predicted
    except (KeyError, InputError, ValueError, ZeroDivisionError, FloatingPointError):
        return math.nan
    return float(v) if math.isfinite(v) else math.nan


# ------------------------------------------------------------------ results


@dataclass
class CheckUncertainty:
    """One check over the plausible range of the free parameters."""

    target: Target
    status: str  # the shipped status (unchanged)
    predicted: float  # the shipped prediction
    q05: float
    q50: float
    q95: float
    share_in_band: float  # NaN for a report row
    n_points: int  # independent points with a finite value
    n_nonfinite: int  # independent points without one (fault, metric undefined)
    names: list[str]
    S1: np.ndarray
    S1_conf: np.ndarray
    ST: np.ndarray
    ST_conf: np.ndarray
    n_used: int  # design points the indices were computed from

    @property
    def top(self) -> list[str]:
        """The free parameters with the largest total index (at most three, ST > 0.01)."""
        st = np.nan_to_num(self.ST, nan=-np.inf)
        order = np.argsort(-st, kind="stable")
        return [self.names[i] for i in order[:TOP] if st[i] > 0.01]

    @property
    def flag(self) -> str:
        """``NARROW``: a PASS with fewer than half of the plausible range inside its band;
        ``robust``: a PASS with at least 90 %; ``mostly passes``: an XFAIL that passes in
        more than half of it."""
        s = self.share_in_band
        if not math.isfinite(s):
            return ""
        if self.status == "PASS":
            if s < NARROW_BELOW:
                return "NARROW"
            return "robust" if s >= ROBUST_FROM else "partial"
        if self.status == "XFAIL" and s > NARROW_BELOW:
            return "mostly passes"
        return ""


@dataclass
class Uncertainty:
    spec: UncertaintySpec
    spec_path: Path
    N: int
    seed: int
    X: np.ndarray  # [n_points, d]
    Y: np.ndarray  # [n_points, n_checks]
    independent: np.ndarray  # row indices of the A and B matrices
    checks: list[CheckUncertainty]
    store: Path
    n_run: int
    failed: np.ndarray
    messages: dict[int, str] = field(default_factory=dict)
    wall_s: float = 0.0
    where: str = ""  # in-process, N worker processes, or the dask scheduler

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.spec.parameters]

    narrow_below = NARROW_BELOW  # the flags' thresholds, written with the report
    robust_from = ROBUST_FROM


def independent_rows(n: int, d: int) -> np.ndarray:
    """Rows of the A and B matrices in SALib's Saltelli layout (blocks of d + 2 rows:
    A_j, AB_1j ... AB_dj, B_j): 2N independent points of the input distribution."""
    starts = np.arange(0, n - n % (d + 2), d + 2)
    return np.sort(np.concatenate([starts, starts + d + 1]))


def varies(y: np.ndarray) -> bool:
    """The design's output is not constant (else its Sobol' indices are undefined: 0/0)."""
    fin = np.asarray(y, dtype=float)
    fin = fin[np.isfinite(fin)]
    return fin.size > 1 and float(np.ptp(fin)) > 1e-9 * max(1.0, float(np.max(np.abs(fin))))


def summarize(
    checks: Sequence[CheckResult],
    names: Sequence[str],
    Y: dict[str, np.ndarray],
    indices: dict[str, MetricIndices],
    rows: np.ndarray,
) -> list[CheckUncertainty]:
    """Intervals, band shares and Sobol' indices of each check (metric = target id)."""
    out = []
    d = len(names)
    for c in checks:
        t = c.target
        y = np.asarray(Y[t.id], dtype=float)[rows]
        fin = y[np.isfinite(y)]
        q = np.quantile(fin, [0.05, 0.5, 0.95]) if fin.size else np.full(3, np.nan)
        share = math.nan
        if t.role != "report" and fin.size:
            share = float(np.mean([inside_band(t, float(v)) for v in fin]))
        mi = indices.get(t.id)
        vals = mi.values if mi is not None and varies(Y[t.id]) else {}
        nan = np.full(d, np.nan)
        out.append(
            CheckUncertainty(
                target=t,
                status=c.status,
                predicted=c.predicted,
                q05=float(q[0]),
                q50=float(q[1]),
                q95=float(q[2]),
                share_in_band=share,
                n_points=int(fin.size),
                n_nonfinite=int(y.size - fin.size),
                names=list(names),
                S1=np.asarray(vals.get("S1", nan), dtype=float),
                S1_conf=np.asarray(vals.get("S1_conf", nan), dtype=float),
                ST=np.asarray(vals.get("ST", nan), dtype=float),
                ST_conf=np.asarray(vals.get("ST_conf", nan), dtype=float),
                n_used=mi.n_used if mi is not None else 0,
            )
        )
    return out


def _h5_name(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", key).strip("_") or "x"


def build(
    checks: Sequence[CheckResult],
    spec: UncertaintySpec,
    spec_path: Path,
    N: int,
    seed: int | None = None,
    base_dir: Path | None = None,
) -> tuple[Plan, ChecksEvaluator]:
    """The Saltelli plan (metrics = target ids) and the evaluator of these checks.

    Every free parameter must be a real field, inside the schema's bounds over its whole
    range, of every listed set that a check uses (InputError otherwise).
    """
    from nmrun.analysis.sweep.plan import plan_from_problem
    from nmrun.analysis.sweep.spec import check_path

    targets = tuple(c.target for c in checks)
    find = near(base_dir)
    keys = run_keys(targets)
    bases: dict[str, Params] = {}
    for p, _pr in keys:
        if p not in bases:
            bases[p] = load_params(find(p))
    protocols = {pr: load_protocol(find(pr)) for _p, pr in keys}
    for fp in spec.parameters:
        for key, base in bases.items():
            if base.name in fp.sets:
                check_path(fp.path, [fp.lower, fp.upper], base, f"{spec_path} ({key})", fp.name)
    used = {b.name for b in bases.values()}
    if not any(set(fp.sets) & used for fp in spec.parameters):
        raise InputError(
            f"{spec_path}: no free parameter applies to the checked sets ({', '.join(used)})"
        )
    ev = ChecksEvaluator(
        bases={k: b.model_dump() for k, b in bases.items()},
        factors=tuple((fp.name, fp.path, tuple(fp.sets)) for fp in spec.parameters),
        tie_mtu=any(t.rule == "mtu_at_optimum" for t in spec.ties),
        protocols=protocols,
        targets=targets,
        source=str(spec_path),
    )
    seed = spec.seed if seed is None else seed
    record = {
        "uncertainty": spec.model_dump(mode="json"),
        "N": N,
        "seed": seed,
        "targets": [t.model_dump(mode="json") for t in targets],
    }
    config = {f"params_{_h5_name(k)}": dump_yaml(b) for k, b in bases.items()}
    config |= {f"protocol_{_h5_name(k)}": dump_yaml(p) for k, p in protocols.items()}
    plan = plan_from_problem(
        names=[fp.name for fp in spec.parameters],
        bounds=[[fp.lower, fp.upper] for fp in spec.parameters],
        dists=[fp.salib_dist for fp in spec.parameters],
        metrics=[t.id for t in targets],
        method="sobol",
        settings=SobolSettings(N=N),
        seed=seed,
        batch_size=len(spec.parameters) + 2,  # one Saltelli block per batch
        spec_yaml=yaml.safe_dump(record, sort_keys=False),
        label=f"validate --uncertainty: {len(targets)} checks, {len(spec.parameters)} "
        "free parameters",
    )
    return replace(plan, config_yaml=config), ev


@dataclass
class Design:
    """What the summary needs of a run design (a fresh :class:`SweepOutcome` or a stored one)."""

    X: np.ndarray
    Y: dict[str, np.ndarray]
    indices: dict[str, MetricIndices]
    failed: np.ndarray
    messages: dict[int, str]
    n_run: int
    wall_s: float  # the design's own run time (stored with it)
    out: Path


def stored_design(plan: Plan, out: Path) -> Design | None:
    """The complete design stored in ``out`` if it is this plan's, computed by this code
    (its fingerprint, :func:`nmrun.io.sweeps.plan_fingerprint`, is today's); None if there
    is none. InputError if it differs or has no fingerprint (as ``--resume`` of a sweep)."""
    from nmrun import provenance
    from nmrun.analysis.sweep.plan import make_samples
    from nmrun.io.sweeps import partial_path, plan_fingerprint
    from nmrun.io.uncertainty import read_design

    if not Path(out).is_file() or partial_path(Path(out)).exists():
        return None
    d = read_design(Path(out))
    if d["fingerprint"] is None:
        raise InputError(
            f"{out}: a finished design without a fingerprint (an older nmrun): whether it "
            "is this one cannot be told; use --force to recompute it"
        )
    changed = provenance.changes(d["fingerprint"], plan_fingerprint(plan, make_samples(plan)))
    if changed:
        raise InputError(
            f"{out}: a finished design of another {', '.join(changed)}; use --force to recompute it"
        )
    indices = {
        m: MetricIndices(m, names, vals, int(np.isfinite(d["outputs"][m]).sum()), 0)
        for m, (names, vals) in d["indices"].items()
    }
    return Design(d["samples"], d["outputs"], indices, d["failed"], {}, 0, d["wall_s"], Path(out))


def run_uncertainty(
    checks: Sequence[CheckResult],
    spec: UncertaintySpec,
    spec_path: Path,
    N: int,
    out: Path,
    opts: RunOptions | None = None,
    *,
    seed: int | None = None,
    base_dir: Path | None = None,
) -> Uncertainty:
    """Run the checks over the Saltelli design (stored, resumable, in ``out``) and
    summarise them (:func:`summarize`). With ``resume`` a finished design of the same
    plan and code is read back instead of run again (the summary and report are rebuilt)."""
    import time

    plan, ev = build(checks, spec, spec_path, N, seed, base_dir)
    opts = opts or RunOptions()
    res: Any = stored_design(plan, out) if opts.resume else None
    if res is None:
        t0 = time.perf_counter()

        def stamp(store: Any, _X: np.ndarray, _Y: dict[str, np.ndarray]) -> None:
            store.f.attrs["wall_s"] = time.perf_counter() - t0  # read back with the design

        res = opts.run(plan, ev, out, before_finish=stamp)
    rows = independent_rows(res.X.shape[0], len(plan.names))
    summary = summarize(checks, plan.names, res.Y, res.indices, rows)
    Y = np.stack([res.Y[m] for m in plan.metrics], axis=1)
    return Uncertainty(
        spec=spec,
        spec_path=Path(spec_path),
        N=N,
        seed=plan.seed,
        X=res.X,
        Y=Y,
        independent=rows,
        checks=summary,
        store=res.out,
        n_run=res.n_run,
        failed=res.failed,
        messages=res.messages,
        wall_s=res.wall_s,
    )
