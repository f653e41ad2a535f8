"""Summary metrics only where the protocol supports them: fatigue compares repeats."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import short_protocol

from nmrun import Simulation, load_params, load_protocol
from nmrun.engine.metrics import contraction_slices, same_drive_as_first
from nmrun.params.loading import data_dir
from nmrun.protocol.grid import compile_grid


def test_same_drive_as_first():
    mode = np.array([0, 1, 1, 0, 1, 1, 0, 4, 4, 0], dtype=np.int8)
    value = np.array([0, 1.1, 1.1, 0, 1.1, 1.1, 0, 20, 20, 0])
    contraction = np.array([-1, 0, 0, -1, 1, 1, -1, 2, 2, -1])
    assert same_drive_as_first(mode, value, contraction).tolist() == [True, True, False]
    assert same_drive_as_first(mode[:1], value[:1], contraction[:1]).size == 0
    assert same_drive_as_first(mode[:0], value[:0], contraction[:0]).size == 0
    # a contraction one step shorter than the first is not a repeat of it
    short = np.array([-1, 0, 0, -1, 1, -1, -1, 2, 2, -1])
    assert same_drive_as_first(mode, value, short).tolist() == [True, False, False]


def test_contraction_slices():
    contraction = np.array([0, 0, -1, -1, 1, -1, 2, 2, 2])
    assert contraction_slices(contraction) == [slice(0, 2), slice(4, 5), slice(6, 9)]
    assert contraction_slices(np.array([-1, -1])) == []
    with pytest.raises(ValueError, match="runs of consecutive steps"):
        contraction_slices(np.array([0, -1, 0]))  # one contraction in two runs


def _same_drive_by_masks(mode, value, contraction):
    """The definition, step by step: contraction c's steps against the first's."""
    first = contraction == 0
    return [
        bool(
            (contraction == c).sum() == first.sum()
            and np.array_equal(mode[contraction == c], mode[first])
            and np.array_equal(value[contraction == c], value[first])
        )
        for c in range(int(contraction.max()) + 1)
    ]


@pytest.mark.parametrize("path", sorted(data_dir("protocols").glob("*.yaml")), ids=lambda p: p.stem)
def test_same_drive_as_first_on_shipped_protocols(path):
    g = compile_grid(load_protocol(str(path)))
    expected = _same_drive_by_masks(g.mode, g.value, g.contraction)
    assert same_drive_as_first(g.mode, g.value, g.contraction).tolist() == expected


def test_trains_at_different_frequencies_have_no_fatigue_metric():
    pr = short_protocol(
        [
            {"stimulate": {"duration_s": 0.3, "frequency_Hz": 10}},
            {"rest": {"duration_s": 0.5}},
            {"stimulate": {"duration_s": 0.3, "frequency_Hz": 40}},
            {"rest": {"duration_s": 0.5}},
        ]
    )
    s = Simulation(load_params("young"), pr).run().summary
    assert math.isnan(s["fatigue_tti_pct"]) and math.isnan(s["fatigue_peak_pct"])


def test_fatigue_from_the_repeats_of_the_first_contraction():
    # MVC probes (2 s) between submaximal contractions (3 s at 30 %): fatigue is probe vs probe
    probe = {"target": {"duration_s": 2, "level": 110}}
    work = {"target": {"duration_s": 3, "level": 30}}
    rest = {"rest": {"duration_s": 1}}
    pr = short_protocol([probe, rest, work, rest, work, rest, probe, rest])
    res = Simulation(load_params("young"), pr).run()
    c, s = res.contractions, res.summary
    assert s["fatigue_peak_pct"] == 100 * c["peak_torque_Nm"][3] / c["peak_torque_Nm"][0]
    assert s["fatigue_tti_pct"] == c["tti_pct"][3]
