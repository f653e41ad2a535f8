"""Step 4 - Hill-type muscle per unit (seed App. D eq. 12-20; van Soest & Bobbert 1993).

Isometric: the muscle-tendon length is fixed; the state is the contractile
element (CE) length ``lce``. Per unit: peak force ``fmax``, Hill constants
``arel`` (a/fmax) and ``brel`` (b/lce_opt, 1/s), SEE stiffness ``ksee``.
Shared geometry is packed in a tuple (see :func:`geometry`).
"""

from __future__ import annotations

import math

import numpy as np

from nmrun._jit import jit, jit_inline
from nmrun.params.schema import MuscleParams
from nmrun.slots import Slot, SlotSpace, bind

FAC_FORMS = {"van_soest": 0.0, "umberger": 1.0, "none": 2.0}
# Numerical guards (not physiology):
# the pennation sine ratio lce_opt sin(pen_opt)/lce is capped below 1 (fibres at 90 deg);
MAX_PENNATION_SINE = 0.999999
# the eccentric hyperbola is continued linearly from 95 % of the way to its force asymptote,
# so the velocity stays finite for any force (van Soest & Bobbert 1993 do the same).
ECCENTRIC_LINEAR_FROM = 0.95


def force_length_c0(width: float) -> float:
    """c0 = -1/width**2 (eq. 13)."""
    return -1.0 / width**2


#: Muscle constants shared by every unit of a parameter set (the ``g`` tuple / ``G`` row).
GEOMETRY = SlotSpace(
    "G",
    (
        Slot("LCE_OPT", "m", "muscle.lce_opt_m", lambda m: m.lce_opt_m),
        Slot(
            "C0",
            "1",
            "force-length c0 = -1/width**2 (eq. 13)",
            lambda m: force_length_c0(m.fl_width),
        ),
        Slot("FISO_MIN", "1", "muscle.fiso_min", lambda m: m.fiso_min),
        Slot(
            "S_PEN",
            "m",
            "lce_opt sin(pen_opt) (eq. 17)",
            lambda m: m.lce_opt_m * math.sin(math.radians(m.pennation_opt_deg)),
        ),
        Slot("L_MT", "m", "muscle.mtu_length_m", lambda m: m.mtu_length_m),
        Slot("L_SLACK", "m", "muscle.tendon_slack_m", lambda m: m.tendon_slack_m),
        Slot(
            "FAC_FORM",
            "code",
            "muscle.velocity_activation_form",
            lambda m: FAC_FORMS[m.velocity_activation_form],
        ),
        Slot(
            "FAC_COEF", "1", "muscle.velocity_activation_coef", lambda m: m.velocity_activation_coef
        ),
        Slot(
            "ECC_ASYM",
            "1",
            "muscle.eccentric_force_asymptote",
            lambda m: m.eccentric_force_asymptote,
        ),
        Slot("ECC_SLOPE", "1", "muscle.eccentric_slope_factor", lambda m: m.eccentric_slope_factor),
        Slot("Q_MIN", "1", "muscle.activation_min", lambda m: m.activation_min),
        # last: computed from the slots above (resting_lce_m)
        Slot(
            "LCE_REST",
            "m",
            "CE length at rest: the isometric equilibrium at q_min (eq. 14-19)",
            lambda m: resting_lce_m(m),
        ),
    ),
)
(
    G_LCE_OPT, G_C0, G_FISO_MIN, G_S_PEN, G_L_MT, G_L_SLACK,
    G_FAC_FORM, G_FAC_COEF, G_ECC_ASYM, G_ECC_SLOPE, G_Q_MIN, G_LCE_REST,
) = bind(
    GEOMETRY, "LCE_OPT", "C0", "FISO_MIN", "S_PEN", "L_MT", "L_SLACK",
    "FAC_FORM", "FAC_COEF", "ECC_ASYM", "ECC_SLOPE", "Q_MIN", "LCE_REST",
)  # fmt: skip
NG = len(GEOMETRY)


def geometry(m: MuscleParams) -> tuple[float, ...]:
    """Shared muscle constants as a float tuple for the kernel (order of ``GEOMETRY``)."""
    return tuple(float(v) for v in GEOMETRY.pack(m))


def resting_lce_m(m: MuscleParams) -> float:
    """The CE length of every unit at rest (activation q_min, isometric): the units' state
    at t = 0, and where the kernel puts a unit that has settled in a rest.

    It is the same for every unit: ksee scales with fmax (:func:`see_stiffness_N_per_m2`),
    so the balance of SEE and CE forces, divided by fmax, does not depend on the unit.
    """
    g = tuple(float(s.value(m)) for s in GEOMETRY.slots[:G_LCE_REST])  # type: ignore[misc]
    ksee_per_fmax = see_stiffness_N_per_m2(1.0, m.tendon_slack_m, m.tendon_strain_at_fmax)
    return equilibrium_lce_m(1.0, float(ksee_per_fmax), m.activation_min, g)


def see_stiffness_N_per_m2(fmax_N: np.ndarray, tendon_slack_m: float, strain: float) -> np.ndarray:
    """ksee such that fsee = fmax at the given tendon strain (eq. 19: fsee = ksee sel**2)."""
    return np.asarray(fmax_N) / (strain * tendon_slack_m) ** 2


@jit
def force_length(lce_m: float, lce_opt_m: float, c0: float, fiso_min: float) -> float:
    """f_iso = c0 x**2 - 2 c0 x + c0 + 1, x = lce/lce_opt (eq. 14), floored at fiso_min."""
    x = lce_m / lce_opt_m
    return max(c0 * x * x - 2.0 * c0 * x + c0 + 1.0, fiso_min)


@jit
def cos_pennation(lce_m: float, s_pen_m: float) -> float:
    """cos(pen) with pen = asin(lce_opt sin(pen_opt) / lce) (eq. 17)."""
    r = s_pen_m / lce_m
    if r > MAX_PENNATION_SINE:
        r = MAX_PENNATION_SINE
    return math.sqrt(1.0 - r * r)


@jit
def see_force_N(
    lce_m: float, cos_pen: float, l_mt_m: float, l_slack_m: float, ksee: float
) -> float:
    """fsee = ksee max(sel, 0)**2, sel = l_mt - lce cos(pen) - l_slack (eq. 18-19)."""
    sel = l_mt_m - lce_m * cos_pen - l_slack_m
    if sel <= 0.0:
        return 0.0
    return ksee * sel * sel


@jit_inline
def velocity_activation_factor(q: float, form: float, coef: float) -> float:
    """f_ac of eq. 15 (garbled in the seed): van Soest min(1, coef q), Umberger q**coef, or 1."""
    if form == 0.0:
        return min(1.0, coef * q)
    if form == 1.0:
        return q**coef
    return 1.0


@jit
def velocity_activation_factors(q: np.ndarray, out: np.ndarray, form: float, coef: float) -> None:
    """:func:`velocity_activation_factor` of every unit, into ``out``.

    The form is chosen once, outside the loop over units. Inside the loop (as the kernel
    had it) the compiler vectorises by computing every branch for every unit and selecting,
    which turns the Umberger branch into a scalar ``pow`` call per unit even when the van
    Soest form is in use: that made the whole activation pass slower than scalar code.
    """
    n = q.shape[0]
    # the same scalar function in every loop, with the form a constant there
    if form == 0.0:
        for m in range(n):
            out[m] = velocity_activation_factor(q[m], 0.0, coef)
    elif form == 1.0:
        for m in range(n):
            out[m] = velocity_activation_factor(q[m], 1.0, coef)
    else:
        for m in range(n):
            out[m] = velocity_activation_factor(q[m], 2.0, coef)


@jit
def hill_velocity_norm(
    fn: float, fiso: float, arel: float, brel: float, ecc_asym: float, ecc_slope: float
) -> float:
    """CE velocity (lce_opt/s, lengthening > 0) at normalised force ``fn = fce/(fmax q)``.

    Concentric (eq. 16): ``(fn + arel)(v + brel) = (fiso + arel) brel``.
    Eccentric (not printed; van Soest & Bobbert 1993): hyperbola through (0, fiso),
    force asymptote ``ecc_asym fiso``, slope ``ecc_slope`` times the concentric one
    at v = 0; continued linearly near the asymptote.
    """
    if fn <= fiso:
        return brel * (1.0 - (fiso + arel) / (fn + arel))
    c = fiso * (ecc_asym - 1.0) * brel / (ecc_slope * (fiso + arel))
    r = fn / fiso
    r_sw = 1.0 + ECCENTRIC_LINEAR_FROM * (ecc_asym - 1.0)
    if r < r_sw:
        return c * ((ecc_asym - 1.0) / (ecc_asym - r) - 1.0)
    u_sw = c * ((ecc_asym - 1.0) / (ecc_asym - r_sw) - 1.0)
    du = c * (ecc_asym - 1.0) / (ecc_asym - r_sw) ** 2 / fiso
    return u_sw + du * (fn - r_sw * fiso)


@jit
def ce_rate(lce_m: float, q: float, fmax: float, arel: float, brel: float, ksee: float, g) -> float:
    """dlce/dt (m/s) of one unit at activation q (eq. 16-20)."""
    cp = cos_pennation(lce_m, g[G_S_PEN])
    fce = see_force_N(lce_m, cp, g[G_L_MT], g[G_L_SLACK], ksee) / cp
    fiso = force_length(lce_m, g[G_LCE_OPT], g[G_C0], g[G_FISO_MIN])
    v = hill_velocity_norm(fce / (fmax * q), fiso, arel, brel, g[G_ECC_ASYM], g[G_ECC_SLOPE])
    return velocity_activation_factor(q, g[G_FAC_FORM], g[G_FAC_COEF]) * g[G_LCE_OPT] * v


@jit
def ce_rate_and_slope(
    lce_m: float, q: float, fmax: float, arel: float, brel: float, ksee: float, g
) -> tuple[float, float]:
    """dlce/dt (m/s) and its derivative with respect to lce (1/s), analytically."""
    f, df, _fsee, _dfsee = ce_rate_slope_force(lce_m, q, fmax, arel, brel, ksee, g)
    return f, df


@jit
def ce_rate_slope_force(
    lce_m: float, q: float, fmax: float, arel: float, brel: float, ksee: float, g
) -> tuple[float, float, float, float]:
    """dlce/dt (m/s), its slope in lce (1/s), the SEE force (N) and its slope (N/m).

    The analytic form of :func:`ce_rate` (tests hold the rate equal to it); one square
    root and shared intermediates. Near the eccentric asymptote (linear continuation)
    only the dominant force term enters the slope, which is all the linearly-implicit
    step needs.
    """
    return ce_rate_slope_force_vector(
        lce_m,
        q,
        velocity_activation_factor(q, g[G_FAC_FORM], g[G_FAC_COEF]),
        fmax,
        arel,
        brel,
        ksee,
        g[G_LCE_OPT],
        g[G_C0],
        g[G_FISO_MIN],
        g[G_S_PEN],
        g[G_L_MT],
        g[G_L_SLACK],
        g[G_ECC_ASYM],
        g[G_ECC_SLOPE],
    )


@jit
def ce_step(
    lce_m: float, q: float, dt_s: float, fmax: float, arel: float, brel: float, ksee: float, g
) -> float:
    """Linearly-implicit (one Newton step of backward Euler) update of lce over dt."""
    f0, jac = ce_rate_and_slope(lce_m, q, fmax, arel, brel, ksee, g)
    den = 1.0 - dt_s * jac
    if den < 1.0:
        den = 1.0
    return lce_m + dt_s * f0 / den


@jit
def ce_step_force(
    lce_m: float, q: float, dt_s: float, fmax: float, arel: float, brel: float, ksee: float, g
) -> tuple[float, float]:
    """:func:`ce_step` plus the SEE force at the new length, to first order in the step.

    ``fsee(lce + d) = fsee(lce) + fsee'(lce) d``. The neglected term, ksee d**2, is
    largest at activation onset (measured up to ~6e-4 of the unit's fmax, i.e. < 0.06 %
    of MVC torque, in one step) and below 1e-7 fmax in a held contraction; it is not
    carried in the state (the next step starts from the exact force of the new length).
    """
    f0, jac, fsee, dfsee = ce_rate_slope_force(lce_m, q, fmax, arel, brel, ksee, g)
    den = 1.0 - dt_s * jac
    if den < 1.0:
        den = 1.0
    d = dt_s * f0 / den
    return lce_m + d, max(fsee + dfsee * d, 0.0)


@jit_inline
def ce_rate_slope_force_vector(
    lce_m: float,
    q: float,
    fac: float,
    fmax: float,
    arel: float,
    brel: float,
    ksee: float,
    lce_opt: float,
    c0: float,
    fiso_min: float,
    s_pen: float,
    l_mt: float,
    l_slack: float,
    ecc_asym: float,
    ecc_slope: float,
) -> tuple[float, float, float, float]:
    """:func:`ce_rate_slope_force` with the geometry unpacked and f_ac (``fac``) given.

    Written without branches (both Hill branches are computed and one is selected) so that
    the kernel's loop over units, which inlines it, compiles to SIMD code. Divisions are
    what the unit loop spends its time on, so every denominator is first written without
    a division and all five reciprocals come from one (``1/a = b/(ab)``; the product stays
    within about 1e-15 .. 1e5, far from underflow and overflow): with the step itself, two
    divisions per unit-step instead of thirteen. Reciprocals of geometry constants are
    loop-invariant and hoisted out of the unit loop by the compiler.
    """
    # pennation (eq. 17): w = lce cos(pen) = sqrt(lce**2 - s_pen**2), sine ratio capped
    l2 = lce_m * lce_m
    w = math.sqrt(max(l2 - s_pen * s_pen, l2 * (1.0 - MAX_PENNATION_SINE * MAX_PENNATION_SINE)))
    # SEE (eq. 18-19)
    sel = l_mt - w - l_slack
    selp = sel if sel > 0.0 else 0.0
    fsee = ksee * selp * selp
    # force-length (eq. 14)
    x = lce_m * (1.0 / lce_opt)
    fiso_raw = c0 * x * x - 2.0 * c0 * x + c0 + 1.0
    floored = fiso_raw < fiso_min
    fiso = fiso_min if floored else fiso_raw
    dfiso = 0.0 if floored else 2.0 * c0 * (x - 1.0) * (1.0 / lce_opt)
    fq = fmax * q
    ffi = fq * fiso
    fa = fiso + arel
    am1 = ecc_asym - 1.0
    r_sw = 1.0 + ECCENTRIC_LINEAR_FROM * am1
    # Every denominator, free of divisions: the CE force fce = fsee lce / w along the fibres,
    # so fce w = fsee lce; rr = fn / fiso = fce / ffi >= r_sw is tested as a product.
    fce_w = fsee * lce_m
    ffi_w = ffi * w
    lin = fce_w >= r_sw * ffi_w
    a1 = lce_m * w  # 1/lce = w/a1, 1/cos(pen) = lce**2/a1
    a2 = fce_w + arel * fq * w  # (fce + arel fq) w
    a3 = ffi  # fq fiso
    a4 = fa  # fiso + arel
    a5 = (ecc_asym - r_sw) * ffi_w if lin else ecc_asym * ffi_w - fce_w  # (A - rr) ffi w
    # one division for all five reciprocals (prefix and suffix products of the others)
    p12 = a1 * a2
    p123 = p12 * a3
    p1234 = p123 * a4
    s45 = a4 * a5
    s345 = a3 * s45
    inv_all = 1.0 / (p1234 * a5)
    inv_l = w * s345 * a2 * inv_all
    inv_cp = l2 * s345 * a2 * inv_all
    inv_den_c = w * a1 * s345 * inv_all  # 1/(fce + arel fq)
    inv_ffi = p12 * s45 * inv_all
    inv_fa = p123 * a5 * inv_all
    inv_g = ffi_w * p1234 * inv_all  # 1/(A - rg)
    r = min(s_pen * inv_l, MAX_PENNATION_SINE)
    dfsee = -2.0 * ksee * selp * inv_cp
    dcp = r * r * inv_l * inv_cp
    fce = fsee * inv_cp
    dfce = (dfsee - fce * dcp) * inv_cp
    rr = fce * inv_ffi
    fn = rr * fiso
    dfn = dfce * fiso * inv_ffi
    inv_fiso = fq * inv_ffi
    # concentric branch (eq. 16): v = brel (1 - (fiso + arel) / (fn + arel))
    v_c = brel * (1.0 - fa * fq * inv_den_c)
    dv_c = brel * fq * inv_den_c * (fa * inv_den_c * dfce - dfiso)
    # eccentric branch: hyperbola, continued linearly near the asymptote
    k_ecc = am1 * brel * (1.0 / ecc_slope)
    c = fiso * k_ecc * inv_fa
    dv_dfn = c * am1 * inv_g * inv_g * inv_fiso
    dc = k_ecc * arel * inv_fa * inv_fa
    v_e = c * (am1 * inv_g - 1.0) + (dv_dfn * (fn - r_sw * fiso) if lin else 0.0)
    dv_e = dv_dfn * dfn + (0.0 if lin else (dc * (am1 * inv_g - 1.0) - dv_dfn * rr) * dfiso)
    conc = fn <= fiso
    v = v_c if conc else v_e
    dv = dv_c if conc else dv_e
    scale = fac * lce_opt
    return scale * v, scale * dv, fsee, dfsee


@jit_inline
def ce_step_vector(
    lce_m: float,
    q: float,
    fac: float,
    dt_s: float,
    fmax: float,
    arel: float,
    brel: float,
    ksee: float,
    lce_opt: float,
    c0: float,
    fiso_min: float,
    s_pen: float,
    l_mt: float,
    l_slack: float,
    ecc_asym: float,
    ecc_slope: float,
) -> tuple[float, float]:
    """:func:`ce_step_force` for the kernel's vectorised unit loop (no branches)."""
    f0, jac, fsee, dfsee = ce_rate_slope_force_vector(
        lce_m,
        q,
        fac,
        fmax,
        arel,
        brel,
        ksee,
        lce_opt,
        c0,
        fiso_min,
        s_pen,
        l_mt,
        l_slack,
        ecc_asym,
        ecc_slope,
    )
    den = max(1.0 - dt_s * jac, 1.0)
    d = dt_s * f0 / den
    return lce_m + d, max(fsee + dfsee * d, 0.0)


@jit
def unit_tendon_force_N(lce_m: float, ksee: float, g) -> float:
    """Force this unit's SEE transmits along the tendon (eq. 19)."""
    return see_force_N(lce_m, cos_pennation(lce_m, g[G_S_PEN]), g[G_L_MT], g[G_L_SLACK], ksee)


def equilibrium_lce_m(fmax_N: float, ksee: float, q: float, g: tuple[float, ...]) -> float:
    """CE length at which SEE and CE forces balance at constant activation q (isometric rest).

    Bisection to the last floating-point digit on a bracket where the imbalance changes sign
    (``fce - fmax q f_iso`` rises monotonically with lce in this range). Written out rather
    than taken from scipy.optimize, whose import alone costs ~36 MB and 0.2 s in a process
    that otherwise never needs it.
    """
    s_pen, l_mt, l_slack = g[G_S_PEN], g[G_L_MT], g[G_L_SLACK]
    free_len = l_mt - l_slack
    hi = math.sqrt(free_len**2 + s_pen**2)  # sel = 0 here: imbalance < 0
    sel_big = 2.0 * math.sqrt(fmax_N / ksee)  # fsee = 4 fmax: imbalance > 0
    lo = math.sqrt(max(free_len - sel_big, 1e-6) ** 2 + s_pen**2)

    def imbalance(lce: float) -> float:
        cp = cos_pennation(lce, s_pen)
        fce = see_force_N(lce, cp, l_mt, l_slack, ksee) / cp
        return fce - fmax_N * q * force_length(lce, g[G_LCE_OPT], g[G_C0], g[G_FISO_MIN])

    f_lo, f_hi = imbalance(lo), imbalance(hi)
    if not (f_lo > 0.0 > f_hi):
        raise ValueError(f"no CE equilibrium in [{lo}, {hi}] m (imbalance {f_lo}, {f_hi} N)")
    while True:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # the bracket is two adjacent floats
            return mid
        if imbalance(mid) > 0.0:
            lo = mid
        else:
            hi = mid
