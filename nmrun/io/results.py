"""Simulation results files (``kind = "simulation"``): the writer and the readers.

Layout documented in docs/results-format.md; the atomic write and the root attributes
are those of every nmrun file (:mod:`nmrun.io.hdf5`). Three readers serve the consumers
of a results file: :func:`read_simulation` what the figures show (named series,
contractions, a few selected units), :func:`read_tables` every table with its units (CSV
export) and :func:`read_result` the whole run back as a :class:`Result` (``nmrun.load``).

Format 2 (convention ``nmrun-1``, :data:`CONVENTIONS`): every ``units`` attribute parses
with UDUNITS-2 and pint (:func:`file_units`), counts are integers, and a ``--set`` run
records its name and overrides in ``/config``. Format 1 files read as before.

One module (about 720 lines) because the writer and its readers (with
:func:`read_extras`, what some figures need beyond :func:`read_simulation`, and
:func:`to_xarray`) must agree on every dataset name, unit and dtype of the layout;
keeping them side by side is what keeps a format change in one place.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from nmrun import limits
from nmrun.engine import layout as K
from nmrun.engine.metrics import META_UNITS, SUMMARY, SUMMARY_KEYS, SUMMARY_UNITS
from nmrun.errors import InputError
from nmrun.io.hdf5 import (
    FORMAT_VERSION,
    STR,
    atomic_h5,
    check_writable,
    floats,
    load,
    need,
    reading,
    series,
    str_array,
    text,
    units_of,
    write_root_attrs,
)
from nmrun.model.citations import references_for
from nmrun.params.loading import dump_yaml, load_yaml_text

if TYPE_CHECKING:  # pragma: no cover: the engine's Result uses this module (save, to_xarray)
    from nmrun.engine.simulation import Result

__all__ = [
    "CONVENTIONS",
    "FORMAT_VERSION",
    "SIMULATION_FORMAT_VERSION",
    "SimulationData",
    "SimulationTables",
    "check_writable",
    "file_units",
    "SimulationExtras",
    "read_extras",
    "read_result",
    "read_simulation",
    "read_summary",
    "read_tables",
    "write_partial",
    "write_result",
    "write_result_group",
]

_CHUNK = 4096

#: layout version of simulation files: 2 = units parseable by UDUNITS-2 / pint, integer
#: counts, ``Conventions``, the run name and overrides in ``/config`` (1: before)
SIMULATION_FORMAT_VERSION = 2
#: the root ``Conventions`` attribute of a simulation file (docs/results-format.md)
CONVENTIONS = "nmrun-1"

#: engine units that no unit library parses -> (units in the file, what the long name adds)
_UNIT_SPELLINGS = {
    "mM ATP/s": ("mM/s", "mM of ATP per second"),
    "lce_opt/s": ("1/s", "in optimal fibre lengths (lce_opt) per second"),
}


def file_units(units: str, long_name: str) -> tuple[str, str]:
    """The ``units`` and ``long_name`` a dataset carries in a file: a unit that names a
    quantity ("mM ATP/s") or a reference length ("lce_opt/s") becomes a UDUNITS-2 / pint
    unit and the quantity moves into the long name."""
    if units not in _UNIT_SPELLINGS:
        return units, long_name
    plain, what = _UNIT_SPELLINGS[units]
    return plain, f"{long_name} ({what})"


def _integers(data: np.ndarray) -> np.ndarray:
    """``data`` as int32 if every value is a whole number (a count), else unchanged."""
    data = np.asarray(data)
    if data.dtype.kind == "f" and np.isfinite(data).all() and (data == np.round(data)).all():
        return data.astype(np.int32)
    return data


def series_data(name: str, data: np.ndarray) -> np.ndarray:
    """A time series as the file stores it: counts (:data:`INTEGER_SERIES`) as integers."""
    return _integers(data) if name in INTEGER_SERIES else np.asarray(data)


def unit_property(res: Result, name: str) -> np.ndarray:
    """A column of the per-unit table as the file stores it (flags as int8)."""
    values = np.asarray(getattr(res.units, name))
    return values.astype(np.int8) if values.dtype == bool else values


def summary_value(key: str, value: float) -> float | np.int64:
    """A summary scalar as the file stores it: counts (:data:`INTEGER_SUMMARY`) as
    integers, the rest as float64."""
    if key in INTEGER_SUMMARY and np.isfinite(value):
        return np.int64(value)
    return float(value)


def _dataset(group: h5py.Group, name: str, data: np.ndarray, units: str, desc: str) -> h5py.Dataset:
    units, desc = file_units(units, desc)
    data = np.asarray(data)
    chunks = tuple(min(_CHUNK, s) if i == 0 else s for i, s in enumerate(data.shape)) or None
    ds = group.create_dataset(
        name,
        data=data,
        chunks=chunks if data.size else None,
        compression="gzip" if data.size else None,
        shuffle=bool(data.size),
    )
    ds.attrs["units"] = units
    ds.attrs["long_name"] = desc
    return ds


def _scale(group: h5py.Group, name: str, data: np.ndarray, units: str, desc: str) -> h5py.Dataset:
    ds = _dataset(group, name, data, units, desc)
    ds.make_scale(name)
    return ds


def write_result_group(f: h5py.Group, res: Result, save_units: bool) -> None:
    """Everything of one run below ``f`` (a file or a group)."""
    cfg = f.create_group("config")
    cfg.create_dataset("params_yaml", data=dump_yaml(res.params))
    cfg.create_dataset("protocol_yaml", data=dump_yaml(res.protocol))
    cfg.attrs["params_name"] = res.name  # the run's name: "young+set-1a2b3c4d" with --set
    cfg.attrs["params_base"] = res.params.name
    cfg.attrs["overrides"] = str_array(res.overrides)
    cfg.attrs["protocol_name"] = res.protocol.name
    cfg.attrs["n_units"] = np.int64(res.units.fmax_N.size)

    cg_ = f.create_group("citations")
    refs = references_for(res.params)
    for name, col in (("key", 0), ("reference", 1), ("used_for", 2)):
        cg_.create_dataset(
            name,
            data=np.array([r[col] for r in refs], dtype=object),
            dtype=STR,
        )

    ts = f.create_group("timeseries")
    t = _scale(ts, "time_s", res.time_s, *COORDINATES["time_s"])
    for name, units, desc in K.SERIES:
        _dataset(ts, name, series_data(name, res.series[name]), units, desc).dims[0].attach_scale(t)

    up = f.create_group("unit_properties")
    n = res.units.fmax_N.size
    u_scale = _scale(up, "unit", np.arange(1, n + 1), *COORDINATES["unit"])
    for name, units, desc in UNIT_PROPERTIES:
        _dataset(up, name, unit_property(res, name), units, desc).dims[0].attach_scale(u_scale)

    if save_units and res.unit_series is not None:
        ug = f.create_group("units")
        tu = _scale(ug, "time_s", res.time_s, *COORDINATES["time_s"])
        uu = _scale(ug, "unit", np.arange(1, n + 1), *COORDINATES["unit"])
        for name, units, desc in K.UNIT_SERIES:
            ds = _dataset(ug, name, res.unit_series[name], units, desc)
            ds.dims[0].attach_scale(tu)
            ds.dims[1].attach_scale(uu)

    sm = f.create_group("summary")
    summary_units = SUMMARY_UNITS | META_UNITS
    for key, val in (res.summary | res.meta).items():
        ds = sm.create_dataset(key, data=summary_value(key, val))
        ds.attrs["units"] = summary_units[key]
        if key in SUMMARY_DESCRIPTIONS:
            ds.attrs["long_name"] = SUMMARY_DESCRIPTIONS[key]
    cg = sm.create_group("contractions")
    nc = res.contractions["start_s"].size
    c_scale = _scale(cg, "contraction", np.arange(1, nc + 1), *COORDINATES["contraction"])
    units_of = dict(K.SEG_FIELDS) | CONTRACTION_DERIVED_UNITS
    for key, arr in res.contractions.items():
        _dataset(cg, key, arr, units_of[key], CONTRACTION_DESCRIPTIONS.get(key, key)).dims[
            0
        ].attach_scale(c_scale)


#: the dimension scales of a simulation file: (units, long name)
COORDINATES = {
    "time_s": ("s", "time"),
    "unit": ("1", "motor unit index (1 = first recruited)"),
    "contraction": ("1", "contraction number"),
}
#: the per-unit table of ``/unit_properties``: (UnitTable attribute, units, description)
UNIT_PROPERTIES = (
    ("recruitment_threshold", "1", "excitation at which the unit is recruited"),
    ("peak_rate_Hz", "Hz", "peak firing rate"),
    ("fmax_N", "N", "maximal isometric force"),
    ("t_act_ms", "ms", "activation time constant"),
    ("t_deact_ms", "ms", "deactivation time constant"),
    ("arel", "1", "Hill constant a/F0 (arel)"),
    ("brel_per_s", "lce_opt/s", "Hill constant b/lce_opt (brel)"),
    ("vmax_lceopt_per_s", "lce_opt/s", "maximal shortening velocity brel/arel"),
    ("glycolysis_peak_mM_per_s", "mM ATP/s", "peak glycolytic rate"),
    ("is_type_I", "1", "1 if a type I (slow) unit (two_type layout)"),
)
#: counts stored as integers (format 2)
INTEGER_SUMMARY = frozenset({"n_contractions"})
INTEGER_SERIES = frozenset({"recruited_units"})
SUMMARY_DESCRIPTIONS = {k.name: k.description for k in SUMMARY} | {
    "predicted_max_torque_Nm": "predicted maximal torque T_max_est (the controller's scale)",
    "ph_out_of_range_s": "time the fmax-weighted pH spent outside 6.0-7.5",
    "partial": "1: the run stopped at a numerical fault (a partial trace)",
}

CONTRACTION_DERIVED_UNITS = {
    "start_s": "s",
    "duration_s": "s",
    "peak_pct_of_first": "%",
    "tti_pct": "%",
}
CONTRACTION_DESCRIPTIONS = {
    "peak_pct_of_first": "peak / first peak (peak-torque fatigue, seed Ch. 5-6)",
    "tti_pct": "TTI / (first peak x duration) (TTI fatigue, seed Ch. 3 H2/H3)",
}


def write_result(path: Path, res: Result, command: str, force: bool, save_units: bool) -> Path:
    """Write one run to ``path`` atomically."""
    with atomic_h5(path, force) as f:
        write_simulation_attrs(f, command)
        write_result_group(f, res, save_units)
    return path


def write_simulation_attrs(f: h5py.File, command: str) -> None:
    """The root attributes of a simulation file (:func:`write_root_attrs`, its format
    version and ``Conventions``)."""
    write_root_attrs(f, command, kind="simulation", format_version=SIMULATION_FORMAT_VERSION)
    f.attrs["Conventions"] = CONVENTIONS


def write_partial(
    path: Path, res: Result, command: str, fault: str, save_units: bool, force: bool = True
) -> Path:
    """The trace up to a numerical fault, clearly marked (root attrs ``partial``, ``fault``)."""
    with atomic_h5(path, force=force) as f:
        write_simulation_attrs(f, command)
        f.attrs["partial"] = True
        f.attrs["fault"] = fault
        write_result_group(f, res, save_units)
    return path


# --------------------------------------------------------------------------- reading

#: the series every figure of a run needs
SIM_SERIES = ("torque_Nm", "target_torque_Nm", "excitation", "pi_mM", "pcr_mM", "ph", "h2po4_mM")
#: the per-contraction columns the figures use
SIM_CONTRACTIONS = (
    "peak_torque_Nm",
    "tti_Nms",
    "peak_pct_of_first",
    "tti_pct",
    "start_s",
    "duration_s",
)


@dataclass
class SimulationData:
    """What the figures need from one ``kind == "simulation"`` file."""

    path: Path
    params_name: str  # "(partial)" appended for a run stopped by a numerical fault
    protocol_name: str
    protocol_description: str
    time_s: np.ndarray
    series: dict[str, np.ndarray]
    contractions: dict[str, np.ndarray]
    stim_frequencies_Hz: list[float | None]
    unit_numbers: np.ndarray | None = None  # selected units (1-based)
    n_units: int = 0
    unit_time_s: np.ndarray | None = None
    unit_firing_Hz: np.ndarray | None = None  # [time, selected unit]
    unit_activation: np.ndarray | None = None
    label: str = ""


def contraction_frequencies(protocol_yaml: str) -> list[float | None]:
    """Per contraction of a stored protocol (YAML text): its stimulation frequency in Hz if
    the contraction consists of ``stimulate`` steps at one frequency, else ``None``."""
    from nmrun.protocol import steps
    from nmrun.protocol.schema import Protocol

    proto = Protocol.model_validate(load_yaml_text(protocol_yaml, "stored protocol"))
    return steps.contraction_frequencies(steps.flat_steps(proto))


def read_simulation(
    path: Path, select_units: Callable[[int], Sequence[int]] | None = None
) -> SimulationData:
    """The named series, contractions and protocol of a results file; with ``select_units``
    (unit count -> 1-based unit numbers) also those units' firing rate and activation
    when the file has per-unit series (``--save-units``)."""
    path = Path(path)
    with reading(path, "simulation result") as f:
        ts = f.get("timeseries")
        if not isinstance(ts, h5py.Group):
            raise InputError(f"{path}: not a complete nmrun simulation file (no /timeseries)")
        time_s = _time_axis(f, "timeseries/time_s", path)
        series = {k: series_of(f, f"timeseries/{k}", path, time_s.size) for k in SIM_SERIES}
        cg = f.get("summary/contractions")
        contractions: dict[str, np.ndarray] = {}
        if isinstance(cg, h5py.Group):
            for k in SIM_CONTRACTIONS:
                if isinstance(cg.get(k), h5py.Dataset):
                    contractions[k] = floats(f, f"summary/contractions/{k}", path)
            lengths = {v.shape for v in contractions.values()}
            if len(lengths) > 1 or any(len(s) != 1 for s in lengths):
                raise InputError(
                    f"{path}: /summary/contractions: columns of different shapes {sorted(lengths)}"
                )
        cfg = f.get("config")
        params_name = protocol_name = description = ""
        freqs: list[float | None] = []
        if isinstance(cfg, h5py.Group):
            params_name = text(cfg.attrs.get("params_name", ""))
            protocol_name = text(cfg.attrs.get("protocol_name", ""))
            if isinstance(cfg.get("protocol_yaml"), h5py.Dataset):
                stored = text(cfg["protocol_yaml"])
                try:
                    freqs = contraction_frequencies(stored)
                    stored_doc = load_yaml_text(stored, path)
                    description = str((stored_doc or {}).get("description", ""))
                except Exception:  # a protocol we cannot parse: no torque-frequency figure
                    freqs = []
        data = SimulationData(
            path=path,
            params_name=params_name or path.stem,
            protocol_name=protocol_name or "?",
            protocol_description=description,
            time_s=time_s,
            series=series,
            contractions=contractions,
            stim_frequencies_Hz=freqs,
            label=params_name or path.stem,
        )
        if bool(f.attrs.get("partial", False)):  # a run stopped by a numerical fault
            data.params_name = f"{data.params_name} (partial)"
            data.label = data.params_name
        ug = f.get("units")
        if (
            select_units is not None
            and isinstance(ug, h5py.Group)
            and "firing_rate_Hz" in ug
            and "activation" in ug
        ):
            unit_time, (fr, act) = _unit_datasets(f, path, ("firing_rate_Hz", "activation"), time_s)
            n = int(fr.shape[1])
            picks = list(select_units(n))
            idx = [p - 1 for p in picks]
            data.n_units = n
            data.unit_numbers = np.array(picks)
            data.unit_time_s = unit_time
            data.unit_firing_Hz = np.asarray(load(fr, path, fr.name, np.s_[:, idx]), dtype=float)
            data.unit_activation = np.asarray(load(act, path, act.name, np.s_[:, idx]), dtype=float)
    return data


def _unit_datasets(
    f: h5py.File, path: Path, names: Sequence[str], time_s: np.ndarray
) -> tuple[np.ndarray, list[h5py.Dataset]]:
    """The time axis of ``/units`` and its datasets ``names``, each 2-D (time, unit) of one
    shape (InputError naming the dataset otherwise)."""
    ug = f["units"]
    unit_time = _time_axis(f, "units/time_s", path) if "time_s" in ug else time_s
    dsets = [need(f, f"units/{n}", path) for n in names]
    for ds in dsets:
        if ds.ndim != 2 or ds.shape[0] != unit_time.size or ds.shape != dsets[0].shape:
            raise InputError(
                f"{path}: {ds.name} has shape {ds.shape}, expected ({unit_time.size}, units)"
            )
    return unit_time, dsets


def read_result(path: Path) -> dict[str, Any]:
    """The fields of the :class:`Result` a simulation results file was written from (any
    format version; ``Result(**read_result(path))`` is ``nmrun.load``): the stored
    parameter set and protocol (validated), every time series, the per-unit series if
    saved, the per-contraction table, the summary, and the run's overrides. Per-unit
    properties are derived anew from the stored parameter set. A file of another kind, an
    incomplete or damaged one is an InputError."""
    from nmrun.io.hdf5 import read_kind
    from nmrun.params.loading import validate
    from nmrun.params.schema import Params
    from nmrun.params.units import derive_units
    from nmrun.protocol.schema import Protocol

    path = Path(path)
    kind = read_kind(path)
    if kind != "simulation":
        raise InputError(f"{path}: a {kind} file, not a simulation result (nmrun simulate)")
    tables = read_tables(path)
    with reading(path, "simulation result") as f:
        cfg = f.get("config")
        if not isinstance(cfg, h5py.Group):
            raise InputError(f"{path}: not a complete nmrun simulation file (missing /config)")
        params = validate(
            Params, load_yaml_text(text(need(f, "config/params_yaml", path)), path), path
        )
        protocol = validate(
            Protocol, load_yaml_text(text(need(f, "config/protocol_yaml", path)), path), path
        )
        overrides = cfg.attrs.get("overrides")
        overrides = tuple(text(o) for o in overrides) if overrides is not None else ()
        command = text(f.attrs.get("command", ""))
        time_s = tables.series[0][2]
        unit_series = None
        if isinstance(f.get("units"), h5py.Group):
            names = [name for name, _u, _d in K.UNIT_SERIES]
            _t, dsets = _unit_datasets(f, path, names, time_s)
            unit_series = {n: load(ds, path, ds.name) for n, ds in zip(names, dsets, strict=True)}
    series = {name: values for name, _u, values in tables.series[1:]}
    summary: dict[str, float] = {}
    meta: dict[str, float] = {}
    for key, value, _u in sorted(tables.summary, key=lambda row: _summary_order(row[0])):
        (summary if key in SUMMARY_KEYS or key == "partial" else meta)[key] = value
    contractions = {
        name: values for name, _u, values in tables.contractions if name != "contraction"
    }
    order = [*(n for n, _u in K.SEG_FIELDS), *CONTRACTION_DERIVED_UNITS]
    contractions = {n: contractions[n] for n in _ordered(contractions, order)}
    return {
        "params": params,
        "protocol": protocol,
        "units": derive_units(params),
        "time_s": time_s,
        "series": series,
        "contractions": contractions,
        "summary": summary,
        "unit_series": unit_series,
        "meta": meta,
        "overrides": overrides,
        "source": command,
    }


def _summary_order(key: str) -> tuple[int, str]:
    keys = (*SUMMARY_KEYS, "partial", *META_UNITS)
    return (keys.index(key) if key in keys else len(keys), key)


#: column order of the per-contraction table (others follow, sorted)
CONTRACTION_ORDER = (
    "start_s",
    "duration_s",
    "peak_torque_Nm",
    "time_of_peak_s",
    "tti_Nms",
    "peak_pct_of_first",
    "tti_pct",
    "end_pi_mM",
    "end_pcr_mM",
    "end_ph",
    "end_h2po4_mM",
)


@dataclass
class SimulationTables:
    """Every table of a results file with its units (``nmrun export --csv``)."""

    series: list[tuple[str, str, np.ndarray]]  # (name, units, values), time_s first
    summary: list[tuple[str, float, str]]  # (name, value, units)
    contractions: list[tuple[str, str, np.ndarray]]  # (name, units, values); index first


def _ordered(names: Iterable[str], preferred: Sequence[str]) -> list[str]:
    names = list(names)
    return [n for n in preferred if n in names] + sorted(n for n in names if n not in preferred)


def _time_axis(f: h5py.Group, name: str, path: Path) -> np.ndarray:
    """A time axis: 1-D, finite, at most :data:`~nmrun.limits.MAX_TIME_STEPS` + 1 samples."""
    ds = need(f, name, path)
    if ds.ndim != 1 or ds.shape[0] > limits.MAX_TIME_STEPS + 1:
        raise InputError(f"{path}: /{name} has shape {ds.shape}, not a time axis")
    t = floats(f, name, path)
    if not np.isfinite(t).all():
        raise InputError(f"{path}: /{name} has non-finite times")
    return t


def series_of(f: h5py.Group, name: str, path: Path, n: int) -> np.ndarray:
    """A series on the time axis of ``n`` samples (missing, misshapen or infinite ->
    InputError naming the dataset)."""
    need(f, name, path)
    return series(f, name, path, n)


def read_tables(path: Path) -> SimulationTables:
    """The time series on the time axis (declared ones first, in the engine's order), the
    scalar summary and the per-contraction columns of a results file.

    Nothing is dropped silently: a series the figures need (:data:`SIM_SERIES`) that is
    missing, a dataset under ``/timeseries`` that is not on the time axis, a summary value
    that is not a number or a contraction column of another length is an InputError."""
    with reading(path, "simulation result") as f:
        ts = f.get("timeseries")
        sm = f.get("summary")
        if not isinstance(ts, h5py.Group) or "time_s" not in ts or not isinstance(sm, h5py.Group):
            raise InputError(f"{path}: incomplete simulation result (/timeseries, /summary)")
        time = _time_axis(f, "timeseries/time_s", path)
        for name in SIM_SERIES:
            need(f, f"timeseries/{name}", path)
        cols = ["time_s"] + [
            n for n in _ordered(ts.keys(), [s[0] for s in K.SERIES]) if n != "time_s"
        ]
        series = [
            (
                n,
                units_of(ts[n]),
                time if n == "time_s" else series_of(f, f"timeseries/{n}", path, time.size),
            )
            for n in cols
        ]
        summary = []
        for k in sm.keys():
            v = sm.get(k)
            if isinstance(v, h5py.Group):
                continue
            val = floats(sm, k, path) if isinstance(v, h5py.Dataset) else None
            if val is None or val.shape != ():
                raise InputError(f"{path}: /summary/{k} is not a single number")
            summary.append((k, float(val), units_of(v)))
        contractions: list[tuple[str, str, np.ndarray]] = []
        cg = sm.get("contractions")
        if isinstance(cg, h5py.Group):
            c_cols = _ordered(cg.keys(), ("contraction", *CONTRACTION_ORDER))
            values = {n: floats(f, f"summary/contractions/{n}", path) for n in c_cols}
            shapes = {n: v.shape for n, v in values.items()}
            first = shapes.get("contraction", next(iter(shapes.values()), None))
            for n, s in shapes.items():
                if len(s) != 1 or s != first:
                    raise InputError(
                        f"{path}: /summary/contractions/{n} has shape {s}, expected {first}"
                    )
            contractions = [(n, units_of(cg[n]), values[n]) for n in c_cols]
    return SimulationTables(series, summary, contractions)


def read_summary(path: Path) -> dict[str, Any]:
    """Scalar summary of a results file (for tools and tests)."""
    with reading(path, "simulation result") as f:
        sm = f.get("summary")
        if not isinstance(sm, h5py.Group):
            raise InputError(f"{path}: not a complete nmrun simulation file (no /summary)")
        return {
            k: float(floats(sm, k, path)) for k in sm.keys() if isinstance(sm.get(k), h5py.Dataset)
        }


# --------------------------------------------------------------------------- figure extras
# What some figures need beyond read_simulation: the stored parameter set and protocol,
# the activation limit, and every unit's series. A file without a series simply lacks the
# figure that needs it (None); a damaged one is an InputError.


@dataclass
class SimulationExtras:
    """Of one results file: the resolved parameter set and protocol (as stored), the
    fmax-weighted activation limit, and, with ``--save-units``, every unit's series."""

    params: dict[str, Any]
    protocol: dict[str, Any]
    activation_limit: np.ndarray | None  # [time], on /timeseries/time_s
    recruitment_threshold: np.ndarray | None  # [unit], 1 = first recruited
    fmax_N: np.ndarray | None
    unit_time_s: np.ndarray | None = None
    firing_Hz: np.ndarray | None = None  # [time, unit]
    pi_mM: np.ndarray | None = None  # [time, unit]
    ph: np.ndarray | None = None  # [time, unit]
    summary: dict[str, float] | None = None

    @property
    def fatigue_defined(self) -> bool:
        """The run repeats its first contraction (its summary has a fatigue value; files
        written before fatigue was reported only then count as defined)."""
        if not self.summary or not any(k.startswith("fatigue_") for k in self.summary):
            return True
        return any(
            math.isfinite(self.summary.get(k, math.nan))
            for k in ("fatigue_tti_pct", "fatigue_peak_pct")
        )


def _doc(f: h5py.File, name: str, path: Path) -> dict[str, Any]:
    ds = f.get(name)
    if not isinstance(ds, h5py.Dataset):
        return {}
    doc = load_yaml_text(text(ds), f"{path}:/{name}")
    return doc if isinstance(doc, dict) else {}


def _optional(f: h5py.File, name: str, path: Path, shape: tuple[int, ...]) -> np.ndarray | None:
    ds = f.get(name)
    if not isinstance(ds, h5py.Dataset) or ds.shape != shape:
        return None
    return np.asarray(load(ds, path, name), dtype=float)


def read_extras(path: Path, units: bool) -> SimulationExtras:
    """The extras of one simulation file; every unit's series only with ``units``."""
    path = Path(path)
    with reading(path, "simulation result") as f:
        n_t = f["timeseries/time_s"].shape[0]
        up = f.get("unit_properties/recruitment_threshold")
        n_u = up.shape[0] if isinstance(up, h5py.Dataset) and up.ndim == 1 else 0
        ex = SimulationExtras(
            params=_doc(f, "config/params_yaml", path),
            protocol=_doc(f, "config/protocol_yaml", path),
            activation_limit=_optional(f, "timeseries/activation_limit", path, (n_t,)),
            recruitment_threshold=_optional(
                f, "unit_properties/recruitment_threshold", path, (n_u,)
            ),
            fmax_N=_optional(f, "unit_properties/fmax_N", path, (n_u,)),
        )
        ug = f.get("units")
        if units and isinstance(ug, h5py.Group) and "time_s" in ug and n_u:
            t = floats(f, "units/time_s", path)
            shape = (t.size, n_u)
            ex.unit_time_s = t
            ex.firing_Hz = _optional(f, "units/firing_rate_Hz", path, shape)
            ex.pi_mM = _optional(f, "units/pi_mM", path, shape)
            ex.ph = _optional(f, "units/ph", path, shape)
    ex.summary = read_summary(path)
    return ex


# --------------------------------------------------------------------------- xarray

XARRAY_HINT = 'pip install "nmrun[xarray]"'


def _xarray() -> Any:
    try:
        import xarray
    except ImportError:
        raise ModuleNotFoundError(
            f"Result.to_xarray needs xarray, which is not installed: {XARRAY_HINT}"
        ) from None
    return xarray


def to_xarray(res: Result) -> Any:
    """``res`` as an ``xarray.Dataset`` with the file's names, units and long names:

    - coordinates ``time_s``, ``contraction`` (1..C) and ``unit`` (1..N);
    - every time series on ``time_s`` (``torque_Nm``, ``pi_mM``, ...);
    - per-unit series on (``unit``, ``time_s``) when saved, named ``unit_<series>``;
      the per-unit properties on ``unit``, named ``unit_<property>``;
    - the per-contraction table on ``contraction``, named ``contraction_<column>``;
    - the summary scalars (and ``predicted_max_torque_Nm``, ``ph_out_of_range_s``) as
      0-d variables under their own names;
    - attributes: the run's name, base set, overrides, protocol and the stored YAML.
    """
    xr = _xarray()

    def var(dims: tuple[str, ...], data: Any, units: str, desc: str) -> Any:
        u, d = file_units(units, desc)
        return xr.Variable(dims, np.asarray(data), {"units": u, "long_name": d})

    n_units = res.units.fmax_N.size
    n_contr = res.contractions["start_s"].size
    sizes = {"time_s": res.time_s, "unit": n_units, "contraction": n_contr}
    coords = {
        name: var((name,), v if name == "time_s" else np.arange(1, v + 1), *COORDINATES[name])
        for name, v in sizes.items()
    }
    data: dict[str, Any] = {}
    for name, units, desc in K.SERIES:
        if name in res.series:
            data[name] = var(("time_s",), series_data(name, res.series[name]), units, desc)
    if res.unit_series is not None:
        for name, units, desc in K.UNIT_SERIES:
            data[f"unit_{name}"] = var(("unit", "time_s"), res.unit_series[name].T, units, desc)
    for name, units, desc in UNIT_PROPERTIES:
        data[f"unit_{name}"] = var(("unit",), unit_property(res, name), units, desc)
    contraction_units = dict(K.SEG_FIELDS) | CONTRACTION_DERIVED_UNITS
    for name, values in res.contractions.items():
        desc = CONTRACTION_DESCRIPTIONS.get(name, name)
        data[f"contraction_{name}"] = var(("contraction",), values, contraction_units[name], desc)
    summary_units = SUMMARY_UNITS | META_UNITS
    for name, value in (res.summary | res.meta).items():
        desc = SUMMARY_DESCRIPTIONS.get(name, name)
        data[name] = var((), summary_value(name, value), summary_units[name], desc)
    attrs = {
        "Conventions": CONVENTIONS,
        "title": f"nmrun simulation: {res.name} on {res.protocol.name}",
        "params": res.name,
        "params_base": res.params.name,
        "overrides": list(res.overrides),
        "protocol": res.protocol.name,
        "params_yaml": dump_yaml(res.params),
        "protocol_yaml": dump_yaml(res.protocol),
        "source": res.source,
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)
