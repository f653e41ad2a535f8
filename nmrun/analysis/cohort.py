"""Virtual cohorts: many simulated people, each a parameter set, against the published SD.

A cohort spec (``cohorts/*.yaml``) names the parameter set of the group, the *traits*
that vary between people, the cohort size, the protocols and the targets of
``validation/targets.yaml`` to compare with. A trait is a factor f with mean 1 that
multiplies one or more parameters of the base set (muscle size scales
``muscle.fmax_total_N``; oxidative recovery scales every coefficient of the Pi recovery
rate curve), drawn from a normal or lognormal distribution with the trait's
coefficient of variation (CV), independently of the other traits, and truncated so that
every scaled value stays inside the schema's bounds (and f > 0).

Subjects run through the sweep machinery (:func:`nmrun.analysis.sweep.run_plan`: batches
on local workers or a dask cluster, the resumable store of :mod:`nmrun.io.sweeps`); the
store holds every subject's factors and summaries (``/outputs/<protocol>.<metric>``) and
the comparison (``/cohort``, :mod:`nmrun.io.cohorts`).

The comparison of each target: the cohort mean and SD beside the published mean, SD and
n; a chi-square test of the published variance against the cohort's (the cohort, 1000
subjects, taken as the population: (n - 1) s^2 / sd_cohort^2 ~ chi2(n - 1), two-sided),
with the 95 % confidence interval of the population SD from the published s and n; and a
one-sample t test of the published mean against the cohort's mean.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field, model_validator

from nmrun.analysis.jobs import RunOptions
from nmrun.analysis.sweep.evaluate import BatchOutput, check_rows
from nmrun.analysis.sweep.plan import Plan, SpecModel
from nmrun.analysis.sweep.spec import _resolve_near
from nmrun.analysis.uncertainty import repeated
from nmrun.analysis.validation import Target, load_targets, metric_value
from nmrun.engine.metrics import SUMMARY_KEYS
from nmrun.errors import InputError
from nmrun.params import paths
from nmrun.params.loading import data_dir, dump_yaml, load_raw, resolve, validate, validate_dump
from nmrun.params.schema import Params
from nmrun.protocol.schema import Protocol, load_protocol

SD_ALPHA = 0.05


class Trait(SpecModel):
    """A between-subject factor f (mean 1) that multiplies the listed parameters."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=60)
    paths: list[str] = Field(min_length=1, description="parameters multiplied by f")
    distribution: Literal["normal", "lognormal"]
    cv: float = Field(ge=0, le=2, description="coefficient of variation of f (SD / mean)")
    lower: float | None = Field(default=None, gt=0, description="extra truncation of f")
    upper: float | None = Field(default=None, gt=0)
    source: str = Field(min_length=1, description="where the CV comes from")
    assumed: bool = Field(default=False, description="the CV is nmrun's assumption")

    @model_validator(mode="after")
    def _bounds(self) -> Trait:
        if self.lower is not None and self.upper is not None and self.lower >= self.upper:
            raise ValueError("lower must be below upper")
        return self


class Comparison(SpecModel):
    """A target of targets.yaml the cohort is compared with, and the published n."""

    target: str
    n: int = Field(ge=2, le=100000, description="subjects behind the published mean +/- SD")
    n_source: str = Field(min_length=1)
    n_assumed: bool = False


class CohortSpec(SpecModel):
    schema_version: Literal[1]
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=100)
    description: str = ""
    params: str = Field(description="parameter set: path (beside the spec first) or name")
    size: int = Field(default=1000, ge=2, le=10_000_000)
    seed: int = Field(default=0, ge=0, le=2**32 - 1)
    batch_size: int = Field(default=25, ge=1, le=100000)
    protocols: list[str] = Field(min_length=1)
    targets_file: str | None = Field(default=None, description="default: shipped targets")
    compare: list[Comparison] = Field(default_factory=list)
    traits: list[Trait] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> CohortSpec:
        dup = repeated(t.name for t in self.traits)
        if dup:
            raise ValueError(f"trait listed twice: {', '.join(dup)}")
        dup = repeated(p for t in self.traits for p in t.paths)
        if dup:
            raise ValueError(f"parameter in two traits: {', '.join(dup)}")
        return self


# ------------------------------------------------------------------ loading


def resolve_cohort(name_or_path: str | Path) -> Path:
    """A cohort spec by path, or a shipped one by name (``young_men``)."""
    return resolve(name_or_path, "cohorts")


@dataclass
class LoadedCohort:
    path: Path
    spec: CohortSpec
    base: Params
    protocols: dict[str, Protocol]  # by the spec's name for it
    comparisons: list[tuple[Comparison, Target]]
    supports: list[tuple[float, float]]  # per trait: the factor's truncation (lo, hi)

    @property
    def outputs(self) -> list[tuple[str, str]]:
        """(protocol, metric) of every per-subject output: the summary of each protocol
        and any derived metric a compared target needs."""
        out = [(pr, k) for pr in self.protocols for k in SUMMARY_KEYS]
        for _c, t in self.comparisons:
            key = (_protocol_key(self, t.protocol), t.metric)
            if key not in out:
                out.append(key)
        return out


def _protocol_key(lc: LoadedCohort | None, name: str, protocols: Any = None) -> str:
    protos = lc.protocols if lc is not None else protocols
    if name in protos:
        return name
    for k, p in protos.items():
        if p.name == name or Path(k).stem == Path(name).stem:
            return k
    raise KeyError(name)


def factor_support(trait: Trait, base: Params, source: str) -> tuple[float, float]:
    """The factor's interval: f > 0, the trait's own lower/upper, and every scaled value
    f v inside its schema bounds (an open bound kept open by a relative 1e-12)."""
    from nmrun.analysis.sweep.spec import check_path

    lo, hi = 0.0, math.inf
    if trait.lower is not None:
        lo = max(lo, trait.lower)
    if trait.upper is not None:
        hi = min(hi, trait.upper)
    for p in trait.paths:
        where = f"{source}: traits.{trait.name}: {p}"
        try:
            v = paths.get(base, p)
        except (KeyError, AttributeError):
            raise InputError(f"{where}: not a field of {base.name}") from None
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InputError(f"{where}: not a number in {base.name}")
        check_path(p, [float(v)], base, source, f"traits.{trait.name}")
        if v == 0:
            raise InputError(f"{where}: is 0 in {base.name}; a factor cannot vary it")
        for op, b in paths.field_bounds(base, p)[1]:
            f = b / v
            bounds_f_below = (op in ("gt", "ge")) == (v > 0)  # the bound is f >= b / v
            nudge = abs(f) * 1e-12 + 1e-300 if op in ("gt", "lt") else 0.0
            if bounds_f_below:
                lo = max(lo, f + nudge)
            else:
                hi = min(hi, f - nudge)
    if not lo <= 1.0 <= hi:
        raise InputError(
            f"{source}: traits.{trait.name}: factor 1 (the base values) is outside the "
            f"allowed factors {lo:g} .. {hi:g}"
        )
    return lo, hi


def load_cohort(name_or_path: str | Path, size: int | None = None) -> LoadedCohort:
    """Read and check a cohort spec (every error an InputError naming file and field)."""
    path = resolve_cohort(name_or_path)
    spec = validate(CohortSpec, load_raw(path), path)
    if size is not None:
        if size < 2:
            raise InputError(f"--size {size}: a cohort needs at least 2 subjects")
        spec = spec.model_copy(update={"size": size})
    base = validate(Params, load_raw(_resolve_near(spec.params, path.parent, "configs")), path)
    protocols = {
        pr: load_protocol(str(_resolve_near(pr, path.parent, "protocols"))) for pr in spec.protocols
    }
    tpath = Path(spec.targets_file) if spec.targets_file else None
    if tpath is not None and not tpath.is_absolute():
        tpath = path.parent / tpath
    targets = {t.id: t for t in load_targets(tpath).targets}
    comparisons = []
    for c in spec.compare:
        t = targets.get(c.target)
        where = f"{path}: compare.{c.target}"
        if t is None:
            raise InputError(f"{where}: no such target in {tpath or 'the shipped targets'}")
        if t.compare_to is not None:
            raise InputError(f"{where}: compares two sets ({t.compare_to}); a cohort has one")
        try:
            _protocol_key(None, t.protocol, protocols)
        except KeyError:
            raise InputError(
                f"{where}: its protocol {t.protocol} is not in protocols ({', '.join(protocols)})"
            ) from None
        if t.mean is None:
            raise InputError(f"{where}: has no published mean to compare with")
        comparisons.append((c, t))
    supports = [factor_support(t, base, str(path)) for t in spec.traits]
    return LoadedCohort(path, spec, base, protocols, comparisons, supports)


# ------------------------------------------------------------------ sampling and running


def draw_factors(lc: LoadedCohort) -> np.ndarray:
    """[size, n_traits] factors: truncated normal or lognormal with mean 1 and the trait's
    CV (inverse CDF of seeded uniforms); a trait with CV 0 is exactly 1."""
    from scipy.stats import norm

    spec = lc.spec
    u = np.random.default_rng(spec.seed).random((spec.size, len(spec.traits)))
    X = np.ones_like(u)
    for j, (t, (lo, hi)) in enumerate(zip(spec.traits, lc.supports, strict=True)):
        if t.cv == 0:
            continue
        if t.distribution == "normal":
            mu, s = 1.0, t.cv
            a, b = (lo - mu) / s, (hi - mu) / s
        else:
            s = math.sqrt(math.log1p(t.cv**2))
            mu = -0.5 * s * s  # mean of f = 1
            a = (math.log(lo) - mu) / s if lo > 0 else -math.inf
            b = (math.log(hi) - mu) / s if math.isfinite(hi) else math.inf
        ca, cb = norm.cdf(a), norm.cdf(b)
        z = norm.ppf(ca + u[:, j] * (cb - ca))
        X[:, j] = mu + s * z if t.distribution == "normal" else np.exp(mu + s * z)
    return X


@dataclass
class CohortEvaluator:
    """Runs each subject (a row of factors) on every protocol (picklable)."""

    base: dict[str, Any]  # Params.model_dump() of the base set (validate_dump relies on it)
    traits: tuple[tuple[str, tuple[str, ...]], ...]
    protocols: dict[str, Protocol]
    outputs: tuple[tuple[str, str], ...]
    source: str = "cohort"
    parallel: bool | None = None

    def make_params(self, row: Sequence[float], index: int | None = None) -> Params:
        values = [
            (p, paths.get(self.base, p) * float(f))
            for (_n, ps), f in zip(self.traits, row, strict=True)
            for p in ps
        ]
        data = paths.with_values(self.base, values)
        where = self.source if index is None else f"{self.source}: subject {index}"
        return validate_dump(Params, data, where)

    def check(self, X: np.ndarray) -> None:
        check_rows(self.make_params, X, [n for n, _p in self.traits], "factors")

    def __call__(self, X: np.ndarray) -> BatchOutput:
        from nmrun.analysis.jobs import run_jobs

        jobs = []
        for i, row in enumerate(X):
            p = self.make_params(row)
            jobs += [((i, pr), p, pr) for pr in self.protocols]
        results, faults = run_jobs(jobs, self.protocols, self.parallel)
        values = np.full((len(X), len(self.outputs)), np.nan)
        failed = np.zeros(len(X), dtype=bool)
        msgs: dict[int, str] = {}
        for (i, _pr), msg in faults.items():
            failed[i] = True
            msgs.setdefault(i, msg)
        for i in range(len(X)):
            for j, (pr, metric) in enumerate(self.outputs):
                r = results.get((i, pr))
                if r is None:
                    continue
                try:
                    values[i, j] = metric_value(r, metric)
                except (InputError, ValueError, ZeroDivisionError):
                    pass
        return BatchOutput(values, failed, msgs)


def output_name(protocol: str, metric: str) -> str:
    return f"{Path(protocol).stem}.{metric}"


def plan_of(lc: LoadedCohort) -> Plan:
    spec = lc.spec
    config = {"params_yaml": dump_yaml(lc.base)}
    config |= {f"protocol_{Path(k).stem}": dump_yaml(p) for k, p in lc.protocols.items()}
    return Plan(
        method="cohort",
        names=tuple(t.name for t in spec.traits),
        bounds=tuple(lc.supports),
        dists=tuple("norm" if t.distribution == "normal" else "lognorm" for t in spec.traits),
        metrics=tuple(output_name(pr, m) for pr, m in lc.outputs),
        seed=spec.seed,
        batch_size=spec.batch_size,
        spec_yaml=yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False),
        config_yaml=config,
        label=f"cohort {spec.name}: {lc.base.name}, {spec.size} subjects",
    )


def evaluator_of(lc: LoadedCohort) -> CohortEvaluator:
    return CohortEvaluator(
        base=lc.base.model_dump(),
        traits=tuple((t.name, tuple(t.paths)) for t in lc.spec.traits),
        protocols=lc.protocols,
        outputs=tuple(lc.outputs),
        source=str(lc.path),
    )


# ------------------------------------------------------------------ comparison


@dataclass
class CohortComparison:
    """A target against the cohort: published mean, SD, n beside the cohort's."""

    target: Target
    n_pub: int
    n_source: str
    n_assumed: bool
    output: str
    n_sim: int
    mean_sim: float
    sd_sim: float
    chi2: float = math.nan  # (n - 1) s_pub^2 / sd_sim^2
    p_sd: float = math.nan  # two-sided
    sd_ci: tuple[float, float] = (math.nan, math.nan)  # 95 % CI of the population SD
    t: float = math.nan
    p_mean: float = math.nan

    @property
    def sd_pub(self) -> float:
        return math.nan if self.target.sd is None else float(self.target.sd)

    @property
    def sd_compatible(self) -> bool | None:
        """p >= 0.05: the published SD is compatible with the cohort's (None: no SD)."""
        return None if math.isnan(self.p_sd) else bool(self.p_sd >= SD_ALPHA)


def compare(
    target: Target, n_pub: int, y: np.ndarray, output: str, n_source: str = "", assumed=False
) -> CohortComparison:
    """Mean +/- SD of the cohort's values ``y`` against the target (tests as module doc)."""
    from scipy import stats

    v = np.asarray(y, dtype=float)
    v = v[np.isfinite(v)]
    mean = float(np.mean(v)) if v.size else math.nan
    sd = float(np.std(v, ddof=1)) if v.size > 1 else math.nan
    c = CohortComparison(target, n_pub, n_source, assumed, output, int(v.size), mean, sd)
    df = n_pub - 1
    if target.sd is not None and math.isfinite(sd):
        s = float(target.sd)
        if sd > 0:
            c.chi2 = df * s * s / (sd * sd)
            cdf = float(stats.chi2.cdf(c.chi2, df))
            c.p_sd = min(1.0, 2 * min(cdf, 1 - cdf))
        else:
            c.chi2, c.p_sd = math.inf, 0.0
        c.sd_ci = (
            s * math.sqrt(df / float(stats.chi2.ppf(0.975, df))),
            s * math.sqrt(df / float(stats.chi2.ppf(0.025, df))),
        )
        c.t = (float(target.mean) - mean) / (s / math.sqrt(n_pub))
        c.p_mean = float(2 * stats.t.sf(abs(c.t), df))
    return c


@dataclass
class Cohort:
    loaded: LoadedCohort
    X: np.ndarray
    Y: dict[str, np.ndarray]
    comparisons: list[CohortComparison]
    store: Path
    n_run: int
    failed: np.ndarray
    messages: dict[int, str] = field(default_factory=dict)
    wall_s: float = 0.0
    where: str = ""


def comparisons_of(lc: LoadedCohort, Y: dict[str, np.ndarray]) -> list[CohortComparison]:
    out = []
    for c, t in lc.comparisons:
        name = output_name(_protocol_key(lc, t.protocol), t.metric)
        out.append(compare(t, c.n, Y[name], name, c.n_source, c.n_assumed))
    return out


def run_cohort(lc: LoadedCohort, out: Path, opts: RunOptions | None = None) -> Cohort:
    """Draw, run (resumable, in ``out``), compare; ``/cohort`` written before the rename."""
    from nmrun.io.cohorts import write_cohort_group

    ev = evaluator_of(lc)
    found: list[list[CohortComparison]] = []

    def finish(store: Any, X: np.ndarray, Y: dict[str, np.ndarray]) -> None:
        comps = comparisons_of(lc, Y)
        write_cohort_group(store.f, lc, X, comps)
        found.append(comps)

    res = (opts or RunOptions()).run(
        plan_of(lc), ev, out, samples=draw_factors(lc), before_finish=finish
    )
    return Cohort(
        lc, res.X, res.Y, found[0], res.out, res.n_run, res.failed, res.messages, res.wall_s
    )


def default_out(lc: LoadedCohort) -> Path:
    return Path("results") / f"cohort_{lc.spec.name}.h5"


def shipped_cohorts() -> list[str]:
    return sorted(p.stem for p in data_dir("cohorts").glob("*.yaml"))
