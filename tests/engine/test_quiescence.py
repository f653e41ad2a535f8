"""Quiescence: a unit resting at q_min skips its CE step without changing the physiology."""

from __future__ import annotations

import numpy as np
from conftest import short_protocol

from nmrun import BatchSimulation, Simulation, load_params
from nmrun.engine import kernel
from nmrun.engine import layout as L
from nmrun.engine.layout import PackContext, pack_units
from nmrun.engine.simulation import initial_state
from nmrun.model.muscle import G_LCE_REST, geometry
from nmrun.params.units import derive_units


def test_rest_only_run_keeps_the_resting_torque_exactly():
    res = Simulation(load_params("young"), short_protocol([{"rest": {"duration_s": 2.0}}])).run()
    t = res["torque_Nm"]
    assert np.all(t == t[0]) and 0.0 < t[0] < 0.05  # settled from t = 0: nothing moves


def test_relaxed_units_settle_and_return_to_the_resting_force():
    pr = short_protocol(
        [
            {"rest": {"duration_s": 0.5}},
            {"target": {"duration_s": 2, "level": 110}},
            {"rest": {"duration_s": 8.0}},
        ],
        period_s=0.01,
    )
    res = Simulation(load_params("young"), pr).run()
    t = res["torque_Nm"]
    rest0 = t[0]
    # 8 s after the contraction every unit is settled: the torque is constant ...
    assert np.all(t[-50:] == t[-1])
    # ... and within 1e-5 of MVC (47 N m) of the resting torque it started from: exactly
    # that torque, as each unit is put at its resting equilibrium once it moves less than
    # SETTLE_TOL_M per step (put_at_rest)
    assert abs(t[-1] - rest0) < 1e-5 * 47.46
    assert t[-1] == rest0


def test_recruitment_wakes_settled_units():
    pr = short_protocol(
        [{"rest": {"duration_s": 0.2}}, {"stimulate": {"duration_s": 0.3, "frequency_Hz": 40}}],
        period_s=0.001,
    )
    res = Simulation(load_params("young"), pr, save_units=True).run()
    force = res.unit_series["force_N"]
    # every unit (the top one included) develops force once the train starts
    assert np.all(force[-1] > 10 * force[0])


def _pass_state(n: int, seed: int) -> list[np.ndarray]:
    """Per-unit state of a pool relaxing after a contraction (random, reproducible)."""
    rng = np.random.default_rng(seed)
    return [
        np.ones(n),  # rec_v: every unit was recruited
        rng.uniform(0.0, 20.0, n),  # cnt_v
        rng.uniform(8.0, 35.0, n),  # fr_v
        rng.uniform(0.0, 1.0, n),  # act_v
        rng.uniform(0.0, 1.0, n),  # gact_v
        rng.uniform(0.0, 5.0, n),  # qsum_v
        np.zeros(n),  # q_v
    ]


def _pool(n: int) -> tuple[np.ndarray, ...]:
    """(RT, peak rate, activation and deactivation decay factors, ActLim) of a pool."""
    rt = np.linspace(1.0, 50.0, n)
    pfr = np.linspace(35.0, 25.0, n)
    aon, aoff = np.full(n, 0.9), np.linspace(0.95, 0.99, n)
    lim = np.linspace(0.6, 1.0, n)
    return rt, pfr, aon, aoff, lim


def _step_args(drive: float) -> tuple:
    """activation_pass's scalars before ``rates_known``: no train, dt 1 ms, gain 1 Hz,
    MFR 8 Hz, Ca_on 5 steps, glycolytic decays 0.99 / 0.999, q_min 0.01."""
    return (False, 0, 0.0, drive, 0.001, 1.0, 8.0, 5.0, 0.99, 0.999, 0.01)


def test_relaxation_pass_is_the_activation_pass_with_no_unit_firing():
    """Below every recruitment threshold the kernel takes the short relaxation pass: it must
    give the very numbers of the full activation pass (state after 30 steps, bit for bit)."""
    n = 120
    pool = _pool(n)
    _rt, _pfr, _aon, aoff, lim = pool
    full, short = _pass_state(n, 3), _pass_state(n, 3)
    args = _step_args(0.5 * pool[0].min())  # no unit reaches its threshold
    for _ in range(30):
        kernel.activation_pass(*args, False, *pool, *full[:3], np.empty(n), *full[3:])
        kernel.relaxation_pass(0.999, 0.01, aoff, lim, *short)
    for a, b in zip(full, short, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.all(full[0] == 0.0) and np.all(full[2] == 0.0)  # nothing recruited or firing


def test_activation_pass_with_known_rates_gives_the_same_numbers():
    """While the drive stays the same the kernel reuses the firing rates and interpulse
    intervals of the previous step: 40 steps that way must equal 40 full steps."""
    n = 120
    pool = _pool(n)
    full, reuse = _pass_state(n, 5), _pass_state(n, 5)
    ipi_full, ipi_reuse = np.empty(n), np.empty(n)
    args = _step_args(30.0)  # about half the pool recruited
    for k in range(40):
        kernel.activation_pass(*args, False, *pool, *full[:3], ipi_full, *full[3:])
        kernel.activation_pass(*args, k > 0, *pool, *reuse[:3], ipi_reuse, *reuse[3:])
    for a, b in zip(full, reuse, strict=True):
        np.testing.assert_array_equal(a, b)
    assert 0 < np.count_nonzero(full[2]) < n  # some units fire, some do not


def test_relaxed_pass_is_the_relaxation_pass_once_every_activation_is_zero():
    n = 120
    _rt, _pfr, _aon, aoff, lim = _pool(n)
    state = _pass_state(n, 11)
    steps = 0
    while kernel.relaxation_pass(0.999, 0.01, aoff, lim, *state) > 0:
        steps += 1
    assert 0 < steps < 5000 and np.all(state[3] == 0.0)  # act_v: exactly 0 (guard)
    full = [a.copy() for a in state]
    short = [a.copy() for a in state]
    _rec, _cnt, _fr, _act, gact, qsum, q = short
    for _ in range(50):
        lim = lim * 0.99  # ActLim moves while the units rest: q stays q_min
        assert kernel.relaxation_pass(0.999, 0.01, aoff, lim, *full) == 0
        kernel.relaxed_pass(0.999, 0.01, gact, qsum)
    for a, b in zip(full, short, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.all(q == 0.01) and np.all(gact > 0.0)


def test_a_rest_where_nothing_moves_steps_as_the_full_step_does():
    """Once every activation is 0 and every CE settled, a rest step that is neither a
    sample nor a metabolic sub-step's end skips the passes. Sampled every step (1 ms), no
    step is skipped; sampled every 10 ms, nine in ten are: every common sample, and every
    contraction record, must be the same to the last bit."""
    steps = [
        {"rest": {"duration_s": 0.2}},
        {"target": {"duration_s": 2.0, "level": 110}},
        {"rest": {"duration_s": 8.0}},  # settled ~4 s into it
        {"target": {"duration_s": 1.0, "level": 50}},
        {"rest": {"duration_s": 2.0}},
    ]
    p = load_params("young")
    every_step = Simulation(p, short_protocol(steps, period_s=0.001)).run()
    skipping = Simulation(p, short_protocol(steps, period_s=0.01)).run()
    for name, series in skipping.series.items():
        np.testing.assert_array_equal(series, every_step.series[name][::10], err_msg=name)
    for name, values in skipping.contractions.items():  # kept at 1 ms in the kernel
        np.testing.assert_array_equal(values, every_step.contractions[name], err_msg=name)
    late_rest = every_step["torque_Nm"][6000:10000]
    assert np.all(late_rest == late_rest[-1])  # the muscle was frozen there


def test_put_at_rest_moves_the_units_that_just_settled_to_their_resting_force():
    p = load_params("young")
    u = derive_units(p)
    g = np.array(geometry(p.muscle))
    ksee = pack_units(PackContext(p, u, 0.001))[L.U_KSEE]
    rest = initial_state(p, u, tuple(g), ksee)  # every unit at its resting equilibrium
    lce_rest = g[G_LCE_REST]
    n = u.fmax_N.size
    lce = rest[L.X_LCE].copy()
    lce[[3, 5, 40]] += [2e-5, -1e-5, 3e-5]  # still creeping back after a contraction
    fsee = np.full(n, -1.0)  # a mark: which forces put_at_rest writes
    kernel.put_at_rest(4, 41, lce_rest, g, lce, fsee, ksee)
    moved = np.zeros(n, dtype=bool)
    moved[[5, 40]] = True
    # units 5 and 40 are at rest, with the resting force of a run's first step ...
    assert np.all(lce[4:41] == lce_rest)
    np.testing.assert_array_equal(fsee[moved], rest[L.X_FSEE][moved])
    # ... unit 3 (below the range) still creeps, and units already at rest are untouched
    assert lce[3] == lce_rest + 2e-5
    assert np.all(fsee[~moved] == -1.0)


def test_results_do_not_depend_on_where_the_kernel_calls_are_cut():
    # each kernel call (a chunk of steps) starts with every unit hot again and lets
    # hot_units and put_at_rest find the settled ones: cutting the run into 50 ms chunks
    # must give the same numbers as one chunk for the whole run
    pr = short_protocol(
        [
            {"rest": {"duration_s": 0.3}},
            {"target": {"duration_s": 1.0, "level": 110}},
            {"rest": {"duration_s": 2.0}},
            {"target": {"duration_s": 0.5, "level": 40}},
            {"rest": {"duration_s": 1.5}},
        ],
        period_s=0.01,
    )
    p = load_params("young")
    whole = BatchSimulation([p], pr).run(parallel=False, chunk_s=60.0)[0]
    cut = BatchSimulation([p], pr).run(parallel=False, chunk_s=0.05)[0]
    for name in whole.series:
        np.testing.assert_array_equal(whole[name], cut[name], err_msg=name)
    np.testing.assert_equal(whole.summary, cut.summary)  # NaN (no task failure) == NaN
