"""exp_vec: the vectorisable exponential of the metabolic step."""

from __future__ import annotations

import math

import numpy as np

from nmrun._jit import jit
from nmrun.numerics import EXP_ARG_MAX, exp_vec


@jit
def _exp_all(x, out):
    # a unit-style loop: the form the kernel compiles (vectorised), not a scalar call
    for i in range(x.shape[0]):
        out[i] = exp_vec(x[i])


def _exp(x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    _exp_all(x, out)
    return out


def test_exp_vec_is_within_one_ulp_of_math_exp():
    rng = np.random.default_rng(7)
    x = np.concatenate(
        [
            np.linspace(-EXP_ARG_MAX, EXP_ARG_MAX, 200_001),
            np.linspace(-2.0, 2.0, 100_001),  # the pH and recovery range
            rng.uniform(-40.0, 40.0, 100_000),
        ]
    )
    got = _exp(x)
    want = np.array([math.exp(v) for v in x])
    assert np.max(np.abs(got / want - 1.0)) <= np.finfo(float).eps


def test_exp_vec_exact_points_and_clamp():
    got = _exp(np.array([0.0, 1.0, -1.0, math.log(10.0), -1000.0, 1000.0]))
    assert got[0] == 1.0
    assert math.isclose(got[1], math.e, rel_tol=3e-16)
    assert math.isclose(got[2], 1.0 / math.e, rel_tol=3e-16)
    assert math.isclose(got[3], 10.0, rel_tol=3e-16)
    # clamped at +-700: finite and positive, never inf or 0 (0 * inf would be NaN)
    assert got[4] == math.exp(-EXP_ARG_MAX) and got[5] == math.exp(EXP_ARG_MAX)


def test_exp_vec_propagates_nan():
    """A NaN pH must stay NaN through 10**(pH - pK), so that the kernel's range check
    sees it and stops the run with a fault."""
    got = _exp(np.array([1.0, np.nan, 2.0, np.nan] * 8))
    assert np.isnan(got[1::2]).all() and np.isfinite(got[0::2]).all()
