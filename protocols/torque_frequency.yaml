# Torque-frequency (seed Ch. 4 Fig. 4.4, Ch. 6 Fig. 6.2): 1 s pulse trains to every unit,
# open loop, at 10-50 Hz, starting at 0.2 s, with 3 s rest between trains.
# (1 s trains at <= 50 Hz raise H2PO4 too little to engage the fatigue limit.)
schema_version: 1
name: torque_frequency
description: 1 s trains at 10, 15, ..., 50 Hz to every unit (open loop), 3 s rest between
period_s: 0.001
steps:
  - rest: {duration_s: 0.2}
  - stimulate: {duration_s: 1.0, frequency_Hz: 10}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 15}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 20}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 25}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 30}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 35}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 40}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 45}
  - rest: {duration_s: 3.0}
  - stimulate: {duration_s: 1.0, frequency_Hz: 50}
  - rest: {duration_s: 3.0}
