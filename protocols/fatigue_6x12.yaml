# Fatigue protocol (seed Ch. 3, 5, 6; Lanza et al.): six 12 s MVCs (target 110 %),
# each followed by 12 s rest; 144 s in all.
schema_version: 1
name: fatigue_6x12
description: Six 12 s MVCs (target 110 % of predicted max), 12 s rest after each, 144 s
period_s: 0.01
steps:
  - repeat:
      count: 6
      steps:
        - target: {duration_s: 12.0, level: 110}
        - rest: {duration_s: 12.0}
