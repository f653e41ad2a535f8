# Single 12 s MVC (seed Ch. 4-6): target 110 % of predicted max torque from 1 to 13 s,
# recovery followed to 300 s.
schema_version: 1
name: mvc_12s
description: 12 s maximal voluntary contraction (target 110 % of predicted max), recovery to 300 s
period_s: 0.005
steps:
  - rest: {duration_s: 1.0}
  - target: {duration_s: 12.0, level: 110}
  - rest: {duration_s: 287.0}
