"""The model layer's own rules (lenssim/scene/_model.py): what a field accepts, the error records,
dumps, copies and pickling.

No ``from __future__ import annotations`` here: the layer reads annotations as objects (it refuses
string annotations, see the last test).
"""

import copy
import pickle
import time
from typing import Annotated, Any, Literal

import cloudpickle
import pytest

from lenssim.scene._model import (
    MAX_ERRORS,
    REQUIRED,
    AfterValidator,
    Field,
    Model,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_serializer,
)


def _no_huge(v: float) -> float:
    if abs(v) > 1e6:
        raise ValueError(f"got {v:g}; expected at most 1e6")
    return v


Small = Annotated[float, AfterValidator(_no_huge)]
Positive = Annotated[Small, Field(gt=0)]


class Leaf(Model):
    x: float
    n: int = 1
    on: bool = False
    label: str | None = None


class Cat(Model):
    type: Literal["cat"]
    lives: Annotated[int, Field(ge=0, le=9)] = 9


class Dog(Model):
    type: Literal["dog"]
    good: bool = True


Pet = Annotated[Cat | Dog, Field(discriminator="type")]


class Tree(Model):
    leaf: Leaf = Field(default_factory=lambda: Leaf(x=0.0))
    leaves: list[Leaf] = []
    size: Positive = 1.0
    vec: Annotated[list[Small], Field(min_length=3, max_length=3)] = [0.0, 0.0, 1.0]
    count: Annotated[int, Field(ge=1, le=64)] | Literal["auto"] = "auto"
    scale: Positive | Annotated[list[Positive], Field(min_length=3, max_length=3)] = 1.0
    mode: Literal["fast", "exact"] = "fast"
    tags: dict[str, int] = {}
    pets: list[Pet] = []
    anything: Any = None

    @field_validator("leaves", mode="before")
    @classmethod
    def _one_or_more(cls, v):
        return [v] if isinstance(v, dict) else v

    @field_validator("tags")
    @classmethod
    def _no_zero(cls, v):
        if 0 in v.values():
            raise ValueError("expected no zero tag")
        return v

    @property
    def area(self) -> float:
        return self.size**2


class Where(Model):
    path: str

    @field_validator("path")
    @classmethod
    def _absolute(cls, v: str, info: ValidationInfo) -> str:
        base = (info.context or {}).get("base")
        return v if base is None else f"{base}/{v}"


class Nested(Model):
    inner: Any = None

    @field_validator("inner")
    @classmethod
    def _as_leaf(cls, v):
        return Leaf.model_validate(v)


class Form(Model):
    a: list[float] = [0.0]
    b: list[float] | None = None

    @model_serializer(mode="wrap")
    def _drop_a(self, handler):
        data = handler(self)
        if self.b is not None and "a" not in self.model_fields_set:
            data.pop("a", None)
        return data


def _errors(model, data, **kw) -> list[tuple]:
    with pytest.raises(ValidationError) as info:
        model.model_validate(data, **kw)
    return [(e["type"], e["loc"], e["msg"]) for e in info.value.errors()]


# --- scalars ------------------------------------------------------------------------------------


def test_bool_is_never_a_number():
    assert _errors(Leaf, {"x": True, "n": False}) == [
        ("float_type", ("x",), "Input should be a valid number"),
        ("int_type", ("n",), "Input should be a valid integer"),
    ]


def test_an_int_is_accepted_for_a_float_and_stored_as_float():
    leaf = Leaf.model_validate({"x": 3})
    assert leaf.x == 3.0 and type(leaf.x) is float


def test_no_string_to_number_or_number_to_string_coercion():
    assert _errors(Leaf, {"x": "1.5", "n": "2", "label": 5}) == [
        ("float_type", ("x",), "Input should be a valid number"),
        ("int_type", ("n",), "Input should be a valid integer"),
        ("string_type", ("label",), "Input should be a valid string"),
    ]
    assert _errors(Leaf, {"x": 1.0, "n": 2.0, "on": 1})[0][0] == "int_type"  # 2.0 is not an int


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), 10**400])
def test_nan_inf_and_unrepresentable_numbers_are_refused(bad):
    ((kind, loc, _),) = _errors(Leaf, {"x": bad})
    assert loc == ("x",) and kind == ("float_type" if isinstance(bad, int) else "finite_number")


def test_unknown_and_non_string_keys_are_refused_after_the_fields():
    assert _errors(Leaf, {"x": "a", "colour": 1, 5: 2}) == [
        ("float_type", ("x",), "Input should be a valid number"),
        ("extra_forbidden", ("colour",), "Extra inputs are not permitted"),
        ("invalid_key", (5,), "Keys should be strings"),
    ]


def test_missing_required_key_and_non_mapping():
    assert _errors(Leaf, {}) == [("missing", ("x",), "Field required")]
    assert _errors(Leaf, [1]) == [
        ("model_type", (), "Input should be a valid dictionary or instance of Leaf")
    ]


def test_literal_lists_the_allowed_values():
    assert _errors(Tree, {"mode": "slow"}) == [
        ("literal_error", ("mode",), "Input should be 'fast' or 'exact'")
    ]
    assert _errors(Tree, {"mode": ["fast"]})[0][0] == "literal_error"  # unhashable input: no crash


# --- bounds, after-validators ------------------------------------------------------------------


def test_bounds_say_which_and_write_integral_floats_as_integers():
    class B(Model):
        a: Annotated[int, Field(gt=0)] = 1
        b: Annotated[float, Field(ge=300.0, le=1100.0)] = 500.0
        c: Annotated[int, Field(lt=2**32)] = 0

    assert _errors(B, {"a": 0, "b": 200, "c": 2**32}) == [
        ("greater_than", ("a",), "Input should be greater than 0"),
        ("greater_than_equal", ("b",), "Input should be greater than or equal to 300"),
        ("less_than", ("c",), "Input should be less than 4294967296"),
    ]
    assert _errors(B, {"b": 1100.5}) == [
        ("less_than_equal", ("b",), "Input should be less than or equal to 1100")
    ]


def test_metadata_runs_in_order_and_errors_show_the_input_as_given():
    # Positive = Annotated[float, AfterValidator(_no_huge), Field(gt=0)]: the validator first
    with pytest.raises(ValidationError) as info:
        Tree.model_validate({"size": -1e300})
    (err,) = info.value.errors()
    assert err["type"] == "value_error" and err["msg"] == "Value error, got -1e+300; expected at most 1e6"
    with pytest.raises(ValidationError) as info:
        Tree.model_validate({"size": -2})
    (err,) = info.value.errors()
    assert (err["type"], err["input"], type(err["input"])) == ("greater_than", -2, int)


# --- lists, dicts -------------------------------------------------------------------------------


def test_list_length_too_long_before_items_too_short_after_items():
    assert _errors(Tree, {"vec": ["a", 2, 3, 4]}) == [
        ("too_long", ("vec",), "List should have at most 3 items after validation, not 4")
    ]
    assert _errors(Tree, {"vec": ["a"]}) == [("float_type", ("vec", 0), "Input should be a valid number")]
    assert _errors(Tree, {"vec": [1]}) == [
        ("too_short", ("vec",), "List should have at least 3 items after validation, not 1")
    ]
    assert _errors(Tree, {"vec": (1, 2, 3)}) == [("list_type", ("vec",), "Input should be a valid list")]


def test_dict_keys_and_values_are_checked():
    assert Tree.model_validate({"tags": {"a": 1}}).tags == {"a": 1}
    assert _errors(Tree, {"tags": {"a": "x", 3: 1}}) == [
        ("int_type", ("tags", "a"), "Input should be a valid integer"),
        ("string_type", ("tags", 3), "Input should be a valid string"),
    ]
    assert _errors(Tree, {"tags": []}) == [("dict_type", ("tags",), "Input should be a valid dictionary")]


# --- unions -------------------------------------------------------------------------------------


def test_union_takes_the_first_member_that_accepts():
    assert Tree.model_validate({"count": 8}).count == 8
    assert Tree.model_validate({"count": "auto"}).count == "auto"
    assert Tree.model_validate({"scale": 2}).scale == 2.0
    assert Tree.model_validate({"scale": [1, 2, 3]}).scale == [1.0, 2.0, 3.0]


def test_a_failed_union_reports_every_member():
    assert _errors(Tree, {"count": "x"}) == [
        ("int_type", ("count",), "Input should be a valid integer"),
        ("literal_error", ("count",), "Input should be 'auto'"),
    ]
    assert _errors(Tree, {"count": 0})[0] == (
        "greater_than_equal",
        ("count",),
        "Input should be greater than or equal to 1",
    )
    # the list member's item error is deeper: the loader shows it (docs/scene-format.md)
    assert _errors(Tree, {"scale": [1, -2, 3]}) == [
        ("float_type", ("scale",), "Input should be a valid number"),
        ("greater_than", ("scale", 1), "Input should be greater than 0"),
    ]


def test_optional_accepts_none_and_reports_only_the_type():
    assert Leaf.model_validate({"x": 1, "label": None}).label is None
    assert _errors(Leaf, {"x": 1, "label": 3}) == [
        ("string_type", ("label",), "Input should be a valid string")
    ]


def test_discriminated_union_picks_by_type_and_names_the_tags():
    tree = Tree.model_validate({"pets": [{"type": "cat", "lives": 3}, {"type": "dog"}]})
    assert [type(p).__name__ for p in tree.pets] == ["Cat", "Dog"]
    with pytest.raises(ValidationError) as info:
        Tree.model_validate(
            {"pets": [{"type": "cow"}, {"lives": 1}, "cat", {"type": "cat", "lives": 10}, {"type": 5}]}
        )
    errs = info.value.errors()
    assert [(e["type"], e["loc"]) for e in errs] == [
        ("union_tag_invalid", ("pets", 0)),
        ("union_tag_not_found", ("pets", 1)),
        ("model_attributes_type", ("pets", 2)),
        ("less_than_equal", ("pets", 3, "lives")),  # only the chosen member's errors
        ("union_tag_invalid", ("pets", 4)),
    ]
    assert errs[0]["ctx"] == {"discriminator": "'type'", "tag": "cow", "expected_tags": "'cat', 'dog'"}
    assert errs[4]["ctx"]["tag"] == "5"
    assert errs[1]["msg"] == "Unable to extract tag using discriminator 'type'"


# --- validators ---------------------------------------------------------------------------------


def test_before_validator_sees_the_raw_value_after_validator_the_checked_one():
    assert Tree.model_validate({"leaves": {"x": 1}}).leaves == [Leaf(x=1.0)]
    assert _errors(Tree, {"tags": {"a": 0}}) == [
        ("value_error", ("tags",), "Value error, expected no zero tag")
    ]
    assert _errors(Tree, {"tags": {"a": "x"}})[0][0] == "int_type"  # the after-validator did not run


def test_validator_with_info_gets_the_context():
    assert Where.model_validate({"path": "a.csv"}).path == "a.csv"
    assert Where.model_validate({"path": "a.csv"}, context={"base": "/data"}).path == "/data/a.csv"


def test_a_nested_validation_error_is_located_under_the_field():
    assert _errors(Nested, {"inner": {"x": "a"}}) == [
        ("float_type", ("inner", "x"), "Input should be a valid number")
    ]


# --- defaults, fields ---------------------------------------------------------------------------


def test_defaults_are_fresh_per_instance_and_not_validated():
    a, b = Tree.model_validate({}), Tree.model_validate({})
    a.vec.append(5.0)
    a.leaf.x = 2.0
    assert b.vec == [0.0, 0.0, 1.0] and b.leaf.x == 0.0
    assert Tree.model_fields["vec"].default == [0.0, 0.0, 1.0]


def test_model_fields_describe_each_field():
    f = Tree.model_fields
    assert list(f)[:3] == ["leaf", "leaves", "size"]
    assert f["size"].default == 1.0 and f["size"].annotation is Positive
    assert Leaf.model_fields["x"].default is REQUIRED and Leaf.model_fields["x"].is_required()
    assert f["leaf"].get_default(call_default_factory=True) == Leaf(x=0.0)
    assert Cat.model_fields["type"].annotation == Literal["cat"]


def test_fields_set_dump_and_exclude_unset():
    tree = Tree.model_validate({"size": 2, "leaves": [{"x": 1, "on": True}]})
    assert tree.model_fields_set == {"size", "leaves"}
    assert tree.leaf.model_fields_set == {"x"}  # Leaf(x=0.0) from the factory
    assert tree.model_dump(exclude_unset=True) == {"size": 2.0, "leaves": [{"x": 1.0, "on": True}]}
    full = tree.model_dump(mode="json")
    assert full["leaf"] == {"x": 0.0, "n": 1, "on": False, "label": None} and full["count"] == "auto"
    assert tree.area == 4.0  # properties stay


def test_model_serializer_wraps_the_dump():
    assert Form.model_validate({}).model_dump() == {"a": [0.0], "b": None}
    assert Form.model_validate({"b": [1]}).model_dump() == {"b": [1.0]}
    assert Form.model_validate({"a": [2], "b": [1]}).model_dump() == {"a": [2.0], "b": [1.0]}


def test_model_copy_updates_without_validation_and_marks_the_keys_set():
    leaf = Leaf.model_validate({"x": 1})
    copy = leaf.model_copy(update={"n": "not checked"})
    assert copy.n == "not checked" and copy.model_fields_set == {"x", "n"}
    assert leaf.n == 1 and leaf.model_fields_set == {"x"}


def test_assignment_marks_the_field_set_and_unknown_names_are_refused():
    leaf = Leaf.model_validate({"x": 1})
    leaf.n = 4
    assert leaf.model_fields_set == {"x", "n"}
    with pytest.raises(ValueError, match='has no field "colour"'):
        leaf.colour = 1


def test_equality_repr_and_construction():
    assert Leaf(x=1) == Leaf.model_validate({"x": 1.0}) != Leaf(x=2)
    assert repr(Leaf(x=1)) == "Leaf(x=1.0, n=1, on=False, label=None)"
    with pytest.raises(ValidationError):
        Leaf(x="a")
    assert Tree.model_validate({"leaf": Leaf(x=3)}).leaf == Leaf(x=3)  # an instance is taken as is


def test_copy_copy_and_deepcopy_do_not_share_the_fields():
    leaf = Leaf.model_validate({"x": 1})
    for clone in (copy.copy(leaf), copy.deepcopy(leaf)):
        clone.n = 5
        assert clone == Leaf(x=1, n=5) and leaf.n == 1 and leaf.model_fields_set == {"x"}


@pytest.mark.parametrize("dumps, loads", [(pickle.dumps, pickle.loads), (cloudpickle.dumps, pickle.loads)])
def test_a_loaded_scene_round_trips_through_pickle_and_cloudpickle(dumps, loads):
    from pathlib import Path

    from lenssim.scene.loader import load_scene

    scenes = Path(__file__).resolve().parents[2] / "scenes"
    for name in ("depth_of_field.yaml", "colorchecker.yaml", "lens_distortion.yaml"):
        scene = load_scene(scenes / name).scene
        back = loads(dumps(scene))
        assert back == scene and back.model_fields_set == scene.model_fields_set
        assert back.camera.sensor.model_fields_set == scene.camera.sensor.model_fields_set
        assert back.model_dump(mode="json") == scene.model_dump(mode="json")


# --- bound on errors, string annotations --------------------------------------------------------


def test_errors_stop_at_the_bound_so_a_huge_bad_input_stays_cheap():
    bad = {"leaves": [{"x": "a"}] * 200_000}
    t0 = time.perf_counter()
    with pytest.raises(ValidationError) as info:
        Tree.model_validate(bad)
    elapsed_s = time.perf_counter() - t0
    print(f"{info.value.error_count()} errors in {elapsed_s * 1e3:.1f} ms")
    assert info.value.error_count() == MAX_ERRORS
    assert info.value.errors()[-1]["loc"] == ("leaves", MAX_ERRORS - 1, "x")
    # 200 000 entries checked would take ~0.5 s; stopping after MAX_ERRORS takes ~1 ms
    assert elapsed_s < 0.1
    assert len(_errors(Tree, {"vec": ["a", "b", "c"]}, max_errors=2)) == 2


def test_string_annotations_are_refused():
    class Later(Model):
        x: "int"

    with pytest.raises(TypeError, match="from __future__ import annotations"):
        Later.model_validate({"x": 1})
