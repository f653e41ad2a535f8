"""Kernel paths the shipped parameter sets never take compute what the shipped ones do.

The metabolic loop is compiled twice: with the PCr exponent 0.5 as a constant (a square
root, the shipped sets) and with any other exponent (a power). f_ac comes in three
forms, chosen outside the unit loop; the shipped sets use van Soest's. (The activation
pass's variants are held to the full pass in test_quiescence.py.)
"""

from __future__ import annotations

import numpy as np
from conftest import short_protocol

from nmrun import Simulation, load_params

PROTOCOL = short_protocol(
    [
        {"target": {"duration_s": 3.0, "level": 110}},
        {"rest": {"duration_s": 2.0}},
        {"target": {"duration_s": 2.0, "level": 40}},
        {"rest": {"duration_s": 1.0}},
    ],
    period_s=0.01,
)


def _run(sets: list[str]):
    return Simulation(load_params("young", sets), PROTOCOL).run()


def test_van_soest_f_ac_at_its_cap_is_the_none_form():
    """With q >= 0.01 and coef = 100, van Soest's min(1, coef q) is 1 for every unit, which
    is the 'none' form: the two runs must agree to the last bit."""
    floor = ["muscle.activation_min=0.01"]
    fused = _run([*floor, "muscle.velocity_activation_form=van_soest",
                  "muscle.velocity_activation_coef=100"])  # fmt: skip
    array = _run([*floor, "muscle.velocity_activation_form=none"])
    np.testing.assert_array_equal(fused["torque_Nm"], array["torque_Nm"])
    np.testing.assert_array_equal(fused["pi_mM"], array["pi_mM"])
    assert fused["torque_Nm"].max() > 30.0  # an MVC was simulated


def test_a_general_pcr_exponent_takes_the_power_and_agrees_with_the_square_root():
    root = _run([])
    power = _run(["metabolism.pcr_limit_exponent=0.5000000001"])
    for name in ("torque_Nm", "pi_mM", "ph"):
        np.testing.assert_allclose(power[name], root[name], rtol=1e-8, atol=1e-9)
    assert root["pi_mM"].max() > root["pi_mM"][0] + 1.0  # Pi rose in the contraction


def test_the_step_loop_is_compiled_without_reference_counting():
    """numba's reference counting left ~20 atomic operations per step in the step loop's
    branches (~20 % of a run): the loop is compiled without numba's runtime (a numba
    without that option compiles it with the runtime: slower, the same numbers)."""
    from numba.core.cpu import CPUTargetOptions

    from nmrun.engine import kernel

    expected = False if hasattr(CPUTargetOptions, "_nrt") else None
    assert kernel.advance_steps.targetoptions.get("_nrt") is expected
