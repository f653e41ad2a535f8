"""Sweep specs (``sweeps/*.yaml``): validated before anything runs, turned into a plan.

:func:`load_spec` reads a :class:`SweepSpec`, resolves its base parameter set (with the
spec's fixed ``set:`` overrides) and protocol, and checks every varied path against the
schema and the base set's bounds and every metric against the summary registry
(:data:`nmrun.engine.metrics.SUMMARY`) before returning a :class:`LoadedSpec`, which
makes the sensitivity or grid :class:`~nmrun.analysis.sweep.plan.Plan` and the
:class:`~nmrun.analysis.sweep.evaluate.ModelEvaluator` that runs it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import Field, field_validator, model_validator

from nmrun.analysis.sweep.evaluate import ModelEvaluator
from nmrun.analysis.sweep.plan import (
    METHODS,
    MorrisSettings,
    Plan,
    SobolSettings,
    SpecModel,
    check_size,
    plan_from_problem,
)
from nmrun.engine.metrics import SUMMARY, SUMMARY_KEYS
from nmrun.errors import InputError
from nmrun.params import paths
from nmrun.params.loading import apply_sets, dump_yaml, load_raw, resolve, validate
from nmrun.params.names import Name
from nmrun.params.schema import Params
from nmrun.protocol.grid import compile_grid
from nmrun.protocol.schema import Protocol, load_protocol

DISTRIBUTIONS = ("uniform", "loguniform", "triangular", "truncnorm")
_SALIB_DIST = {
    "uniform": "unif",
    "loguniform": "logunif",
    "triangular": "triang",
    "truncnorm": "truncnorm",
}
#: contractions a protocol needs for each summary metric to be defined
CONTRACTIONS_NEEDED = {k.name: k.min_contractions for k in SUMMARY}


class ParamRange(SpecModel):
    """One varied parameter: ``lower``/``upper`` is the support of its distribution."""

    lower: float
    upper: float
    distribution: Literal["uniform", "loguniform", "triangular", "truncnorm"] = "uniform"
    peak: float | None = Field(default=None, description="triangular: the mode")
    mean: float | None = Field(default=None, description="truncnorm: mean")
    sd: float | None = Field(default=None, gt=0, description="truncnorm: standard deviation")

    @model_validator(mode="after")
    def _check(self) -> ParamRange:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)):
            raise ValueError("lower and upper must be finite")
        if self.lower >= self.upper:
            raise ValueError(f"lower ({self.lower}) must be below upper ({self.upper})")
        d = self.distribution
        if d == "triangular":
            if self.peak is None or not self.lower <= self.peak <= self.upper:
                raise ValueError("distribution triangular needs peak between lower and upper")
        elif self.peak is not None:
            raise ValueError("peak is only used by distribution triangular")
        if d == "truncnorm":
            if self.mean is None or self.sd is None:
                raise ValueError("distribution truncnorm needs mean and sd")
        elif self.mean is not None or self.sd is not None:
            raise ValueError("mean and sd are only used by distribution truncnorm")
        if d == "loguniform" and self.lower <= 0:
            raise ValueError("distribution loguniform needs lower > 0")
        return self

    def salib_bounds(self) -> list[float]:
        if self.distribution == "triangular":
            assert self.peak is not None
            return [self.lower, self.upper, (self.peak - self.lower) / (self.upper - self.lower)]
        if self.distribution == "truncnorm":
            assert self.mean is not None and self.sd is not None
            return [self.lower, self.upper, self.mean, self.sd]
        return [self.lower, self.upper]


class GridRange(SpecModel):
    """``num`` evenly spaced values from ``lower`` to ``upper`` (both included)."""

    lower: float
    upper: float
    num: int = Field(ge=2, le=10000)

    @model_validator(mode="after")
    def _check(self) -> GridRange:
        if self.lower >= self.upper:
            raise ValueError(f"lower ({self.lower}) must be below upper ({self.upper})")
        return self

    def values(self) -> list[float]:
        return [float(v) for v in np.linspace(self.lower, self.upper, self.num)]


class SweepSpec(SpecModel):
    """A sweep: base model, protocol, what to vary, what to measure, how."""

    name: Name
    description: str = ""
    base: str = Field(default="young", description="parameter set: path or shipped name")
    protocol: str = Field(default="fatigue_6x12", description="protocol: path or shipped name")
    set: dict[str, Any] = Field(default_factory=dict, description="fixed overrides of base")
    parameters: dict[str, ParamRange] = Field(default_factory=dict)
    grid: dict[str, list[float] | GridRange] = Field(default_factory=dict)
    metrics: list[str] = Field(min_length=1)
    method: Literal["morris", "sobol"] = "morris"
    morris: MorrisSettings = Field(default_factory=MorrisSettings)
    sobol: SobolSettings = Field(default_factory=SobolSettings)
    batch_size: int = Field(default=16, ge=1, le=100000)
    seed: int = Field(default=0, ge=0, le=2**32 - 1)

    @field_validator("grid")
    @classmethod
    def _grid(cls, v: dict[str, Any]) -> dict[str, Any]:
        if len(v) > 2:
            raise ValueError(f"grid takes one or two parameters (got {len(v)})")
        for path, axis in v.items():
            if isinstance(axis, list) and not axis:
                raise ValueError(f"{path}: empty list of values")
        return v

    @field_validator("metrics")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        dup = sorted({m for m in v if v.count(m) > 1})
        if dup:
            raise ValueError(f"metric listed twice: {', '.join(dup)}")
        return v


def check_path(path: str, values: Sequence[float], base: Params, source: str, section: str) -> None:
    """Unknown path, non-real field or values outside the schema's bounds -> InputError."""
    where = f"{source}: {section}.{path}"
    parts = path.split(".")
    if not all(parts) or not paths.is_schema_path(Params, parts):
        raise InputError(f"{where}: unknown parameter path")
    try:
        ann, ops = paths.field_bounds(base, parts)
    except KeyError:
        raise InputError(
            f"{where}: not a field of base parameter set {base.name!r} "
            "(a field of another form of that curve?)"
        ) from None
    if not paths.is_real(ann):
        raise InputError(
            f"{where}: only real-valued parameters can be varied (this field is {ann})"
        )
    allowed = " and ".join(f"{paths.BOUND_SYMBOLS[op]} {b:g}" for op, b in ops)
    for v in values:
        for op, b in ops:
            if not paths.within(v, op, b):
                raise InputError(
                    f"{where}: value {v:g} outside the schema's bounds (allowed {allowed})"
                )


@dataclass
class LoadedSpec:
    """A validated spec with its base parameter set and protocol resolved."""

    path: Path
    spec: SweepSpec
    base: Params
    protocol: Protocol

    def _config(self) -> dict[str, str]:
        return {"params_yaml": dump_yaml(self.base), "protocol_yaml": dump_yaml(self.protocol)}

    def _spec_yaml(self, spec: SweepSpec) -> str:
        return yaml.safe_dump(spec.model_dump(mode="json"), sort_keys=False)

    def plan(self, method: str | None = None) -> Plan:
        """The sensitivity plan (``method`` overrides the spec's)."""
        spec = self.spec
        if method is not None and method not in METHODS:
            raise InputError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
        method = method or spec.method
        if not spec.parameters:
            raise InputError(f"{self.path}: parameters: none given (needed by sweep sensitivity)")
        spec = spec.model_copy(update={"method": method})
        settings = spec.morris if method == "morris" else spec.sobol
        plan = plan_from_problem(
            names=list(spec.parameters),
            bounds=[r.salib_bounds() for r in spec.parameters.values()],
            dists=[_SALIB_DIST[r.distribution] for r in spec.parameters.values()],
            metrics=spec.metrics,
            method=method,
            settings=settings,
            seed=spec.seed,
            batch_size=spec.batch_size,
            spec_yaml=self._spec_yaml(spec),
            label=f"{spec.name}: {self.base.name} on {self.protocol.name}",
        )
        plan = replace(plan, config_yaml=self._config())
        check_size(plan, f"{self.path}: {method}")
        return plan

    def grid_plan(self) -> Plan:
        spec = self.spec
        if not spec.grid:
            raise InputError(f"{self.path}: grid: none given (needed by sweep grid)")
        axes = [tuple(_axis_values(a)) for a in spec.grid.values()]
        plan = Plan(
            method="grid",
            names=tuple(spec.grid),
            bounds=tuple((min(a), max(a)) for a in axes),
            dists=("grid",) * len(axes),
            metrics=tuple(spec.metrics),
            seed=spec.seed,
            batch_size=spec.batch_size,
            grid_values=tuple(axes),
            spec_yaml=self._spec_yaml(spec),
            config_yaml=self._config(),
            label=f"{spec.name}: {self.base.name} on {self.protocol.name}",
        )
        check_size(plan, f"{self.path}: grid")
        return plan

    def evaluator(self, plan: Plan) -> ModelEvaluator:
        return ModelEvaluator(
            base=self.base.model_dump(),
            paths=plan.names,
            protocol=self.protocol,
            metrics=plan.metrics,
            source=str(self.path),
        )


def _axis_values(axis: list[float] | GridRange) -> list[float]:
    return axis.values() if isinstance(axis, GridRange) else [float(v) for v in axis]


def _resolve_near(name: str, spec_dir: Path, kind: str) -> Path:
    """A path relative to the spec's directory, else ``--params``-style resolution."""
    p = Path(name).expanduser()
    if not p.is_absolute():
        for cand in (spec_dir / p, spec_dir / f"{p}.yaml"):
            if cand.is_file():
                return cand
    return resolve(name, kind)


def resolve_spec(name_or_path: str | Path) -> Path:
    """A spec by path, or a shipped one by name (``young_fatigue_morris``)."""
    return resolve(name_or_path, "sweeps")


def load_spec(name_or_path: str | Path) -> LoadedSpec:
    """Read and validate a sweep spec; every error is an InputError naming file and field."""
    path = resolve_spec(name_or_path)
    data = load_raw(path)
    spec = validate(SweepSpec, data, path)
    base_path = _resolve_near(spec.base, path.parent, "configs")
    raw = load_raw(base_path)
    if spec.set:
        sets = []
        for k, v in spec.set.items():
            if not paths.is_schema_path(Params, k):
                raise InputError(f"{path}: set.{k}: unknown parameter path")
            sets.append((k.split("."), v))
        raw = apply_sets(raw, sets, Params, path)
    base = validate(Params, raw, f"{path} (base {base_path})")
    protocol = load_protocol(str(_resolve_near(spec.protocol, path.parent, "protocols")))
    for pth, r in spec.parameters.items():
        check_path(pth, [r.lower, r.upper], base, str(path), "parameters")
    for pth, axis in spec.grid.items():
        check_path(pth, _axis_values(axis), base, str(path), "grid")
    n_contr = compile_grid(protocol).n_contractions
    for m in spec.metrics:
        if m not in SUMMARY_KEYS:
            raise InputError(
                f"{path}: metrics: unknown metric {m!r} "
                f"(Result.summary keys: {', '.join(SUMMARY_KEYS)})"
            )
        need = CONTRACTIONS_NEEDED[m]
        if n_contr < need:
            raise InputError(
                f"{path}: metrics: {m} needs a protocol with >= {need} contraction(s); "
                f"{protocol.name} has {n_contr}"
            )
    return LoadedSpec(path=path, spec=spec, base=base, protocol=protocol)
