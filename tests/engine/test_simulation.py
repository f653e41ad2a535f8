"""End-to-end physiology of the engine: published targets, invariants, batch, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import short_protocol

from nmrun import BatchSimulation, Simulation, load_params, load_protocol
from nmrun.engine.reference import run_reference


def test_young_mvc_peak_within_published_sd(young_fatigue):
    # seed Ch. 3: young men 45.0 +/- 6.9 N m
    peak = young_fatigue.summary["peak_torque_Nm"]
    assert 45.0 - 6.9 <= peak <= 45.0 + 6.9


def test_old_mvc_peak_within_published_sd(mvc_short):
    # seed Ch. 3: older men 39.7 +/- 7.9 N m (12 s MVC)
    res = Simulation(load_params("old"), mvc_short).run()
    assert 39.7 - 7.9 <= res.summary["peak_torque_Nm"] <= 39.7 + 7.9


def test_old_fatigues_less_than_young(young_fatigue, old_fatigue):
    # seed Ch. 6: the Old model keeps a larger fraction of its torque
    assert old_fatigue.summary["fatigue_tti_pct"] > young_fatigue.summary["fatigue_tti_pct"]
    assert old_fatigue.summary["fatigue_peak_pct"] > young_fatigue.summary["fatigue_peak_pct"]


def test_mvc_reaches_97pct_within_250ms(young_fatigue):
    # seed Ch. 4: ~97 % of peak within 250 ms of onset
    assert young_fatigue.summary["time_to_97pct_peak_s"] <= 0.25


def test_fatigue_protocol_structure(young_fatigue):
    c = young_fatigue.contractions
    assert c["start_s"].tolist() == [0.0, 24.0, 48.0, 72.0, 96.0, 120.0]
    np.testing.assert_allclose(c["duration_s"], 12.0)
    # torque falls over the protocol while Pi accumulates and pH falls
    assert c["peak_torque_Nm"][-1] < c["peak_torque_Nm"][0]
    assert np.all(np.diff(c["end_pi_mM"]) > 0)
    assert c["end_ph"][-1] < c["end_ph"][0]
    # fatigue metric: TTI of the last contraction over (first peak x 12 s)
    expected = 100 * c["tti_Nms"][-1] / (c["peak_torque_Nm"][0] * 12.0)
    assert young_fatigue.summary["fatigue_tti_pct"] == pytest.approx(expected)


def test_physical_invariants(young_fatigue):
    r = young_fatigue
    p = r.params.metabolism
    us = r.unit_series
    assert us is not None
    act = us["activation"]
    assert act.min() >= 0.0 and act.max() <= 1.0
    np.testing.assert_allclose(r["pi_mM"] + r["pcr_mM"], p.phosphate_total_mM)
    assert us["pi_mM"].min() >= p.pi_rest_mM - 1e-6
    assert np.all((us["ph"] > 6.0) & (us["ph"] < 7.5))
    assert np.all((r["excitation"] >= 0) & (r["excitation"] <= 1))
    # recruitment in size order: whenever unit m fires, every lower-threshold unit fires
    firing = us["firing_rate_Hz"] > 0
    n_firing = firing.sum(axis=1)
    prefix = np.arange(firing.shape[1])[None, :] < n_firing[:, None]
    assert np.array_equal(firing, prefix)


def test_rest_is_a_steady_state():
    pr = short_protocol([{"rest": {"duration_s": 2.0}}], period_s=0.1)
    r = Simulation(load_params("young"), pr).run()
    assert np.ptp(r["torque_Nm"]) < 1e-9
    np.testing.assert_allclose(r["pi_mM"], 3.94)
    np.testing.assert_allclose(r["ph"], 7.05)


def test_submax_tracking_settles_near_target():
    pr = short_protocol(
        [{"rest": {"duration_s": 0.5}}, {"target": {"duration_s": 4, "level": 50}}], period_s=0.001
    )
    r = Simulation(load_params("young"), pr).run()
    t = r.time_s
    late = (t > 2.5) & (t <= 4.5)
    target = np.nanmean(r["target_torque_Nm"][late])
    assert abs(np.mean(r["torque_Nm"][late]) - target) / target < 0.05


def test_batch_equals_single_runs():
    pr = short_protocol(
        [
            {"target": {"duration_s": 3, "level": 110}},
            {"rest": {"duration_s": 1}},
            {"target": {"duration_s": 2, "level": 30}},
        ],
        period_s=0.01,
    )
    sets = [
        load_params("young"),
        load_params("old"),
        load_params("young", ["motor_pool.peak_rate_Hz=50", "muscle.pennation_opt_deg=12"]),
    ]
    batch = BatchSimulation(sets, pr).run(parallel=True)
    # the serial kernel steps the items one after another in one scratch set
    serial = BatchSimulation(sets, pr).run(parallel=False, chunk_s=0.5)
    for p, rb, rr in zip(sets, batch, serial, strict=True):
        rs = Simulation(p, pr).run()
        for name in rs.series:
            np.testing.assert_array_equal(rb.series[name], rs.series[name], err_msg=name)
            np.testing.assert_array_equal(rr.series[name], rs.series[name], err_msg=name)
        np.testing.assert_equal(rb.summary, rs.summary)  # NaN == NaN here
        np.testing.assert_equal(rr.summary, rs.summary)


def test_determinism():
    pr = short_protocol([{"target": {"duration_s": 2, "level": 40}}], period_s=0.01)
    a = Simulation(load_params("young"), pr).run()
    b = Simulation(load_params("young"), pr).run()
    for name in a.series:
        np.testing.assert_array_equal(a.series[name], b.series[name])


def test_fast_kernel_matches_scipy_reference():
    """Fast kernel vs solve_ivp (Radau, rtol 1e-8) on MVC onset, hold, relaxation and an
    unfused 20 Hz train: max torque difference <= 1 % of MVC (40 units to keep it quick)."""
    params = load_params("young", ["motor_pool.n_units=40"])
    pr = short_protocol(
        [
            {"rest": {"duration_s": 0.05}},
            {"target": {"duration_s": 0.5, "level": 110}},
            {"rest": {"duration_s": 0.25}},
            {"stimulate": {"duration_s": 0.3, "frequency_Hz": 20}},
        ],
        period_s=0.001,
    )
    _t, ref = run_reference(params, pr)
    fast = Simulation(params, pr).run()["torque_Nm"][1:]
    mvc = ref.max()
    assert mvc > 40.0
    assert np.max(np.abs(fast - ref)) <= 0.01 * mvc


def test_protocol_ramp_and_absolute_targets():
    pr = short_protocol(
        [
            {"target": {"duration_s": 2, "level": 0, "end_level": 40}},
            {"target": {"duration_s": 1, "level": 10, "unit": "Nm"}},
        ],
        period_s=0.01,
    )
    r = Simulation(load_params("young"), pr).run()
    tmax = r.meta["predicted_max_torque_Nm"]
    tgt = r["target_torque_Nm"]
    assert tgt[100] == pytest.approx(0.5 * 0.4 * tmax, rel=0.01)
    assert tgt[-1] == pytest.approx(10.0)


def test_torque_frequency_rises_and_old_shifts_left():
    pr = load_protocol("torque_frequency")
    young, old = BatchSimulation([load_params("young"), load_params("old")], pr).run()
    yp, op = young.contractions["peak_torque_Nm"], old.contractions["peak_torque_Nm"]
    # strictly rising up to 40 Hz; at >= 1/Ca_on (43 Hz Young, 34 Hz Old) every unit is
    # fully fused, so the curve plateaus there (a property of the seed's pulse model)
    assert np.all(np.diff(yp[:7]) > 0) and np.all(np.diff(op[:5]) > 0)
    assert np.all(np.diff(yp) >= -1e-9) and np.all(np.diff(op) >= -1e-9)
    # left shift: at low frequencies Old reaches a larger fraction of its 50 Hz torque
    assert np.all((op / op[-1])[:5] > (yp / yp[-1])[:5])


def test_a_scratch_set_is_what_the_serial_kernel_is_given():
    """``Simulation`` makes the serial kernel's scratch set in Python: ``N_SCRATCH`` arrays,
    as many as ``new_scratch`` makes for the batch kernel's threads."""
    from nmrun.engine import kernel as K

    scratch = K.new_scratch(3)
    assert len(scratch) == K.N_SCRATCH
    assert all(a.shape == (3,) and a.dtype == np.float64 for a in scratch)
