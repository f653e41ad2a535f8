"""Every YAML input is bounded before it is expanded, and read strictly (issue 13, classes
4, 5 and 7): alias bombs, nesting, size, encodings, duplicate keys, booleans as numbers,
``extends:`` outside the file's folder, names that are paths, shadowed shipped names.
Each case is one line of InputError naming the file, quickly."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from nmrun import limits
from nmrun.errors import InputError
from nmrun.params import paths
from nmrun.params.loading import (
    bool_as_number,
    load_params,
    load_raw,
    load_yaml_text,
    parse_set,
    resolve,
    validate_dump,
)
from nmrun.params.schema import Params
from nmrun.protocol.schema import load_protocol

ROOT = Path(__file__).resolve().parents[2]
YOUNG = (ROOT / "configs" / "young.yaml").read_text()


def bomb(levels: int = 9, width: int = 9, key: str = "description") -> str:
    lines = ['a0: &a0 ["lol"]']
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join(lines) + f"\n{key}: *a{levels - 1}\n"


# (id, file text, words the one-line message must contain)
YAML_CASES = [
    ("alias-bomb", bomb(), ("MAX_YAML_NODES",)),
    ("alias-count", "a: &a 1\nb: [" + ", ".join(["*a"] * 1001) + "]\n", ("MAX_YAML_ALIASES",)),
    ("depth-600", "a: " + "[" * 600 + "]" * 600, ("MAX_YAML_DEPTH", "line 1")),
    (
        "depth-via-aliases",
        "a: &a " + "[" * 40 + "1" + "]" * 40 + "\nb: " + "[" * 40 + "*a" + "]" * 40,
        ("MAX_YAML_DEPTH",),
    ),
    ("recursive-alias", "steps: &s [{repeat: {count: 2, steps: *s}}]\n", ("recursive alias",)),
    ("duplicate-key", "a: 1\nb: 2\na: 3\n", ("line 3", "duplicate key 'a'", "line 1")),
    ("duplicate-flow-key", "a: {x: 1, x: 2}\n", ("duplicate key 'x'",)),
    ("nan", "a: .nan\n", ("finite",)),
    ("inf", "a: [1, -.inf]\n", ("finite",)),
    ("unhashable-key", "? [1, 2]\n: 3\n", ("plain value",)),
    ("too-big", "a: " + "x" * (limits.MAX_YAML_BYTES + 1), ("MAX_YAML_BYTES",)),
]


@pytest.mark.parametrize("text, words", [c[1:] for c in YAML_CASES], ids=[c[0] for c in YAML_CASES])
def test_yaml_bounds(text, words):
    t0 = time.perf_counter()
    with pytest.raises(InputError) as exc:
        load_yaml_text(text, "f.yaml")
    msg = str(exc.value)
    assert time.perf_counter() - t0 < 5
    assert msg.startswith("f.yaml") and "\n" not in msg and len(msg) < 300, msg
    for w in words:
        assert w in msg, msg


def test_yaml_merge_keys_and_shared_anchors_still_load():
    data = load_yaml_text("base: &b {x: 1, y: 2}\nc: {<<: *b, y: 3}\nd: [*b, *b]\n", "f.yaml")
    assert data["c"] == {"x": 1, "y": 3} and data["d"] == [{"x": 1, "y": 2}] * 2


# (id, file bytes, words)
FILE_CASES = [
    ("utf16", YOUNG.encode("utf-16"), ("UTF-16", "UTF-8")),
    ("utf32", YOUNG.encode("utf-32"), ("UTF-32",)),
    ("invalid-utf8", YOUNG.encode().replace(b"name: young", b"name: yo\xffng"), ("not UTF-8",)),
    ("top-level-list", b"- 1\n- 2\n", ("mapping",)),
    (
        "bool-as-float",
        YOUNG.replace("fmax_total_N: 1433.4", "fmax_total_N: yes").encode(),
        ("muscle.fmax_total_N", "boolean"),
    ),
    (
        "bool-as-int",
        YOUNG.replace("n_units: 120", "n_units: on").encode(),
        ("motor_pool.n_units", "boolean"),
    ),
    (
        "duplicate",
        YOUNG.replace(
            "  fmax_total_N: 1433.4", "  fmax_total_N: 1\n  fmax_total_N: 1433.4"
        ).encode(),
        ("duplicate key 'fmax_total_N'",),
    ),
    ("name-path", YOUNG.replace("name: young", "name: ../../escaped").encode(), ("name", "path")),
    ("name-escape", YOUNG.replace("name: young", 'name: "\\e[31mred"').encode(), ("name",)),
    (
        "long-value-echo",
        YOUNG.replace("name: young", "name: " + "A" * 100_000).encode(),
        ("at most 100 characters", "100000 characters"),
    ),
]


@pytest.mark.parametrize("raw, words", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_parameter_file_errors(tmp_path, raw, words):
    path = tmp_path / "p.yaml"
    path.write_bytes(raw)
    with pytest.raises(InputError) as exc:
        load_params(str(path))
    msg = str(exc.value)
    assert str(path) in msg and "\n" not in msg and len(msg) < 400, msg
    for w in words:
        assert w in msg, msg


def test_set_values_are_bounded_and_booleans_are_not_numbers():
    with pytest.raises(InputError, match="boolean"):
        load_params("young", ["muscle.fmax_total_N=true"])
    v = (
        "["
        + ", ".join(
            ["&a0 [1]"] + [f"&a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)]
        )
        + "]"
    )
    with pytest.raises(InputError, match="MAX_YAML_NODES"):
        parse_set(f"description={v}")
    assert load_params("young", ["muscle.fmax_total_N=1e3"]).muscle.fmax_total_N == 1000.0
    assert load_params("young", ["fatigue.enabled=off"]).fatigue.enabled is False


def test_extends_chain_is_bounded(tmp_path):
    (tmp_path / "f0.yaml").write_text(YOUNG)
    n = limits.MAX_EXTENDS_DEPTH + 5
    for i in range(1, n):
        (tmp_path / f"f{i}.yaml").write_text(f"extends: f{i - 1}.yaml\nname: f{i}\n")
    with pytest.raises(InputError, match="MAX_EXTENDS_DEPTH"):
        load_params(str(tmp_path / f"f{n - 1}.yaml"))
    ok = limits.MAX_EXTENDS_DEPTH - 1
    assert load_params(str(tmp_path / f"f{ok}.yaml")).name == f"f{ok}"


@pytest.mark.parametrize(
    "parent, words",
    [
        ("{secret}", ("outside",)),
        ("../secret.yaml", ("outside",)),
        ("/etc/hostname", (".yaml",)),
        ("sub/../../secret.yaml", ("outside",)),
    ],
    ids=["absolute", "dotdot", "not-yaml", "dotdot-via-sub"],
)
def test_extends_reads_only_the_files_folder_and_shipped_files(tmp_path, parent, words):
    secret = tmp_path / "secret.yaml"
    secret.write_text("api_token: s3cr3t-TOKEN-1234\n")
    d = tmp_path / "d"
    (d / "sub").mkdir(parents=True)
    (d / "p.yaml").write_text(f"extends: {parent.format(secret=secret)}\n" + YOUNG)
    with pytest.raises(InputError) as exc:
        load_params(str(d / "p.yaml"))
    msg = str(exc.value)
    assert "s3cr3t" not in msg
    for w in words:
        assert w in msg, msg


def test_extends_inside_the_folder_and_into_shipped_files_still_work(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "base.yaml").write_text(YOUNG)
    (tmp_path / "a.yaml").write_text("extends: sub/base.yaml\nname: a\n")
    (tmp_path / "b.yaml").write_text(f"extends: {ROOT / 'configs' / 'old.yaml'}\nname: b\n")
    assert load_params(str(tmp_path / "a.yaml")).name == "a"
    assert load_params(str(tmp_path / "b.yaml")).name == "b"
    assert load_raw(ROOT / "configs" / "old_two_type.yaml")["name"] == "old_two_type"


def test_extends_a_shipped_set_by_bare_name_from_any_folder(tmp_path):
    (tmp_path / "mine.yaml").write_text("extends: old\nname: mine\n")
    p = load_params(str(tmp_path / "mine.yaml"))
    assert p.name == "mine"
    assert p.muscle.fmax_total_N == load_params("old").muscle.fmax_total_N
    (tmp_path / "bad.yaml").write_text("extends: no_such_set\nname: bad\n")
    with pytest.raises(InputError, match="extends: 'no_such_set'.*shipped set by name"):
        load_params(str(tmp_path / "bad.yaml"))


def test_a_file_named_like_a_shipped_set_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "young").write_text(YOUNG.replace("fmax_total_N: 1433.4", "fmax_total_N: 700"))
    assert resolve("young", "configs") == ROOT / "configs" / "young.yaml"
    assert load_params("./young").muscle.fmax_total_N == 700
    (tmp_path / "mine").write_text(YOUNG)
    assert resolve("mine", "configs") == Path("mine")


def test_protocol_booleans_and_duplicates(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(
        "schema_version: 1\nname: p\nsteps:\n  - excitation: {duration_s: 1, level: true}\n"
    )
    with pytest.raises(InputError, match=r"steps\.0\.excitation\.level: expected a number"):
        load_protocol(str(path))
    path.write_text(
        "schema_version: 1\nname: p\nsteps:\n  - rest: {duration_s: 1, duration_s: 2}\n"
    )
    with pytest.raises(InputError, match="duplicate key"):
        load_protocol(str(path))


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "configs").glob("*.yaml")))
def test_a_validated_sets_dump_has_no_boolean_that_could_become_a_number(name):
    """What ``validate_dump`` (sweep samples, cohort subjects, uncertainty draws) relies on
    to leave out ``validate``'s walk for booleans: in the dump of a validated set, with
    numbers set at any numeric leaves, no boolean stands where the model keeps a number."""
    p = load_params(name)
    dump = p.model_dump()
    numeric = [k for k, v in paths.flatten(p) if isinstance(v, float)]
    moved = paths.with_values(dump, [(k, float(paths.get(dump, k))) for k in numeric])
    for data in (dump, moved):
        q = validate_dump(Params, data, "sample")
        assert bool_as_number(data, q) is None
        assert q == p


def test_validate_dump_names_the_sample_the_field_and_the_range():
    dump = load_params("young").model_dump()
    bad = paths.with_values(dump, [("muscle.fmax_total_N", -5.0)])
    with pytest.raises(InputError) as exc:
        validate_dump(Params, bad, "sweep.yaml: sample 7")
    msg = str(exc.value)
    assert msg.startswith("sweep.yaml: sample 7: muscle.fmax_total_N") and "\n" not in msg, msg
    assert "-5" in msg and ">" in msg, msg
