"""The one declared layout of the kernel's flat arrays.

Every array the kernel reads or writes is declared here as a sequence of slots
(name, unit, where the value comes from). The index constants the kernel uses
(``L.P_GAIN_UP``, ``L.U_FMAX``, ``L.X_PI``, ``L.S_TORQUE`` ...) and the arrays' packing
are generated from these declarations, so a parameter is added in one place (a slot
here, a field in the schema) and cannot be left unpacked: :meth:`SlotSpace.pack` fails
on a slot without a value and on a non-finite value.

Arrays (B = batch, N = units):

* ``P[B, NP]`` scalar parameters (``SCALARS``), ``U[B, NU, N]`` per-unit constants
  (``UNITS``), ``G[B, NG]`` muscle geometry (:data:`nmrun.model.muscle.GEOMETRY`);
* ``X[B, NX, N]`` per-unit state (``UNIT_STATE``), ``Z[B, NZ]`` per-item state
  (``ITEM_STATE``);
* outputs ``TS[B, NS, n_samples]`` (``SERIES_SPACE``; each series contiguous),
  ``UO[B, NUO, n_samples, N]`` (``UNIT_SERIES_SPACE``),
  ``SEG[B, n_contractions, NSEG]`` (``CONTRACTION_SPACE``);
* fault codes (``FAULT_SPACE``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nmrun.engine.modes import DRIVE_SPACE  # per-step drive (``D[:, k]``): the grid's rows
from nmrun.model.activation import decay_factor
from nmrun.model.controller import predicted_max_torque_Nm
from nmrun.model.metabolism import PI_RISE_FORMS, PROTON_COEF_FORMS, proton_coefficient_norm
from nmrun.model.muscle import see_stiffness_N_per_m2
from nmrun.params.schema import Params, SigmoidRise, exponential_rise_amplitude_mM
from nmrun.params.units import UnitTable
from nmrun.slots import Slot, SlotSpace, declare


@dataclass(frozen=True)
class PackContext:
    """What the packed values are computed from: one parameter set on one time grid."""

    params: Params
    units: UnitTable
    dt_s: float
    metabolic_substeps: int = 1


def field_slot(name: str, unit: str, path: str) -> Slot:
    """A slot that copies the parameter-set field at ``path`` (``controller.gain_up_per_s``)."""
    parts = path.split(".")

    def get(c: PackContext) -> float:
        node: object = c.params
        for part in parts:
            node = getattr(node, part)
        return float(node)  # type: ignore[arg-type]

    return Slot(name, unit, path, get, field=path)


def _polyexp(name: str, unit: str, curve: str) -> tuple[Slot, ...]:
    """The five coefficients of a PolyExp curve at ``metabolism.<curve>``."""

    fields = (("C0", "c0"), ("C1", "c1"), ("C2", "c2"), ("EA", "exp_amplitude"), ("ER", "exp_rate"))
    return tuple(
        field_slot(f"{name}_{short}", unit, f"metabolism.{curve}.{field}")
        for short, field in fields
    )


def _rise(c: PackContext) -> tuple[float, float, float]:
    """Pi-rise coefficients: sigmoid (amplitude, midpoint, width) or exponential
    (Pi_a = Pi_rest + Pi_b, Pi_b, Pi_c)."""
    me = c.params.metabolism
    rise = me.pi_rise
    if isinstance(rise, SigmoidRise):
        return rise.amplitude_mM, rise.midpoint_s, rise.width_s
    amp = exponential_rise_amplitude_mM(rise, me.drive.dep_max_mM_per_s)
    return me.pi_rest_mM + amp, amp, rise.rate_per_s


def _form(table: dict[str, float], value: str) -> float:
    return table[value]


def _met(c: PackContext):  # noqa: ANN202 - shorthand
    return c.params.metabolism


SCALARS = SlotSpace(
    "P",
    (
        # Step 1: controller (App. D eq. 1-3)
        field_slot("GAIN_UP", "1/s", "controller.gain_up_per_s"),
        field_slot("GAIN_DOWN", "1/s", "controller.gain_down_per_s"),
        field_slot("EXP_DOWN", "1", "controller.exponent_down"),
        Slot(
            "TMAX_EST",
            "N m",
            "predicted max torque sum(fmax) Lma0 (1 + LmaR)",
            lambda c: predicted_max_torque_Nm(
                c.params.muscle.fmax_total_N,
                c.params.joint.moment_arm_rest_m,
                c.params.joint.moment_arm_gain,
            ),
        ),
        # Step 2: motor pool (eq. 4-8)
        Slot("EMAX", "1", "excitation drive at S = 1 (derived)", lambda c: c.units.excitation_max),
        field_slot("FR_GAIN", "Hz", "motor_pool.gain_Hz"),
        field_slot("MFR", "Hz", "motor_pool.min_rate_Hz"),
        # Step 3: activation
        Slot(
            "CA_ON_STEPS",
            "steps",
            "activation.ca_on_ms / dt",
            lambda c: round(c.params.activation.ca_on_ms * 1e-3 / c.dt_s, 9),
        ),
        # Step 5: joint (eq. 38-40)
        field_slot("LMA_FMAX", "N", "joint.moment_arm_force_max_N"),
        field_slot("LMA0", "m", "joint.moment_arm_rest_m"),
        field_slot("LMA_GAIN", "1", "joint.moment_arm_gain"),
        # fatigue (Ch. 5 eq. 4)
        Slot(
            "FAT_ON",
            "1",
            "fatigue.enabled (1/0)",
            lambda c: 1.0 if c.params.fatigue.enabled else 0.0,
        ),
        field_slot("FAT_INT", "1", "fatigue.intercept"),
        field_slot("FAT_SLOPE", "1/mM", "fatigue.slope_per_mM"),
        # Step 4a: bioenergetics (eq. 21-36, App. E-F)
        field_slot("PI_REST", "mM", "metabolism.pi_rest_mM"),
        field_slot("PI_TOTAL", "mM", "metabolism.phosphate_total_mM"),
        field_slot("PH_REST", "1", "metabolism.ph_rest"),
        field_slot("PK", "1", "metabolism.pk_h2po4"),
        *_polyexp("DRV", "mM/s", "drive.curve"),  # act_met numerator (eq. 21)
        field_slot("DRV_DEP", "mM/s", "metabolism.drive.dep_max_mM_per_s"),
        Slot(
            "RISE_FORM",
            "code",
            "metabolism.pi_rise.form (0 sigmoid, 1 exponential)",
            lambda c: _form(PI_RISE_FORMS, _met(c).pi_rise.form),
        ),
        Slot("RISE_P1", "mM", "sigmoid amplitude / exponential Pi_a", lambda c: _rise(c)[0]),
        Slot("RISE_P2", "s or mM", "sigmoid midpoint / exponential Pi_b", lambda c: _rise(c)[1]),
        Slot("RISE_P3", "s or 1/s", "sigmoid width / exponential Pi_c", lambda c: _rise(c)[2]),
        field_slot("PCR_K", "1", "metabolism.pcr_limit_exponent"),
        Slot(
            "CLOCK_CUMULATIVE",
            "1",
            "metabolism.contraction_clock == cumulative (1/0)",
            lambda c: 1.0 if _met(c).contraction_clock == "cumulative" else 0.0,
        ),
        *_polyexp("RA", "mM", "recovery_amplitude_mM"),  # Pi_ar(Pi_p)
        *_polyexp("RK", "1/s", "recovery_rate_per_s"),  # Pi_kr(Pi_p)
        Slot(
            "GLY_DECAY_ON",
            "1",
            "exp(-dt / glycolysis_t_act_s)",
            lambda c: decay_factor(_met(c).glycolysis_t_act_s, c.dt_s),
        ),
        Slot(
            "GLY_DECAY_OFF",
            "1",
            "exp(-dt / glycolysis_t_deact_s)",
            lambda c: decay_factor(_met(c).glycolysis_t_deact_s, c.dt_s),
        ),
        field_slot("KM", "mM", "metabolism.glycolysis_km_mM"),
        field_slot("ATP_PER_H", "1", "metabolism.atp_per_proton_glycolysis"),
        field_slot("THETA", "1", "metabolism.ck_proton_coef_rest"),
        field_slot("THETA_PK", "1", "metabolism.ck_proton_pk"),
        Slot(
            "THETA_DEP",
            "code",
            "metabolism.ck_proton_form",
            lambda c: _form(PROTON_COEF_FORMS, _met(c).ck_proton_form),
        ),
        field_slot("MOX", "1", "metabolism.oxidative_proton_coef_rest"),
        field_slot("MOX_PK", "1", "metabolism.oxidative_proton_pk"),
        Slot(
            "MOX_DEP",
            "code",
            "metabolism.oxidative_proton_form",
            lambda c: _form(PROTON_COEF_FORMS, _met(c).oxidative_proton_form),
        ),
        field_slot("EFFLUX", "mM/s/pH", "metabolism.efflux_rate_mM_per_s_per_pH"),
        field_slot("BETA_INH", "mM/pH", "metabolism.buffer_inherent_mM_per_pH"),
        field_slot("BETA_PI", "1", "metabolism.buffer_pi_factor"),
        Slot(
            "MET_SUBSTEPS",
            "steps",
            "metabolic sub-step / dt (protocol)",
            lambda c: float(c.metabolic_substeps),
        ),
        Slot(
            "THETA_NORM",
            "1",
            "pH-independent factor of theta(pH) (derived)",
            lambda c: proton_coefficient_norm(
                _met(c).ck_proton_coef_rest,
                _met(c).ck_proton_pk,
                _met(c).ph_rest,
                _form(PROTON_COEF_FORMS, _met(c).ck_proton_form),
            ),
        ),
        Slot(
            "MOX_NORM",
            "1",
            "pH-independent factor of M(pH) (derived)",
            lambda c: proton_coefficient_norm(
                _met(c).oxidative_proton_coef_rest,
                _met(c).oxidative_proton_pk,
                _met(c).ph_rest,
                _form(PROTON_COEF_FORMS, _met(c).oxidative_proton_form),
            ),
        ),
        # 10**(pH - pK_x) = 10**(pH - pK) 10**(pK - pK_x): one exp per metabolic sub-step
        Slot(
            "THETA_YFAC",
            "1",
            "10**(pK - pK_theta)",
            lambda c: 10.0 ** (_met(c).pk_h2po4 - _met(c).ck_proton_pk),
        ),
        Slot(
            "MOX_YFAC",
            "1",
            "10**(pK - pK_M)",
            lambda c: 10.0 ** (_met(c).pk_h2po4 - _met(c).oxidative_proton_pk),
        ),
        Slot(
            "RA_AT_LEAST_ACCUMULATED",
            "1",
            "metabolism.recovery_amplitude_reading == at_least_accumulated (1/0)",
            lambda c: 1.0 if _met(c).recovery_amplitude_reading == "at_least_accumulated" else 0.0,
        ),
    ),
)

UNITS = SlotSpace(
    "U",
    (
        Slot("RT", "1", "recruitment threshold (eq. 7)", lambda c: c.units.recruitment_threshold),
        Slot("PFR", "Hz", "peak firing rate (eq. 8)", lambda c: c.units.peak_rate_Hz),
        Slot("FMAX", "N", "peak force", lambda c: c.units.fmax_N),
        Slot("AREL", "1", "Hill a/fmax", lambda c: c.units.arel),
        Slot("BREL", "1/s", "Hill b/lce_opt", lambda c: c.units.brel_per_s),
        Slot(
            "KSEE",
            "N/m^2",
            "SEE stiffness (eq. 19)",
            lambda c: see_stiffness_N_per_m2(
                c.units.fmax_N,
                c.params.muscle.tendon_slack_m,
                c.params.muscle.tendon_strain_at_fmax,
            ),
        ),
        Slot(
            "ACT_ON",
            "1",
            "exp(-dt / t_act)",
            lambda c: decay_factor(c.units.t_act_ms * 1e-3, c.dt_s),
        ),
        Slot(
            "ACT_OFF",
            "1",
            "exp(-dt / t_deact)",
            lambda c: decay_factor(c.units.t_deact_ms * 1e-3, c.dt_s),
        ),
        Slot("L0", "mM ATP/s", "peak glycolytic rate", lambda c: c.units.glycolysis_peak_mM_per_s),
        Slot("WEIGHT", "1", "fmax / sum fmax (eq. 37 weights)", lambda c: c.units.force_weights),
    ),
)

# State: initial None = set by engine.simulation.initial_state from the parameter set
UNIT_STATE = SlotSpace(
    "X",
    (
        Slot("ACT", "1", "activation act"),
        Slot("LCE", "m", "CE length (resting equilibrium at t = 0)", initial=None),
        Slot("COUNTER", "s", "time into the current inter-pulse interval"),
        Slot("RECRUITED", "1", "1 while the unit fires"),
        Slot("GACT", "1", "glycolytic activation Gact"),
        Slot("PI", "mM", "inorganic phosphate", initial=None),
        Slot("PH", "1", "intracellular pH", initial=None),
        Slot("REC_AMP", "mM", "recovery amplitude Pi_ar of the last contraction"),
        Slot("REC_RATE", "1/s", "recovery rate Pi_kr of the last contraction"),
        Slot("FR", "Hz", "firing (or stimulation) rate"),
        Slot("LIM", "1", "H2PO4 activation limit ActLim", initial=None),
        Slot("QSUM", "1", "sum of q over the current metabolic sub-step"),
        Slot("PH_POWER", "1", "10**(pH - pK), carried with the pH", initial=None),
        Slot(
            "SETTLED",
            "1",
            "1 while the CE rests at its q_min equilibrium (its step is skipped)",
            initial=1.0,
        ),
        Slot("FSEE", "N", "SEE force of the last step (kept while settled)", initial=None),
    ),
)

ITEM_STATE = SlotSpace(
    "Z",
    (
        Slot("S", "1", "excitation S"),
        Slot("TORQUE", "N m", "joint torque of the last step (controller input)", initial=None),
        Slot("CT", "s", "contraction clock Ct"),
        Slot("RT", "s", "recovery clock Rt"),
        Slot("CONTRACTION", "1", "index of the current contraction (-1 in rest)", initial=-1.0),
        Slot(
            "RESPONSE",
            "1",
            "contraction whose response window is open (until the next one starts; -1 before)",
            initial=-1.0,
        ),
        Slot("FAULT_STEP", "1", "step of a numerical fault"),
        Slot("FAULT_UNIT", "1", "unit of a numerical fault (0-based)"),
        Slot("FAULT_CODE", "1", "FAULT_* code of a numerical fault"),
        Slot("BELOW", "1", "steps the torque has stayed below a task-failure threshold"),
        Slot(
            "STOP_STEP",
            "1",
            "step at which the task failed and the run ended (-1: running)",
            initial=-1.0,
        ),
        Slot("FAIL_TIME", "s", "onset of the task failure (-1: none)", initial=-1.0),
    ),
)

SERIES_SPACE = SlotSpace(
    "S",
    (
        Slot("TORQUE", "N m", "joint torque T = F_t Lma", key="torque_Nm"),
        Slot(
            "TARGET", "N m", "target torque (NaN outside closed-loop steps)", key="target_torque_Nm"
        ),
        Slot("EXC", "1", "excitation S in [0, 1]", key="excitation"),
        Slot("FT", "N", "tendon force F_t = sum of unit SEE forces", key="tendon_force_N"),
        Slot("LMA", "m", "ankle moment arm Lma", key="moment_arm_m"),
        Slot("PI", "mM", "inorganic phosphate, fmax-weighted mean over units", key="pi_mM"),
        Slot("PCR", "mM", "phosphocreatine, fmax-weighted mean", key="pcr_mM"),
        Slot("PH", "1", "intracellular pH, fmax-weighted mean", key="ph"),
        Slot("H2PO4", "mM", "diprotonated phosphate, fmax-weighted mean", key="h2po4_mM"),
        Slot(
            "GLY",
            "mM ATP/s",
            "glycolytic ATP rate L, fmax-weighted mean",
            key="glycolysis_mM_per_s",
        ),
        Slot("ACT", "1", "activation act, fmax-weighted mean", key="activation"),
        Slot(
            "LIM", "1", "H2PO4 activation limit ActLim, fmax-weighted mean", key="activation_limit"
        ),
        Slot("NREC", "1", "number of recruited (firing) units", key="recruited_units"),
    ),
)

UNIT_SERIES_SPACE = SlotSpace(
    "UO",
    (
        Slot("ACT", "1", "activation act", key="activation"),
        Slot("FR", "Hz", "firing (or stimulation) rate", key="firing_rate_Hz"),
        Slot("FORCE", "N", "SEE force", key="force_N"),
        Slot("PI", "mM", "inorganic phosphate", key="pi_mM"),
        Slot("PH", "1", "intracellular pH", key="ph"),
    ),
)

CONTRACTION_SPACE = SlotSpace(
    "SEG",
    (
        Slot("PEAK", "N m", "peak torque", key="peak_torque_Nm"),
        Slot("TTI", "N m s", "time-torque integral", key="tti_Nms"),
        Slot("PI", "mM", "Pi at the contraction's last step", key="end_pi_mM"),
        Slot("PCR", "mM", "PCr at the contraction's last step", key="end_pcr_mM"),
        Slot("PH", "1", "pH at the contraction's last step", key="end_ph"),
        Slot("H2PO4", "mM", "H2PO4 at the contraction's last step", key="end_h2po4_mM"),
        Slot("TPEAK", "s", "time of the peak", key="time_of_peak_s"),
    ),
)

#: What advance_* report per batch item
STATUS_RUNNING, STATUS_FAULT, STATUS_STOPPED = 0, 1, 2

FAULT_SPACE = SlotSpace(
    "FAULT",
    (
        Slot("LCE", "m", "CE length became non-finite or non-positive", key="lce_m"),
        Slot("PH", "1", "pH became non-finite or left (PH_FAULT_MIN, PH_FAULT_MAX)", key="ph"),
    ),
)

# A pH outside this open range is not physiology any more: the run stops with a fault.
PH_FAULT_MIN = 4.0
PH_FAULT_MAX = 9.0

for _space in (
    SCALARS,
    UNITS,
    UNIT_STATE,
    ITEM_STATE,
    SERIES_SPACE,
    UNIT_SERIES_SPACE,
    CONTRACTION_SPACE,
    DRIVE_SPACE,
    FAULT_SPACE,
):
    declare(_space, globals())


def _named(space: SlotSpace) -> tuple[tuple[str, str, str], ...]:
    return tuple((s.key or s.name, s.unit, s.doc) for s in space.slots)


#: (name, unit, description) of the outputs, in array order (the HDF5 writer's layout)
SERIES = _named(SERIES_SPACE)
UNIT_SERIES = _named(UNIT_SERIES_SPACE)
SEG_FIELDS = tuple((name, unit) for name, unit, _doc in _named(CONTRACTION_SPACE))
FAULT_VARS = tuple(s.key or s.name for s in FAULT_SPACE.slots)


def pack_scalars(ctx: PackContext) -> np.ndarray:
    """``P[:]`` for one parameter set."""
    return SCALARS.pack(ctx)


def pack_units(ctx: PackContext) -> np.ndarray:
    """``U[:, m]`` for one parameter set."""
    return UNITS.pack(ctx, width=ctx.units.fmax_N.size)
