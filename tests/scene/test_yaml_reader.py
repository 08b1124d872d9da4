"""The scene YAML reader: one pass, PyYAML's safe types plus YAML 1.2 floats, line numbers, bounds."""

from __future__ import annotations

import time

import pytest
import yaml

from lenssim.scene.yaml_reader import MAX_DEPTH, MAX_NODES, YamlProblem, read_yaml

SCENE = """\
name: x   # line 1
render:
  spp: 4
objects:
  - {type: sphere, center: [0, 0, 3]}
  - type: disk
    normal: [0, 0, 1]
"""


def test_data_is_what_pyyaml_safe_load_gives():
    data, _ = read_yaml(SCENE)
    assert data == yaml.safe_load(SCENE)


def test_lines_of_keys_and_list_items():
    _, lines = read_yaml(SCENE)
    assert lines[("name",)] == 1
    assert lines[("render", "spp")] == 3
    assert lines[("objects", 0)] == 5
    assert lines[("objects", 0, "center")] == 5
    assert lines[("objects", 1, "normal")] == 7


@pytest.mark.parametrize(
    "text, value",
    [("1e-3", 0.001), (".5", 0.5), ("1E5", 1e5), ("+1e3", 1000.0), ("-.5e-2", -0.005), ("2.5", 2.5)],
)
def test_yaml_12_floats(text, value):
    data, _ = read_yaml(f"a: {text}\n")
    assert data["a"] == value and isinstance(data["a"], float)


@pytest.mark.parametrize(
    "text, value",
    [
        ("10", 10),
        ("0x10", 16),
        ("09", 9),  # YAML 1.2 core: decimal with a leading zero (YAML 1.1: a bad octal, a string)
        ("010", 10),  # YAML 1.1: octal 8
        ("0o10", 8),
        ("1:30", "1:30"),  # YAML 1.1: sexagesimal 90
        ("1_0", "1_0"),
        ("1_0.5", "1_0.5"),
        ("'1e3'", "1e3"),
        ("e3", "e3"),
    ],
)
def test_integers_follow_yaml_12_core_and_the_rest_are_strings(text, value):
    assert read_yaml(f"a: {text}\n")[0]["a"] == value


def test_merge_keys_work_as_in_pyyaml():
    text = "base: &b {x: 1, y: 2}\nc:\n  <<: *b\n  y: 3\n"
    assert read_yaml(text)[0] == yaml.safe_load(text) == {"base": {"x": 1, "y": 2}, "c": {"x": 1, "y": 3}}


def test_an_alias_shares_its_anchor_value():
    data, _ = read_yaml("a: &s [1, 2]\nb: *s\n")
    assert data["a"] is data["b"]


def _problem(text: str) -> YamlProblem:
    with pytest.raises(YamlProblem) as info:
        read_yaml(text)
    return info.value


def test_duplicate_key_names_both_lines():
    p = _problem("render:\n  spp: 4\n  seed: 1\n  spp: 8\n")
    assert (p.line, p.path) == (4, ("render", "spp"))
    assert "line 2" in p.message and "line 4" in p.message


def test_recursive_alias_is_refused():
    p = _problem("a:\n  - &x [1, *x]\n")
    assert p.line == 2 and "recursive alias" in p.message


def test_alias_bomb_is_refused_quickly():
    bomb = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]\n" for i in range(9)
    )
    start = time.perf_counter()
    p = _problem(bomb)
    # Unbounded, the bomb expands to 10⁹ values (hours); bounded it stops after 10⁶ (tenths of a
    # second). 5 s leaves room for a loaded 2-core machine and still tells the two apart.
    assert time.perf_counter() - start < 5.0
    assert f"{MAX_NODES:,}" in p.message and "aliases" in p.message


def test_a_huge_list_is_refused_at_the_bound():
    start = time.perf_counter()
    p = _problem("x: [" + "1," * MAX_NODES + "1]\n")
    assert time.perf_counter() - start < 20  # ~5 µs a value on a shared machine
    assert p.path[0] == "x" and p.line == 1 and "more than 1,000,000 values" in p.message


def test_nesting_is_bounded_without_recursion():
    depth = MAX_DEPTH + 1
    p = _problem("a: " + "[" * depth + "]" * depth + "\n")
    assert "nested deeper" in p.message
    read_yaml("a: " + "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1) + "\n")


def test_python_tags_are_refused():
    assert "unsupported YAML tag" in _problem("a: !!python/name:os.system x\n").message


def test_a_normal_scene_reads_faster_than_pyyaml_twice():
    from pathlib import Path

    text = (Path(__file__).parents[2] / "scenes" / "colorchecker.yaml").read_text()
    start = time.perf_counter()
    for _ in range(20):
        read_yaml(text)
    ours = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(20):
        yaml.compose(text, Loader=yaml.SafeLoader)
        yaml.safe_load(text)
    before = time.perf_counter() - start
    assert ours < before


@pytest.mark.parametrize(
    "value",
    ["!!bool maybe", "!!timestamp foo", "!!set foo", "!!omap foo", "!!binary aGk=", "!!python/none ''"],
)
def test_tags_that_are_not_plain_values_are_one_clean_error(value):
    """Explicit tags beyond null/bool/int/float/str, or a tag whose value its constructor
    refuses, are refused at their line (they used to escape as KeyError/AttributeError, or
    reach the schema as generator objects)."""
    text = f"name: t\nrender: {{spp: {value}}}\n"
    with pytest.raises(YamlProblem) as info:
        read_yaml(text)
    assert info.value.line == 2


def test_an_unquoted_date_is_text():
    data, _ = read_yaml("name: 2026-01-01\n")
    assert data == {"name": "2026-01-01"}
