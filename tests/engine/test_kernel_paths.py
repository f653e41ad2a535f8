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


def test_the_two_loop_muscle_pass_is_the_one_unit_step():
    """The kernel's muscle pass runs the CE step as two loops over the units (pennation and
    the one reciprocal, then the rest); per unit it must give what the one-unit step
    (ce_step_vector, held to the Hill equations in test_pathway.py) gives, to the last bit,
    for slack and taut tendons, shortening and lengthening units, at q_min, and for a pool
    that is not a multiple of the SIMD width."""
    from nmrun.engine.kernel import muscle_pass
    from nmrun.model import muscle as M

    m = load_params("young").muscle
    g = M.geometry(m)
    names = ("LCE_OPT", "C0", "FISO_MIN", "S_PEN", "L_MT", "L_SLACK", "ECC_ASYM", "ECC_SLOPE")
    geo = tuple(g[getattr(M, f"G_{name}")] for name in names)
    q_min = g[M.G_Q_MIN]
    n, dt = 37, 0.001
    rng = np.random.default_rng(3)
    fmax = rng.uniform(5.0, 60.0, n)
    ksee = M.see_stiffness_N_per_m2(fmax, m.tendon_slack_m, m.tendon_strain_at_fmax)
    arel, brel = rng.uniform(0.1, 0.3, n), rng.uniform(2.0, 6.0, n)
    q = rng.choice([q_min, 0.05, 0.4, 1.0], n)
    # around each unit's equilibrium at another activation: shortening and lengthening
    q_eq = rng.choice([q_min, 0.3, 1.0], n)
    lce = np.array([M.equilibrium_lce_m(fmax[i], ksee[i], q_eq[i], g) for i in range(n)])
    lce += rng.uniform(-0.004, 0.004, n)
    fac = np.array([M.velocity_activation_factor(qi, g[M.G_FAC_FORM], g[M.G_FAC_COEF]) for qi in q])
    expected = np.array([
        M.ce_step_vector(lce[i], q[i], fac[i], dt, fmax[i], arel[i], brel[i], ksee[i], *geo)
        for i in range(n)
    ])  # fmt: skip
    lce_v, fsee_v, settled_v = lce.copy(), np.zeros(n), np.zeros(n)
    scratch = np.empty(n), np.empty(n)
    n_bad = muscle_pass(n, q, fac, lce_v, fsee_v, settled_v, *scratch, dt, fmax, arel, brel,
                        ksee, *geo, q_min)  # fmt: skip
    assert n_bad == 0
    np.testing.assert_array_equal(lce_v, expected[:, 0])
    np.testing.assert_array_equal(fsee_v, expected[:, 1])
    assert (lce_v > lce + 1e-7).any() and (lce_v < lce - 1e-7).any()  # both ways
    assert (fsee_v == 0.0).any() and (fsee_v > 0.0).any()  # slack and taut tendons
