# Submaximal 12 s contraction at 50 % of predicted max torque (seed Ch. 4-6), recovery to 145 s.
schema_version: 1
name: submax_50
description: 12 s contraction at 50 % of predicted max torque, recovery to 145 s
period_s: 0.005
steps:
  - rest: {duration_s: 1.0}
  - target: {duration_s: 12.0, level: 50}
  - rest: {duration_s: 132.0}
