"""Honest calibration: fit declared free parameters to ``calibration``-role targets only.

The spec (``validation/calibration.yaml``) lists each free parameter with its
literature range and source; ``scipy.optimize.minimize`` (Powell, bounded) fits
them inside those ranges. ``validation``-role targets never enter the objective.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from scipy.optimize import minimize

from nmrun.config import InputError, data_dir, load_raw, resolve, schema_has_path, validate
from nmrun.params import Params
from nmrun.validation import (
    CheckResult,
    Target,
    evaluate,
    load_targets,
    needed_runs,
    run_all,
)


def default_spec_path() -> Path:
    return data_dir("validation") / "calibration.yaml"


class FreeParameter(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    path: str
    lower: float
    upper: float
    scale: Literal["linear", "log"] = "linear"
    initial: float | None = None
    unit: str
    source: str = Field(description="literature range reference")

    @model_validator(mode="after")
    def _range(self) -> FreeParameter:
        if not self.lower < self.upper:
            raise ValueError("lower must be below upper")
        if self.scale == "log" and self.lower <= 0:
            raise ValueError("log scale needs lower > 0")
        if not schema_has_path(Params, self.path.split(".")):
            raise ValueError(f"unknown parameter path {self.path}")
        return self


class CalibrationSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    schema_version: Literal[1]
    targets_file: str = "targets.yaml"
    config_file: str = Field(
        default="../configs/young.yaml", description="parameter file the fitted values go into"
    )
    free_parameters: list[FreeParameter] = Field(min_length=1)
    max_evaluations: int = Field(default=60, ge=1, le=10000)
    bound_weight: float = Field(
        default=10.0, gt=0, description="penalty per unit of relative bound violation"
    )


def load_spec(path: str | Path | None = None) -> tuple[CalibrationSpec, Path]:
    p = Path(path) if path is not None else default_spec_path()
    if not p.is_file():
        raise InputError(f"{p}: no such calibration spec")
    return validate(CalibrationSpec, load_raw(p), p), p


def residual(check: CheckResult, bound_weight: float) -> float:
    """Normalised miss: z for mean +/- sd targets, relative violation for bounds (0 inside)."""
    t = check.target
    x = check.predicted
    if not math.isfinite(x):
        return 1e3
    if t.mean is not None and t.sd is not None:
        return (x - t.mean) / t.sd
    lo, hi = t.band
    if x > hi:
        return bound_weight * (x - hi) / max(abs(hi), 1e-9)
    if x < lo:
        return bound_weight * (lo - x) / max(abs(lo), 1e-9)
    return 0.0


@dataclass
class CalibrationResult:
    names: list[str]
    values: list[float]
    initial: list[float]
    objective: float
    evaluations: int
    checks: list[CheckResult]
    history: list[tuple[list[float], float]] = field(default_factory=list)


def _with_values(base: dict, names: Sequence[str], values: Sequence[float]) -> dict:
    import copy

    d = copy.deepcopy(base)
    for name, v in zip(names, values, strict=True):
        node = d
        parts = name.split(".")
        for k in parts[:-1]:
            node = node[k]
        node[parts[-1]] = float(v)
    return d


def calibrate(spec: CalibrationSpec, spec_path: Path) -> CalibrationResult:
    base_dir = spec_path.parent
    targets_all = load_targets(base_dir / spec.targets_file).targets
    targets: list[Target] = [t for t in targets_all if t.role == "calibration"]
    if not targets:
        raise InputError(f"{spec_path}: no calibration-role targets in {spec.targets_file}")
    config_path = (base_dir / spec.config_file).resolve()
    base_raw = load_raw(config_path)
    base_params = validate(Params, base_raw, config_path)
    base_dump = base_params.model_dump(mode="json")
    names = [fp.path for fp in spec.free_parameters]
    keys = needed_runs(targets)
    param_names = sorted({k[0] for k in keys})

    def resolved(name: str) -> Path:
        local = base_dir / name
        return (local if local.is_file() else resolve(name, "configs")).resolve()

    if any(resolved(n) != config_path for n in param_names):
        raise InputError(
            f"{spec_path}: calibration targets must all use the parameter set of "
            f"{spec.config_file}; got {param_names}"
        )

    def current(path: str) -> float:
        node = base_dump
        for k in path.split("."):
            node = node[k]
        return float(node)

    def to_unit(fp: FreeParameter, v: float) -> float:
        if fp.scale == "log":
            return (math.log(v) - math.log(fp.lower)) / (math.log(fp.upper) - math.log(fp.lower))
        return (v - fp.lower) / (fp.upper - fp.lower)

    def from_unit(fp: FreeParameter, u: float) -> float:
        u = min(1.0, max(0.0, u))
        if fp.scale == "log":
            return math.exp(math.log(fp.lower) + u * (math.log(fp.upper) - math.log(fp.lower)))
        return fp.lower + u * (fp.upper - fp.lower)

    initial = [
        fp.initial if fp.initial is not None else current(fp.path) for fp in spec.free_parameters
    ]
    for fp, v in zip(spec.free_parameters, initial, strict=True):
        if not fp.lower <= v <= fp.upper:
            raise InputError(
                f"{spec_path}: {fp.path}: starting value {v} outside its range "
                f"[{fp.lower}, {fp.upper}]"
            )
    history: list[tuple[list[float], float]] = []
    cache: dict[tuple[float, ...], tuple[float, list[CheckResult]]] = {}

    def run(values: list[float]) -> tuple[float, list[CheckResult]]:
        key = tuple(round(v, 12) for v in values)
        if key in cache:
            return cache[key]
        params = validate(Params, _with_values(base_dump, names, values), config_path)
        runs = run_all(keys, overrides={n: params for n in param_names}, base_dir=base_dir)
        checks = evaluate(targets, runs)
        obj = float(sum(residual(c, spec.bound_weight) ** 2 for c in checks))
        history.append((list(values), obj))
        cache[key] = (obj, checks)
        return obj, checks

    def objective(u: np.ndarray) -> float:
        vals = [from_unit(fp, x) for fp, x in zip(spec.free_parameters, u, strict=True)]
        return run(vals)[0]

    u0 = np.array([to_unit(fp, v) for fp, v in zip(spec.free_parameters, initial, strict=True)])
    opt = minimize(
        objective, u0, method="Powell", bounds=[(0.0, 1.0)] * len(names),
        options={"maxfev": spec.max_evaluations, "xtol": 1e-3, "ftol": 1e-4},
    )
    best = [from_unit(fp, x) for fp, x in zip(spec.free_parameters, opt.x, strict=True)]
    obj, checks = run(best)
    return CalibrationResult(names, best, initial, obj, len(history), checks, history)


def apply_to_yaml(
    path: Path, names: Sequence[str], values: Sequence[float], comments: Sequence[str]
) -> str:
    """Rewrite ``section.key: value`` lines in a YAML file, keeping its comments.

    Returns the new text; only two-level paths (``section.key``) are supported.
    """
    lines = path.read_text().splitlines()
    for name, value, comment in zip(names, values, comments, strict=True):
        parts = name.split(".")
        if len(parts) != 2:
            raise InputError(f"{path}: cannot rewrite nested path {name} in place")
        section, key = parts
        in_section = False
        done = False
        for i, line in enumerate(lines):
            if re.match(rf"^{re.escape(section)}:\s*(#.*)?$", line):
                in_section = True
                continue
            if in_section and re.match(r"^\S", line):
                break
            m = re.match(rf"^(\s+){re.escape(key)}:\s*([^#\s]+)(\s*)(#.*)?$", line)
            if in_section and m:
                indent = m.group(1)
                lines[i] = f"{indent}{key}: {value:.6g}  # {comment}"
                done = True
                break
        if not done:
            raise InputError(f"{path}: {name} not found to rewrite")
    return "\n".join(lines) + "\n"


def calibration_comment(fp: FreeParameter, spec_path: Path, date: str) -> str:
    return (
        f"free, {fp.lower:g}-{fp.upper:g} {fp.unit}; calibrated: nmrun calibrate "
        f"({spec_path.parent.name}/{spec_path.name}, {date})"
    )
