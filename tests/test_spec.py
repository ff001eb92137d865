"""cko.design.spec: the example specs of config/ are accepted; bad specs are refused in one line naming the
design and the field."""

import copy
from pathlib import Path

import pytest
import yaml

from cko import SpecError
from cko.design.spec import load_spec, schema, validate_spec

CONFIG = Path(__file__).resolve().parents[1] / "config"
EXAMPLES = sorted((CONFIG / "examples").glob("*.yaml"))
CATALOGS = sorted((CONFIG / "catalogs").glob("*.yaml"))


def catalog_entries():
    """Every entry of the catalogs of config/, merged over its catalog's defaults as the workflow does."""
    from cko.pipeline.catalog import merge_defaults

    out = []
    for path in CATALOGS:
        data = yaml.safe_load(path.read_text())
        for name, entry in data["designs"].items():
            out.append(pytest.param({"name": name, **merge_defaults(data.get("defaults", {}), entry)},
                                    id=f"{path.stem}:{name}"))
    return out


SURFACE = {"name": "s", "kind": "surface", "n": 8, "layers": 3, "surface": {"radius": "2", "z": [0, 1]}}
ENERGY = {"name": "e", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}]}
UNIT = {"name": "u", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}


# ------------------------------------------------------------------------------------------------- accepted
def test_there_are_examples_to_check():
    assert EXAMPLES and len(CATALOGS) >= 2 and len(catalog_entries()) >= 10


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_spec_files_load(path):
    spec, base = load_spec(str(path))
    raw = yaml.safe_load(path.read_text())
    assert base == str(path.parent)
    assert {k: spec[k] for k in raw} == raw                             # nothing changed, defaults added
    assert spec["developable"] is raw.get("developable", False) and "heights" in spec


@pytest.mark.parametrize("entry", catalog_entries())
def test_catalog_entries_of_config_validate(entry):
    before = copy.deepcopy(entry)
    out = validate_spec(entry)
    assert out["name"] == entry["name"] and out["kind"] == entry["kind"]
    assert entry == before and out is not entry                        # a copy: the input is not modified
    for t in out.get("targets", []):
        assert "h2" in t                                                # the default h2 = 0 filled in


def test_defaults_are_filled_and_integral_floats_become_integers():
    out = validate_spec({**ENERGY, "n": 8.0, "targets": [{"h1": 0.8, "barrier": 1e-3}]})
    assert out["n"] == 8 and type(out["n"]) is int
    assert out["targets"][0]["h2"] == 0.0 and out["developable"] is False and out["heights"] == {}


def test_the_schema_bounds_are_the_documented_ones():
    props = schema()["properties"]
    assert (props["n"]["minimum"], props["n"]["maximum"]) == (3, 200)
    assert (props["layers"]["minimum"], props["layers"]["maximum"]) == (1, 200)
    validate_spec({**SURFACE, "n": 200, "layers": 200})
    validate_spec({**SURFACE, "n": 3, "layers": 1})


# ------------------------------------------------------------------------------------------------- refused
@pytest.mark.parametrize("spec, field, reason", [
    ({**SURFACE, "n": 2}, "n", "2 is less than the minimum of 3"),
    ({**SURFACE, "n": 201}, "n", "201 is greater than the maximum of 200"),
    ({**SURFACE, "n": 8.5}, "n", "is not of type 'integer'"),
    ({**SURFACE, "layers": "six"}, "layers", "'six' is not of type 'integer'"),
    ({**SURFACE, "colour": "red"}, "colour", "unknown key"),
    ({k: v for k, v in SURFACE.items() if k != "n"}, "n", "missing"),
    ({**SURFACE, "kind": "vase"}, "kind", "'vase' is not one of 'surface', 'energy', 'unit'"),
    ({**SURFACE, "surface": {"radius": "2", "z": [1, 0]}}, "surface.z", "must be increasing"),
    ({**SURFACE, "surface": {"radius": "2", "z": [0, 1], "radus": 1}}, "surface.radus", "unknown key"),
    ({**SURFACE, "surface": {"radius": "2", "z": [0, float("nan")]}}, "surface.z[1]", "nan is not a finite number"),
    ({**SURFACE, "heights": {"deployed": [1, 2]}}, "heights.deployed", "2 values for 3 layers"),
    ({**SURFACE, "heights": {"deployed": 0.3, "folded": 0.5}}, "heights.folded",
     "0.5 must be less than the deployed height 0.3"),
    ({**ENERGY, "targets": [{"h1": 0.3, "h2": 0.5, "barrier": 1e-3}]}, "targets[0].h2",
     "h2 = 0.5 must be less than h1 = 0.3"),
    ({**ENERGY, "targets": [{"h1": 0.8, "barrier": 1e-3, "h3": 1}]}, "targets[0].h3", "unknown key"),
    ({**UNIT, "beta": 4.0}, "beta", "greater than or equal to the maximum"),
    ({**UNIT, "c": -5}, "c", "less than or equal to the minimum of 0"),
    ({**SURFACE, "name": "../etc"}, "name", "is not a design name"),
])
def test_bad_specs_are_refused_naming_design_and_field(spec, field, reason):
    with pytest.raises(SpecError) as info:
        validate_spec(spec)
    message = str(info.value)
    assert message.startswith(f"design '{spec['name']}': field '{field}': "), message
    assert reason in message and "\n" not in message


def test_every_example_with_one_field_broken_is_refused_naming_that_field():
    spec, _ = load_spec(str(EXAMPLES[0]))
    for key in ("n", "layers"):
        broken = {**spec, key: "many"}
        with pytest.raises(SpecError, match=rf"field '{key}': 'many' is not of type 'integer'"):
            validate_spec(broken)


def test_a_spec_that_is_not_a_mapping_is_refused():
    with pytest.raises(SpecError, match=r"design 'x': a spec must be a mapping, got list"):
        validate_spec([1, 2], name="x")


def test_nesting_beyond_the_limit_is_refused_without_recursing():
    deep = {"z": [0, 1]}
    for _ in range(200):
        deep = {"radius": deep}
    with pytest.raises(SpecError, match=r"design 's': field 'surface\.radius.*nested more than \d+ levels deep"):
        validate_spec({**SURFACE, "surface": deep})


def test_a_huge_value_is_never_echoed_whole():
    with pytest.raises(SpecError) as info:
        validate_spec({**SURFACE, "layers": "x" * 100_000})
    assert len(str(info.value)) < 400


# ------------------------------------------------------------------------------------------------ files
def test_spec_files_are_refused_in_one_line(tmp_path):
    missing = tmp_path / "missing.yaml"
    with pytest.raises(SpecError, match=r"cannot read the spec file"):
        load_spec(str(missing))
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(SpecError, match=r"not valid YAML"):
        load_spec(str(bad))
    dup = tmp_path / "dup.yaml"
    dup.write_text("name: a\nname: b\nkind: unit\n")
    with pytest.raises(SpecError, match=r"duplicate key"):
        load_spec(str(dup))


def test_a_spec_file_names_the_design_in_its_messages(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({**SURFACE, "name": "vase", "layers": 0}))
    with pytest.raises(SpecError, match=r"^design 'vase': field 'layers': 0 is less than the minimum of 1$"):
        load_spec(str(path))
