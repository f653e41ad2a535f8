"""Dotted parameter paths (nmrun.params.paths) on the shipped parameter sets."""

from __future__ import annotations

import pytest

from nmrun.params import paths
from nmrun.params.loading import load_params, load_raw, resolve
from nmrun.params.paths import unit_of
from nmrun.params.schema import Params


@pytest.fixture(scope="module")
def young() -> Params:
    return load_params("young")


@pytest.fixture(scope="module")
def old() -> Params:
    return load_params("old")


def test_get_reads_models_and_dicts(young):
    assert paths.get(young, "motor_pool.n_units") == 120
    assert paths.get(young, ["muscle", "fiber_types", "layout"]) == "gradient"
    dump = young.model_dump()
    assert paths.get(dump, "metabolism.pi_rise.form") == "sigmoid"
    assert paths.get(dump, "motor_pool.peak_rate_Hz") == young.motor_pool.peak_rate_Hz
    with pytest.raises(KeyError):
        paths.get(dump, "motor_pool.nope")


def test_set_and_with_values(young):
    dump = young.model_dump()
    changed = paths.with_values(
        dump, {"motor_pool.peak_rate_Hz": 50.0, "metabolism.drive.curve.c1": 0.5}
    )
    assert changed["motor_pool"]["peak_rate_Hz"] == 50.0
    assert changed["metabolism"]["drive"]["curve"]["c1"] == 0.5
    assert dump["motor_pool"]["peak_rate_Hz"] == young.motor_pool.peak_rate_Hz  # a copy
    assert Params.model_validate(changed).motor_pool.peak_rate_Hz == 50.0
    raw = {"a": 1}
    with pytest.raises(KeyError):
        paths.set_value(raw, "b.c", 2)
    paths.set_value(raw, "a.c", 2, create=True)  # --set on a raw file: sections made
    assert raw == {"a": {"c": 2}}


def test_copy_tree_is_a_deep_copy(young):
    import datetime
    from collections import OrderedDict

    dump = young.model_dump()
    copied = paths.copy_tree(dump)
    assert copied == dump
    assert copied["metabolism"] is not dump["metabolism"]
    copied["metabolism"]["drive"]["curve"]["c1"] = -1.0
    assert dump["metabolism"]["drive"]["curve"]["c1"] != -1.0
    shared = [1.0, {"x": 2}]
    raw = {"a": shared, "b": shared, "when": datetime.date(2012, 1, 1), "o": OrderedDict(k=[1])}
    out = paths.copy_tree(raw)
    assert out == raw and out["a"] is not shared and out["a"][1] is not shared[1]
    assert type(out["o"]) is OrderedDict and out["o"]["k"] is not raw["o"]["k"]
    out["a"][1]["x"] = 3
    assert shared[1]["x"] == 2 and out["b"][1]["x"] == 2  # an alias's target, copied per use


def test_flatten_lists_every_leaf_in_schema_order(young):
    flat = paths.flatten(young)
    keys = [k for k, _ in flat]
    assert keys[:3] == ["schema_version", "name", "description"]
    assert keys.index("controller.gain_up_per_s") < keys.index("joint.moment_arm_rest_m")
    assert dict(flat)["metabolism.pi_rise.amplitude_mM"] == young.metabolism.pi_rise.amplitude_mM
    assert len(keys) == len(set(keys))
    # a curve whole: one leaf per form mapping, its value the mapping
    whole = dict(paths.flatten(young, curves_whole=True))
    assert whole["metabolism.pi_rise"]["form"] == "sigmoid"
    assert "metabolism.pi_rise.amplitude_mM" not in whole
    assert "metabolism.drive.curve" in whole and "metabolism.drive.dep_max_mM_per_s" in whole
    # empty mappings: a leaf only with keep_empty
    assert paths.flatten({"a": {}, "b": {"c": 1}}) == [("b.c", 1)]
    assert paths.flatten({"a": {}, "b": {"c": 1}}, keep_empty=True) == [("a", {}), ("b.c", 1)]


def test_diff_of_young_and_old(young, old):
    diff = paths.diff(young, old)
    changed = {k for k, _, _ in diff}
    assert "motor_pool.peak_rate_Hz" in changed and "motor_pool.n_units" not in changed
    assert all(va != vb for _, va, vb in diff)
    # Young's sigmoid and Old's exponential Pi rise: fields one side lacks are ABSENT
    absent = {k: (va, vb) for k, va, vb in diff if paths.ABSENT in (va, vb)}
    assert absent["metabolism.pi_rise.midpoint_s"][1] is paths.ABSENT
    assert absent["metabolism.pi_rise.rate_per_s"][0] is paths.ABSENT
    order = [k for k, _ in paths.flatten(young)]  # young's order, then paths only old has
    in_young = [k for k, _, _ in diff if k in order]
    assert in_young == sorted(in_young, key=order.index)
    assert all(k not in order for k, _, _ in diff[len(in_young) :])
    whole = paths.diff(young, old, curves_whole=True, missing=None)
    assert "metabolism.pi_rise" in {k for k, _, _ in whole}
    assert paths.diff(young, young) == []


def test_schema_paths_bounds_and_units(young):
    assert paths.is_schema_path(Params, "motor_pool.peak_rate_Hz")
    assert paths.is_schema_path(Params, "metabolism.pi_rise.rate_per_s")  # Old's form
    assert not paths.is_schema_path(Params, "motor_pool.nope")
    assert not paths.is_schema_path(Params, ["nope"])
    ann, ops = paths.field_bounds(young, "muscle.fmax_total_N")
    assert ann is float and ops == [("gt", 0.0), ("le", 1e5)]
    assert paths.is_real(ann)
    ann, _ = paths.field_bounds(young, "muscle.fiber_types.layout")
    assert not paths.is_real(ann)
    assert paths.is_real(paths.field_bounds(young, "motor_pool.excitation_max")[0])  # | None
    with pytest.raises(KeyError):
        paths.field_bounds(young, "metabolism.pi_rise.rate_per_s")  # not Young's form
    assert paths.within(1.0, "gt", 0.0) and not paths.within(0.0, "gt", 0.0)
    assert paths.within(0.0, "ge", 0.0) and not paths.within(2.0, "le", 1.0)
    assert paths.unit_of("activation.t_act_first_ms") == "ms"
    assert paths.unit_of("metabolism.efflux_rate_mM_per_s_per_pH") == "mM/s/pH"
    assert paths.ancestors("a.b.c") == ["a.b", "a"]


def test_every_leaf_of_a_parameter_file_is_a_schema_path():
    own = paths.flatten(load_raw(resolve("old", "configs")))
    assert own and all(paths.is_schema_path(Params, k) for k, _ in own)


def test_unit_suffixes():
    cases = {
        "activation.ca_on_ms": "ms",
        "metabolism.pi_rest_mM": "mM",
        "muscle.fmax_total_N": "N",
        "muscle.lce_opt_m": "m",
        "motor_pool.peak_rate_Hz": "Hz",
        "metabolism.pi_rise.width_s": "s",
        "muscle.pennation_opt_deg": "deg",
        "controller.gain_up_per_s": "1/s",
        "metabolism.glycolysis_peak_mean_mM_per_s": "mM/s",
        "metabolism.buffer_inherent_mM_per_pH": "mM/pH",
        "metabolism.efflux_rate_mM_per_s_per_pH": "mM/s/pH",
        "fatigue.slope_per_mM": "1/mM",
        "metabolism.ph_rest": "pH",
        "metabolism.pk_h2po4": "pH",
        "motor_pool.n_units": "",
    }
    for path, unit in cases.items():
        assert unit_of(path) == unit, path
