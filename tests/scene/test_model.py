"""The model layer's own rules (lenssim/scene/_model.py): what a field accepts, the error records,
dumps, copies and pickling.

No ``from __future__ import annotations`` here: the layer reads annotations as objects (it refuses
string annotations, see the last test).
"""

import copy
import pickle
import threading
import types
from decimal import Decimal
from fractions import Fraction
from typing import Annotated, Any, Literal

import cloudpickle
import numpy as np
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
    # no wall-clock bound (the machine is shared): count the entries the check looks at
    examined = []

    class Counted(Model):
        x: float

        @field_validator("x", mode="before")
        @classmethod
        def _count(cls, v):
            examined.append(1)
            return v

    class Many(Model):
        items: list[Counted]

    bad = {"items": [{"x": "a"}] * 200_000}
    with pytest.raises(ValidationError) as info:
        Many.model_validate(bad)
    print(f"{info.value.error_count()} errors, {len(examined)} of {len(bad['items'])} entries examined")
    assert info.value.error_count() == MAX_ERRORS
    assert info.value.errors()[-1]["loc"] == ("items", MAX_ERRORS - 1, "x")
    assert len(examined) == MAX_ERRORS  # one record per bad entry, then it stops
    with pytest.raises(ValidationError) as info:
        Tree.model_validate({"leaves": [{"x": "a"}] * 200_000})
    assert info.value.errors()[-1]["loc"] == ("leaves", MAX_ERRORS - 1, "x")
    assert len(_errors(Tree, {"vec": ["a", "b", "c"]}, max_errors=2)) == 2


def test_string_annotations_are_refused():
    class Later(Model):
        x: "int"

    with pytest.raises(TypeError, match="from __future__ import annotations"):
        Later.model_validate({"x": 1})


# --- class definition: annotations, Field() defaults, validators (review 5) ---------------------


class _LazyAnnotations:
    """An ``__annotations__`` computed on access, as Python 3.14 does (PEP 649): the class dict
    holds no plain dict of annotations."""

    def __init__(self, annotations: dict):
        self.annotations = annotations

    def __get__(self, obj, cls=None):
        return self.annotations


def test_fields_come_from_the_class_annotations_even_when_computed_lazily():
    lazy = types.new_class(
        "Lazy", (Model,), exec_body=lambda ns: ns.update(__annotations__=_LazyAnnotations({"x": float}))
    )
    assert list(lazy.model_fields) == ["x"]
    assert lazy.model_validate({"x": 2}).x == 2.0


def test_fields_come_from_the_model_s_own_annotations_and_its_bases_only():
    class Same(Leaf):  # no annotation of its own: Leaf's fields, once
        def twice(self) -> float:
            return 2 * self.x

    class More(Same):
        y: int = 0

    assert list(Same.model_fields) == ["x", "n", "on", "label"]
    assert list(More.model_fields) == ["x", "n", "on", "label", "y"]
    assert list(Leaf.model_fields) == ["x", "n", "on", "label"]  # the subclass's y is not Leaf's
    assert More.model_validate({"x": 1, "y": 2}).twice() == 2.0
    assert _errors(Same, {"x": 1, "y": 2}) == [("extra_forbidden", ("y",), "Extra inputs are not permitted")]


def test_model_list_and_nested_defaults_are_copied_per_instance():
    class Holder(Model):
        leaf: Leaf = Leaf(x=1.0)
        leaves: list[Leaf] = [Leaf(x=1.0)]
        table: dict[str, list[float]] = {"a": [1.0]}

    a, b = Holder.model_validate({}), Holder.model_validate({})
    a.leaf.x, a.leaves[0].x = 5.0, 6.0
    a.table["a"].append(2.0)
    assert (b.leaf.x, b.leaves[0].x, b.table) == (1.0, 1.0, {"a": [1.0]})
    assert Holder.model_fields["leaf"].default == Leaf(x=1.0)  # the declared default untouched
    assert Holder.model_fields["leaves"].get_default() is not Holder.model_fields["leaves"].default


def test_a_bound_given_in_an_assigned_field_is_applied():
    class Lamp(Model):
        power_w: float = Field(1.0, gt=0)
        names: list[str] = Field(default_factory=list, max_length=2)

    assert Lamp.model_validate({}).power_w == 1.0
    assert _errors(Lamp, {"power_w": -5, "names": ["a", "b", "c"]}) == [
        ("greater_than", ("power_w",), "Input should be greater than 0"),
        ("too_long", ("names",), "List should have at most 2 items after validation, not 3"),
    ]
    assert Lamp.model_fields["power_w"].annotation is float  # as written


def test_field_arguments_the_layer_cannot_apply_are_refused_when_the_class_is_made():
    with pytest.raises(TypeError):
        Field(1.0, alias="power")
    with pytest.raises(TypeError, match="min_length/max_length apply to lists"):

        class Bad(Model):
            x: float = Field(1.0, min_length=1)

    class DefaultInside(Model):
        x: Annotated[float, Field(1.0)]

    with pytest.raises(TypeError, match="give a default after"):
        DefaultInside._build()


def test_a_field_validator_naming_no_field_is_refused_when_the_class_is_made():
    with pytest.raises(TypeError, match=r"names no field of the model: 'y'"):

        class Typo(Model):
            x: float = 0.0

            @field_validator("y")
            @classmethod
            def _positive(cls, v):
                return v


# --- the checker cache keeps a union's order (review 5) ----------------------------------------


class _KA(Model):
    k: int = 0


class _KB(Model):
    k: int = 0


def test_reordered_unions_and_literals_keep_their_own_order():
    class U1(Model):
        u: _KA | _KB
        m: Literal["a", "b"] = "a"

    class U2(Model):
        u: _KB | _KA
        m: Literal["b", "a"] = "b"

    assert type(U1.model_validate({"u": {"k": 1}}).u) is _KA
    assert type(U2.model_validate({"u": {"k": 1}}).u) is _KB
    assert _errors(U2, {"u": {}, "m": "c"}) == [("literal_error", ("m",), "Input should be 'b' or 'a'")]
    assert _errors(U1, {"u": {}, "m": "c"}) == [("literal_error", ("m",), "Input should be 'a' or 'b'")]

    class L1(Model):
        u: list[_KA | _KB]

    class L2(Model):
        u: list[_KB | _KA]

    assert type(L2.model_validate({"u": [{"k": 1}]}).u[0]) is _KB
    assert type(L1.model_validate({"u": [{"k": 1}]}).u[0]) is _KA


# --- strict numbers (review 5): pydantic 2.14 strict, except that no bool is a number ----------


@pytest.mark.parametrize("value", [np.float64(1.5), np.float32(1.5), np.int64(2), np.uint8(2), 2, 1.5])
def test_float_fields_take_python_and_numpy_numbers_as_float(value):
    x = Leaf.model_validate({"x": value}).x
    assert type(x) is float and x == float(value)


@pytest.mark.parametrize(
    "value", [np.bool_(True), np.bool_(False), Decimal("1.5"), Fraction(1, 2), True, 1j, "1"]
)
def test_float_fields_refuse_bools_decimals_fractions_and_complex(value):
    assert _errors(Leaf, {"x": value}) == [("float_type", ("x",), "Input should be a valid number")]


@pytest.mark.parametrize("value", [np.int64(2), np.bool_(True), True, 2.0, np.float64(2.0)])
def test_int_fields_take_only_python_ints_that_are_not_bools(value):
    assert _errors(Leaf, {"x": 1, "n": value}) == [("int_type", ("n",), "Input should be a valid integer")]


def test_numpy_nan_and_inf_are_refused():
    assert _errors(Leaf, {"x": np.float32("inf")})[0][0] == "finite_number"
    assert _errors(Leaf, {"x": np.float64("nan")})[0][0] == "finite_number"


# --- tagged unions (review 5) --------------------------------------------------------------------


class Kennel(Model):
    pet: Annotated[Cat | Dog | None, Field(discriminator="type")] = None
    pets: list[Pet] = []


def test_an_optional_tagged_union_takes_none_and_picks_by_tag():
    assert Kennel.model_validate({"pet": None}).pet is None
    assert type(Kennel.model_validate({"pet": {"type": "dog"}}).pet) is Dog
    assert _errors(Kennel, {"pet": {"type": "cow"}})[0][:2] == ("union_tag_invalid", ("pet",))


def test_a_tagged_union_takes_an_instance_of_a_member_as_is():
    cat = Cat(type="cat", lives=3)
    kennel = Kennel.model_validate({"pet": cat, "pets": [cat, {"type": "dog"}]})
    assert kennel.pet is cat and kennel.pets[0] is cat and type(kennel.pets[1]) is Dog
    assert _errors(Kennel, {"pet": Leaf(x=1)})[0][0] == "model_attributes_type"


def test_a_discriminator_with_other_metadata_or_a_non_model_union_is_refused():
    class WithBound(Model):
        pet: Annotated[Cat | Dog, Field(discriminator="type"), AfterValidator(lambda v: v)]

    class BoundInField(Model):
        pet: Annotated[Cat | Dog, Field(discriminator="type", gt=0)]

    class NotModels(Model):
        pet: Annotated[int | str, Field(discriminator="type")]

    with pytest.raises(TypeError, match="cannot be combined"):
        WithBound._build()
    with pytest.raises(TypeError, match="cannot be combined"):
        BoundInField._build()
    with pytest.raises(TypeError, match="not a model with a Literal field 'type'"):
        NotModels._build()


# --- every schema model builds and validates (review 5) ------------------------------------------


def _schema_models() -> list[type[Model]]:
    from lenssim.scene import schema

    found = {
        id(v): v
        for v in vars(schema).values()
        if isinstance(v, type) and issubclass(v, Model) and v is not Model
    }
    return sorted(found.values(), key=lambda c: c.__name__)


def test_every_schema_model_builds_its_checker():
    models = _schema_models()
    print(f"{len(models)} schema models built")
    assert len(models) >= 30
    for cls in models:
        plan = cls._build()
        assert [p[0] for p in plan] == list(cls.model_fields), cls.__name__


#: Minimal data of the schema models that have a required field and appear in no shipped scene.
_MINIMAL = {
    "ColourCorrection": {"matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
    "PoseTo": {"position": [0, 0, 1], "look_at": [0, 0, 0]},
    "MitsubaScene": {"file": "xml/cornell_box.xml", "parameters": {"spp": 4}},
}


def test_every_schema_model_validates_a_minimal_instance():
    # a model with no required field validates {}; every other one validates _MINIMAL's data or
    # appears in a shipped scene (its YAML validated, without the loader's physics checks:
    # they read lens files) and re-validates from its own dump
    from pathlib import Path

    import yaml

    from lenssim.scene.schema import Scene

    folder = Path(__file__).resolve().parents[2] / "scenes"
    seen: dict[type, Model] = {}
    for path in sorted(folder.glob("*.yaml")):
        try:  # a scene the loader completes first (e.g. camera.match_scene_sensor) is not used
            stack = [Scene.model_validate(yaml.safe_load(path.read_text()), context={"base_dir": folder})]
        except ValidationError:
            continue
        while stack:
            v = stack.pop()
            if isinstance(v, Model):
                seen.setdefault(type(v), v)
                stack.extend(v.__dict__.values())
            elif isinstance(v, (list, tuple)):
                stack.extend(v)
            elif isinstance(v, dict):
                stack.extend(v.values())
    missing = []
    for cls in _schema_models():
        if all(not f.is_required() for f in cls.model_fields.values()):
            assert isinstance(cls.model_validate({}), cls)
        elif cls.__name__ in _MINIMAL:
            assert isinstance(cls.model_validate(_MINIMAL[cls.__name__]), cls)
        elif cls in seen:
            data = seen[cls].model_dump(exclude_unset=True)
            assert cls.model_validate(data, context={"base_dir": folder}) == seen[cls], cls.__name__
        else:
            missing.append(cls.__name__)
    print(f"{len(_schema_models())} models; required fields and in no shipped scene: {missing}")
    assert missing == []


def test_threads_building_one_class_at_once_get_equal_results():
    class Fresh(Model):
        a: list[Annotated[float, Field(gt=0)]] = []
        b: Literal["x", "y"] = "x"

    results, barrier = [], threading.Barrier(4)

    def work():
        barrier.wait()
        results.append(Fresh.model_validate({"a": [1, 2], "b": "y"}))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [Fresh(a=[1.0, 2.0], b="y")] * 4
