# H1 step input (seed Ch. 3, "Hypothesis 1"): excitation 0 for 0.5 s, 1 from 0.5 to 4.5 s, 5 s total.
schema_version: 1
name: h1_step_5s
description: Open-loop excitation step 0 -> 1 -> 0 (Ch. 3 H1 test of peak torque)
period_s: 0.001
steps:
  - rest: {duration_s: 0.5}                 # excitation 0
  - excitation: {duration_s: 4.0, level: 1.0}
  - rest: {duration_s: 0.5}
