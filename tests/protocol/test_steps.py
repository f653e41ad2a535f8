"""Protocol steps: one model per kind in the keyed YAML form, flattened on the time axis."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from nmrun.params.loading import dump_yaml
from nmrun.protocol.grid import compile_grid
from nmrun.protocol.schema import (
    ExcitationStep,
    Protocol,
    RepeatStep,
    RestStep,
    StimulateStep,
    TargetStep,
    load_protocol,
)
from nmrun.protocol.steps import contraction_frequencies, flat_steps, n_contractions

SHIPPED = ("h1_step_5s", "mvc_12s", "submax_20", "submax_50", "fatigue_6x12", "torque_frequency")


def test_steps_are_one_model_per_kind():
    pr = load_protocol("fatigue_6x12")
    (rep,) = pr.steps
    assert isinstance(rep, RepeatStep) and rep.count == 6
    assert [type(s) for s in rep.steps] == [TargetStep, RestStep]
    assert [s.kind for s in rep.steps] == ["target", "rest"]
    h1 = load_protocol("h1_step_5s")
    assert [type(s) for s in h1.steps] == [RestStep, ExcitationStep, RestStep]
    tf = load_protocol("torque_frequency")
    assert {type(s) for s in tf.steps} == {RestStep, StimulateStep}


@pytest.mark.parametrize("name", SHIPPED)
def test_dump_is_the_keyed_form_and_reads_back(name):
    pr = load_protocol(name)
    data = yaml.safe_load(dump_yaml(pr))
    for item in data["steps"]:
        assert list(item) == ["rest", "target", "excitation", "stimulate", "repeat"]
        assert sum(v is not None for v in item.values()) == 1
    assert Protocol.model_validate(data) == pr
    # models, keyed dicts with or without the other kinds' nulls, all the same protocol
    assert (
        Protocol(
            schema_version=1,
            name=pr.name,
            description=pr.description,
            dt_s=pr.dt_s,
            period_s=pr.period_s,
            metabolic_dt_s=pr.metabolic_dt_s,
            steps=list(pr.steps),
        )
        == pr
    )


def test_malformed_steps_name_the_item():
    def err(step) -> str:
        with pytest.raises(ValidationError) as exc:
            Protocol(schema_version=1, name="x", steps=[step])
        e = exc.value.errors()[0]
        return ".".join(map(str, e["loc"])) + ": " + e["msg"]

    assert err({"rest": {"duration_s": -1}}).startswith("steps.0.rest.duration_s: ")
    assert err({"rest": {"duration_s": 1}, "target": {"duration_s": 1, "level": 1}}) == (
        "steps.0: Value error, each step needs exactly one of rest, target, excitation, "
        "stimulate, repeat (got ['rest', 'target'])"
    )
    assert err({}).endswith("(got none)")
    assert err({"ramp": {"duration_s": 1}}) == (
        "steps.0: Value error, unknown step kind 'ramp' (allowed: rest, target, excitation, "
        "stimulate, repeat)"
    )
    # a typo of a field names the typo and what the kind allows, not "level" missing
    assert err({"target": {"duration_s": 1, "levle": 50}}) == (
        "steps.0.target: Value error, unknown key 'levle' in a target step (allowed: "
        "duration_s, level, end_level, unit, until)"
    )
    assert err("rest") == "steps.0: Input should be a valid dictionary or instance of Step"
    assert err({"rest": 5}) == (
        "steps.0.rest: Input should be a valid dictionary or instance of RestStep"
    )


def test_flat_steps_number_contractions_and_match_the_grid():
    pr = Protocol(
        schema_version=1,
        name="mix",
        steps=[
            {"rest": {"duration_s": 1}},
            {"target": {"duration_s": 2, "level": 0, "end_level": 50}},
            {"excitation": {"duration_s": 1, "level": 0.5}},  # same contraction
            {"rest": {"duration_s": 1}},
            {
                "repeat": {
                    "count": 2,
                    "steps": [
                        {"stimulate": {"duration_s": 1, "frequency_Hz": 20}},
                        {"rest": {"duration_s": 0.5}},
                    ],
                }
            },
            {"target": {"duration_s": 1, "level": 10, "unit": "Nm"}},
        ],
    )
    fs = flat_steps(pr)
    assert [s.kind for s in fs] == [
        "rest",
        "target",
        "excitation",
        "rest",
        "stimulate",
        "rest",
        "stimulate",
        "rest",
        "target",
    ]
    assert [s.contraction for s in fs] == [0, 1, 1, 0, 2, 0, 3, 0, 4]
    assert n_contractions(fs) == 4
    assert [s.unit for s in fs] == ["", "%", "S", "", "Hz", "", "Hz", "", "N m"]
    assert (fs[1].start_level, fs[1].end_level) == (0.0, 50.0)
    assert fs[4].frequency_Hz == 20.0 and fs[1].frequency_Hz is None
    assert fs[-1].end_s == pytest.approx(9.0) and fs[2].duration_s == 1.0
    assert [s.drive for s in fs[:3]] == ["-", "0 -> 50 % of max", "S = 0.5"]
    assert contraction_frequencies(fs) == [None, 20.0, 20.0, None]
    grid = compile_grid(pr)
    assert grid.n_contractions == 4
    for s in fs:
        a, b = round(s.start_s / pr.dt_s), round(s.end_s / pr.dt_s)
        assert np.all(grid.contraction[a:b] == s.contraction - 1)
    starts = [
        s.start_s
        for s in fs
        if s.contraction and s.index == min(t.index for t in fs if t.contraction == s.contraction)
    ]
    np.testing.assert_allclose(grid.contraction_start_s, starts)
    np.testing.assert_allclose(grid.contraction_duration_s, [3.0, 1.0, 1.0, 1.0])
