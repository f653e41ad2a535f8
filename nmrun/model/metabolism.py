"""Step 4a - bioenergetics per unit (seed App. D eq. 21-36; App. E, F; Ch. 5).

States per unit: Pi (mM; PCr = total - Pi), pH, glycolytic activation Gact.
During a contraction Pi rises at the derivative of the fitted Pi(Ct) curve,
scaled by the metabolic drive act_met(100 q) and by (PCr/PCr_rest)**k; after it,
Pi recovers at ``-Pi_ar Pi_kr exp(-Pi_kr Rt)`` with Pi_ar, Pi_kr functions of
the Pi reached at the end of the contraction (Pi_p). Protons: glycolysis makes
L/1.5, creatine kinase consumes theta dPi/dt, oxidative recovery makes M per ATP,
efflux removes E (pH_rest - pH) when acidic; dpH/dt = -(net H+)/beta.
"""

from __future__ import annotations

import math

from nmrun._jit import jit
from nmrun.numerics import exp_vec

PI_RISE_FORMS = {"sigmoid": 0.0, "exponential": 1.0}
LN10 = math.log(10.0)


@jit
def polyexp(x: float, c0: float, c1: float, c2: float, e_amp: float, e_rate: float) -> float:
    """c0 + c1 x + c2 x**2 + e_amp exp(e_rate x): the seed's fitted coefficient curves."""
    v = c0 + c1 * x + c2 * x * x
    if e_amp != 0.0:
        v += e_amp * exp_vec(e_rate * x)
    return v


@jit
def metabolic_drive(
    q: float, c0: float, c1: float, c2: float, e_amp: float, e_rate: float, dep_max: float
) -> float:
    """act_met at A = 100 q (App. D eq. 21 / App. F eq. 2), 1 at A = 100, floored at 0."""
    return max(0.0, polyexp(100.0 * q, c0, c1, c2, e_amp, e_rate) / dep_max)


@jit
def pi_rise_slope_mM_per_s(ct_s: float, form: float, p1: float, p2: float, p3: float) -> float:
    """dPi/dCt of the fitted rise: sigmoid (p1 amplitude, p2 midpoint, p3 width) or
    exponential rise to a plateau (p1 plateau, p2 amplitude, p3 rate)."""
    if form == 0.0:
        e = math.exp(-(ct_s - p2) / p3)
        return p1 * e / (p3 * (1.0 + e) ** 2)
    return p2 * p3 * math.exp(-p3 * ct_s)


@jit
def pi_contraction_rate(
    slope: float, drive: float, pi_mM: float, pi_rest_mM: float, total_mM: float, k: float
) -> float:
    """dPi/dt while contracting: slope x act_met x (PCr/PCr_rest)**k (Ch. 5 eq. 1)."""
    pcr_ratio = max(total_mM - pi_mM, 0.0) / (total_mM - pi_rest_mM)
    if k == 0.5:
        # max(., 0): lets the compiler emit a square-root instruction, not a library
        # call that must set errno on a negative argument (that call keeps loops scalar)
        return slope * drive * math.sqrt(max(pcr_ratio, 0.0))
    return slope * drive * pcr_ratio**k


@jit
def pi_recovery_rate(rt_s: float, amplitude_mM: float, rate_per_s: float) -> float:
    """dPi/dt in recovery: -Pi_ar Pi_kr exp(-Pi_kr Rt) (App. D eq. 22b)."""
    return -amplitude_mM * rate_per_s * exp_vec(-rate_per_s * rt_s)


@jit
def recovery_amplitude_mM(
    printed_mM: float, pi_peak_mM: float, pi_rest_mM: float, at_least_accumulated: bool
) -> float:
    """Pi_ar, the Pi a unit recovers after a contraction that ended at ``pi_peak_mM``.

    ``printed_mM`` is the seed's fitted curve Pi_ar(Pi_p) (App. E eq. 5 / App. F eq. 5),
    floored at 0 (a negative amplitude would make Pi rise in recovery). Read literally,
    Pi settles at Pi_p - Pi_ar, which lies above Pi_rest wherever the curve is below
    Pi_p - Pi_rest (App. F eq. 5: 3.6 < Pi_p < 21.4 mM, up to 2.8 mM short): Pi would
    never recover. With ``at_least_accumulated`` the amplitude is at least the Pi
    accumulated above rest, so the fitted monoexponential ends at its own asymptote,
    rest (a curve above it is already cut at Pi_rest: Pi never goes below rest).
    """
    amp = max(printed_mM, 0.0)
    if at_least_accumulated:
        amp = max(amp, pi_peak_mM - pi_rest_mM)
    return amp


@jit
def glycolysis_rate_mM_per_s(
    gact: float, peak_mM_per_s: float, pi_mM: float, pi_rest_mM: float, km_mM: float
) -> float:
    """L = Gact L0 (Pi - Pi_rest) / ((Km - Pi_rest) + (Pi - Pi_rest)) (eq. 28), ATP units."""
    x = max(pi_mM - pi_rest_mM, 0.0)
    return gact * peak_mM_per_s * x / ((km_mM - pi_rest_mM) + x)


PROTON_COEF_FORMS = {"constant": 0.0, "lohmann": 1.0, "co2_hydration": 2.0}


@jit
def proton_coefficient(
    ph: float, coef_rest: float, pk: float, ph_rest: float, form: float
) -> float:
    """theta (CK) or M (oxidative) at pH, scaled to ``coef_rest`` at pH_rest.

    form 1 (Lohmann, rises when acidic):
        coef_rest (1 + 10**(pH_rest - pK)) / (1 + 10**(pH - pK));
    form 2 (CO2 hydration, falls when acidic):
        coef_rest (1 + 10**(pK - pH_rest)) / (1 + 10**(pK - pH));
    form 0: constant.
    """
    if form == 0.0:
        return coef_rest
    norm = proton_coefficient_norm(coef_rest, pk, ph_rest, form)
    return proton_coefficient_from_power(ph_power(ph, pk), norm, form)


@jit
def proton_coefficient_norm(coef_rest: float, pk: float, ph_rest: float, form: float) -> float:
    """The pH-independent factor of :func:`proton_coefficient` (precomputed by the kernel)."""
    if form == 1.0:
        return coef_rest * (1.0 + math.exp(LN10 * (ph_rest - pk)))
    if form == 2.0:
        return coef_rest * (1.0 + math.exp(LN10 * (pk - ph_rest)))
    return coef_rest


@jit
def proton_coefficient_from_power(y: float, norm: float, form: float) -> float:
    """:func:`proton_coefficient` from ``y = 10**(pH - pK)`` and its normalisation."""
    if form == 1.0:
        return norm / (1.0 + y)
    if form == 2.0:
        return norm / (1.0 + 1.0 / y)
    return norm


@jit
def buffer_capacity_mM_per_pH(
    pi_mM: float, ph: float, inherent: float, pi_factor: float, pk: float
) -> float:
    """beta = beta_inh + f Pi / ((1 + 10**(pH - pK)) (1 + 10**(pK - pH))) (eq. 35)."""
    return buffer_capacity_from_power_mM_per_pH(pi_mM, ph_power(ph, pk), inherent, pi_factor)


@jit
def buffer_capacity_from_power_mM_per_pH(
    pi_mM: float, ph_power: float, inherent: float, pi_factor: float
) -> float:
    """:func:`buffer_capacity_mM_per_pH` given ``ph_power = 10**(pH - pK)`` (the kernel
    carries it with the pH: 10**(pK - pH) = 1 / ph_power)."""
    return inherent + pi_factor * pi_mM / ((1.0 + ph_power) * (1.0 + 1.0 / ph_power))


@jit
def ph_power(ph: float, pk: float) -> float:
    """10**(pH - pK): the HPO4(2-)/H2PO4(-) ratio (Henderson-Hasselbalch)."""
    return exp_vec(LN10 * (ph - pk))


@jit
def h2po4_mM(pi_mM: float, ph: float, pk: float) -> float:
    """Diprotonated phosphate: Pi / (1 + 10**(pH - pK)) (eq. 34)."""
    return h2po4_from_power_mM(pi_mM, ph_power(ph, pk))


@jit
def h2po4_from_power_mM(pi_mM: float, ph_power: float) -> float:
    """:func:`h2po4_mM` given ``ph_power = 10**(pH - pK)``."""
    return pi_mM / (1.0 + ph_power)


@jit
def proton_efflux_mM_per_s(ph: float, ph_rest: float, rate: float) -> float:
    """E_rate (pH_rest - pH) when acidic, else 0 (Ch. 5 eq. 2)."""
    if ph < ph_rest:
        return rate * (ph_rest - ph)
    return 0.0


@jit
def net_proton_rate_mM_per_s(
    glycolysis: float,
    dpi_dt: float,
    oxidative: float,
    theta: float,
    m_ox: float,
    efflux: float,
    atp_per_proton: float,
) -> float:
    """Net H+ load: L/1.5 - theta dPi/dt + M oxidative ATP - efflux (eq. 29-31, Ch. 5)."""
    return glycolysis / atp_per_proton - theta * dpi_dt + m_ox * oxidative - efflux
