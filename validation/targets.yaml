# nmrun validation targets: published human data (mean +/- 1 SD) or the seed's stated bounds.
# role: calibration = free parameters may be fitted to it (nmrun calibrate);
#       validation  = held out, nothing is tuned against it.
# A check passes when the simulated value lies inside mean +/- sd (or the explicit bound).
schema_version: 1
targets:
  - id: H1_young_mvc_step
    description: Young peak torque, 4 s maximal excitation step in a 5 s simulation (Ch. 3 H1)
    params: young
    protocol: h1_step_5s
    metric: peak_torque_Nm
    mean: 45.0
    sd: 6.9
    unit: N m
    source: seed Ch. 3 (H1; young men, n = 8)
    role: validation

  - id: H1_young_mvc_12s
    description: Young peak torque, 12 s MVC (target 110 % of predicted max)
    params: young
    protocol: mvc_12s
    metric: peak_torque_Nm
    mean: 45.0
    sd: 6.9
    unit: N m
    source: seed Ch. 3-4 (young men, n = 8)
    role: validation

  - id: H2_young_fatigue_tti
    description: Young fatigue, TTI of MVC 6 / (baseline peak x 12 s), 6 x 12 s MVC / 12 s rest
    params: young
    protocol: fatigue_6x12
    metric: fatigue_tti_pct
    mean: 73.6
    sd: 8.3
    unit: "%"
    source: seed Ch. 3 (H2), Lanza et al. 2007
    role: validation

  - id: H3_old_mvc_12s
    description: Old peak torque, 12 s MVC
    params: old
    protocol: mvc_12s
    metric: peak_torque_Nm
    mean: 39.7
    sd: 7.9
    unit: N m
    source: seed Ch. 3 (H3; older men, n = 8)
    role: validation

  - id: H3_old_fatigue_tti
    description: Old fatigue, TTI of MVC 6 / (baseline peak x 12 s)
    params: old
    protocol: fatigue_6x12
    metric: fatigue_tti_pct
    mean: 84.6
    sd: 6.9
    unit: "%"
    source: seed Ch. 3 (H3), Lanza et al. 2007
    role: validation

  - id: H3_old_fatigues_less
    description: Old minus Young fatigue TTI on the same protocol is positive (age-related fatigue resistance)
    params: old
    compare_to: young
    protocol: fatigue_6x12
    metric: fatigue_tti_pct
    lower: 0.0
    unit: "% points"
    source: seed Ch. 6
    role: validation

  - id: young_end_exercise_pi
    description: Young Pi at the end of MVC 6 (end of exercise)
    params: young
    protocol: fatigue_6x12
    metric: end_exercise_pi_mM
    mean: 32.6
    sd: 0.9
    unit: mM
    source: seed Ch. 5 (Lanza et al.)
    role: validation

  - id: young_end_exercise_ph
    description: Young pH at the end of MVC 6 (end of exercise)
    params: young
    protocol: fatigue_6x12
    metric: end_exercise_ph
    mean: 6.70
    sd: 0.03
    unit: "1"
    source: seed Ch. 5 (Lanza et al.)
    role: calibration   # the proton efflux rate (free) is fitted to it

  - id: young_mvc_rise_97pct
    description: Time from MVC onset to 97 % of peak torque is at most 250 ms
    params: young
    protocol: mvc_12s
    metric: time_to_97pct_peak_s
    upper: 0.25
    unit: s
    source: seed Ch. 4 ("~97 % of peak torque within 250 ms")
    role: calibration   # controller gains (free) are fitted to it

  - id: young_submax20_tracking
    description: Mean |T - target| / target over the middle 90 % of a 12 s contraction at 20 %
    params: young
    protocol: submax_20
    metric: tracking_error_mean_pct
    upper: 2.1
    unit: "%"
    source: seed Ch. 4 ("torque within 2.1 % for the middle 90 % of contraction time"; read as the mean deviation)
    role: calibration

  - id: young_submax50_tracking
    description: Mean |T - target| / target over the middle 90 % of a 12 s contraction at 50 %
    params: young
    protocol: submax_50
    metric: tracking_error_mean_pct
    upper: 2.1
    unit: "%"
    source: seed Ch. 4 (as above)
    role: calibration

  - id: young_torque_frequency_monotonic
    description: Young peak torque does not fall from 10 to 50 Hz (smallest step between trains >= 0)
    params: young
    protocol: torque_frequency
    metric: tf_min_step_Nm
    lower: 0.0
    unit: N m
    source: seed Ch. 4 Fig. 4.4
    role: validation

  - id: old_torque_frequency_monotonic
    description: Old peak torque does not fall from 10 to 50 Hz
    params: old
    protocol: torque_frequency
    metric: tf_min_step_Nm
    lower: 0.0
    unit: N m
    source: seed Ch. 6 Fig. 6.2
    role: validation

  - id: old_torque_frequency_left_shift
    description: Old minus Young relative torque at <= 30 Hz (fraction of own max) is positive
    params: old
    compare_to: young
    protocol: torque_frequency
    metric: tf_low_frequency_rel_torque
    lower: 0.0
    unit: "1"
    source: seed Ch. 6 Fig. 6.2 (Old curve shifted left)
    role: validation
