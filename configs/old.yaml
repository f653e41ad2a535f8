# nmrun parameter set: Old model (Callahan 2012, Ch. 6, App. F). Only what differs from Young.
extends: young.yaml
name: old
description: Older men (65-80 y, n = 9), ankle dorsiflexors, Callahan 2012 Old model

motor_pool:
  peak_rate_Hz: 45.0             # seed Ch. 6 "Motor Neuron Pool": PFR 56 -> 45 Hz
  peak_rate_range_Hz: 8.0        # seed Ch. 6: range 10 -> 8 Hz (last unit 37 Hz)

activation:
  ca_on_ms: 29.0                 # seed Ch. 6 / Simulation Procedures: 0.029 s
  t_act_last_ms: 45.0            # seed Table 6.1 (range 35 % -> 25 %)
  t_deact_first_ms: 120.0        # seed Table 6.1 / Ch. 6 (92 -> 120 ms)
  t_deact_last_ms: 84.3          # seed Table 6.1

muscle:
  fmax_total_N: 1334.0           # seed Table 6.1: fmax_N 50.73 N (-6.9 %); text says -4.55 % (MODEL.md)
  arel_last: 0.16                # Vmax_N 15.75 lce_opt/s (Table 6.1) = brel 2.52 / arel 0.16 [choice]

metabolism:
  drive:                         # seed App. F eq. 2
    curve: {form: polyexp, c0: -1.4175, exp_amplitude: 1.4046, exp_rate: -0.012}
    dep_max_mM_per_s: -0.9944    # seed App. F, Dep_max = 0.9944 (sign as Young's: act_met(100) = 1)
  pi_rise:                       # seed App. F eq. 1, coefficients not printed: free
    form: exponential
    plateau_mM: 25.0             # free: fit by eye to App. F figure (Pi ~ 20 mM after 12 s MVC)
    amplitude_mM: 21.0           # free: Pi(0) = plateau - amplitude = 4.0 mM ~ Pi_rest
    rate_per_s: 0.12             # free: 0.05-0.3 /s
  recovery_amplitude_mM: {form: polyexp, c0: -1.2379, c1: 0.117, c2: 0.0354}  # seed App. F eq. 5
  recovery_rate_per_s: {form: polyexp, c0: 0.0203, c1: 0.0009}                # seed App. F eq. 4
  glycolysis_peak_mean_mM_per_s: 0.74  # seed Ch. 6: weighted mean 1.50 -> 0.74 mM ATP/s
