"""Step 3 - pulse-driven activation (seed App. D eq. 9-11, He et al. 1991).

A recruited unit runs a counter over its interpulse interval; ``Stim = 1``
while the counter is below ``Ca_on``. ``d act/dt = (Stim - act)(rc1 Stim + rc2)``
with ``rc2 = 1/t_deact``, ``rc1 = 1/t_act - rc2``: for Stim = 1 the rate constant
is ``1/t_act``, for Stim = 0 it is ``1/t_deact``. Stim is constant over a step, so
the update is exact: ``act' = Stim + (act - Stim) exp(-k dt)``.
"""

from __future__ import annotations

import math

import numpy as np

from nmrun._jit import jit, jit_inline


def decay_factor(time_constant_s: np.ndarray | float, dt_s: float) -> np.ndarray | float:
    """exp(-dt / tau): the exact one-step decay of a first-order system."""
    return np.exp(-dt_s / np.asarray(time_constant_s))


# Below this an activation is set to exactly 0: a relaxed unit otherwise decays into
# subnormal floating-point numbers, whose arithmetic is ~100x slower. (Numerical, not
# physiological: 1e-12 of full activation is far below anything measurable.)
SUBNORMAL_GUARD = 1e-12


@jit_inline
def activation_step(act: float, stim: float, decay_on: float, decay_off: float) -> float:
    """Exact step of eq. 9 over dt with piecewise-constant Stim (decay = exp(-dt/tau)).

    Written as selects (no branches) so the kernel's unit loop vectorises.
    """
    rising = 1.0 + (act - 1.0) * decay_on
    falling = act * decay_off
    falling = falling if falling > SUBNORMAL_GUARD else 0.0
    return rising if stim > 0.5 else falling


@jit
def activation_rate(act: float, stim: float, t_act_s: float, t_deact_s: float) -> float:
    """Right-hand side of eq. 9 (used by the scipy reference path)."""
    rc2 = 1.0 / t_deact_s
    rc1 = 1.0 / t_act_s - rc2
    return (stim - act) * (rc1 * stim + rc2)


# Tolerance when comparing accumulated step counts (floating-point round-off only).
COUNT_TOL = 1e-9


@jit_inline
def pulse_on(counter_steps: float, ca_on_steps: float) -> float:
    """Stim = 1 while the interpulse counter is below Ca_on (both in steps)."""
    return 1.0 if counter_steps < ca_on_steps - COUNT_TOL else 0.0


@jit_inline
def interpulse_steps(rate_Hz: float, dt_s: float) -> float:
    """The interpulse interval 1/FR in steps (inf for a unit that does not fire)."""
    return 1.0 / (rate_Hz * dt_s)


@jit_inline
def advance_counter_by(counter_steps: float, ipi_steps: float) -> float:
    """Advance the interpulse counter by one step; wrap at the interval (phase kept).

    Subtracting the interval rather than zeroing keeps the mean rate exact when
    1/FR is not a whole number of steps [nmrun choice; the seed resets to zero].
    """
    c = counter_steps + 1.0
    wrapped = c - ipi_steps
    wrapped = 0.0 if (wrapped >= ipi_steps or wrapped < 0.0) else wrapped
    return wrapped if c >= ipi_steps - COUNT_TOL else c


@jit_inline
def advance_counter(counter_steps: float, rate_Hz: float, dt_s: float) -> float:
    """:func:`advance_counter_by` at the interval of ``rate_Hz``."""
    return advance_counter_by(counter_steps, interpulse_steps(rate_Hz, dt_s))


def periodic_peak_activation(
    rate_Hz: float, ca_on_s: float, t_act_s: float, t_deact_s: float
) -> float:
    """Peak activation of the steady periodic orbit of a unit firing at ``rate_Hz``.

    1 (fully fused) when the interpulse interval is no longer than Ca_on; else from
    ``a_peak = 1 + (a_trough - 1) e_on`` and ``a_trough = a_peak e_off``.
    """
    ipi = 1.0 / rate_Hz
    if ipi <= ca_on_s:
        return 1.0
    on, off = math.exp(-ca_on_s / t_act_s), math.exp(-(ipi - ca_on_s) / t_deact_s)
    return (1.0 - on) / (1.0 - on * off)
