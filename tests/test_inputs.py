"""One home for every rule on what a user gives (``cko.inputs``): the validator of a number given for an
option, the finite-number rule, the design-name rule; each shared by every module that reads one."""

import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import yaml
from common import random_tessellation

import cko
import cko.design.expr
import cko.design.record
import cko.design.surface
import cko.fabrication.crease_pattern
import cko.fabrication.exchange.dxf
import cko.fabrication.solid.options
from cko import inputs
from cko.design.spec import schema, validate_spec
from cko.errors import FabricationError, SpecError
from cko.fabrication.crease_pattern import crease_pattern
from cko.fabrication.fabricate import FabricationOptions
from cko.fabrication.solid import SolidOptions
from cko.inputs import Bound, finite_float, finite_number, positive_number

REPO = Path(cko.__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def small():
    return random_tessellation(np.random.default_rng(3), 6, 2)


# ------------------------------------------------------------------------------ a number given for an option
def test_every_fabrication_module_uses_the_validator_of_cko_inputs():
    for module in (cko.fabrication.crease_pattern, cko.fabrication.exchange.dxf, cko.fabrication.solid.options):
        assert module.positive_number is inputs.positive_number, module.__name__
    assert "positive_number" not in cko.fabrication.crease_pattern.__all__        # no re-export: one home


@pytest.mark.parametrize("make, option", [
    (lambda t: FabricationOptions(scale_mm="10"), "fabrication option 'scale_mm'"),
    (lambda t: FabricationOptions.from_spec({"fabrication": {"scale_mm": "10"}}), "fabrication option 'scale_mm'"),
    (lambda t: crease_pattern(t, scale_mm="10"), "fabrication option 'scale_mm'"),
    (lambda t: SolidOptions(thickness_mm="10"), "solid option 'thickness_mm'"),
    (lambda t: FabricationOptions(solid_parameters={"thickness_mm": "10"}), "solid option 'thickness_mm'"),
    (lambda t: FabricationOptions.from_spec({"fabrication": {"thickness_mm": "10"}}), "solid option 'thickness_mm'"),
    (lambda t: FabricationOptions(tab_mm="10"), "fabrication option 'tab_mm'"),
    (lambda t: FabricationOptions(sheet_mm=("10", 297.0)), "fabrication option 'sheet width'"),
])
def test_the_string_10_is_refused_everywhere_in_one_line_naming_the_option(small, make, option):
    with pytest.raises(FabricationError) as e:
        make(small)
    msg = str(e.value)
    assert msg.startswith(f"{option} must be positive, got '10' (a str: give a number of mm"), msg
    assert "\n" not in msg and len(msg) <= 200


def test_a_sheet_may_still_be_text_or_a_name():
    assert FabricationOptions(sheet_mm="420x297").sheet_mm == (420.0, 297.0)
    assert FabricationOptions(sheet_mm="a4").sheet_mm == (297.0, 210.0)
    assert FabricationOptions(scale_mm=np.float64(10)).scale_mm == 10.0 and FabricationOptions(scale_mm=10).scale_mm == 10.0


def test_the_validator_raises_the_callers_class_and_bounds_with_reasons():
    with pytest.raises(SpecError, match=r"^option 'k' must be at least 2 mm \(the least\), got 1$"):
        positive_number(1, "k", at_least=Bound(2.0, "the least"), error=SpecError, prefix="option")
    with pytest.raises(FabricationError, match=r"must be at most 100000 mm \(100 m: no sheet"):
        positive_number(10 ** 400, "x_mm")
    with pytest.raises(FabricationError, match="must be a finite number of mm per unit"):
        positive_number(10 ** 400, "scale_mm", at_most=None, unit="mm per unit")
    assert positive_number(Fraction(3, 2), "x", at_most=Bound(2.0)) == 1.5


# ------------------------------------------------------------------------------ the finite-number rule
@pytest.mark.parametrize("value, expected", [
    (1, 1.0), (-2.5, -2.5), (np.float32(0.5), 0.5), (Fraction(1, 4), 0.25), (True, None), (None, None), ("1", None),
    (math.nan, None), (-math.inf, None), (10 ** 400, None), (-(10 ** 400), None), ([1.0], None), (1j, None),
])
def test_finite_float(value, expected):
    assert finite_float(value) == expected


@pytest.mark.parametrize("text, expected", [("1e-3", 0.001), (" 6\n", 6.0), ("nan", None), ("1e309", None),
                                            ("0x10", None), ("", None), ("½", None)])
def test_finite_float_of_text(text, expected):
    assert finite_float(text, text=True) == expected


def test_finite_number_messages():
    with pytest.raises(FabricationError, match=r"^where: 'x' is not a number$"):
        finite_number("x", "where", error=FabricationError)
    with pytest.raises(SpecError, match=r"^the z value is not a finite double$"):
        finite_number("inf", text=True, what="the z value", finite="a finite double")


def test_every_finite_number_check_shares_the_rule():
    """design.json numbers, expression constants, profile cells, CLI numbers and spec values: one rule."""
    for module in (cko.design.record, cko.design.expr, cko.design.spec):
        assert module.finite_float is inputs.finite_float, module.__name__
    assert cko.design.surface.finite_number is inputs.finite_number
    with pytest.raises(FabricationError, match=r"field 'layers\[0\]\.c': inf is not a finite number"):
        cko.design.record._number("design.json", "layers[0].c", math.inf)
    with pytest.raises(SpecError, match="radius: the number 1e999 is not a finite double"):
        cko.design.expr.compile_expression("1e999 + z", ("z",), field="radius")
    with pytest.raises(SpecError, match=r"field 'a\.b': inf is not a finite number"):
        inputs.require_finite({"a": {"b": math.inf}}, "spec")


def test_the_cli_reads_numbers_with_the_rule():
    from cko.pipeline.cli import _cells, _finite_number

    assert _finite_number("a")(" 1.5 ") == 1.5 and _cells("6") == 6 and _cells("6.0") == 6
    for bad, needle in (("inf", "a = inf is not a finite number"), ("x", "a = x is not a number")):
        with pytest.raises(Exception, match=needle):
            _finite_number("a")(bad)
    for bad in ("nan", "6.5", "x"):
        with pytest.raises(Exception, match=f"n = {bad} is not an integer"):
            _cells(bad)


# ------------------------------------------------------------------------------ the design-name rule
def test_the_schemas_state_the_name_rule_of_cko_inputs():
    rule = schema()["properties"]["name"]
    catalog = yaml.safe_load((REPO / "workflow" / "schemas" / "catalog.schema.yaml").read_text())
    names = catalog["properties"]["designs"]["propertyNames"]
    assert rule["maxLength"] == names["maxLength"] == inputs.NAME_MAX
    assert rule["pattern"] == names["pattern"] == "^" + inputs.NAME_RE.pattern + "(?!\\n)$"


@pytest.mark.parametrize("name, ok", [("vase", True), ("a.b-c_D9", True), ("a" * 100, True), ("a" * 101, False),
                                      ("abc\n", False), (".hidden", False), ("a/b", False), ("", False), (7, False)])
def test_spec_and_design_json_use_the_one_name_rule(name, ok):
    assert inputs.is_design_name(name) is ok
    design = {"name": name}
    if ok:
        cko.design.record.check_design(design, "design.json")
        validate_spec({"name": name, "kind": "unit", "n": 6, "a": 1.0, "b": 2.0, "c": 5.0, "beta": 1.5})
    else:
        with pytest.raises(FabricationError, match="field 'name'"):
            cko.design.record.check_design(design, "design.json")
        with pytest.raises(SpecError, match="is not a design name: a design name is 1 to 100"):
            cko.design.spec.check_name(name)


def test_json_of_a_checked_number_is_unchanged():
    """A validated option is a plain float: records of options serialise as before."""
    opts = FabricationOptions(scale_mm=np.int64(12), tab_mm=Fraction(5, 1))
    assert json.dumps(opts.flat()["scale_mm"]) == "12.0" and type(opts.tab_mm) is float
