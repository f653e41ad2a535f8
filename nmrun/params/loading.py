"""Loading YAML parameter sets and protocols: name lookup, ``extends:``, ``--set``, errors.

Every failure raises :class:`InputError` whose message is one line naming the
file, the field and the allowed range; the CLI turns it into exit code 2.

Every YAML text nmrun reads (parameter sets, protocols, sweep specs, targets, calibration
specs, ``--set`` values) goes through one bounded loader, :func:`load_yaml_text`: at most
:data:`~nmrun.limits.MAX_YAML_BYTES` of UTF-8, nesting at most
:data:`~nmrun.limits.MAX_YAML_DEPTH`, at most :data:`~nmrun.limits.MAX_YAML_ALIASES`
aliases and :data:`~nmrun.limits.MAX_YAML_NODES` values once they are expanded, no
recursive aliases, no duplicate keys and no ``.nan``/``.inf``, each checked before the
document is expanded. In validation (:func:`validate`) a boolean (YAML 1.1 reads
``yes``/``on`` as true) is not a number.
"""

from __future__ import annotations

import copy
import math
import os
import stat
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, get_args

import yaml
from pydantic import BaseModel, ValidationError

from nmrun import limits
from nmrun.errors import InputError
from nmrun.limits import clip, short
from nmrun.params import paths

if TYPE_CHECKING:  # pragma: no cover
    from nmrun.params.schema import Params

M = TypeVar("M", bound=BaseModel)

_PKG = Path(__file__).resolve().parent.parent


def data_dir(kind: str) -> Path:
    """Directory of the shipped ``configs`` or ``protocols`` (installed wheel or checkout)."""
    installed = _PKG / "_data" / kind
    if installed.is_dir():
        return installed
    return _PKG.parent / kind


def resolve(name_or_path: str | Path, kind: str) -> Path:
    """Find a file: an existing path as given, else a bare name among the shipped files.

    ``--params old`` is the shipped ``old.yaml`` (from any directory), even if the
    working directory holds a file named ``old``; anything with a directory part
    (``./old``, ``my/old.yaml``) or a ``.yaml`` suffix is a path and must exist.
    """
    text = str(name_or_path)
    p = Path(text).expanduser()
    shipped = data_dir(kind)
    bare = not any(sep in text for sep in ("/", "\\")) and not text.startswith("~")
    if bare and p.suffix.lower() not in (".yaml", ".yml") and (shipped / f"{text}.yaml").is_file():
        return shipped / f"{text}.yaml"
    if p.is_file():
        return p
    if bare:
        for cand in (shipped / p.name, shipped / f"{p.name}.yaml"):
            if cand.is_file():
                return cand
    available = ", ".join(sorted(q.stem for q in shipped.glob("*.yaml")))
    raise InputError(
        f"{clip(text, 120)}: no such file or shipped {kind[:-1]} (shipped: {available})"
    )


_BaseLoader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_MERGE = "tag:yaml.org,2002:merge"
_BOMS = {
    b"\xff\xfe\x00\x00": "UTF-32",
    b"\x00\x00\xfe\xff": "UTF-32",
    b"\xff\xfe": "UTF-16",
    b"\xfe\xff": "UTF-16",
}


class _YamlProblem(Exception):
    def __init__(self, line: int | None, problem: str):
        super().__init__(problem)
        self.line, self.problem = line, problem


class _Loader(_BaseLoader):  # type: ignore[misc, valid-type]
    """The safe loader, refusing duplicate keys (YAML would keep the last one silently)."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _value in node.value:
                if key_node.tag == _MERGE:
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                try:
                    first = seen.get(key)
                except TypeError:
                    raise _YamlProblem(
                        line, f"a key must be a plain value, got {short(key)}"
                    ) from None
                if first is not None:
                    raise _YamlProblem(line, f"duplicate key {short(key)} (first at line {first})")
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


def _yaml_error(source: str | Path, exc: yaml.YAMLError) -> InputError:
    mark = getattr(exc, "problem_mark", None)
    where = f" line {mark.line + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return InputError(f"{source}:{where}: not valid YAML ({clip(problem, 200)})")


def _scan(text: str, source: str | Path) -> None:
    """Nesting depth and alias count from the event stream, before anything is built."""
    depth = aliases = 0
    for ev in yaml.parse(text, Loader=_BaseLoader):
        if isinstance(ev, yaml.MappingStartEvent | yaml.SequenceStartEvent):
            depth += 1
            if depth > limits.MAX_YAML_DEPTH:
                line = ev.start_mark.line + 1
                raise limits.exceeded(
                    f"{source}: line {line}", "the nesting depth", depth, "MAX_YAML_DEPTH"
                )
        elif isinstance(ev, yaml.MappingEndEvent | yaml.SequenceEndEvent):
            depth -= 1
        elif isinstance(ev, yaml.AliasEvent):
            aliases += 1
            if aliases > limits.MAX_YAML_ALIASES:
                raise limits.exceeded(
                    f"{source}", "the number of aliases (*name)", aliases, "MAX_YAML_ALIASES"
                )


def _children(obj: dict[Any, Any] | list[Any]) -> list[Any]:
    return [*obj.keys(), *obj.values()] if isinstance(obj, dict) else obj


def _check_expanded(data: Any, source: str | Path) -> None:
    """Values and depth of ``data`` with its aliases expanded, counted without expanding
    them (shared sub-documents are counted once and multiplied); recursive aliases and
    non-finite numbers are refused."""
    memo: dict[int, tuple[int, int]] = {}  # id -> (values, depth) of a finished container
    open_: set[int] = set()
    stack: list[tuple[Any, bool]] = [(data, False)]
    while stack:
        obj, finished = stack.pop()
        if isinstance(obj, float) and not math.isfinite(obj):
            raise InputError(f"{source}: {obj!r} is not allowed (numbers must be finite)")
        if not isinstance(obj, dict | list):
            continue
        i = id(obj)
        if finished:
            n, d = 1, 0
            for c in _children(obj):
                cn, cd = memo.get(id(c), (1, 0)) if isinstance(c, dict | list) else (1, 0)
                n, d = n + cn, max(d, cd)
            memo[i] = (n, d + 1)
            open_.discard(i)
            if n > limits.MAX_YAML_NODES:
                raise limits.exceeded(
                    str(source), "the number of values with aliases expanded", n, "MAX_YAML_NODES"
                )
            if d + 1 > limits.MAX_YAML_DEPTH:
                raise limits.exceeded(
                    str(source), "the nesting depth with aliases expanded", d + 1, "MAX_YAML_DEPTH"
                )
            continue
        if i in memo:
            continue
        if i in open_:
            raise InputError(f"{source}: a recursive alias (a value that contains itself)")
        open_.add(i)
        stack.append((obj, True))
        stack.extend((c, False) for c in _children(obj) if id(c) not in memo)


def load_yaml_text(text: str, source: str | Path) -> Any:
    """One YAML document, within the limits of :mod:`nmrun.limits` (see module doc)."""
    if len(text) > limits.MAX_YAML_BYTES:
        raise limits.exceeded(str(source), "the text", len(text), "MAX_YAML_BYTES", "bytes")
    try:
        _scan(text, source)
        loader = _Loader(text)
        try:
            data = loader.get_single_data()
        finally:
            loader.dispose()
    except _YamlProblem as exc:
        where = f" line {exc.line}" if exc.line is not None else ""
        raise InputError(f"{source}:{where}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise _yaml_error(source, exc) from None
    except RecursionError:
        raise limits.exceeded(
            str(source), "the nesting depth", limits.MAX_YAML_DEPTH + 1, "MAX_YAML_DEPTH"
        ) from None
    _check_expanded(data, source)
    return data


def read_text(path: Path) -> str:
    """A regular file's UTF-8 text, at most :data:`~nmrun.limits.MAX_YAML_BYTES`."""
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: not a regular file")
        with open(path, "rb") as fh:
            raw = fh.read(limits.MAX_YAML_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    if len(raw) > limits.MAX_YAML_BYTES:
        raise limits.exceeded(str(path), "the file", st.st_size, "MAX_YAML_BYTES", "bytes")
    for bom, enc in _BOMS.items():
        if raw.startswith(bom):
            raise InputError(f"{path}: the file is {enc} text; save it as UTF-8")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError(
            f"{path}: line {line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); save it as UTF-8"
        ) from None


def read_yaml(path: Path) -> dict[str, Any]:
    """One YAML file's top-level mapping (``extends:`` not followed); InputError otherwise."""
    data = load_yaml_text(read_text(path), path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping of fields at top level")
    return data


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Recursive dict merge; ``over`` wins. Mappings with a ``form`` key are replaced whole."""
    out = copy.deepcopy(dict(base))
    for key, val in over.items():
        if isinstance(val, Mapping) and isinstance(out.get(key), Mapping) and "form" not in val:
            out[key] = deep_merge(out[key], val)
        else:
            out[key] = copy.deepcopy(val)
    return out


def load_raw(path: Path) -> dict[str, Any]:
    """Read a YAML file and resolve its ``extends:`` chain (relative to the file), at most
    :data:`~nmrun.limits.MAX_EXTENDS_DEPTH` files."""
    path = path.resolve()
    root = path.parent
    chain: list[Path] = []
    layers: list[dict[str, Any]] = []
    current: Path | None = path
    while current is not None:
        if current in chain:
            names = " -> ".join(p.name for p in (*chain, current))
            raise InputError(f"{current}: extends: cycle ({names})")
        if len(chain) >= limits.MAX_EXTENDS_DEPTH:
            raise limits.exceeded(
                str(path), "the extends: chain", len(chain) + 1, "MAX_EXTENDS_DEPTH"
            )
        chain.append(current)
        data = read_yaml(current)
        parent = extends_parent(current, data, root)
        data.pop("extends", None)
        layers.append(data)
        current = parent
    out = layers.pop()
    while layers:
        out = deep_merge(out, layers.pop())
    return out


def shipped_dirs() -> list[Path]:
    """Every folder of files shipped with nmrun (configs, protocols, sweeps, validation)."""
    return [
        data_dir(k).resolve() for k in ("configs", "protocols", "sweeps", "validation", "cohorts")
    ]


def shipped_name(parent: str) -> Path | None:
    """The shipped file a bare ``extends:`` name (``young``, no folder, no suffix) means."""
    if any(sep in parent for sep in ("/", "\\")) or Path(parent).suffix.lower() in (
        ".yaml",
        ".yml",
    ):
        return None
    for folder in shipped_dirs():
        cand = folder / f"{parent}.yaml"
        if cand.is_file():
            return cand
    return None


def extends_parent(path: Path, data: Mapping[str, Any], root: Path | None = None) -> Path | None:
    """The file that ``path`` (read as ``data``) extends, resolved beside it; None if none.

    A bare name without a suffix (``extends: young``) is a shipped file, as ``--params young``.

    The parent must be a ``.yaml``/``.yml`` file inside ``root`` (the folder of the file
    the chain started from; default ``path``'s folder) or among nmrun's shipped files:
    ``extends:`` cannot read (and echo) any other file on the system.
    """
    parent = data.get("extends")
    if parent is None:
        return None
    if not isinstance(parent, str):
        raise InputError(f"{path}: extends: must be a file name, got {short(parent)}")
    shipped = shipped_name(parent)
    if shipped is not None:
        return shipped
    ppath = path.parent / parent
    if ppath.suffix.lower() not in (".yaml", ".yml"):
        raise InputError(
            f"{path}: extends: {short(parent)}: must name a .yaml file (or a shipped set by "
            "name, e.g. extends: young)"
        )
    resolved = ppath.resolve()
    allowed = [(root or path.parent).resolve(), *shipped_dirs()]
    if not any(resolved.is_relative_to(a) for a in allowed):
        raise InputError(
            f"{path}: extends: {short(parent)} lies outside {allowed[0]} and nmrun's shipped "
            "files; a parent must be in the folder of the file you named (or below it)"
        )
    if not resolved.is_file():
        raise InputError(f"{path}: extends: parent file {parent} not found in {path.parent}")
    return resolved


def parse_set(expr: str, source: str | Path = "") -> tuple[list[str], Any]:
    """Parse ``a.b.c=value`` (value read as YAML: numbers, true/false, null, lists)."""
    where = f"{source}: " if source else ""
    if "=" not in expr:
        raise InputError(
            f"{where}--set {expr}: expected PATH=VALUE, e.g. motor_pool.peak_rate_Hz=50"
        )
    key, _, raw = expr.partition("=")
    parts = [k for k in key.strip().split(".") if k]
    if not parts:
        raise InputError(f"{where}--set {expr}: empty parameter path")
    try:
        value = load_yaml_text(raw, f"{where}--set {'.'.join(parts)}")
    except InputError as exc:
        if "not valid YAML" not in str(exc):
            raise
        value = raw
    return parts, value


def apply_sets(
    data: dict[str, Any],
    sets: Iterable[str | tuple[list[str], Any]],
    model: type[BaseModel],
    source: str | Path = "",
) -> dict[str, Any]:
    """Apply dotted overrides; a path that is not in the schema is an error."""
    out = copy.deepcopy(data)
    where = f"{source}: " if source else ""
    for item in sets:
        parts, value = parse_set(item, source) if isinstance(item, str) else item
        if not paths.is_schema_path(model, parts):
            raise InputError(f"{where}--set {'.'.join(parts)}: unknown parameter path")
        paths.set_value(out, parts, value, create=True)
    return out


def _bound_text(err: Mapping[str, Any]) -> str:
    ctx = err.get("ctx") or {}
    parts = []
    for key in ("ge", "gt", "le", "lt"):
        if key in ctx:
            parts.append(f"{paths.BOUND_SYMBOLS[key]} {ctx[key]}")
    if "expected" in ctx:
        parts.append(f"one of {ctx['expected']}")
    return f"; allowed {' and '.join(parts)}" if parts else ""


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models an annotation holds (through unions, lists, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in get_args(annotation) for m in _models_in(arg)]


def fields_at(model: type[BaseModel], loc: Sequence[Any]) -> list[str]:
    """The field names allowed at ``loc`` of ``model``'s input (list indices skipped; the
    union of every form a union field allows; [] where the schema cannot tell)."""
    nodes = [model]
    for key in loc:
        if isinstance(key, int):
            continue
        nodes = [
            m
            for n in nodes
            if key in n.model_fields
            for m in _models_in(n.model_fields[key].annotation)
        ]
    return list(dict.fromkeys(f for n in nodes for f in n.model_fields))


def _unknown_key(err: Mapping[str, Any], model: type[BaseModel] | None) -> str:
    """An extra key's message: name it and list the keys allowed beside it."""
    *parent, key = err["loc"] or ("",)
    allowed = fields_at(model, parent) if model is not None else []
    listed = f" (allowed: {', '.join(allowed)})" if allowed else ""
    return clip(f"unknown key {str(key)!r}{listed}", limits.MAX_MESSAGE_CHARS // 2)


def format_validation(
    source: str | Path, exc: ValidationError, model: type[BaseModel] | None = None
) -> str:
    """One line: ``FILE: field.path: message (got X; allowed ...)``; extra errors counted.

    An unknown key is reported first (a typo ``levle:`` also makes ``level`` missing; the
    typo is the cause), with the keys allowed there when ``model`` is given.
    """
    errs = exc.errors(include_url=False)
    errs.sort(key=lambda e: e["type"] != "extra_forbidden")
    first = errs[0]
    loc = ".".join(str(x) for x in first["loc"])
    if first["type"] == "extra_forbidden":
        more = f" [+{len(errs) - 1} more]" if len(errs) > 1 else ""
        return f"{source}: {loc or '<top>'}: {_unknown_key(first, model)}{more}"
    got = first.get("input")
    got_txt = "" if isinstance(got, dict) or first["type"] == "missing" else f" (got {short(got)})"
    if isinstance(got, bool) and first["type"] in ("float_type", "int_type"):
        got_txt += "; YAML reads true/false, yes/no and on/off as booleans"
    more = f" [+{len(errs) - 1} more]" if len(errs) > 1 else ""
    msg = clip(first["msg"].replace("Value error, ", ""), limits.MAX_MESSAGE_CHARS // 2)
    return f"{source}: {loc or '<top>'}: {msg}{got_txt}{_bound_text(first)}{more}"


_ABSENT = object()


def _child(node: Any, key: Any) -> Any:
    """The part of a validated model that the input's ``key`` became (_ABSENT if none)."""
    if isinstance(node, BaseModel):
        if isinstance(key, str) and key in type(node).model_fields:
            return getattr(node, key)
        if getattr(node, "kind", None) == key:  # a step in its keyed form {kind: fields}
            return node
        return _ABSENT
    if isinstance(node, Mapping):
        return node.get(key, _ABSENT)
    return _ABSENT


def bool_as_number(data: Any, validated: Any) -> list[str] | None:
    """The location of a boolean of ``data`` that validation turned into a number
    (``true``, ``on``, ``yes`` taken as 1), or None."""
    stack: list[tuple[Any, Any, list[str]]] = [(data, validated, [])]
    while stack:
        raw, node, loc = stack.pop()
        if isinstance(raw, bool):
            if isinstance(node, int | float) and not isinstance(node, bool):
                return loc
        elif isinstance(raw, Mapping):
            for k, v in raw.items():
                child = _child(node, k)
                if child is not _ABSENT:
                    stack.append((v, child, [*loc, str(k)]))
        elif isinstance(raw, list) and isinstance(node, list | tuple) and len(raw) == len(node):
            stack.extend(
                (v, c, [*loc, str(i)]) for i, (v, c) in enumerate(zip(raw, node, strict=True))
            )
    return None


def validate_dump(model: type[M], data: Mapping[str, Any], source: str | Path) -> M:
    """``model`` from the dump of a validated model with numbers set at some paths (a sweep
    sample, a cohort subject, an uncertainty draw). Every boolean in such data was one of
    the validated model's, so none can have become a number: :func:`validate`'s walk for
    booleans (about half of a sample's validation) is left out. Errors as in
    :func:`validate` (the range of a value set out of bounds)."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation(source, exc, model)) from None


def validate(model: type[M], data: Mapping[str, Any], source: str | Path) -> M:
    """``model`` from ``data``; a boolean where a number belongs is an error (pydantic
    would read ``true`` as 1)."""
    out = validate_dump(model, data, source)
    loc = bool_as_number(data, out)
    if loc is not None:
        raise InputError(
            f"{source}: {'.'.join(loc)}: expected a number, got a boolean (YAML reads "
            "true/false, yes/no and on/off as booleans)"
        )
    return out


def load_params(name_or_path: str | Path = "young", sets: Iterable[str] = ()) -> Params:
    """Load and validate a parameter set by path or shipped name, with ``--set`` overrides."""
    path = resolve(name_or_path, "configs")
    # imported here: the protocol commands load YAML through this module, and building the
    # parameter schema's models costs them ~50 ms at start-up
    from nmrun.params.schema import Params

    data = apply_sets(load_raw(path), sets, Params, path)
    return validate(Params, data, path)


def dump_yaml(model: BaseModel) -> str:
    """The resolved model as YAML text (stored in result files)."""
    return yaml.safe_dump(model.model_dump(mode="json"), sort_keys=False)
