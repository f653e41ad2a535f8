"""Pathway steps against values worked out by hand from the printed equations.

Equation numbers are the seed's Appendix D (``/work/shared/seed``, Callahan 2012)
unless a chapter is named; ``MODEL.md`` is the project's reading of them. Every
expected value below is computed in the test from the equation, never copied
from nmrun's output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nmrun.engine import layout as K
from nmrun.model.activation import (
    activation_rate,
    activation_step,
    advance_counter,
    decay_factor,
    periodic_peak_activation,
    pulse_on,
)
from nmrun.model.controller import excitation_update, predicted_max_torque_Nm
from nmrun.model.fatigue import activation_limit, limited_activation
from nmrun.model.joint import joint_torque_Nm, moment_arm_m
from nmrun.model.metabolism import (
    buffer_capacity_mM_per_pH,
    glycolysis_rate_mM_per_s,
    h2po4_mM,
    metabolic_drive,
    net_proton_rate_mM_per_s,
    pi_contraction_rate,
    pi_recovery_rate,
    pi_rise_slope_mM_per_s,
    polyexp,
    proton_coefficient,
    proton_efflux_mM_per_s,
    recovery_amplitude_mM,
)
from nmrun.model.motor_pool import (
    excitation_max,
    firing_rate_Hz,
    peak_firing_rate,
    recruitment_threshold,
)
from nmrun.model.muscle import (
    FAC_FORMS,
    G_LCE_REST,
    ce_step,
    cos_pennation,
    equilibrium_lce_m,
    force_length,
    force_length_c0,
    geometry,
    hill_velocity_norm,
    resting_lce_m,
    see_force_N,
    see_stiffness_N_per_m2,
    velocity_activation_factor,
)
from nmrun.params.loading import load_params
from nmrun.params.schema import Params
from nmrun.params.units import UnitTable, derive_units

DT = 0.001  # s, the seed's 1 ms step

# Seed constants (App. D), written here so the tests do not read them from nmrun.
N_UNITS = 120
RT_RANGE = 30.0
GAIN = 2.0  # Hz per unit of excitation
MFR = 8.0  # Hz
PFR_YOUNG, FR_RANGE_YOUNG = 56.0, 10.0
PFR_OLD, FR_RANGE_OLD = 45.0, 8.0  # Ch. 6
CA_ON_YOUNG_S, CA_ON_OLD_S = 0.023, 0.029  # App. D III / Ch. 6
LCE_OPT = 0.058  # m
WIDTH = 0.56
PI_REST, PI_TOTAL, PH_REST, PK = 3.94, 42.5, 7.05, 6.75


# --------------------------------------------------------------------------------------
# Step 2 - motor-neuron pool (eq. 4-8)
# --------------------------------------------------------------------------------------


class TestMotorPool:
    def test_recruitment_thresholds(self):
        rt = recruitment_threshold(120, 30.0)
        # eq. 5: a = ln(A_range)/MN_num; eq. 7: RT_m = exp(a m)
        a = math.log(30.0) / 120
        assert rt.shape == (120,)
        assert rt[0] == pytest.approx(30.0 ** (1.0 / 120), rel=1e-14)
        assert rt[0] == pytest.approx(1.0287, abs=5e-5)
        # eq. 6: RT_last = exp(a MN_num) = A_range = 30. exp(log(30)) is 30 to the last
        # bit or two of a double (3.6e-15 off here), so this is 30 up to rounding.
        assert rt[-1] == pytest.approx(30.0, rel=1e-14)
        assert rt[59] == pytest.approx(math.exp(a * 60), rel=1e-14)
        assert np.all(np.diff(rt) > 0)  # size order: unit 1 first

    def test_peak_rates_young(self):
        rt = recruitment_threshold(N_UNITS, RT_RANGE)
        pfr = peak_firing_rate(rt, PFR_YOUNG, FR_RANGE_YOUNG)
        # eq. 8: PFR_m = PFR - FR_range RT_m / RT_last
        rt1 = 30.0 ** (1.0 / 120)
        assert pfr[0] == pytest.approx(56.0 - 10.0 * rt1 / 30.0, rel=1e-12)
        assert pfr[-1] == pytest.approx(56.0 - 10.0, rel=1e-12)  # 46 Hz
        assert np.all(np.diff(pfr) < 0)  # earliest units fire fastest (eq. 8)

    def test_peak_rates_old(self):
        rt = recruitment_threshold(N_UNITS, RT_RANGE)
        pfr = peak_firing_rate(rt, PFR_OLD, FR_RANGE_OLD)
        assert pfr[-1] == pytest.approx(45.0 - 8.0, rel=1e-12)  # 37 Hz (Ch. 6)
        assert pfr[0] == pytest.approx(45.0 - 8.0 * 30.0 ** (1.0 / 120) / 30.0, rel=1e-12)

    def test_excitation_max_fuglevand(self):
        rt = recruitment_threshold(N_UNITS, RT_RANGE)
        young = excitation_max(rt, peak_firing_rate(rt, 56.0, 10.0), GAIN, MFR, None)
        old = excitation_max(rt, peak_firing_rate(rt, 45.0, 8.0), GAIN, MFR, None)
        # MODEL.md Step 2: E_max = RT_N + (PFR_N - MFR)/G
        assert young == pytest.approx(30.0 + (46.0 - 8.0) / 2.0, rel=1e-12)  # 49
        assert old == pytest.approx(30.0 + (37.0 - 8.0) / 2.0, rel=1e-12)  # 44.5
        assert excitation_max(rt, rt, GAIN, MFR, 12.5) == 12.5  # override wins

    def test_firing_rate_below_at_above_threshold(self):
        rt, pfr = 10.0, 40.0
        # eq. 4: FR = G (E - RT) + MFR once E >= RT, else 0; capped at the unit's PFR
        assert firing_rate_Hz(9.999, rt, pfr, GAIN, MFR) == 0.0
        assert firing_rate_Hz(0.0, rt, pfr, GAIN, MFR) == 0.0
        assert firing_rate_Hz(10.0, rt, pfr, GAIN, MFR) == 8.0  # MFR exactly at threshold
        assert firing_rate_Hz(15.0, rt, pfr, GAIN, MFR) == pytest.approx(2.0 * 5.0 + 8.0)
        assert firing_rate_Hz(25.0, rt, pfr, GAIN, MFR) == pytest.approx(2.0 * 15.0 + 8.0)
        # 2 (30 - 10) + 8 = 48 > 40: capped
        assert firing_rate_Hz(30.0, rt, pfr, GAIN, MFR) == 40.0
        assert firing_rate_Hz(1e3, rt, pfr, GAIN, MFR) == 40.0

    def test_last_unit_just_reaches_peak_at_emax(self):
        # With E = E_max = 49 the last unit fires G (49 - 30) + MFR = 46 Hz = its peak rate,
        # and unit 1 is capped at its own peak rate 56 - 10 RT_1/30.
        rt1 = 30.0 ** (1.0 / 120)
        pfr1 = 56.0 - 10.0 * rt1 / 30.0
        assert firing_rate_Hz(49.0, 30.0, 46.0, GAIN, MFR) == pytest.approx(46.0)
        assert firing_rate_Hz(49.0, rt1, pfr1, GAIN, MFR) == pytest.approx(pfr1)
        assert firing_rate_Hz(48.0, 30.0, 46.0, GAIN, MFR) == pytest.approx(44.0)


# --------------------------------------------------------------------------------------
# Step 3 - activation (eq. 9-11, He et al. 1991)
# --------------------------------------------------------------------------------------


def _pulse_train(rate_Hz: float, n_steps: int, ca_on_steps: float) -> np.ndarray:
    """Stim per step for a unit recruited at step 0 (counter starts at 0, as in the kernel)."""
    counter = 0.0
    stim = np.empty(n_steps)
    for k in range(n_steps):
        stim[k] = pulse_on(counter, ca_on_steps)
        counter = advance_counter(counter, rate_Hz, DT)
    return stim


class TestActivation:
    def test_decay_factor(self):
        assert decay_factor(0.039, DT) == pytest.approx(math.exp(-0.001 / 0.039), rel=1e-15)

    def test_rate_constants(self):
        # eq. 9-11: rc2 = 1/t_deact, rc1 = 1/t_act - rc2; d act/dt = (Stim - act)(rc1 Stim + rc2)
        t_act, t_deact = 0.060, 0.092
        rc2 = 1.0 / t_deact
        rc1 = 1.0 / t_act - rc2
        assert activation_rate(0.3, 1.0, t_act, t_deact) == pytest.approx((1 - 0.3) * (rc1 + rc2))
        assert activation_rate(0.3, 1.0, t_act, t_deact) == pytest.approx(0.7 / t_act)
        assert activation_rate(0.3, 0.0, t_act, t_deact) == pytest.approx(-0.3 / t_deact)

    def test_exact_step_rise(self):
        # Stim = 1: d act/dt = (1 - act)/t_act, so act(t) = 1 - (1 - a0) exp(-t/t_act)
        t_act, t_deact, a0, n = 0.060, 0.092, 0.1, 150
        on, off = math.exp(-DT / t_act), math.exp(-DT / t_deact)
        act = a0
        for _ in range(n):
            act = activation_step(act, 1.0, on, off)
        assert act == pytest.approx(1.0 - (1.0 - a0) * math.exp(-n * DT / t_act), rel=1e-12)

    def test_exact_step_decay(self):
        # Stim = 0: d act/dt = -act/t_deact, so act(t) = a0 exp(-t/t_deact)
        t_act, t_deact, a0, n = 0.039, 0.0646, 0.9, 200
        on, off = math.exp(-DT / t_act), math.exp(-DT / t_deact)
        act = a0
        for _ in range(n):
            act = activation_step(act, 0.0, on, off)
        assert act == pytest.approx(a0 * math.exp(-n * DT / t_deact), rel=1e-12)

    def test_pulses_fused_at_46_Hz(self):
        # IPI = 1/46 s = 21.7 steps < Ca_on = 23 steps: the counter never reaches Ca_on
        stim = _pulse_train(46.0, 1000, 23.0)
        assert np.all(stim == 1.0)

    def test_pulses_at_20_Hz(self):
        # IPI = 1/20 s = 50 steps; Stim = 1 while the counter (0, 1, ..., 49) is < 23
        stim = _pulse_train(20.0, 1000, 23.0)
        blocks = stim.reshape(20, 50)
        assert np.all(blocks.sum(axis=1) == 23)
        assert np.all(blocks[:, :23] == 1.0) and np.all(blocks[:, 23:] == 0.0)
        onsets = np.count_nonzero(np.diff(np.concatenate(([0.0], stim))) == 1.0)
        assert onsets / 1.0 == 20  # pulses per second over 1 s

    def test_mean_rate_kept_for_non_integer_interval(self):
        # 30 Hz: IPI = 33.3 steps; the counter keeps its phase, so 3 s hold 90 pulses
        stim = _pulse_train(30.0, 3000, 23.0)
        onsets = np.count_nonzero(np.diff(np.concatenate(([0.0], stim))) == 1.0)
        assert onsets == 90

    def test_periodic_peak_fused(self):
        # 1/rate <= Ca_on: Stim never drops, the orbit is act = 1
        assert periodic_peak_activation(46.0, CA_ON_YOUNG_S, 0.039, 0.0646) == 1.0
        assert periodic_peak_activation(50.0, CA_ON_YOUNG_S, 0.060, 0.092) == 1.0
        assert periodic_peak_activation(37.0, CA_ON_OLD_S, 0.045, 0.0843) == 1.0  # 27 ms < 29

    def test_periodic_peak_unfused(self):
        # Orbit of eq. 9 at 20 Hz: rise for Ca_on with tau t_act, fall for IPI - Ca_on with
        # tau t_deact: a_p = 1 - (1 - a_t) e_on, a_t = a_p e_off => a_p = (1-e_on)/(1-e_on e_off)
        t_act, t_deact = 0.060, 0.092
        e_on = math.exp(-0.023 / t_act)
        e_off = math.exp(-(0.050 - 0.023) / t_deact)
        expected = (1.0 - e_on) / (1.0 - e_on * e_off)
        got = periodic_peak_activation(20.0, CA_ON_YOUNG_S, t_act, t_deact)
        assert got == pytest.approx(expected, rel=1e-12)
        assert got < 1.0
        # the same orbit reached by stepping the pulse train for 3 s
        stim = _pulse_train(20.0, 3000, 23.0)
        act, peak = 0.0, 0.0
        on, off = math.exp(-DT / t_act), math.exp(-DT / t_deact)
        for k, s in enumerate(stim):
            act = activation_step(act, s, on, off)
            if k >= 2950:
                peak = max(peak, act)
        assert peak == pytest.approx(expected, rel=1e-9)

    def test_fused_activation_at_lowest_peak_rate_young(self):
        # Young unit N: peak rate 46 Hz, t_act 39 ms, t_deact 64.6 ms (Table 6.1); 1 s train
        t_act, t_deact = 0.039, 0.0646
        on, off = math.exp(-DT / t_act), math.exp(-DT / t_deact)
        act = 0.0
        for s in _pulse_train(46.0, 1000, 23.0):
            act = activation_step(act, s, on, off)
        assert act > 0.999
        assert act == pytest.approx(1.0 - math.exp(-1.0 / t_act), rel=1e-12)

    def test_fused_activation_at_lowest_peak_rate_old(self):
        # Old unit N: 37 Hz, Ca_on 29 ms, t_act 45 ms, t_deact 84.3 ms
        t_act, t_deact = 0.045, 0.0843
        on, off = math.exp(-DT / t_act), math.exp(-DT / t_deact)
        act = 0.0
        for s in _pulse_train(37.0, 1000, 29.0):
            act = activation_step(act, s, on, off)
        assert act > 0.999


# --------------------------------------------------------------------------------------
# Step 4 - Hill muscle (eq. 12-20)
# --------------------------------------------------------------------------------------


def muscle_of(name: str) -> tuple[Params, UnitTable, tuple[float, ...], np.ndarray]:
    """A shipped set, its unit table, its muscle geometry and its units' SEE stiffness."""
    p = load_params(name)
    u = derive_units(p)
    g = geometry(p.muscle)
    ksee = see_stiffness_N_per_m2(u.fmax_N, p.muscle.tendon_slack_m, p.muscle.tendon_strain_at_fmax)
    return p, u, g, ksee


@pytest.fixture(scope="module")
def young_muscle():
    return muscle_of("young")


class TestMuscle:
    def test_c0(self):
        # eq. 13: c0 = -1/width**2
        assert force_length_c0(0.56) == pytest.approx(-1.0 / 0.3136, rel=1e-15)

    def test_force_length_at_optimum(self):
        c0 = -1.0 / 0.56**2
        # eq. 14 at x = 1: c0 - 2 c0 + c0 + 1 = 1
        assert force_length(LCE_OPT, LCE_OPT, c0, 0.01) == 1.0

    @pytest.mark.parametrize("sign", [-1.0, 1.0])
    def test_force_length_zero_at_width(self, sign):
        c0 = -1.0 / 0.56**2
        # eq. 14 = c0 (x - 1)**2 + 1 = 0 at x = 1 +/- width, floored at fiso_min
        lce = LCE_OPT * (1.0 + sign * 0.56)
        assert force_length(lce, LCE_OPT, c0, 0.01) == pytest.approx(0.01, abs=1e-12)
        assert force_length(lce, LCE_OPT, c0, 0.001) == pytest.approx(0.001, abs=1e-12)

    def test_force_length_halfway(self):
        c0 = -1.0 / 0.56**2
        # x = 1.28: c0 0.28**2 + 1 = 1 - 0.0784/0.3136 = 0.75
        assert force_length(1.28 * LCE_OPT, LCE_OPT, c0, 0.01) == pytest.approx(0.75, rel=1e-12)

    def test_cos_pennation(self):
        pen = math.radians(10.0)
        s_pen = LCE_OPT * math.sin(pen)
        # eq. 17: pen = asin(lce_opt sin(pen_opt) / lce)
        assert cos_pennation(LCE_OPT, s_pen) == pytest.approx(math.cos(pen), rel=1e-14)
        expected = math.cos(math.asin(math.sin(pen) / 2.0))
        assert cos_pennation(2.0 * LCE_OPT, s_pen) == pytest.approx(expected, rel=1e-14)

    def test_see_force(self):
        ksee, l_mt, l_slack = 7000.0, 0.289, 0.223
        cp = math.cos(math.radians(10.0))
        # eq. 18-19: sel = l_mt - lce cos(pen) - l_slack; fsee = ksee sel**2 when sel > 0
        lce = 0.05
        sel = 0.289 - 0.05 * cp - 0.223
        assert see_force_N(lce, cp, l_mt, l_slack, ksee) == pytest.approx(7000.0 * sel**2)
        assert see_force_N(0.07, cp, l_mt, l_slack, ksee) == 0.0  # sel < 0: slack
        assert see_force_N((0.289 - 0.223) / cp, cp, l_mt, l_slack, ksee) == pytest.approx(
            0.0, abs=1e-20
        )

    def test_see_stiffness(self):
        fmax, slack, strain = np.array([0.566, 54.51]), 0.223, 0.04
        ksee = see_stiffness_N_per_m2(fmax, slack, strain)
        # fsee = ksee (strain l_slack)**2 = fmax
        np.testing.assert_allclose(ksee * (0.04 * 0.223) ** 2, fmax, rtol=1e-14)
        cp = 1.0
        lce = 0.289 - 0.223 * 1.04  # sel = 0.04 l_slack with cos(pen) = 1
        assert see_force_N(lce, cp, 0.289, slack, float(ksee[1])) == pytest.approx(54.51)

    def test_hill_isometric_point(self):
        # eq. 16: (fn + arel)(v + brel) = (fiso + arel) brel -> v = 0 at fn = fiso
        assert hill_velocity_norm(0.8, 0.8, 0.2, 2.4, 1.5, 2.0) == pytest.approx(0.0, abs=1e-15)
        assert hill_velocity_norm(1.0, 1.0, 0.14, 2.52, 1.5, 2.0) == pytest.approx(0.0, abs=1e-15)

    @pytest.mark.parametrize("fiso", [1.0, 0.6])
    def test_hill_unloaded(self, fiso):
        # eq. 16 at fn = 0: v = brel (1 - (fiso + arel)/arel) = -brel fiso/arel = -Vmax fiso
        arel, brel = 0.2, 2.4
        v = hill_velocity_norm(0.0, fiso, arel, brel, 1.5, 2.0)
        assert v == pytest.approx(-brel * fiso / arel, rel=1e-12)
        assert v == pytest.approx(-12.0 * fiso, rel=1e-12)  # Vmax = 2.4/0.2 = 12 lce_opt/s

    def test_hill_concentric_midpoint(self):
        # fn = fiso/2 = 0.5, arel 0.2, brel 2.4: v = 2.4 (1 - 1.2/0.7) = -1.7142857
        v = hill_velocity_norm(0.5, 1.0, 0.2, 2.4, 1.5, 2.0)
        assert v == pytest.approx(2.4 * (1.0 - 1.2 / 0.7), rel=1e-12)

    def test_hill_eccentric_sign_monotone_continuous(self):
        fiso, arel, brel = 0.8, 0.2, 2.4
        fn = np.linspace(0.0, 2.0 * fiso, 4001)
        v = np.array([hill_velocity_norm(x, fiso, arel, brel, 1.5, 2.0) for x in fn])
        assert np.all(np.diff(v) > 0)  # monotonic increasing in force
        assert np.all(v[fn > fiso] > 0)  # lengthening above the isometric force
        assert np.all(v[fn < fiso] < 0)  # shortening below it
        eps = 1e-9
        lo = hill_velocity_norm(fiso - eps, fiso, arel, brel, 1.5, 2.0)
        hi = hill_velocity_norm(fiso + eps, fiso, arel, brel, 1.5, 2.0)
        assert abs(lo) < 1e-7 and abs(hi) < 1e-7  # continuous at fn = fiso

    def test_hill_eccentric_slope_factor(self):
        # van Soest & Bobbert 1993: dF/dv just above v = 0 is slope_factor x the concentric one.
        # Concentric dv/dfn at fn = fiso: brel (fiso + arel)/(fiso + arel)**2 = brel/(fiso + arel)
        fiso, arel, brel, slope = 0.8, 0.2, 2.4, 2.0
        h = 1e-7
        conc = (
            hill_velocity_norm(fiso, fiso, arel, brel, 1.5, slope)
            - hill_velocity_norm(fiso - h, fiso, arel, brel, 1.5, slope)
        ) / h
        ecc = (
            hill_velocity_norm(fiso + h, fiso, arel, brel, 1.5, slope)
            - hill_velocity_norm(fiso, fiso, arel, brel, 1.5, slope)
        ) / h
        assert conc == pytest.approx(brel / (fiso + arel), rel=1e-5)
        assert ecc == pytest.approx(conc / slope, rel=1e-5)

    def test_velocity_activation_factor(self):
        vs, um, no = FAC_FORMS["van_soest"], FAC_FORMS["umberger"], FAC_FORMS["none"]
        # van Soest: min(1, 3.33 q)
        assert velocity_activation_factor(0.1, vs, 3.33) == pytest.approx(0.333)
        assert velocity_activation_factor(0.5, vs, 3.33) == 1.0
        assert velocity_activation_factor(1.0, vs, 3.33) == 1.0
        # Umberger: q**0.3
        assert velocity_activation_factor(0.5, um, 0.3) == pytest.approx(0.5**0.3)
        assert velocity_activation_factor(1.0, um, 0.3) == 1.0
        assert velocity_activation_factor(0.2, no, 3.33) == 1.0

    @pytest.mark.parametrize("unit", [0, -1])
    @pytest.mark.parametrize("q", [1.0, 0.5, 0.05])
    def test_equilibrium_balances_forces(self, young_muscle, unit, q):
        p, u, g, ksee = young_muscle
        fmax, k = float(u.fmax_N[unit]), float(ksee[unit])
        lce = equilibrium_lce_m(fmax, k, q, g)
        m = p.muscle
        # eq. 17-20 and 14 by hand
        cp = math.sqrt(1.0 - (m.lce_opt_m * math.sin(math.radians(m.pennation_opt_deg)) / lce) ** 2)
        sel = m.mtu_length_m - lce * cp - m.tendon_slack_m
        fce = k * max(sel, 0.0) ** 2 / cp
        x = lce / m.lce_opt_m
        fiso = max(1.0 - ((x - 1.0) / m.fl_width) ** 2, m.fiso_min)
        assert abs(fce - fmax * q * fiso) < 1e-9 * fmax

    @pytest.mark.parametrize("name", ["young", "old"])
    def test_resting_length_is_every_units_equilibrium_at_q_min(self, name):
        # ksee scales with fmax, so the smallest and the largest unit rest at the same
        # length: the geometry's LCE_REST, from which each run starts
        p, u, g, ksee = muscle_of(name)
        mu = p.muscle
        rest = resting_lce_m(mu)
        assert g[G_LCE_REST] == rest
        for m in (0, -1):
            each = equilibrium_lce_m(float(u.fmax_N[m]), float(ksee[m]), mu.activation_min, g)
            assert each == pytest.approx(rest, rel=1e-14)
        # at rest the CE is longer than at full activation's equilibrium, where the active
        # fibres shorten against the tendon
        assert rest > equilibrium_lce_m(float(u.fmax_N[0]), float(ksee[0]), 1.0, g)

    def test_equilibrium_at_full_activation_near_lce_opt(self, young_muscle):
        # young.yaml: mtu_length_m was chosen so lce = lce_opt at full activation
        _, u, g, ksee = young_muscle
        lce = equilibrium_lce_m(float(u.fmax_N[-1]), float(ksee[-1]), 1.0, g)
        assert lce == pytest.approx(LCE_OPT, rel=1e-3)

    def test_ce_step_stays_at_equilibrium(self, young_muscle):
        _, u, g, ksee = young_muscle
        for m in (0, 60, 119):
            fmax, k = float(u.fmax_N[m]), float(ksee[m])
            arel, brel = float(u.arel[m]), float(u.brel_per_s[m])
            lce = equilibrium_lce_m(fmax, k, 1.0, g)
            new = lce
            for _ in range(100):
                new = ce_step(new, 1.0, DT, fmax, arel, brel, k, g)
            assert abs(new - lce) < 1e-9 * LCE_OPT

    def test_ce_step_relaxes_to_new_equilibrium(self, young_muscle):
        # drop q from 1 to 0.5: the CE cannot hold the force, lengthens (eccentric branch)
        # and settles where the SEE force equals 0.5 fmax f_iso
        _, u, g, ksee = young_muscle
        fmax, k = float(u.fmax_N[-1]), float(ksee[-1])
        arel, brel = float(u.arel[-1]), float(u.brel_per_s[-1])
        start = equilibrium_lce_m(fmax, k, 1.0, g)
        end = equilibrium_lce_m(fmax, k, 0.5, g)
        lce = ce_step(start, 0.5, DT, fmax, arel, brel, k, g)
        assert lce > start
        for _ in range(3000):
            lce = ce_step(lce, 0.5, DT, fmax, arel, brel, k, g)
        assert lce == pytest.approx(end, rel=1e-6)


# --------------------------------------------------------------------------------------
# Step 4a - metabolism (eq. 21-36, App. E-F, Ch. 5)
# --------------------------------------------------------------------------------------


class TestMetabolism:
    def test_h2po4_rest(self):
        # eq. 34: H2PO4 = Pi / (1 + 10**(pH - 6.75))
        expected = 3.94 / (1.0 + 10.0**0.3)
        assert h2po4_mM(3.94, 7.05, 6.75) == pytest.approx(expected, rel=1e-13)
        assert h2po4_mM(3.94, 7.05, 6.75) == pytest.approx(1.315, abs=1e-3)
        assert h2po4_mM(20.0, 6.75, 6.75) == pytest.approx(10.0, rel=1e-13)  # half at pH = pK

    @pytest.mark.parametrize(("pi", "ph"), [(3.94, 7.05), (20.0, 6.75), (33.9, 6.6)])
    def test_buffer_capacity(self, pi, ph):
        # eq. 35 with 2.303: beta = 5 + 2.303 Pi / ((1 + 10**(pH - 6.75)) (1 + 10**(6.75 - pH)))
        expected = 5.0 + 2.303 * pi / ((1.0 + 10.0 ** (ph - 6.75)) * (1.0 + 10.0 ** (6.75 - ph)))
        assert buffer_capacity_mM_per_pH(pi, ph, 5.0, 2.303, 6.75) == pytest.approx(
            expected, rel=1e-13
        )

    def test_buffer_capacity_at_pk(self):
        # at pH = pK the Pi term is 2.303 Pi / 4: Pi = 20 -> 5 + 11.515
        assert buffer_capacity_mM_per_pH(20.0, 6.75, 5.0, 2.303, 6.75) == pytest.approx(16.515)

    def test_metabolic_drive_young(self):
        # App. D eq. 21: (0.0045 - 0.0161 A + 4.19e-5 A**2) / (-1.189), A = 100 q
        a = 100.0
        by_hand = (0.0045 - 0.0161 * a + 4.19e-5 * a * a) / -1.189
        got = metabolic_drive(1.0, 0.0045, -0.0161, 4.19e-5, 0.0, 0.0, -1.189)
        assert got == pytest.approx(by_hand, rel=1e-13)
        assert got == pytest.approx(1.0, rel=3e-3)
        a = 50.0
        half = (0.0045 - 0.0161 * a + 4.19e-5 * a * a) / -1.189
        assert metabolic_drive(0.5, 0.0045, -0.0161, 4.19e-5, 0.0, 0.0, -1.189) == pytest.approx(
            half, rel=1e-13
        )
        # A = 0: 0.0045/-1.189 < 0 -> floored at 0
        assert metabolic_drive(0.0, 0.0045, -0.0161, 4.19e-5, 0.0, 0.0, -1.189) == 0.0

    def test_metabolic_drive_old(self):
        # App. F eq. 2: (-1.4175 + 1.4046 exp(-0.012 A)) / (-0.9944)
        by_hand = (-1.4175 + 1.4046 * math.exp(-1.2)) / -0.9944
        got = metabolic_drive(1.0, -1.4175, 0.0, 0.0, 1.4046, -0.012, -0.9944)
        assert got == pytest.approx(by_hand, rel=1e-13)
        assert got == pytest.approx(1.0, abs=1e-3)

    def test_polyexp_recovery_coefficients(self):
        pip = 30.0
        # Young eq. 23-24: Pi_ar = -5.049 + 1.196 Pi_p; Pi_kr = 0.0296 + 1.0236 exp(-0.4093 Pi_p)
        assert polyexp(pip, -5.049, 1.196, 0.0, 0.0, 0.0) == pytest.approx(-5.049 + 35.88)
        assert polyexp(pip, 0.0296, 0.0, 0.0, 1.0236, -0.4093) == pytest.approx(
            0.0296 + 1.0236 * math.exp(-12.279), rel=1e-13
        )
        # Old App. F eq. 4-5
        assert polyexp(pip, 0.0203, 0.0009, 0.0, 0.0, 0.0) == pytest.approx(0.0203 + 0.027)
        assert polyexp(pip, -1.2379, 0.117, 0.0354, 0.0, 0.0) == pytest.approx(
            -1.2379 + 3.51 + 31.86
        )

    @pytest.mark.parametrize("ct", [0.0, 5.0, 10.94, 12.0, 30.0])
    def test_pi_rise_sigmoid_is_derivative(self, ct):
        # App. E eq. 1: Pi(Ct) = 48.19 / (1 + exp(-(Ct - 10.94)/6.03)); dPi/dCt numerically
        def pi_of(t: float) -> float:
            return 48.19 / (1.0 + math.exp(-(t - 10.94) / 6.03))

        h = 1e-5
        numeric = (pi_of(ct + h) - pi_of(ct - h)) / (2 * h)
        got = pi_rise_slope_mM_per_s(ct, 0.0, 48.19, 10.94, 6.03)
        assert got == pytest.approx(numeric, rel=1e-7)

    def test_pi_rise_sigmoid_peak(self):
        # the slope peaks at the midpoint: amplitude / (4 width)
        got = pi_rise_slope_mM_per_s(10.94, 0.0, 48.19, 10.94, 6.03)
        assert got == pytest.approx(48.19 / (4 * 6.03), rel=1e-13)

    @pytest.mark.parametrize("ct", [0.0, 3.0, 12.0])
    def test_pi_rise_exponential_is_derivative(self, ct):
        # App. F eq. 1: Pi(Ct) = Pi_a - Pi_b exp(-Pi_c Ct)  (example coefficients 25, 21, 0.12)
        def pi_of(t: float) -> float:
            return 25.0 - 21.0 * math.exp(-0.12 * t)

        h = 1e-5
        numeric = (pi_of(ct + h) - pi_of(ct - h)) / (2 * h)
        got = pi_rise_slope_mM_per_s(ct, 1.0, 25.0, 21.0, 0.12)
        assert got == pytest.approx(numeric, rel=1e-7)

    def test_old_rise_tied_to_dep_max(self):
        # App. F: the initial rate at full activation (act_met = 1, Ct = 0) is Dep_max
        from nmrun.engine.simulation import pack_scalars
        from nmrun.params.schema import exponential_rise_amplitude_mM

        old = load_params("old")
        rise = old.metabolism.pi_rise
        amp = exponential_rise_amplitude_mM(rise, old.metabolism.drive.dep_max_mM_per_s)
        assert amp * rise.rate_per_s == pytest.approx(0.9944, rel=1e-12)
        p = pack_scalars(old, derive_units(old), 0.001)
        slope0 = pi_rise_slope_mM_per_s(0.0, 1.0, p[K.P_RISE_P1], p[K.P_RISE_P2], p[K.P_RISE_P3])
        drive = metabolic_drive(1.0, -1.4175, 0.0, 0.0, 1.4046, -0.012, -0.9944)
        assert slope0 * drive == pytest.approx(0.9944, rel=2e-4)
        # Pi_a = Pi_rest + Pi_b: the curve starts at rest and may not exceed Pi + PCr
        assert p[K.P_RISE_P1] - p[K.P_RISE_P2] == pytest.approx(3.94)
        assert p[K.P_RISE_P1] <= 42.5
        # an explicit amplitude is used as given (the by-eye curve of nmrun 0.1)
        by_eye = rise.model_copy(update={"amplitude_mM": 21.0, "rate_per_s": 0.12})
        assert exponential_rise_amplitude_mM(by_eye, -0.9944) == 21.0

    @pytest.mark.parametrize(
        ("pip", "printed", "reading"),
        [
            (13.5, True, "printed"),  # App. F eq. 5 below the accumulation: Pi settles high
            (13.5, False, "at_least_accumulated"),
            (25.0, True, "at_least_accumulated"),  # above it: the printed value is kept
        ],
    )
    def test_recovery_amplitude_reading(self, pip, printed, reading):
        old_curve = -1.2379 + 0.117 * pip + 0.0354 * pip**2
        got = recovery_amplitude_mM(old_curve, pip, PI_REST, reading == "at_least_accumulated")
        assert got == pytest.approx(old_curve if printed else pip - PI_REST)

    def test_old_printed_amplitude_falls_short_between_3_6_and_21_4_mM(self):
        # eq. 5 = Pi_p - Pi_rest at the roots of 0.0354 x^2 - 0.883 x + 2.7021
        roots = np.sort(np.roots([0.0354, 0.117 - 1.0, -1.2379 + PI_REST]).real)
        assert roots == pytest.approx([3.57, 21.37], abs=0.01)
        shortfall = [
            (x - PI_REST) - (-1.2379 + 0.117 * x + 0.0354 * x * x) for x in np.linspace(4, 21, 2001)
        ]
        assert max(shortfall) == pytest.approx(2.80, abs=0.01)  # at Pi_p = 12.5 mM
        assert recovery_amplitude_mM(-3.0, 4.0, PI_REST, False) == 0.0  # floored at 0

    def test_pi_contraction_rate(self):
        # Ch. 5 eq. 1: slope x act_met x (PCr/PCr_rest)**0.5, PCr = 42.5 - Pi
        assert pi_contraction_rate(2.0, 0.5, PI_REST, PI_REST, PI_TOTAL, 0.5) == pytest.approx(1.0)
        expected = 2.0 * 0.5 * ((42.5 - 22.5) / (42.5 - 3.94)) ** 0.5
        assert pi_contraction_rate(2.0, 0.5, 22.5, PI_REST, PI_TOTAL, 0.5) == pytest.approx(
            expected, rel=1e-13
        )
        assert pi_contraction_rate(2.0, 0.5, PI_TOTAL, PI_REST, PI_TOTAL, 0.5) == 0.0

    @pytest.mark.parametrize("rt", [0.0, 10.0, 60.0])
    def test_pi_recovery_rate(self, rt):
        # eq. 22b: dPi/dt = -Pi_ar Pi_kr exp(-Pi_kr Rt), the derivative of
        # Pi(Rt) = Pi_p - Pi_ar (1 - exp(-Pi_kr Rt)); Young coefficients at Pi_p = 30
        pip = 30.0
        ar = -5.049 + 1.196 * pip
        kr = 0.0296 + 1.0236 * math.exp(-0.4093 * pip)

        def pi_of(t: float) -> float:
            return pip - ar * (1.0 - math.exp(-kr * t))

        h = 1e-4
        numeric = (pi_of(rt + h) - pi_of(rt - h)) / (2 * h)
        got = pi_recovery_rate(rt, ar, kr)
        assert got == pytest.approx(numeric, rel=1e-7)
        assert got == pytest.approx(-ar * kr * math.exp(-kr * rt), rel=1e-13)
        assert got < 0

    def test_glycolysis(self):
        l0, km = 1.5, 18.94
        # eq. 28: L = Gact L0 (Pi - Pi_rest) / ((Km - Pi_rest) + (Pi - Pi_rest))
        assert glycolysis_rate_mM_per_s(1.0, l0, PI_REST, PI_REST, km) == 0.0
        assert glycolysis_rate_mM_per_s(1.0, l0, 3.0, PI_REST, km) == 0.0  # below rest
        # Pi - Pi_rest = Km - Pi_rest (Pi = Km): half of Gact L0
        assert glycolysis_rate_mM_per_s(0.8, l0, km, PI_REST, km) == pytest.approx(0.8 * 1.5 / 2)
        x = 30.0 - 3.94
        expected = 0.5 * 1.5 * x / ((18.94 - 3.94) + x)
        assert glycolysis_rate_mM_per_s(0.5, l0, 30.0, PI_REST, km) == pytest.approx(expected)

    def test_proton_coefficient(self):
        dep, const = 1.0, 0.0
        # theta(pH) = theta_rest (1 + 10**(pH_rest - pK)) / (1 + 10**(pH - pK))
        assert proton_coefficient(PH_REST, 0.357, 6.75, PH_REST, dep) == pytest.approx(
            0.357, rel=1e-15
        )
        expected = 0.357 * (1.0 + 10.0**0.3) / (1.0 + 10.0 ** (6.5 - 6.75))
        got = proton_coefficient(6.5, 0.357, 6.75, PH_REST, dep)
        assert got == pytest.approx(expected, rel=1e-13)
        assert got > 0.357  # rises when acidic
        assert proton_coefficient(7.2, 0.357, 6.75, PH_REST, dep) < 0.357
        for ph in (6.5, 7.05, 7.3):
            assert proton_coefficient(ph, 0.14, 6.1, PH_REST, const) == 0.14

    def test_proton_efflux(self):
        # Ch. 5 eq. 2: E_rate (pH_rest - pH) when acidic, else 0
        assert proton_efflux_mM_per_s(6.75, PH_REST, 1.0) == pytest.approx(0.3)
        assert proton_efflux_mM_per_s(6.9, PH_REST, 2.0) == pytest.approx(2.0 * 0.15)
        assert proton_efflux_mM_per_s(PH_REST, PH_REST, 1.0) == 0.0
        assert proton_efflux_mM_per_s(7.2, PH_REST, 1.0) == 0.0

    def test_net_proton_rate(self):
        # eq. 29-31 + Ch. 5: L/1.5 - theta dPi/dt + M oxidative - efflux
        got = net_proton_rate_mM_per_s(0.9, 2.0, 0.5, 0.357, 0.14, 0.1, 1.5)
        assert got == pytest.approx(0.9 / 1.5 - 0.357 * 2.0 + 0.14 * 0.5 - 0.1)


# --------------------------------------------------------------------------------------
# Fatigue (Ch. 5 eq. 4)
# --------------------------------------------------------------------------------------


class TestFatigue:
    def test_activation_limit(self):
        # ActLim = 1.09275 - 0.0175 H2PO4, clipped to [0, 1]
        assert activation_limit(20.0, 1.09275, 0.0175, 1.0) == pytest.approx(1.09275 - 0.35)
        assert activation_limit(10.0, 1.09275, 0.0175, 1.0) == pytest.approx(0.91775)
        assert activation_limit(100.0, 1.09275, 0.0175, 1.0) == 0.0  # 1.09275 - 1.75 < 0
        assert activation_limit(0.0, 1.09275, 0.0175, 1.0) == 1.0

    def test_no_limit_at_rest(self):
        # resting H2PO4 = 3.94/(1 + 10**0.3) = 1.315 mM: 1.09275 - 0.023 = 1.07 -> 1
        h_rest = 3.94 / (1.0 + 10.0**0.3)
        assert 1.09275 - 0.0175 * h_rest > 1.0
        assert activation_limit(h_rest, 1.09275, 0.0175, 1.0) == 1.0

    def test_limit_starts_at_5_3_mM(self):
        # ActLim = 1 at H2PO4 = 0.09275/0.0175 = 5.3 mM
        h1 = 0.09275 / 0.0175
        assert activation_limit(h1 + 1.0, 1.09275, 0.0175, 1.0) == pytest.approx(1.0 - 0.0175)

    def test_disabled(self):
        assert activation_limit(40.0, 1.09275, 0.0175, 0.0) == 1.0

    def test_limited_activation(self):
        # q = max(min(act, ActLim), q_min)
        assert limited_activation(0.9, 0.7, 0.001) == 0.7
        assert limited_activation(0.5, 0.7, 0.001) == 0.5
        assert limited_activation(0.0, 0.7, 0.001) == 0.001


# --------------------------------------------------------------------------------------
# Step 5 - joint (eq. 38-40)
# --------------------------------------------------------------------------------------


class TestJoint:
    def test_moment_arm(self):
        # eq. 39: Lma = Lma0 + Lma0 LmaR / (F_max / F_t) = Lma0 (1 + LmaR F_t / F_max)
        assert moment_arm_m(1433.4, 0.027, 0.249, 1433.4) == pytest.approx(0.027 * 1.249)
        assert moment_arm_m(1433.4, 0.027, 0.249, 1433.4) == pytest.approx(0.033723, rel=1e-12)
        assert moment_arm_m(0.0, 0.027, 0.249, 1433.4) == 0.027

    def test_old_moment_arm_uses_printed_fmax(self):
        # eq. 39 prints F_max = 1433.4 N; the Old model keeps it though its fmax is 1334 N
        old = load_params("old")
        assert old.joint.moment_arm_force_max_N == 1433.4
        lma = moment_arm_m(1334.0, 0.027, 0.249, old.joint.moment_arm_force_max_N)
        assert lma == pytest.approx(0.027 * (1 + 0.249 * 1334.0 / 1433.4), rel=1e-12)

    def test_torque(self):
        # eq. 40: T = F_t Lma
        f = 700.0
        lma = 0.027 * (1.0 + 0.249 * 700.0 / 1433.4)
        assert joint_torque_Nm(f, 0.027, 0.249, 1433.4) == pytest.approx(f * lma, rel=1e-13)
        assert joint_torque_Nm(1433.4, 0.027, 0.249, 1433.4) == pytest.approx(1433.4 * 0.033723)

    def test_predicted_max_torque(self):
        # Ch. 4 Step 1: T_max_est = sum(fmax) Lma_max = 1433.4 x 0.027 x 1.249 = 48.34 N m
        assert predicted_max_torque_Nm(1433.4, 0.027, 0.249) == pytest.approx(1433.4 * 0.033723)


# --------------------------------------------------------------------------------------
# Step 1 - controller (eq. 1-3)
# --------------------------------------------------------------------------------------


class TestController:
    TMAX = 1433.4 * 0.027 * 1.249

    def test_raises_when_below_target(self):
        s = excitation_update(0.3, 10.0, 20.0, self.TMAX, 1000.0, 1000.0, 0.7, DT)
        assert s > 0.3

    def test_lowers_when_above_target(self):
        s = excitation_update(0.3, 30.0, 20.0, self.TMAX, 1000.0, 1000.0, 0.7, DT)
        assert s < 0.3

    def test_unchanged_on_target(self):
        assert excitation_update(0.3, 20.0, 20.0, self.TMAX, 1000.0, 1000.0, 0.7, DT) == 0.3

    def test_seed_literal_steps(self):
        # gains 1000/s x dt 1 ms = 1: eq. 1-3 read per step
        s, tc, tt = 0.3, 10.0, 20.0
        rd = abs(tc - tt) / self.TMAX
        up = excitation_update(s, tc, tt, self.TMAX, 1000.0, 1000.0, 0.7, DT)
        assert up == pytest.approx(s + rd * (1.0 - s), rel=1e-14)  # eq. 2
        tc = 35.0
        rd = abs(tc - tt) / self.TMAX
        down = excitation_update(s, tc, tt, self.TMAX, 1000.0, 1000.0, 0.7, DT)
        assert down == pytest.approx(s - rd**0.7 * s, rel=1e-14)  # eq. 3

    @pytest.mark.parametrize("gain", [1000.0, 1e5])
    @pytest.mark.parametrize(
        ("s", "tc", "tt"),
        [(0.99, 0.0, 1000.0), (0.01, 1000.0, 0.0), (1.0, 0.0, 50.0), (0.0, 50, 0)],
    )
    def test_stays_in_unit_interval(self, gain, s, tc, tt):
        new = excitation_update(s, float(tc), float(tt), self.TMAX, gain, gain, 0.7, DT)
        assert 0.0 <= new <= 1.0


def test_every_jitted_module_keys_the_compile_cache():
    """A jitted module missing from _jit.JIT_MODULES would bring back stale cached kernels."""
    from pathlib import Path

    from nmrun import _jit

    pkg = Path(_jit.__file__).parent
    jitted = {
        p.name for p in pkg.glob("*.py") if "@jit" in p.read_text() or "numba.njit" in p.read_text()
    }
    assert jitted <= set(_jit.JIT_MODULES), jitted - set(_jit.JIT_MODULES)


class _Features(dict):
    def flatten(self) -> str:
        return ",".join(("+" if v else "-") + k for k, v in self.items())


@pytest.mark.parametrize("avx512", [True, False])
def test_512_bit_vectors_only_with_avx512_and_no_user_choice(monkeypatch, avx512):
    import llvmlite.binding
    import numba

    from nmrun import _jit

    fake = _Features(avx2=True, avx512f=avx512)
    monkeypatch.setattr(llvmlite.binding, "get_host_cpu_features", lambda: fake)
    monkeypatch.setattr(numba.config, "CPU_NAME", None)
    monkeypatch.setattr(numba.config, "CPU_FEATURES", None)
    assert _jit.prefer_512_bit_vectors() is avx512
    if avx512:
        assert numba.config.CPU_FEATURES == "+avx2,+avx512f,-prefer-256-bit"
    else:
        assert numba.config.CPU_FEATURES is None
    # a choice the user made (NUMBA_CPU_FEATURES / NUMBA_CPU_NAME) is left alone
    monkeypatch.setattr(numba.config, "CPU_FEATURES", "+avx2")
    assert _jit.prefer_512_bit_vectors() is False
    assert numba.config.CPU_FEATURES == "+avx2"


def test_analytic_muscle_rate_equals_the_hill_equations():
    """The kernel's branch-free, analytic CE rate (inside ce_step_vector) equals ce_rate,
    written directly from eq. 14-20 and the Hill branches, across slack/taut tendon,
    concentric/eccentric and hyperbolic/linear eccentric regions; its SEE force equals
    see_force_N; and the kernel's step equals ce_step_force."""
    import numpy as np

    from nmrun.model.muscle import (
        ce_rate,
        ce_rate_slope_force,
        ce_step_force,
        ce_step_vector,
        cos_pennation,
        equilibrium_lce_m,
        geometry,
        see_force_N,
        see_stiffness_N_per_m2,
        velocity_activation_factor,
    )
    from nmrun.params.loading import load_params

    m = load_params("young").muscle
    g = np.array(geometry(m))
    fmax = 20.0
    ksee = float(see_stiffness_N_per_m2(fmax, m.tendon_slack_m, m.tendon_strain_at_fmax))
    rng = np.random.default_rng(7)
    n_checked = 0
    for q in (0.001, 0.02, 0.3, 0.8, 1.0):
        le = equilibrium_lce_m(fmax, ksee, q, tuple(g))
        for dl in rng.uniform(-0.006, 0.006, 60):
            lce = le + dl
            f, _df, fsee, _dfsee = ce_rate_slope_force(lce, q, fmax, 0.17, 2.45, ksee, g)
            assert f == pytest.approx(
                ce_rate(lce, q, fmax, 0.17, 2.45, ksee, g), rel=1e-11, abs=1e-14
            )
            exact_fsee = see_force_N(lce, cos_pennation(lce, g[3]), g[4], g[5], ksee)
            assert fsee == pytest.approx(exact_fsee, rel=1e-12, abs=1e-12)
            a = ce_step_force(lce, q, 0.001, fmax, 0.17, 2.45, ksee, g)
            fac = velocity_activation_factor(q, g[6], g[7])
            b = ce_step_vector(
                lce,
                q,
                fac,
                0.001,
                fmax,
                0.17,
                2.45,
                ksee,
                g[0],
                g[1],
                g[2],
                g[3],
                g[4],
                g[5],
                g[8],
                g[9],
            )
            assert b == a
            n_checked += 1
    assert n_checked == 300


def test_analytic_muscle_slopes_equal_finite_differences():
    """The CE-rate slope the linearly-implicit step uses, and the SEE-force slope behind the
    first-order force update, equal central differences of the rate and force themselves,
    in the taut-tendon concentric and hyperbolic eccentric regions. In the linear
    continuation near the eccentric asymptote the slope keeps only the dominant force
    term (documented in ce_rate_slope_force): there it is within 3 %, which only changes
    the damping of the implicit step, not the rate it integrates."""
    import numpy as np

    from nmrun.model.muscle import (
        ECCENTRIC_LINEAR_FROM,
        ce_rate,
        ce_rate_slope_force,
        cos_pennation,
        equilibrium_lce_m,
        force_length,
        geometry,
        see_force_N,
        see_stiffness_N_per_m2,
    )
    from nmrun.params.loading import load_params

    m = load_params("young").muscle
    r_linear = 1.0 + ECCENTRIC_LINEAR_FROM * (m.eccentric_force_asymptote - 1.0)
    g = np.array(geometry(m))
    fmax = 20.0
    ksee = float(see_stiffness_N_per_m2(fmax, m.tendon_slack_m, m.tendon_strain_at_fmax))
    h = 1e-8
    n_conc = n_ecc = n_lin = 0
    for q in (0.02, 0.3, 1.0):
        le = equilibrium_lce_m(fmax, ksee, q, tuple(g))
        for dl in (-2e-3, -1e-3, -3e-4, 3e-4, 1e-3, 2e-3):
            lce = le + dl
            f, df, fsee, dfsee = ce_rate_slope_force(lce, q, fmax, 0.17, 2.45, ksee, g)
            fd = (
                ce_rate(lce + h, q, fmax, 0.17, 2.45, ksee, g)
                - ce_rate(lce - h, q, fmax, 0.17, 2.45, ksee, g)
            ) / (2 * h)
            fn_over_fiso = (
                fsee / cos_pennation(lce, g[3]) / (fmax * q) / force_length(lce, g[0], g[1], g[2])
            )
            linear = fn_over_fiso > r_linear
            n_lin += linear
            assert df == pytest.approx(fd, rel=3e-2 if linear else 1e-6)

            def see(x):
                return see_force_N(x, cos_pennation(x, g[3]), g[4], g[5], ksee)

            assert dfsee == pytest.approx((see(lce + h) - see(lce - h)) / (2 * h), rel=1e-5)
            n_conc += f < 0.0  # CE shortening (concentric): too long for the SEE force
            n_ecc += f > 0.0
    assert n_conc >= 6 and n_ecc - n_lin >= 3 and n_lin >= 3


@pytest.mark.parametrize("form", [0.0, 1.0, 2.0])
def test_velocity_activation_factors_equal_the_scalar_form(form):
    """The kernel's per-unit f_ac loop (form chosen outside the loop) gives exactly the
    scalar eq. 15 of every form: van Soest, Umberger, none."""
    import numpy as np

    from nmrun.model.muscle import velocity_activation_factor, velocity_activation_factors

    q = np.linspace(0.001, 1.0, 37)
    out = np.empty_like(q)
    velocity_activation_factors(q, out, form, 3.33 if form == 0.0 else 0.6)
    expected = [velocity_activation_factor(v, form, 3.33 if form == 0.0 else 0.6) for v in q]
    assert out.tolist() == expected
