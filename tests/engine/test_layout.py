"""The declared layout: every slot is packed, finite, and equal to the schema field it names."""

from __future__ import annotations

import ast
import inspect
import re

import numpy as np
import pytest

from nmrun.engine import kernel, layout, reference
from nmrun.engine.layout import PackContext
from nmrun.engine.simulation import initial_state
from nmrun.model import muscle
from nmrun.params.loading import load_params
from nmrun.params.units import derive_units
from nmrun.protocol import grid
from nmrun.protocol.schema import load_protocol
from nmrun.slots import Slot, SlotSpace, bind, declare

SHIPPED = ["young", "old", "young_two_type", "old_two_type"]


def _schema_value(params, dotted: str):
    node = params
    for part in dotted.split("."):
        node = getattr(node, part)
    return node


@pytest.mark.parametrize("name", SHIPPED)
def test_every_slot_is_packed_finite_and_equals_its_schema_field(name):
    p = load_params(name)
    u = derive_units(p)
    ctx = PackContext(p, u, 0.001, 20)
    P = layout.pack_scalars(ctx)
    U = layout.pack_units(ctx)
    assert P.shape == (layout.NP,) and np.all(np.isfinite(P))
    assert U.shape == (layout.NU, u.fmax_N.size) and np.all(np.isfinite(U))
    checked = 0
    for i, slot in enumerate(layout.SCALARS.slots):
        if slot.field is not None:  # a copy of a schema field: the same number
            assert P[i] == float(_schema_value(p, slot.field)), slot.name
            checked += 1
    assert checked >= 40
    g = muscle.geometry(p.muscle)
    assert len(g) == muscle.NG and all(np.isfinite(g))
    assert g[muscle.G_LCE_OPT] == p.muscle.lce_opt_m
    assert g[muscle.G_Q_MIN] == p.muscle.activation_min


def test_spot_values_and_derived_slots():
    old = load_params("old")
    u = derive_units(old)
    P = layout.pack_scalars(PackContext(old, u, 0.001, 20))
    assert P[layout.P_LMA_FMAX] == 1433.4  # eq. 39's printed F_max, for Old too
    assert P[layout.P_CA_ON_STEPS] == 29.0
    assert P[layout.P_MET_SUBSTEPS] == 20.0
    assert P[layout.P_RISE_P2] * P[layout.P_RISE_P3] == pytest.approx(0.9944)  # App. F tie
    assert P[layout.P_RA_AT_LEAST_ACCUMULATED] == 1.0
    U = layout.pack_units(PackContext(old, u, 0.001))
    np.testing.assert_array_equal(U[layout.U_FMAX], u.fmax_N)
    assert U[layout.U_WEIGHT].sum() == pytest.approx(1.0)


def test_initial_state_has_every_slot_set():
    p = load_params("young")
    u = derive_units(p)
    ctx = PackContext(p, u, 0.001)
    U = layout.pack_units(ctx)
    x = initial_state(p, u, muscle.geometry(p.muscle), U[layout.U_KSEE])
    assert x.shape == (layout.NX, u.fmax_N.size) and np.all(np.isfinite(x))
    assert np.all(x[layout.X_PI] == 3.94) and np.all(x[layout.X_PH] == 7.05)
    z = layout.ITEM_STATE.initial()
    assert z[layout.Z_CONTRACTION] == -1.0 and np.isnan(z[layout.Z_TORQUE])


def test_a_slot_without_a_value_or_with_a_nan_cannot_be_packed():
    space = SlotSpace("T", (Slot("A", "1", "a", lambda c: 1.0), Slot("B", "1", "b")))
    with pytest.raises(ValueError, match="T_B has no value source"):
        space.pack(None)
    bad = SlotSpace("T", (Slot("A", "1", "a", lambda c: float("nan")),))
    with pytest.raises(ValueError, match="T_A"):
        bad.pack(None)
    with pytest.raises(ValueError, match="duplicate"):
        SlotSpace("T", (Slot("A", "1", "a"), Slot("A", "1", "a")))
    ns: dict = {}
    declare(SlotSpace("T", (Slot("A", "1", "a"), Slot("B", "1", "b"))), ns)
    assert ns == {"T_A": 0, "T_B": 1, "NT": 2}
    with pytest.raises(ValueError, match="bound"):
        bind(SlotSpace("T", (Slot("A", "1", "a"), Slot("B", "1", "b"))), "B", "A")


def test_kernel_constants_all_come_from_the_layout():
    """No index constant is defined in the kernel itself; every L.<NAME> it uses exists."""
    src = inspect.getsource(kernel)
    tree = ast.parse(src)
    assigned = {
        t.id
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign)
        for t in node.targets
        if isinstance(t, ast.Name)
    }
    assert not {a for a in assigned if re.match(r"^(P|U|X|Z|S|UO|SEG)_[A-Z]", a)}
    used = set(re.findall(r"\bL\.([A-Z][A-Z0-9_]*)", src + inspect.getsource(reference)))
    missing = [u for u in used if not hasattr(layout, u)]
    assert not missing and len(used) > 60


def test_reference_path_reads_the_schema_not_the_packed_arrays():
    src = inspect.getsource(reference)
    assert "pack_scalars" not in src and "pack_units" not in src and "L.P_" not in src
    rp = reference.ref_params(load_params("old"))
    assert rp.dep_max == -0.9944 and rp.beta_pi == 3.303


def test_named_fault_codes():
    assert layout.FAULT_VARS[layout.FAULT_LCE] == "lce_m"
    assert layout.FAULT_VARS[layout.FAULT_PH] == "ph"
    assert len(layout.FAULT_VARS) == layout.NFAULT


def test_the_grid_lays_out_its_drive_rows_as_the_kernel_reads_them():
    assert layout.ND == 3
    assert (grid.D_INTENSITY, grid.D_UNTIL_FRACTION, grid.D_UNTIL_STEPS) == (
        layout.D_INTENSITY,
        layout.D_UNTIL_FRACTION,
        layout.D_UNTIL_STEPS,
    )
    g = grid.compile_grid(load_protocol("sustained_30pct_to_failure"))
    assert g.drive.flags.c_contiguous and g.drive.shape == (3, g.n_steps)
    assert np.all(g.intensity == 1.0) and np.isfinite(g.until_fraction).any()
