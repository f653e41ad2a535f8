"""Parameter-set schema (YAML -> pydantic).

One section per step of the physiological pathway. Every field carries its unit
in its name (``_ms``, ``_mM``, ``_N`` ...) or is dimensionless, and its bounds.
The YAML files in ``configs/`` carry the values with their sources in comments;
``docs/model.md`` explains every equation, choice and free parameter.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from nmrun.params.names import Name

SCHEMA_VERSION = 1


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ControllerParams(_Section):
    """Step 1: excitation controller (App. D eq. 1-3, Ch. 4 eq. 1-3).

    Written as rates so that the law does not depend on dt: with
    ``gain_up_per_s = gain_down_per_s = 1/dt = 1000`` it is the seed's literal
    per-millisecond update.
    """

    gain_up_per_s: float = Field(gt=0, le=1e5, description="rate gain when torque < target")
    gain_down_per_s: float = Field(gt=0, le=1e5, description="rate gain when torque > target")
    exponent_down: float = Field(gt=0, le=5, description="exponent r on the relative error (0.7)")


class MotorPoolParams(_Section):
    """Step 2: motor-neuron pool (App. D eq. 4-8, Fuglevand et al. 1993)."""

    n_units: int = Field(ge=1, le=2000, description="number of motor units N")
    recruitment_range: float = Field(gt=1, le=1000, description="RT_N / RT_1 (30)")
    gain_Hz: float = Field(gt=0, le=100, description="firing-rate gain G, Hz per unit of E")
    min_rate_Hz: float = Field(gt=0, le=100, description="minimum firing rate MFR")
    peak_rate_Hz: float = Field(gt=0, le=300, description="peak rate PFR of the first unit")
    peak_rate_range_Hz: float = Field(ge=0, le=200, description="FR_range, eq. 8")
    excitation_max: float | None = Field(
        default=None,
        gt=0,
        le=1e4,
        description="E at S = 1; null = Fuglevand's convention RT_N + (PFR_N - MFR)/G",
    )

    @model_validator(mode="after")
    def _rates(self) -> MotorPoolParams:
        if self.peak_rate_Hz - self.peak_rate_range_Hz < self.min_rate_Hz:
            raise ValueError(
                "peak_rate_Hz - peak_rate_range_Hz (last unit's peak rate) must be "
                f">= min_rate_Hz ({self.min_rate_Hz})"
            )
        return self


class ActivationParams(_Section):
    """Step 3: pulse-driven activation (App. D eq. 9-11, He et al. 1991)."""

    ca_on_ms: float = Field(gt=0, le=500, description="Ca2+ transient 'on' duration per pulse")
    t_act_first_ms: float = Field(gt=0, le=1000, description="activation time constant, unit 1")
    t_act_last_ms: float = Field(gt=0, le=1000, description="activation time constant, unit N")
    t_deact_first_ms: float = Field(gt=0, le=2000, description="deactivation time constant, unit 1")
    t_deact_last_ms: float = Field(gt=0, le=2000, description="deactivation time constant, unit N")


class FiberTypeMix(_Section):
    """Per-unit layout of contractile and metabolic properties (Ch. 3 vs Ch. 4-6)."""

    layout: Literal["gradient", "two_type"] = Field(
        description="gradient: linear/geometric from unit 1 to N (Ch. 4-6); "
        "two_type: type I units take unit-1 values, type II unit-N values (Ch. 3)"
    )
    type_I_fraction: float | None = Field(
        default=None, ge=0, le=1, description="fraction of type I units (two_type layout only)"
    )

    @model_validator(mode="after")
    def _fraction_has_effect(self) -> FiberTypeMix:
        if self.layout == "two_type" and self.type_I_fraction is None:
            raise ValueError("layout two_type needs type_I_fraction (0..1)")
        if self.layout == "gradient" and self.type_I_fraction is not None:
            raise ValueError(
                "type_I_fraction has no effect in layout 'gradient'; set layout: two_type "
                "or remove type_I_fraction"
            )
        return self


class MuscleParams(_Section):
    """Step 4: Hill-type muscle per unit (App. D eq. 12-20; van Soest & Bobbert 1993)."""

    fmax_total_N: float = Field(gt=0, le=1e5, description="sum of unit peak forces")
    fmax_range: float = Field(ge=1, le=1e4, description="fmax_N / fmax_1 fold range (100)")
    lce_opt_m: float = Field(gt=0, le=1, description="optimal CE length")
    fl_width: float = Field(gt=0.05, le=5, description="force-length width (0.56)")
    fiso_min: float = Field(gt=0, le=0.5, description="floor of the force-length factor")
    arel_first: float = Field(gt=0, le=5, description="Hill a/fmax, unit 1")
    arel_last: float = Field(gt=0, le=5, description="Hill a/fmax, unit N")
    brel_first_per_s: float = Field(gt=0, le=100, description="Hill b/lce_opt, unit 1 (1/s)")
    brel_last_per_s: float = Field(gt=0, le=100, description="Hill b/lce_opt, unit N (1/s)")
    velocity_activation_form: Literal["van_soest", "umberger", "none"] = Field(
        description="f_ac of eq. 15: min(1, k*q) | q**k | 1"
    )
    velocity_activation_coef: float = Field(gt=0, le=100, description="k in f_ac")
    eccentric_force_asymptote: float = Field(gt=1, le=5, description="F/F_iso as v -> -inf")
    eccentric_slope_factor: float = Field(gt=0, le=20, description="ecc/conc dF/dv at v = 0")
    pennation_opt_deg: float = Field(ge=0, lt=60, description="pennation at lce_opt")
    tendon_slack_m: float = Field(gt=0, le=2, description="SEE slack length l_slack")
    tendon_strain_at_fmax: float = Field(gt=0.001, le=0.3, description="SEE strain at fmax")
    mtu_length_m: float = Field(gt=0, le=3, description="muscle-tendon length (isometric)")
    activation_min: float = Field(gt=0, le=0.1, description="floor of activation q in eq. 16")
    fiber_types: FiberTypeMix

    @model_validator(mode="after")
    def _geometry(self) -> MuscleParams:
        if self.mtu_length_m <= self.tendon_slack_m:
            raise ValueError("mtu_length_m must exceed tendon_slack_m")
        return self


class SigmoidRise(_Section):
    """Young Pi rise (App. E eq. 1): Pi(Ct) = amplitude / (1 + exp(-(Ct - midpoint)/width))."""

    form: Literal["sigmoid"]
    amplitude_mM: float = Field(gt=0, le=200)
    midpoint_s: float = Field(ge=-1000, le=1000)
    width_s: float = Field(gt=0, le=1000)


class ExponentialRise(_Section):
    """Old Pi rise (App. F eq. 1): Pi(Ct) = Pi_a - Pi_b exp(-Pi_c Ct), used as its derivative
    Pi_b Pi_c exp(-Pi_c Ct).

    ``amplitude_mM`` (Pi_b) null ties the curve to App. F's maximum initial PCr-depletion
    rate: Pi_b = |Dep_max| / Pi_c, so that at full activation (act_met = 1) the initial
    rate is Dep_max; the curve starts at rest (Pi_a = Pi_rest + Pi_b). Only the rate
    constant ``rate_per_s`` (Pi_c) is then free. A number gives Pi_b explicitly.
    """

    form: Literal["exponential"]
    rate_per_s: float = Field(gt=0, le=100, description="Pi_c, rate constant of the rise")
    amplitude_mM: float | None = Field(
        default=None, gt=0, le=200, description="Pi_b; null = |dep_max| / rate_per_s (App. F)"
    )


class PolyExp(_Section):
    """c0 + c1*x + c2*x**2 + exp_amplitude * exp(exp_rate * x).

    ``form: polyexp`` is required so that an ``extends:`` override replaces the
    whole curve (coefficients left out are 0, never inherited from the parent).
    """

    form: Literal["polyexp"]
    c0: float = Field(default=0.0, ge=-1e3, le=1e3)
    c1: float = Field(default=0.0, ge=-1e3, le=1e3)
    c2: float = Field(default=0.0, ge=-1e3, le=1e3)
    exp_amplitude: float = Field(default=0.0, ge=-1e3, le=1e3)
    exp_rate: float = Field(default=0.0, ge=-100, le=100)


def exponential_rise_amplitude_mM(rise: ExponentialRise, dep_max_mM_per_s: float) -> float:
    """Pi_b of an exponential rise: as given, or |Dep_max| / Pi_c (initial slope Dep_max)."""
    if rise.amplitude_mM is not None:
        return rise.amplitude_mM
    return abs(dep_max_mM_per_s) / rise.rate_per_s


class MetabolicDrive(_Section):
    """act_met(A) = PolyExp(A) / dep_max, A = 100*q (App. D eq. 21; App. E eq. 2; App. F eq. 2)."""

    curve: PolyExp
    dep_max_mM_per_s: float = Field(ge=-100, le=100, description="max PCr depletion rate")

    @model_validator(mode="after")
    def _nonzero(self) -> MetabolicDrive:
        if self.dep_max_mM_per_s == 0:
            raise ValueError("dep_max_mM_per_s must be non-zero")
        return self


class MetabolismParams(_Section):
    """Step 4a: bioenergetics per unit (App. D eq. 21-36, App. E-F, Ch. 5)."""

    pi_rest_mM: float = Field(gt=0, le=50)
    phosphate_total_mM: float = Field(gt=0, le=200, description="Pi + PCr")
    ph_rest: float = Field(ge=6, le=8)
    pk_h2po4: float = Field(ge=5, le=8.5, description="pK of H2PO4-/HPO4 2-")
    drive: MetabolicDrive
    pi_rise: Annotated[SigmoidRise | ExponentialRise, Field(discriminator="form")]
    pcr_limit_exponent: float = Field(ge=0, le=5, description="(PCr/PCr_rest)**k, Ch. 5 eq. 1")
    contraction_clock: Literal["reset", "cumulative"] = Field(
        description="Ct restarts at each protocol contraction, or accumulates over the protocol"
    )
    recovery_amplitude_mM: PolyExp = Field(description="Pi_ar(Pi_p), App. E eq. 5 / F eq. 5")
    recovery_rate_per_s: PolyExp = Field(description="Pi_kr(Pi_p), App. E eq. 4 / F eq. 4")
    recovery_amplitude_reading: Literal["printed", "at_least_accumulated"] = Field(
        description="printed: Pi_ar(Pi_p) as fitted (Pi may settle above rest); "
        "at_least_accumulated: Pi_ar >= Pi_p - Pi_rest, so Pi returns to rest"
    )
    glycolysis_t_act_s: float = Field(gt=0, le=100, description="GT_act")
    glycolysis_t_deact_s: float = Field(gt=0, le=100, description="GT_deact")
    glycolysis_peak_mean_mM_per_s: float = Field(
        ge=0, le=20, description="force-weighted mean of L0 over units"
    )
    glycolysis_peak_range: float = Field(ge=1, le=100, description="L0_N / L0_1 (geometric)")
    glycolysis_km_mM: float = Field(gt=0, le=200, description="Km of phosphorylase for Pi")
    atp_per_proton_glycolysis: float = Field(gt=0, le=10, description="eq. 29 (1.5)")
    ck_proton_coef_rest: float = Field(ge=0, le=2, description="theta at pH_rest")
    ck_proton_form: Literal["lohmann", "constant"] = Field(
        description="theta(pH) = theta_rest*(1+10**(pH_rest-pK))/(1+10**(pH-pK)), or constant"
    )
    ck_proton_pk: float = Field(ge=4, le=9, description="pK of the theta(pH) form")
    oxidative_proton_coef_rest: float = Field(ge=0, le=2, description="M at pH_rest")
    oxidative_proton_form: Literal["co2_hydration", "constant"] = Field(
        description="M(pH) = M_rest*(1+10**(pK-pH_rest))/(1+10**(pK-pH)) (falls when acidic)"
    )
    oxidative_proton_pk: float = Field(ge=4, le=9, description="pK of the M(pH) form")
    efflux_rate_mM_per_s_per_pH: float = Field(ge=0, le=100, description="E_rate, Ch. 5 eq. 2")
    buffer_inherent_mM_per_pH: float = Field(gt=0, le=200, description="beta_inh")
    buffer_pi_factor: float = Field(
        ge=0, le=10, description="f in beta_Pi = f Pi/(...) (eq. 35 prints 3.303; ln 10 = 2.303)"
    )

    @model_validator(mode="after")
    def _pools(self) -> MetabolismParams:
        if self.pi_rest_mM >= self.phosphate_total_mM:
            raise ValueError("pi_rest_mM must be below phosphate_total_mM")
        return self


class FatigueParams(_Section):
    """Fatigue: H2PO4- limits activation (Ch. 5 eq. 4): ActLim = intercept - slope*H2PO4."""

    enabled: bool = Field(description="false switches the H2PO4 limit off")
    intercept: float = Field(ge=0, le=5)
    slope_per_mM: float = Field(ge=0, le=1)


class JointParams(_Section):
    """Step 5: ankle joint (App. D eq. 38-40)."""

    moment_arm_rest_m: float = Field(gt=0, le=1, description="Lma0")
    moment_arm_gain: float = Field(ge=0, le=10, description="LmaR")
    moment_arm_force_max_N: float = Field(
        gt=0, le=1e5, description="F_max of eq. 39 (printed 1433.4 N for both models)"
    )


class Params(BaseModel):
    """A complete, resolved parameter set."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    schema_version: Literal[1] = Field(description="parameter-schema version")
    name: Name
    description: str = ""
    controller: ControllerParams
    motor_pool: MotorPoolParams
    activation: ActivationParams
    muscle: MuscleParams
    metabolism: MetabolismParams
    fatigue: FatigueParams
    joint: JointParams
