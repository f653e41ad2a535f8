"""The time-stepping kernel: steps the pathway modules in order, per unit, per batch item.

The arrays and their index constants are declared in :mod:`nmrun.engine.layout` (``L``).
:func:`advance_steps` runs one time step (``dt``) as named passes:

1. :func:`controller_pass` - Step 1, excitation S from the previous step's torque;
2. :func:`activation_pass` - Steps 2-3 and the fatigue cap, per unit: firing rate, pulse
   counter, exact activation step, H2PO4-limited activation q, glycolytic activation
   (:func:`relaxation_pass` when no unit fires, :func:`pulse_activation_pass` under
   single stimulation pulses);
3. :func:`muscle_pass` - Step 4, per unit: linearly-implicit CE step and SEE force
   (after the velocity factors f_ac of every unit);
4. Step 5 - tendon force, moment arm, torque;
5. :func:`metabolism_pass` - Step 4a, per unit, at the end of each metabolic sub-step:
   Pi, protons, pH and the new activation limit (one vectorised loop,
   :func:`metabolism_units`);
6. :func:`record_contraction_pass` every step from the first contraction on (peak over
   the response window, TTI over the drive) and
   :func:`record_sample_pass` on sample steps (series, per-contraction end values).

Passes 1-3, 5 and the per-contraction record are compiled inline (``jit_inline``), so each
unit loop is one loop of :func:`advance_steps` and vectorises as before. Measured while
splitting the step (bench: 0.14 s per Young fatigue run): a pass that takes many arrays
*and* calls another jitted function on arrays costs ~10 % when inlined, so the velocity
factors and the sample writer are called from :func:`advance_steps` itself.

Why this module is long (some 1000 lines): it holds the loop structure only. The
physiology of every pass is a small pure function of its pathway module
(:mod:`nmrun.model.motor_pool`, ``activation``, ``fatigue``, ``muscle``, ``metabolism``,
``joint``, ``controller``), which the passes call and numba inlines; what stays here is
which arrays each pass reads and writes, the unit loops that must stay one loop each to
vectorise (see docs/performance.md, "Three traps"), the quiescence bookkeeping and the
per-contraction and sample records. Splitting the passes into more files would not make a
pass shorter, and would put the arrays one loop shares into several files.

The kernel is resumable: it advances steps ``[k0, k1)`` and leaves the state in
``X``/``Z``. A numerical fault stops the item with a ``FAULT_*`` code in ``Z``.
"""

from __future__ import annotations

import numba
import numpy as np

from nmrun._jit import jit, jit_inline, jit_no_refcounts, jit_parallel, jit_reassoc
from nmrun.engine import layout as L
from nmrun.engine.modes import (
    MODE_EXCITATION,
    MODE_PULSES,
    MODE_REST,
    MODE_STIMULATE,
    MODE_TARGET_FRACTION,
)
from nmrun.model.activation import (
    activation_step,
    advance_counter_by,
    interpulse_steps,
    pulse_on,
)
from nmrun.model.controller import excitation_update
from nmrun.model.fatigue import activation_limit, limited_activation
from nmrun.model.joint import joint_torque_Nm, moment_arm_m
from nmrun.model.metabolism import (
    buffer_capacity_from_power_mM_per_pH,
    glycolysis_rate_mM_per_s,
    h2po4_from_power_mM,
    metabolic_drive,
    net_proton_rate_mM_per_s,
    ph_power,
    pi_contraction_rate,
    pi_recovery_rate,
    pi_rise_slope_mM_per_s,
    polyexp,
    proton_coefficient_from_power,
    proton_efflux_mM_per_s,
    recovery_amplitude_mM,
)
from nmrun.model.motor_pool import firing_rate_Hz
from nmrun.model.muscle import (
    G_C0,
    G_ECC_ASYM,
    G_ECC_SLOPE,
    G_FAC_COEF,
    G_FAC_FORM,
    G_FISO_MIN,
    G_L_MT,
    G_L_SLACK,
    G_LCE_OPT,
    G_LCE_REST,
    G_Q_MIN,
    G_S_PEN,
    ce_step_vector,
    unit_tendon_force_N,
    velocity_activation_factors,
)

# Quiescence: a unit at activation q_min whose CE moves by no more than this in one step
# has settled: it is put at the resting equilibrium its CE creeps towards (put_at_rest)
# and its CE step is skipped until it is activated again. The creep is geometric, so
# putting the unit there once it moves < 1e-7 m per step (0.1 mm/s) only ends it early,
# and a rest ends at the resting force exactly. Against the earlier rule (1e-9, a unit
# frozen where it settled): units settle ~0.7 s after a contraction instead of ~3 s, a
# fatigue_6x12 run is ~10 % faster, its torque within 0.014 % of MVC, and every validate
# check within 2e-6 TTI points and 0.013 tracking-error points (docs/performance.md).
SETTLE_TOL_M = 1e-7


# ------------------------------------------------------------------ per-unit helpers
@jit
def recovery_coefficients(pi_peak_mM, p):
    """Pi_ar and Pi_kr from the Pi at the end of the contraction (App. E eq. 4-5 / F eq. 4-5);
    see :func:`nmrun.model.metabolism.recovery_amplitude_mM` for the amplitude reading."""
    printed = polyexp(
        pi_peak_mM, p[L.P_RA_C0], p[L.P_RA_C1], p[L.P_RA_C2], p[L.P_RA_EA], p[L.P_RA_ER]
    )
    amp = recovery_amplitude_mM(
        printed, pi_peak_mM, p[L.P_PI_REST], p[L.P_RA_AT_LEAST_ACCUMULATED] != 0.0
    )
    rate = polyexp(pi_peak_mM, p[L.P_RK_C0], p[L.P_RK_C1], p[L.P_RK_C2], p[L.P_RK_EA], p[L.P_RK_ER])
    return amp, max(rate, 0.0)


@jit_inline
def metabolic_constants(p):
    """The parameters of the metabolic step, read from ``p`` once per sub-step into a tuple
    (values, not memory: the unit loop then loads nothing conditionally, which would keep
    it from vectorising)."""
    return (
        p[L.P_PI_REST],
        p[L.P_PI_TOTAL],
        p[L.P_KM],
        p[L.P_DRV_C0],
        p[L.P_DRV_C1],
        p[L.P_DRV_C2],
        p[L.P_DRV_EA],
        p[L.P_DRV_ER],
        p[L.P_DRV_DEP],
        p[L.P_THETA],
        p[L.P_THETA_DEP],
        p[L.P_THETA_YFAC],
        p[L.P_THETA_NORM],
        p[L.P_MOX],
        p[L.P_MOX_DEP],
        p[L.P_MOX_YFAC],
        p[L.P_MOX_NORM],
        p[L.P_PH_REST],
        p[L.P_EFFLUX],
        p[L.P_ATP_PER_H],
        p[L.P_BETA_INH],
        p[L.P_BETA_PI],
        p[L.P_PK],
        p[L.P_FAT_INT],
        p[L.P_FAT_SLOPE],
        p[L.P_FAT_ON],
    )


@jit_inline
def unit_metabolism_step(
    pi,
    ph,
    y,
    gact,
    l0,
    q_mean,
    contracting,
    recruited,
    slope,
    rt,
    rec_amp,
    rec_rate,
    dt_met,
    pcr_k,
    mc,
):
    """Explicit step of one unit's Pi and pH over the metabolic sub-step.

    ``y = 10**(pH - pK)`` is carried with the pH (one exp per sub-step gives H2PO4, the
    Pi buffer, theta and M: ``10**(pH - pK_x) = y 10**(pK - pK_x)``, the constant factor
    precomputed). During a protocol contraction Pi rises only in recruited units ("during
    muscle model activation", App. D IVb). Returns (Pi, pH, y, ActLim) at the end of the
    sub-step. ``mc`` is :func:`metabolic_constants`; ``pcr_k`` the PCr exponent, passed
    as a constant where it is 0.5 (see :func:`metabolism_pass`).
    """
    (
        pi_rest,
        pi_total,
        km,
        drv_c0,
        drv_c1,
        drv_c2,
        drv_ea,
        drv_er,
        drv_dep,
        theta_rest,
        theta_dep,
        theta_yfac,
        theta_norm,
        mox_rest,
        mox_dep,
        mox_yfac,
        mox_norm,
        ph_rest,
        efflux,
        atp_per_h,
        beta_inh,
        beta_pi,
        pk,
        fat_int,
        fat_slope,
        fat_on,
    ) = mc
    gly = glycolysis_rate_mM_per_s(gact, l0, pi, pi_rest, km)
    if contracting:
        drive = 0.0
        if recruited:
            drive = metabolic_drive(q_mean, drv_c0, drv_c1, drv_c2, drv_ea, drv_er, drv_dep)
        dpi = pi_contraction_rate(slope, drive, pi, pi_rest, pi_total, pcr_k)
        oxid = 0.0
    else:
        if pi > pi_rest:
            dpi = pi_recovery_rate(rt, rec_amp, rec_rate)
            if pi + dpi * dt_met < pi_rest:
                dpi = (pi_rest - pi) / dt_met
        else:
            dpi = 0.0
        oxid = max(0.0, -dpi - gly)
    # metabolism.proton_coefficient from the carried y (same formula)
    theta = theta_rest
    if theta_dep != 0.0:
        theta = proton_coefficient_from_power(y * theta_yfac, theta_norm, theta_dep)
    mox = mox_rest
    if mox_dep != 0.0:
        mox = proton_coefficient_from_power(y * mox_yfac, mox_norm, mox_dep)
    eff = proton_efflux_mM_per_s(ph, ph_rest, efflux)
    net = net_proton_rate_mM_per_s(gly, dpi, oxid, theta, mox, eff, atp_per_h)
    beta = buffer_capacity_from_power_mM_per_pH(pi, y, beta_inh, beta_pi)
    ph_new = ph - net / beta * dt_met
    pi_new = min(max(pi + dpi * dt_met, pi_rest), pi_total)
    y_new = ph_power(ph_new, pk)
    lim = activation_limit(h2po4_from_power_mM(pi_new, y_new), fat_int, fat_slope, fat_on)
    return pi_new, ph_new, y_new, lim


@jit_reassoc
def tendon_force_sum_N(fsee_N):
    """F_t = sum of the unit SEE forces. Reassociation lets the compiler add in SIMD lanes
    (partial sums; differs from a serial sum only in the last bits)."""
    ft = 0.0
    for m in range(fsee_N.shape[0]):
        ft += fsee_N[m]
    return ft


# ------------------------------------------------------------------ the five passes
@jit_inline
def controller_pass(mode, val, s, torque_prev_Nm, t_max_Nm, gain_up, gain_down, exp_down, dt):
    """Step 1: excitation S of this step and the target torque (NaN if open loop)."""
    target = np.nan
    if mode == MODE_REST or mode == MODE_STIMULATE or mode == MODE_PULSES:
        s = 0.0
    elif mode == MODE_EXCITATION:
        s = val
    else:
        target = val * t_max_Nm if mode == MODE_TARGET_FRACTION else val
        s = excitation_update(s, torque_prev_Nm, target, t_max_Nm, gain_up, gain_down, exp_down, dt)
    return s, target


@jit_inline
def activation_pass(
    is_stim,
    m0,
    val,
    drive_e,
    dt,
    fr_gain,
    mfr,
    ca_on,
    gly_on,
    gly_off,
    q_min,
    rates_known,
    rt_v,
    pfr_v,
    aon_v,
    aoff_v,
    lim_v,
    rec_v,
    cnt_v,
    fr_v,
    ipi_v,
    act_v,
    gact_v,
    qsum_v,
    q_v,
):
    """Steps 2-3 and the fatigue cap, per unit (branch-free: vectorised across units). A
    stimulation train at ``val`` Hz reaches the units from ``m0`` up.

    ``rates_known`` (a constant at each call): the drive is that of the previous step, so
    every firing rate and interpulse interval is the one in ``fr_v``/``ipi_v``; the loop
    then skips the rate and the division of the interval (same numbers)."""
    for m in range(rt_v.shape[0]):
        # Step 2: firing rate (or the stimulation train, to the units it reaches)
        if rates_known:
            fr = fr_v[m]
            ipi = ipi_v[m]
        else:
            stim_fr = val if m >= m0 else 0.0
            fr = stim_fr if is_stim else firing_rate_Hz(drive_e, rt_v[m], pfr_v[m], fr_gain, mfr)
            ipi = interpulse_steps(fr, dt)
            ipi_v[m] = ipi
        # Step 3: pulses and activation (a newly recruited unit fires at once)
        active = fr > 0.0
        counter = cnt_v[m] if (active and rec_v[m] > 0.0) else 0.0
        stim = pulse_on(counter, ca_on) if active else 0.0
        cnt_v[m] = advance_counter_by(counter, ipi) if active else 0.0
        rec_v[m] = 1.0 if active else 0.0
        fr_v[m] = fr
        act = activation_step(act_v[m], stim, aon_v[m], aoff_v[m])
        act_v[m] = act
        # Fatigue: H2PO4 limits activation (limit refreshed every metabolic sub-step)
        q = limited_activation(act, lim_v[m], q_min)
        q_v[m] = q
        # Step 4a (part): glycolytic activation follows the pulses every step
        gact_v[m] = activation_step(gact_v[m], stim, gly_on, gly_off)
        qsum_v[m] += q


@jit_inline
def relaxation_pass(gly_off, q_min, aoff_v, lim_v, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, q_v):
    """:func:`activation_pass` when no unit fires (the drive is below every recruitment
    threshold, as in a rest): Stim = 0 everywhere, so only the falling branch of each
    activation step is left; no firing rate and no interpulse interval (a division per
    unit) to compute. The same arithmetic as that pass, so the same numbers. Returns the
    number of units whose activation is still above 0."""
    n_active = 0
    for m in range(act_v.shape[0]):
        rec_v[m] = 0.0
        cnt_v[m] = 0.0
        fr_v[m] = 0.0
        act = activation_step(act_v[m], 0.0, 0.0, aoff_v[m])
        act_v[m] = act
        q = limited_activation(act, lim_v[m], q_min)
        q_v[m] = q
        gact_v[m] = activation_step(gact_v[m], 0.0, 0.0, gly_off)
        qsum_v[m] += q
        n_active += 1 if act > 0.0 else 0
    return n_active


@jit_inline
def relaxed_pass(gly_off, q_min, gact_v, qsum_v):
    """:func:`relaxation_pass` once it has found every activation at 0 (the subnormal
    guard sets a relaxed unit's to exactly 0, some 2.5 s into a rest): activations stay 0,
    q stays q_min whatever ActLim (>= 0) does, and recruitment, counters and rates stay 0,
    so only the glycolytic activation, which relaxes over seconds, is left to step."""
    for m in range(gact_v.shape[0]):
        gact_v[m] = activation_step(gact_v[m], 0.0, 0.0, gly_off)
        qsum_v[m] += q_min


@jit_inline
def pulse_activation_pass(
    pulse_now,
    m0,
    ca_on,
    gly_on,
    gly_off,
    q_min,
    aon_v,
    aoff_v,
    lim_v,
    rec_v,
    cnt_v,
    fr_v,
    act_v,
    gact_v,
    qsum_v,
    q_v,
):
    """Step 3 under single stimulation pulses (a ``stimulate`` step with ``pulses_ms``):
    every unit from ``m0`` up gets Stim = 1 for Ca_on after each pulse onset; the counter
    is the time since the last pulse, in steps."""
    for m in range(aon_v.shape[0]):
        on = m >= m0
        since = cnt_v[m] + 1.0 if rec_v[m] > 0.0 else ca_on  # no pulse yet: none active
        counter = 0.0 if pulse_now else since
        stim = pulse_on(counter, ca_on) if on else 0.0
        cnt_v[m] = counter if on else 0.0
        rec_v[m] = 1.0 if on else 0.0
        fr_v[m] = 0.0
        act = activation_step(act_v[m], stim, aon_v[m], aoff_v[m])
        act_v[m] = act
        q = limited_activation(act, lim_v[m], q_min)
        q_v[m] = q
        gact_v[m] = activation_step(gact_v[m], stim, gly_on, gly_off)
        qsum_v[m] += q


@jit_inline
def muscle_pass(
    n_hot,
    q_v,
    fac_v,
    lce_v,
    fsee_v,
    settled_v,
    dt,
    fmax_v,
    arel_v,
    brel_v,
    ksee_v,
    lce_opt,
    c0,
    fiso_min,
    s_pen,
    l_mt,
    l_slack,
    ecc_asym,
    ecc_slope,
    q_min,
):
    """Step 4 for units ``[0, n_hot)`` (branch-free, vectorised): CE length and SEE force
    at activation q with velocity factor f_ac. A unit at q_min whose CE moved by at most
    ``SETTLE_TOL_M`` is marked settled. Returns the number of those units whose CE length
    is not finite and positive (an integer sum vectorises).

    (Computing f_ac = min(1, coef q) inside this loop instead of reading ``fac_v`` made a
    run ~12 % slower: interleaved A/B, 25 rounds.)"""
    n_bad = 0
    for m in range(n_hot):
        lce_old = lce_v[m]
        lce_new, fsee_v[m] = ce_step_vector(
            lce_old,
            q_v[m],
            fac_v[m],
            dt,
            fmax_v[m],
            arel_v[m],
            brel_v[m],
            ksee_v[m],
            lce_opt,
            c0,
            fiso_min,
            s_pen,
            l_mt,
            l_slack,
            ecc_asym,
            ecc_slope,
        )
        lce_v[m] = lce_new
        rests = q_v[m] == q_min and abs(lce_new - lce_old) <= SETTLE_TOL_M
        settled_v[m] = 1.0 if rests else 0.0
        n_bad += 0 if (lce_new > 0.0 and lce_new < np.inf) else 1
    return n_bad


@jit_inline
def put_at_rest(m_lo, m_hi, lce_rest, g, lce_v, fsee_v, ksee_v):
    """Units ``[m_lo, m_hi)`` have just settled (:func:`hot_units`): each is put at the
    resting equilibrium its CE was creeping towards (``lce_rest``, the same for every
    unit), so that skipping its step does not freeze it short of it. A unit already there
    is left untouched (a run that starts at rest keeps its first torque exactly)."""
    for m in range(m_lo, m_hi):
        if lce_v[m] != lce_rest:
            lce_v[m] = lce_rest
            fsee_v[m] = unit_tendon_force_N(lce_rest, ksee_v[m], g)


@jit_inline
def hot_units(q_v, settled_v, q_min, n_hot):
    """Units [0, n_hot) need their CE step: above n_hot every unit is at q_min and settled.

    Updated from the previous step's ``n_hot``: units are recruited from the bottom of the
    pool up and relax from the top down (``t_deact`` falls with m), so the boundary moves
    by a few units per step. The top unit is tested on its own as well (a stimulation
    train activates every unit at once).
    """
    n = q_v.shape[0]
    if q_v[n - 1] != q_min:
        return n
    while n_hot < n and (q_v[n_hot] != q_min or settled_v[n_hot] == 0.0):
        n_hot += 1
    while n_hot > 0 and settled_v[n_hot - 1] > 0.0 and q_v[n_hot - 1] == q_min:
        n_hot -= 1
    return n_hot


@jit_inline
def metabolism_units(
    X, U, p, b, gact_v, qsum_v, rec_v, n_met, contracting, slope, rt, dt_met, pcr_k, met_v
):
    """Step 4a for every unit into the arrays ``met_v`` (Pi, pH, 10**(pH - pK), ActLim),
    branch-free so that the loop vectorises (the new state goes to separate arrays, not
    into the rows of ``X`` it reads: see docs/performance.md, "Three traps"). Returns the
    number of units whose pH left its range."""
    pi_v, ph_v, y_v, lim_v = met_v
    mc = metabolic_constants(p)
    n_bad = 0
    for m in range(X.shape[2]):
        pi_new, ph_new, y_new, lim_new = unit_metabolism_step(
            X[b, L.X_PI, m],
            X[b, L.X_PH, m],
            X[b, L.X_PH_POWER, m],
            gact_v[m],
            U[b, L.U_L0, m],
            qsum_v[m] / n_met,
            contracting,
            rec_v[m] > 0.0,
            slope,
            rt,
            X[b, L.X_REC_AMP, m],
            X[b, L.X_REC_RATE, m],
            dt_met,
            pcr_k,
            mc,
        )
        qsum_v[m] = 0.0
        pi_v[m] = pi_new
        ph_v[m] = ph_new
        y_v[m] = y_new
        lim_v[m] = lim_new
        n_bad += 0 if (L.PH_FAULT_MIN < ph_new < L.PH_FAULT_MAX) else 1
    return n_bad


@jit_inline
def metabolism_pass(
    b, X, U, p, gact_v, qsum_v, rec_v, n_met, contracting, slope, rt, dt_met, met_v
):
    """Step 4a, per unit, at the end of a metabolic sub-step. Returns the first unit whose
    pH left its range (a NaN pH included), or -1.

    The PCr exponent of the seed, 0.5, gets a loop of its own with the exponent a
    constant: the compiler then keeps only the square root of ``pi_contraction_rate``
    (a general power is a library call per unit, which would keep the loop scalar)."""
    if p[L.P_PCR_K] == 0.5:
        n_bad = metabolism_units(
            X, U, p, b, gact_v, qsum_v, rec_v, n_met, contracting, slope, rt, dt_met, 0.5, met_v
        )
    else:
        n_bad = metabolism_units(
            X, U, p, b, gact_v, qsum_v, rec_v, n_met, contracting, slope, rt, dt_met,
            p[L.P_PCR_K], met_v,
        )  # fmt: skip
    pi_v, ph_v, y_v, lim_v = met_v
    for m in range(X.shape[2]):  # element by element: no temporary (no allocation)
        X[b, L.X_PI, m] = pi_v[m]
        X[b, L.X_PH, m] = ph_v[m]
        X[b, L.X_PH_POWER, m] = y_v[m]
        X[b, L.X_LIM, m] = lim_v[m]
    if n_bad == 0:
        return -1
    return first_unit_outside(ph_v, L.PH_FAULT_MIN, L.PH_FAULT_MAX)


@jit_reassoc
def whole_muscle_sums(
    weight_v, pi_v, ph_v, y_v, lim_v, l0_v, act_v, gact_v, rec_v, pi_rest_mM, km_mM
):
    """fmax-weighted sums over the units (eq. 37): Pi, pH, H2PO4, glycolytic rate,
    activation, ActLim, and the number of recruited units. Reassociated, so that the sums
    run in SIMD lanes (they differ from serial sums in the last bits only)."""
    pi_w = 0.0
    ph_w = 0.0
    h2_w = 0.0
    gly_w = 0.0
    act_w = 0.0
    lim_w = 0.0
    nrec = 0.0
    for m in range(pi_v.shape[0]):
        w = weight_v[m]
        pi = pi_v[m]
        pi_w += w * pi
        ph_w += w * ph_v[m]
        h2_w += w * h2po4_from_power_mM(pi, y_v[m])
        act_w += w * act_v[m]
        lim_w += w * lim_v[m]
        gly_w += w * glycolysis_rate_mM_per_s(gact_v[m], l0_v[m], pi, pi_rest_mM, km_mM)
        nrec += rec_v[m]
    return pi_w, ph_w, h2_w, gly_w, act_w, lim_w, nrec


@jit
def _write_sample(
    b, j, ts, uo, X, Z, P, U, s, target, ft, save_units, need_units, act_v, fr_v, rec_v, gact_v
):
    """Whole-muscle (fmax-weighted, eq. 37) values of sample ``j``; per-unit series if saved.
    Returns (Pi, pH, H2PO4), the per-contraction end values."""
    pi_w, ph_w, h2_w, gly_w, act_w, lim_w, nrec = whole_muscle_sums(
        U[b, L.U_WEIGHT],
        X[b, L.X_PI],
        X[b, L.X_PH],
        X[b, L.X_PH_POWER],
        X[b, L.X_LIM],
        U[b, L.U_L0],
        act_v,
        gact_v,
        rec_v,
        P[b, L.P_PI_REST],
        P[b, L.P_KM],
    )
    if save_units and need_units:
        for m in range(X.shape[2]):
            uo[b, L.UO_ACT, j, m] = act_v[m]
            uo[b, L.UO_FR, j, m] = fr_v[m]
            uo[b, L.UO_PI, j, m] = X[b, L.X_PI, m]
            uo[b, L.UO_PH, j, m] = X[b, L.X_PH, m]
    torque = Z[b, L.Z_TORQUE]
    if need_units:
        ts[b, L.S_TORQUE, j] = torque
        ts[b, L.S_TARGET, j] = target
        ts[b, L.S_EXC, j] = s
        ts[b, L.S_FT, j] = ft
        ts[b, L.S_LMA, j] = moment_arm_m(ft, P[b, L.P_LMA0], P[b, L.P_LMA_GAIN], P[b, L.P_LMA_FMAX])
        ts[b, L.S_PI, j] = pi_w
        ts[b, L.S_PCR, j] = P[b, L.P_PI_TOTAL] - pi_w
        ts[b, L.S_PH, j] = ph_w
        ts[b, L.S_H2PO4, j] = h2_w
        ts[b, L.S_GLY, j] = gly_w
        ts[b, L.S_ACT, j] = act_w
        ts[b, L.S_LIM, j] = lim_w
        ts[b, L.S_NREC, j] = nrec
    return pi_w, ph_w, h2_w


@jit_inline
def record_contraction_pass(seg, b, c, k, torque, dt, driven):
    """Per-contraction peak and time of peak over the contraction's response window (its
    drive and the rest that follows, until the next contraction starts: a twitch peaks
    after its pulse), and the TTI over the drive itself, at full time resolution."""
    if torque > seg[b, c, L.SEG_PEAK]:
        seg[b, c, L.SEG_PEAK] = torque
        seg[b, c, L.SEG_TPEAK] = (k + 1) * dt
    if driven:
        seg[b, c, L.SEG_TTI] += torque * dt


@jit
def record_sample_pass(
    b,
    j,
    c,
    seg_end,
    need_sample,
    s,
    target,
    ft,
    P,
    U,
    X,
    Z,
    ts,
    uo,
    seg,
    save_units,
    act_v,
    fr_v,
    rec_v,
    gact_v,
):
    """Sample ``j`` of the series (every ``stride`` steps) and a contraction's end values
    (at its last step). Called only on those steps."""
    pi_w, ph_w, h2_w = _write_sample(
        b,
        j,
        ts,
        uo,
        X,
        Z,
        P,
        U,
        s,
        target,
        ft,
        save_units,
        need_sample,
        act_v,
        fr_v,
        rec_v,
        gact_v,
    )
    if seg_end:
        seg[b, c, L.SEG_PI] = pi_w
        seg[b, c, L.SEG_PCR] = P[b, L.P_PI_TOTAL] - pi_w
        seg[b, c, L.SEG_PH] = ph_w
        seg[b, c, L.SEG_H2PO4] = h2_w


# ------------------------------------------------------------------ stepping
@jit
def _load_unit_state(b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v):
    """Copy the per-unit state the steps hold in separate arrays (a scratch set,
    :func:`new_scratch`) from X, as :func:`_store_unit_state` stores it back."""
    for m in range(X.shape[2]):  # element by element: no temporary (no allocation)
        fsee_v[m] = X[b, L.X_FSEE, m]
        settled_v[m] = X[b, L.X_SETTLED, m]
        rec_v[m] = X[b, L.X_RECRUITED, m]
        cnt_v[m] = X[b, L.X_COUNTER, m]
        fr_v[m] = X[b, L.X_FR, m]
        act_v[m] = X[b, L.X_ACT, m]
        gact_v[m] = X[b, L.X_GACT, m]
        qsum_v[m] = X[b, L.X_QSUM, m]


@jit
def _store_unit_state(b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v):
    """Store the per-unit state the steps hold in separate arrays (a scratch set,
    :func:`new_scratch`) back into X."""
    for m in range(X.shape[2]):  # element by element: no temporary (no allocation)
        X[b, L.X_FSEE, m] = fsee_v[m]
        X[b, L.X_SETTLED, m] = settled_v[m]
        X[b, L.X_RECRUITED, m] = rec_v[m]
        X[b, L.X_COUNTER, m] = cnt_v[m]
        X[b, L.X_FR, m] = fr_v[m]
        X[b, L.X_ACT, m] = act_v[m]
        X[b, L.X_GACT, m] = gact_v[m]
        X[b, L.X_QSUM, m] = qsum_v[m]


@jit
def _fault(b, Z, k, m, code):
    Z[b, L.Z_FAULT_STEP] = k
    Z[b, L.Z_FAULT_UNIT] = m
    Z[b, L.Z_FAULT_CODE] = code


@jit
def first_unit_outside(values, lower, upper):
    """First unit whose value is not strictly between ``lower`` and ``upper`` (a NaN
    included), or -1: which unit a pass's fault count is about."""
    for m in range(values.shape[0]):
        if not (lower < values[m] < upper):
            return m
    return -1


@jit
def start_recovery(b, X, p):
    """At a contraction's end: every unit's Pi_ar and Pi_kr from its Pi then (Pi_p)."""
    for m in range(X.shape[2]):
        X[b, L.X_REC_AMP, m], X[b, L.X_REC_RATE, m] = recovery_coefficients(X[b, L.X_PI, m], p)


N_SCRATCH = 15  # arrays in a scratch set (new_scratch)


@jit
def new_scratch(n):
    """A scratch set for ``n`` units: the per-unit arrays :func:`advance_steps` works in,
    ``N_SCRATCH`` separate allocations (LLVM vectorises the passes only when the arrays
    they write are separate: as rows of one array, X, they run their scalar fallback,
    3.5x slower in isolation). Made once per chunk on a batch thread, once per run for the
    serial kernel (by ``Simulation``): not per step."""
    return (
        np.empty(n),  # q
        np.empty(n),  # f_ac
        np.empty(n),  # the metabolic pass's new Pi, pH, 10**(pH - pK), ActLim
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),  # persisted (_load_unit_state): SEE force, a settled unit keeps it
        np.empty(n),  # settled
        np.empty(n),  # recruited
        np.empty(n),  # interpulse counter
        np.empty(n),  # firing rate
        np.empty(n),  # activation
        np.empty(n),  # glycolytic activation
        np.empty(n),  # pulse sum
        np.empty(n),  # interpulse intervals
    )


@jit_no_refcounts
def advance_steps(
    b,
    k0,
    k1,
    dt,
    mode_g,
    value_g,
    contr_g,
    drive_g,
    stride,
    P,
    G,
    U,
    X,
    Z,
    ts,
    uo,
    seg,
    save_units,
    scratch,
):
    """Advance batch item ``b`` over steps [k0, k1) in a scratch set (:func:`new_scratch`),
    its persisted unit state copied in from X first and stored back on every exit.
    Returns ``STATUS_RUNNING``, ``STATUS_FAULT`` (numerical fault, details in Z) or
    ``STATUS_STOPPED`` (task failure: the run of this item has ended).

    Compiled without reference counting: every array it touches is owned by its caller
    for the whole call, and numba's counting of array references (an atomic add at each
    binding of an array to a variable) cost ~20 % of a run in the step loop's branches."""
    if Z[b, L.Z_STOP_STEP] >= 0.0:
        return L.STATUS_STOPPED
    (
        q_v,
        fac_v,
        met_pi_v,
        met_ph_v,
        met_y_v,
        met_lim_v,
        fsee_v,
        settled_v,
        rec_v,
        cnt_v,
        fr_v,
        act_v,
        gact_v,
        qsum_v,
        ipi_v,
    ) = scratch
    _load_unit_state(b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v)
    met_v = (met_pi_v, met_ph_v, met_y_v, met_lim_v)
    n = X.shape[2]
    g = G[b]
    p = P[b]
    n_steps = mode_g.shape[0]
    n_met = int(p[L.P_MET_SUBSTEPS])
    dt_met = n_met * dt
    lce_v = X[b, L.X_LCE]
    lim_v = X[b, L.X_LIM]
    rt_v, pfr_v = U[b, L.U_RT], U[b, L.U_PFR]
    rt_min = np.inf  # below it no unit fires (firing_rate_Hz)
    for m in range(n):
        rt_min = min(rt_min, rt_v[m])
    aon_v, aoff_v = U[b, L.U_ACT_ON], U[b, L.U_ACT_OFF]
    fmax_v, arel_v, brel_v, ksee_v = U[b, L.U_FMAX], U[b, L.U_AREL], U[b, L.U_BREL], U[b, L.U_KSEE]
    fr_gain, mfr, ca_on = p[L.P_FR_GAIN], p[L.P_MFR], p[L.P_CA_ON_STEPS]
    gly_on, gly_off = p[L.P_GLY_DECAY_ON], p[L.P_GLY_DECAY_OFF]
    q_min, fac_form, fac_coef = g[G_Q_MIN], g[G_FAC_FORM], g[G_FAC_COEF]
    lce_opt, c0, fiso_min = g[G_LCE_OPT], g[G_C0], g[G_FISO_MIN]
    s_pen, l_mt, l_slack = g[G_S_PEN], g[G_L_MT], g[G_L_SLACK]
    ecc_asym, ecc_slope = g[G_ECC_ASYM], g[G_ECC_SLOPE]
    lce_rest = g[G_LCE_REST]
    n_hot = n
    # the drive of the previous step's activation pass (none yet in this chunk): while it
    # stays the same, so do the firing rates and intervals (ipi_v, in steps)
    prev_mode, prev_drive, prev_val, prev_m0 = -1, np.nan, np.nan, -1
    # every activation at 0 after a relaxation pass (none known yet in this chunk)
    relaxed = False
    for k in range(k0, k1):
        mode = mode_g[k]
        val = value_g[k]
        c = contr_g[k]
        # clocks: Ct restarts with a contraction, Rt (and Pi_ar, Pi_kr) at its end
        prev_c = Z[b, L.Z_CONTRACTION]
        if c >= 0 and prev_c < 0 and p[L.P_CLOCK_CUMULATIVE] == 0.0:
            Z[b, L.Z_CT] = 0.0
        if c < 0 and prev_c >= 0:
            Z[b, L.Z_RT] = 0.0
            start_recovery(b, X, p)
        Z[b, L.Z_CONTRACTION] = c
        if c >= 0:
            Z[b, L.Z_RESPONSE] = c
        resp = int(Z[b, L.Z_RESPONSE])
        contracting = c >= 0
        ct = Z[b, L.Z_CT]
        rt = Z[b, L.Z_RT]
        sample_now = (k + 1) % stride == 0
        # A step of a rest in which nothing moves any more (every activation at 0, every
        # CE settled: the muscle, its tendon force and the torque stay as they are) that is
        # neither a sample nor the end of a metabolic sub-step: what the full step below
        # would do, without its passes. Only the glycolytic activations and the rest clock
        # advance.
        if (
            relaxed
            and n_hot == 0
            and mode == MODE_REST
            and c < 0
            and prev_c < 0
            and not sample_now
            and (k + 1) % n_met != 0
        ):
            relaxed_pass(gly_off, q_min, gact_v, qsum_v)
            Z[b, L.Z_S] = 0.0
            Z[b, L.Z_RT] = rt + dt
            if resp >= 0:
                record_contraction_pass(seg, b, resp, k, Z[b, L.Z_TORQUE], dt, False)
            Z[b, L.Z_BELOW] = 0.0
            continue

        # 1. controller
        s, target = controller_pass(
            mode,
            val,
            Z[b, L.Z_S],
            Z[b, L.Z_TORQUE],
            p[L.P_TMAX_EST],
            p[L.P_GAIN_UP],
            p[L.P_GAIN_DOWN],
            p[L.P_EXP_DOWN],
            dt,
        )
        # 2. motor pool, activation, fatigue cap
        m0 = n - int(round(drive_g[L.D_INTENSITY, k] * n))
        drive_e = s * p[L.P_EMAX]
        if mode == MODE_PULSES:
            prev_mode = -1  # fr_v and the intervals are no longer those of a drive
            relaxed = False
            pulse_activation_pass(
                val > 0.5,
                m0,
                ca_on,
                gly_on,
                gly_off,
                q_min,
                aon_v,
                aoff_v,
                lim_v,
                rec_v,
                cnt_v,
                fr_v,
                act_v,
                gact_v,
                qsum_v,
                q_v,
            )
        elif mode != MODE_STIMULATE and drive_e < rt_min:
            prev_mode = -1
            if relaxed:
                relaxed_pass(gly_off, q_min, gact_v, qsum_v)
            else:
                n_active = relaxation_pass(
                    gly_off, q_min, aoff_v, lim_v, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, q_v
                )
                relaxed = n_active == 0
        else:
            relaxed = False
            # the drive of the previous step: the same firing rates and intervals
            same = mode == prev_mode and drive_e == prev_drive and val == prev_val and m0 == prev_m0
            if same:
                activation_pass(
                    mode == MODE_STIMULATE, m0, val, drive_e, dt, fr_gain, mfr, ca_on, gly_on,
                    gly_off, q_min, True, rt_v, pfr_v, aon_v, aoff_v, lim_v, rec_v, cnt_v,
                    fr_v, ipi_v, act_v, gact_v, qsum_v, q_v,
                )  # fmt: skip
            else:
                activation_pass(
                    mode == MODE_STIMULATE, m0, val, drive_e, dt, fr_gain, mfr, ca_on, gly_on,
                    gly_off, q_min, False, rt_v, pfr_v, aon_v, aoff_v, lim_v, rec_v, cnt_v,
                    fr_v, ipi_v, act_v, gact_v, qsum_v, q_v,
                )  # fmt: skip
            prev_mode, prev_drive, prev_val, prev_m0 = mode, drive_e, val, m0
        # 3. muscle
        velocity_activation_factors(q_v, fac_v, fac_form, fac_coef)
        n_prev = n_hot
        n_hot = hot_units(q_v, settled_v, q_min, n_hot)
        if n_hot < n_prev:
            put_at_rest(n_hot, n_prev, lce_rest, g, lce_v, fsee_v, ksee_v)
        n_bad = muscle_pass(
            n_hot,
            q_v,
            fac_v,
            lce_v,
            fsee_v,
            settled_v,
            dt,
            fmax_v,
            arel_v,
            brel_v,
            ksee_v,
            lce_opt,
            c0,
            fiso_min,
            s_pen,
            l_mt,
            l_slack,
            ecc_asym,
            ecc_slope,
            q_min,
        )
        if n_bad > 0:
            _fault(b, Z, k, first_unit_outside(lce_v, 0.0, np.inf), L.FAULT_LCE)
            _store_unit_state(b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v)
            return L.STATUS_FAULT
        # 4. joint: tendon force (eq. 38); per-unit forces sampled here if saved
        ft = tendon_force_sum_N(fsee_v)
        if save_units and sample_now:
            j_out = (k + 1) // stride
            for m in range(n):
                uo[b, L.UO_FORCE, j_out, m] = fsee_v[m]
        # 5. bioenergetics, every metabolic sub-step
        if (k + 1) % n_met == 0:
            slope = 0.0
            if contracting:
                slope = pi_rise_slope_mM_per_s(
                    ct, p[L.P_RISE_FORM], p[L.P_RISE_P1], p[L.P_RISE_P2], p[L.P_RISE_P3]
                )
            bad = metabolism_pass(
                b, X, U, p, gact_v, qsum_v, rec_v, n_met, contracting, slope, rt, dt_met, met_v
            )
            if bad >= 0:
                _fault(b, Z, k, bad, L.FAULT_PH)
                _store_unit_state(
                    b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v
                )
                return L.STATUS_FAULT
        # 4. (cont.) joint: moment arm and torque (eq. 39-40)
        torque = joint_torque_Nm(ft, p[L.P_LMA0], p[L.P_LMA_GAIN], p[L.P_LMA_FMAX])
        Z[b, L.Z_TORQUE] = torque
        Z[b, L.Z_S] = s
        if contracting:
            Z[b, L.Z_CT] = ct + dt
        else:
            Z[b, L.Z_RT] = rt + dt
        # 6. record
        seg_end = contracting and (k + 1 == n_steps or contr_g[k + 1] != c)
        if resp >= 0:
            record_contraction_pass(seg, b, resp, k, torque, dt, contracting)
        if sample_now or seg_end:
            record_sample_pass(
                b,
                (k + 1) // stride,
                c,
                seg_end,
                sample_now,
                s,
                target,
                ft,
                P,
                U,
                X,
                Z,
                ts,
                uo,
                seg,
                save_units,
                act_v,
                fr_v,
                rec_v,
                gact_v,
            )
        # task failure: the torque below a fraction of the target for long enough ends the run
        frac = drive_g[L.D_UNTIL_FRACTION, k]
        below = Z[b, L.Z_BELOW] + 1.0 if (contracting and torque < frac * target) else 0.0
        Z[b, L.Z_BELOW] = below
        if below > 0.0 and below >= drive_g[L.D_UNTIL_STEPS, k]:
            Z[b, L.Z_STOP_STEP] = k
            Z[b, L.Z_FAIL_TIME] = (k + 2 - below) * dt
            if not seg_end:  # the contraction ends here: its end values
                record_sample_pass(
                    b, (k + 1) // stride, c, True, False, s, target, ft, P, U, X, Z, ts, uo,
                    seg, save_units, act_v, fr_v, rec_v, gact_v,
                )  # fmt: skip
            _store_unit_state(b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v)
            return L.STATUS_STOPPED
    _store_unit_state(b, X, rec_v, cnt_v, fr_v, act_v, gact_v, qsum_v, fsee_v, settled_v)
    return L.STATUS_RUNNING


@jit
def write_initial_sample(b, P, U, X, Z, ts, uo, save_units, target, ft):
    """Sample 0: the resting state at t = 0."""
    _write_sample(
        b,
        0,
        ts,
        uo,
        X,
        Z,
        P,
        U,
        Z[b, L.Z_S],
        target,
        ft,
        save_units,
        True,
        X[b, L.X_ACT],
        X[b, L.X_FR],
        X[b, L.X_RECRUITED],
        X[b, L.X_GACT],
    )


@jit_parallel
def advance_batch(
    k0, k1, dt, mode_g, value_g, contr_g, drive_g, stride, P, G, U, X, Z, ts, uo, seg, save_units,
    status,
):  # fmt: skip
    """Advance every batch item in parallel (prange over the batch, a scratch set made for
    each); the items' statuses, written into ``status``."""
    nb = P.shape[0]
    for b in numba.prange(nb):
        status[b] = advance_steps(
            b, k0, k1, dt, mode_g, value_g, contr_g, drive_g, stride, P, G, U, X, Z, ts, uo, seg,
            save_units, new_scratch(X.shape[2]),
        )  # fmt: skip
    return status


@jit
def advance_serial(
    k0, k1, dt, mode_g, value_g, contr_g, drive_g, stride, P, G, U, X, Z, ts, uo, seg, save_units,
    status, scratch,
):  # fmt: skip
    """Advance every batch item on the calling thread, one after another in the caller's
    scratch set (:func:`new_scratch`'s arrays); the items' statuses, written into
    ``status``. It allocates nothing, so loading it from the cache imports none of
    numba's array implementation (~30 ms of a command's start-up)."""
    nb = P.shape[0]
    for b in range(nb):
        status[b] = advance_steps(
            b, k0, k1, dt, mode_g, value_g, contr_g, drive_g, stride, P, G, U, X, Z, ts, uo, seg,
            save_units, scratch,
        )  # fmt: skip
    return status
