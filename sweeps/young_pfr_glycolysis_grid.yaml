# Two-parameter scan of the Young model on the fatigue protocol (nmrun sweep grid):
# first-unit peak firing rate from the Old value range up to Young's 56 Hz, crossed with the
# force-weighted mean peak glycolytic rate (Old 0.74 -> Young 1.5 mM ATP/s). 8 x 4 = 32 runs.
name: young_pfr_glycolysis_grid
description: PFR x glycolytic capacity, Young model, fatigue_6x12
base: young
protocol: fatigue_6x12
metrics: [fatigue_tti_pct, peak_torque_Nm, end_exercise_h2po4_mM]
grid:
  motor_pool.peak_rate_Hz: {lower: 35, upper: 56, num: 8}
  metabolism.glycolysis_peak_mean_mM_per_s: [0.74, 1.0, 1.25, 1.5]
batch_size: 8
