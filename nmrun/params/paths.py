"""Dotted parameter paths (``metabolism.pi_rise.amplitude_mM``): the one place that reads,
writes, lists, compares and bounds the fields of a parameter set.

A path names a field through the sections of the schema (:mod:`nmrun.params.schema`).
The functions work on a resolved pydantic model (a :class:`~nmrun.params.schema.Params`
or any of its sections) and on the plain nested dicts of YAML files and ``model_dump()``:

* :func:`get`, :func:`set_value`, :func:`with_values` read and write one value;
* :func:`flatten` lists every leaf, :func:`diff` the leaves that differ between two sets;
* :func:`is_schema_path`, :func:`field_bounds`, :func:`is_real` and :func:`unit_of`
  say what the schema allows at a path.

Two readings of a "leaf" are in use, chosen by the options of :func:`flatten` and
:func:`diff`: a curve (a mapping with a ``form`` key, such as ``metabolism.pi_rise``) is
either one leaf (``curves_whole``: the mechanism attribution swaps curves whole, as an
``extends:`` override replaces them whole) or a section of leaves (``params show`` and
``params diff`` list every coefficient); an empty mapping is either a leaf of value ``{}``
(``keep_empty``) or no leaf at all.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping, MutableMapping, Sequence
from typing import Any

from pydantic import BaseModel

#: pydantic's bound constraints and the symbols messages write them with
BOUND_SYMBOLS: dict[str, str] = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}

# longest suffix first; matched against the leaf field name
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_mM_per_s_per_pH", "mM/s/pH"),
    ("_mM_per_s", "mM/s"),
    ("_mM_per_pH", "mM/pH"),
    ("_per_mM", "1/mM"),
    ("_per_s", "1/s"),
    ("_mM", "mM"),
    ("_ms", "ms"),
    ("_Hz", "Hz"),
    ("_Nm", "N m"),
    ("_deg", "deg"),
    ("_N", "N"),
    ("_m", "m"),
    ("_s", "s"),
)

PathLike = str | Sequence[str]


class _Absent:
    """A path that one of two parameter sets does not have (e.g. another pi_rise form)."""

    def __repr__(self) -> str:
        return "(absent)"


#: what :func:`diff` reports for a path missing on one side (unless told otherwise)
ABSENT: Any = _Absent()


def parts_of(path: PathLike) -> list[str]:
    """``"a.b.c"`` (or an already split path) as ``["a", "b", "c"]``."""
    return path.split(".") if isinstance(path, str) else list(path)


def ancestors(path: str) -> list[str]:
    """The sections above a dotted path, nearest first: ``a.b.c`` -> ``[a.b, a]``."""
    parts = path.split(".")
    return [".".join(parts[:i]) for i in range(len(parts) - 1, 0, -1)]


def get(data: BaseModel | Mapping[str, Any], path: PathLike) -> Any:
    """The value at ``path`` (attributes of a model, keys of a mapping); KeyError or
    AttributeError if it is not there."""
    node: Any = data
    for k in parts_of(path):
        node = getattr(node, k) if isinstance(node, BaseModel) else node[k]
    return node


def set_value(
    data: MutableMapping[str, Any], path: PathLike, value: Any, *, create: bool = False
) -> None:
    """Set ``path`` in a nested dict, in place.

    ``create``: a missing section, or one that is not a mapping, becomes an empty one
    (``--set`` on a raw YAML file); otherwise every section must exist (KeyError).
    """
    *head, last = parts_of(path)
    node = data
    for k in head:
        if create and not isinstance(node.get(k), dict):
            node[k] = {}
        node = node[k]
    node[last] = value


#: the types a copy of a tree shares rather than copies (immutable)
_ATOMIC_TYPES = frozenset({str, int, float, bool, type(None)})


def copy_tree(data: Any) -> Any:
    """A deep copy of nested dicts and lists of plain values (a YAML document, a
    ``model_dump()``), ~4x faster than :func:`copy.deepcopy` (15 vs 70 us for a Young
    dump), which keeps a memo for shared and cyclic objects such trees do not have (a
    YAML alias's target is copied once per use). Anything else in it (a subclass of dict,
    a date) is copied by ``copy.deepcopy``."""
    kind = type(data)
    if kind is dict:
        return {k: v if type(v) in _ATOMIC_TYPES else copy_tree(v) for k, v in data.items()}
    if kind is list:
        return [v if type(v) in _ATOMIC_TYPES else copy_tree(v) for v in data]
    if kind in _ATOMIC_TYPES:
        return data
    return copy.deepcopy(data)


def with_values(
    data: Mapping[str, Any],
    values: Mapping[str, Any] | Iterable[tuple[PathLike, Any]],
    *,
    create: bool = False,
) -> dict[str, Any]:
    """A deep copy of ``data`` (:func:`copy_tree`) with every ``(path, value)`` set (see
    :func:`set_value`). Sweeps, cohorts and uncertainty designs call it once per sample."""
    out: dict[str, Any] = copy_tree(data if type(data) is dict else dict(data))
    items = values.items() if isinstance(values, Mapping) else values
    for path, value in items:
        set_value(out, path, value, create=create)
    return out


def _as_mapping(data: BaseModel | Mapping[str, Any]) -> Mapping[str, Any]:
    return data.model_dump(mode="json") if isinstance(data, BaseModel) else data


def flatten(
    data: BaseModel | Mapping[str, Any],
    *,
    curves_whole: bool = False,
    keep_empty: bool = False,
) -> list[tuple[str, Any]]:
    """Every leaf as ``(dotted path, value)``, in document (schema) order.

    ``curves_whole``: a mapping with a ``form`` key is one leaf (its value the mapping);
    else its fields are leaves. ``keep_empty``: an empty mapping is a leaf of value ``{}``;
    else it has no leaves. A model is read as ``model_dump(mode="json")``.
    """
    out: list[tuple[str, Any]] = []

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for k, v in node.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if isinstance(v, Mapping) and not (curves_whole and "form" in v):
                if v or not keep_empty:
                    walk(v, key)
                    continue
            out.append((key, v))

    walk(_as_mapping(data), "")
    return out


def diff(
    a: BaseModel | Mapping[str, Any],
    b: BaseModel | Mapping[str, Any],
    *,
    curves_whole: bool = False,
    keep_empty: bool = False,
    missing: Any = ABSENT,
) -> list[tuple[str, Any, Any]]:
    """``(path, value in a, value in b)`` of every leaf that differs, ``a``'s order first,
    then the paths only ``b`` has. A path one side lacks has the value ``missing`` there
    (and so differs unless the other side holds ``missing`` itself). Leaves as in
    :func:`flatten`.
    """
    fa = dict(flatten(a, curves_whole=curves_whole, keep_empty=keep_empty))
    fb = dict(flatten(b, curves_whole=curves_whole, keep_empty=keep_empty))
    out = []
    for k in list(fa) + [k for k in fb if k not in fa]:
        va, vb = fa.get(k, missing), fb.get(k, missing)
        if va != vb:
            out.append((k, va, vb))
    return out


def is_schema_path(model: type[BaseModel], path: PathLike) -> bool:
    """True if the path names a field of the (nested) pydantic schema, in any of the forms
    a union field allows (``metabolism.pi_rise.rate_per_s`` is a path although Young's
    ``pi_rise`` is a sigmoid)."""
    parts = parts_of(path)
    fields = model.model_fields
    head = parts[0]
    if head not in fields:
        return False
    if len(parts) == 1:
        return True
    ann = fields[head].annotation
    candidates = getattr(ann, "__args__", None) or (ann,)
    for c in candidates:
        inner = getattr(c, "__args__", None)
        for cc in inner or (c,):
            if isinstance(cc, type) and issubclass(cc, BaseModel):
                if is_schema_path(cc, parts[1:]):
                    return True
    return False


def field_bounds(obj: BaseModel, path: PathLike) -> tuple[Any, list[tuple[str, float]]]:
    """``(annotation, [(op, bound), ...])`` of the field at ``path`` in the layout of this
    resolved model (``op`` a key of :data:`BOUND_SYMBOLS`).

    Raises KeyError if the path is not a field of this model (e.g. a field of another
    ``pi_rise`` form than the one it has).
    """
    *head, last = parts_of(path)
    node: Any = obj
    for k in head:
        if not isinstance(node, BaseModel) or k not in type(node).model_fields:
            raise KeyError(k)
        node = getattr(node, k)
    if not isinstance(node, BaseModel) or last not in type(node).model_fields:
        raise KeyError(last)
    info = type(node).model_fields[last]
    ops = []
    for meta in info.metadata:
        for op in ("gt", "ge", "lt", "le"):
            val = getattr(meta, op, None)
            if val is not None:
                ops.append((op, float(val)))
    return info.annotation, ops


def within(value: float, op: str, bound: float) -> bool:
    """``value`` satisfies the constraint ``op`` (gt, ge, lt, le) of ``bound``."""
    if op == "gt":
        return value > bound
    if op == "ge":
        return value >= bound
    if op == "lt":
        return value < bound
    return value <= bound


def is_real(annotation: Any) -> bool:
    """A ``float`` field, or an optional one (``float | None``)."""
    if annotation is float:
        return True
    args = getattr(annotation, "__args__", ())
    return bool(args) and float in args and all(a in (float, type(None)) for a in args)


def unit_of(path: str) -> str:
    """Unit of a parameter from its field-name suffix (``_ms`` -> ms ...); '' if none."""
    leaf = path.rsplit(".", 1)[-1]
    for suffix, unit in UNIT_SUFFIXES:
        if leaf.endswith(suffix):
            return unit
    if leaf == "ph_rest" or leaf.startswith("pk_") or leaf.endswith("_pk"):
        return "pH"
    return ""


def near_bounds(model: BaseModel, rel: float = 1e-9) -> list[tuple[str, float]]:
    """Real fields of a resolved model within ``rel`` of a bound (relative to the range),
    or so small or large that arithmetic on them underflows or overflows."""
    out = []
    for path, value in flatten(model):
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue
        try:
            ann, ops = field_bounds(model, path)
        except KeyError:
            continue
        if not is_real(ann):
            continue
        bounds = [b for _op, b in ops]
        span = max(bounds) - min(bounds) if len(bounds) == 2 else max(abs(b) for b in bounds or [1])
        v = float(value)
        tiny = v != 0 and abs(v) < 1e-100
        if tiny or abs(v) > 1e100 or any(abs(v - b) <= rel * max(span, 1e-300) for b in bounds):
            out.append((path, v))
    return out
