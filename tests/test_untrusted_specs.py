"""Untrusted specs and catalogs: read within bounds, refused in one line, never a traceback.

Every refusal through ``cko design SPEC --out DIR`` runs in a subprocess
bounded in time and memory (:mod:`untrusted`) and must end with exit code 2,
one line ``cko design: error: ...`` on stderr, no ``design.json`` and nothing
changed outside the output directory.  Catalogs are checked through the API
(:mod:`cko.pipeline.catalog`) and through ``snakemake -n`` in a temporary copy of the
workflow, which loads them with the same library function.  Validation is
fuzzed in-process with hypothesis.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from untrusted import EXIT_INVALID, assert_refused, assert_unchanged, run_cko, snapshot

from cko import SpecError, solve
from cko.pipeline.catalog import RESERVED, catalog_specs, load_catalogs
from cko.inputs import LIMITS, MAX_DEPTH
from cko.design.spec import load_spec, schema, validate_spec
from cko.inputs import NAME_MAX, NAME_RE

ROOT = Path(__file__).resolve().parents[1]

SURFACE = {"name": "x", "kind": "surface", "n": 6, "layers": 3, "surface": {"radius": "2 + 0.2*z", "z": [0, 2]}}
ENERGY = {"name": "e", "kind": "energy", "n": 10, "targets": [{"h1": 0.8, "h2": 0.2, "barrier": 1e-3}]}
UNIT = {"name": "u", "kind": "unit", "n": 6, "a": 1, "b": 2, "c": 5, "beta": 1.5}

#: One spec line as cko design prints it.
LINE = re.compile(r"^cko design: error: design '[^\n]*': field '[^\n]+': [^\n]+$")

#: 465 bytes of YAML expanding to 9^10 (3.5e9) strings if aliases were followed.
ALIAS_BOMB = "\n".join(
    ["a: &a [x,x,x,x,x,x,x,x,x]"]
    + [f"{b}: &{b} [{','.join([f'*{a}'] * 9)}]" for a, b in zip("abcdefghi", "bcdefghij")]
    + ["name: bomb", "kind: surface", "layers: 3", "surface: {radius: '2', z: [0, 1]}", "n: *j", ""])

#: The same bomb in a catalog.
CATALOG_BOMB = "\n".join(ALIAS_BOMB.splitlines()[:10] + ["designs: {u: {kind: unit, n: *j, a: 1, b: 2, c: 5, beta: 1}}",
                                                        ""])


def design_refused(tmp_path, content, *contains, cwd=None, spec_name="spec.yaml"):
    """``cko design`` on a spec file holding ``content`` (dict, str, bytes; None: the file is there):
    exit 2, one line, nothing written outside the output directory, no design.json, in bounded time."""
    spec = tmp_path / spec_name
    if isinstance(content, dict):
        content = yaml.safe_dump(content)
    if content is not None:
        (spec.write_bytes if isinstance(content, bytes) else spec.write_text)(content)
    before = snapshot(tmp_path)
    run = run_cko("design", spec, "--out", tmp_path / "out", cwd=cwd or tmp_path)
    line = assert_refused(run, EXIT_INVALID, *contains)
    assert run.seconds < 30, run.seconds
    assert_unchanged(before, tmp_path, inside="out")
    assert not (tmp_path / "out" / "design.json").exists()
    return line


def copy_workflow(tmp_path):
    for name in ("config", "workflow"):
        src = ROOT / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, tmp_path / name)
    return tmp_path


def snakemake_dry_run(d, catalog):
    t0 = time.perf_counter()
    p = subprocess.run(["snakemake", "-n", "--config", f"catalog={catalog}"], cwd=d, capture_output=True, text=True,
                       timeout=120)
    return p, time.perf_counter() - t0


# --------------------------------------------------------- 1. bounded reading
def test_an_alias_bomb_is_refused_at_once(tmp_path):
    assert len(ALIAS_BOMB.encode()) <= 465
    line = design_refused(tmp_path, ALIAS_BOMB, "spec.yaml': line 6: with its aliases followed, the YAML has more "
                                                "than 200000 values")
    assert line.startswith("cko design: error: design '")


def test_ordinary_anchors_and_aliases_are_read(tmp_path):
    # yaml.safe_dump writes &id001 / *id001 for a mapping used twice: a catalog written so must load
    shared = {"scale_mm": 40, "solid": "none"}
    catalog = {"designs": {"a": {"kind": "energy", "n": 6, "targets": [{"h1": 0.8, "barrier": 1e-3}],
                                 "fabrication": shared},
                           "b": {"kind": "energy", "n": 8, "targets": [{"h1": 0.8, "barrier": 1e-3}],
                                 "fabrication": shared}}}
    text = yaml.safe_dump(catalog)
    assert "&id001" in text and "*id001" in text
    (tmp_path / "c.yaml").write_text(text)
    specs = load_catalogs(tmp_path / "c.yaml")
    assert specs["a"]["fabrication"] == specs["b"]["fabrication"] == shared


def test_files_over_the_size_limit_are_refused_unread(tmp_path):
    with open(tmp_path / "spec.yaml", "wb") as f:        # sparse: over the limit on paper, nothing on disk
        f.write(b"name: big\n")
        f.truncate(LIMITS["spec"] + 1)
    design_refused(tmp_path, None, "is 1048577 bytes, more than the 1048576 bytes accepted for a spec")
    cat = tmp_path / "big-catalog.yaml"
    with open(cat, "wb") as f:
        f.truncate(LIMITS["catalog"] + 1)
    with pytest.raises(SpecError, match=r"^catalog: .*big-catalog.yaml' is 8388609 bytes, more than the 8388608"):
        load_catalogs(cat)


def test_nesting_3000_deep_is_refused_in_one_line(tmp_path):
    deep = "name: deep\nkind: surface\nn: 6\nlayers: 3\nsurface: {radius: " + "[" * 3000 + "]" * 3000 + ", z: [0, 1]}\n"
    design_refused(tmp_path, deep, f"nested more than {MAX_DEPTH} levels deep")
    with pytest.raises(SpecError, match=f"field 'surface.radius.*: nested more than {MAX_DEPTH} levels deep"):
        deep_dict = nested = {}
        for _ in range(3000):
            nested["k"] = {}
            nested = nested["k"]
        validate_spec({**SURFACE, "surface": {"radius": deep_dict, "z": [0, 1]}})


def test_duplicate_keys_are_refused_in_specs_and_catalogs(tmp_path):
    design_refused(tmp_path, "name: d\nkind: surface\nn: 6\nn: 8\nlayers: 3\nsurface: {radius: '2', z: [0, 1]}\n",
                   "line 4", "duplicate key 'n'")
    (tmp_path / "c.yaml").write_text("designs:\n  a: {kind: unit, n: 6, a: 1, b: 2, c: 5, beta: 1.5}\n"
                                     "  a: {kind: unit, n: 8, a: 1, b: 2, c: 5, beta: 1.5}\n")
    with pytest.raises(SpecError, match=r"^catalog '.*c.yaml': line 3: duplicate key 'a'$"):
        load_catalogs(tmp_path / "c.yaml")


def test_1e_3_is_read_as_a_number(tmp_path):
    (tmp_path / "e.yaml").write_text("name: e\nkind: energy\nn: 10\ntargets: [{h1: 0.8, h2: 0.2, barrier: 1e-3}]\n")
    spec, _ = load_spec(tmp_path / "e.yaml")
    assert spec["targets"][0]["barrier"] == 0.001
    run = run_cko("design", tmp_path / "e.yaml", "--out", tmp_path / "out", cwd=tmp_path)
    assert run.code == 0, run.stderr
    assert json.loads((tmp_path / "out" / "design.json").read_text())["spec"]["targets"][0]["barrier"] == 0.001


@pytest.mark.parametrize("encoding, needle", [
    ("latin-1", "is not UTF-8 text: byte 9 is invalid"),
    ("utf-16", "(it looks like UTF-16)"),
    ("broken", "is not UTF-8 text: byte 14 is invalid"),
])
def test_specs_and_catalogs_not_in_utf8_are_refused_in_one_line(tmp_path, encoding, needle):
    text = "name: caf\u00e9\nkind: surface\nn: 6\nlayers: 3\nsurface: {radius: '2', z: [0, 1]}\n"
    data = text.encode(encoding) if encoding != "broken" else b"name: x\nkind: \xc3\x28surface\n"
    design_refused(tmp_path, data, needle)
    (tmp_path / "c.yaml").write_bytes(data)
    with pytest.raises(SpecError, match=re.escape(needle)):
        load_catalogs(tmp_path / "c.yaml")


# ----------------------------------------------------- 2. echoes are truncated
@pytest.mark.slow
def test_a_huge_string_field_is_never_echoed_whole(tmp_path):
    huge = "A" * 900_000                                   # under the 1 MiB spec limit
    for field in ("name", "kind", "n"):
        line = design_refused(tmp_path, yaml.safe_dump({**SURFACE, field: huge}), f"field '{field}'")
        assert "A" * 100 not in line
    t0 = time.perf_counter()
    for spec in ({**SURFACE, "n": "x" * 10**7}, {**SURFACE, "surface": {"radius": ["x" * 10**7] * 10, "z": [0, 1]}},
                 {**SURFACE, "x" * 10**7: 1}, {**SURFACE, "heights": {"deployed": ["x" * 10**7] * 5}},
                 {**SURFACE, "n": 10**5000}, {**SURFACE, "fabrication": {"sheet": b"x" * 10**7}}):
        with pytest.raises(SpecError) as info:
            validate_spec(spec)
        assert len(str(info.value)) < 300 and "\n" not in str(info.value), str(info.value)[:500]
    assert time.perf_counter() - t0 < 5


# ------------------------------------------------ 3. non-finite numbers, orderings
@pytest.mark.parametrize("mutate, field, reason", [
    (lambda s: s["surface"].update(z=[0, float("nan")]), "surface.z[1]", "nan is not a finite number"),
    (lambda s: s["surface"].update(z=[float("-inf"), 1]), "surface.z[0]", "-inf is not a finite number"),
    (lambda s: s.update(heights={"deployed": [0.5, float("inf"), 0.5]}), "heights.deployed[1]", "inf is not"),
    (lambda s: s.update(layers=float("nan")), "layers", "nan is not a finite number"),
    (lambda s: s.update(kind="energy", targets=[{"h1": 0.8, "barrier": float("inf")}]), "targets[0].barrier",
     "inf is not a finite number"),
    (lambda s: s.update(fabrication={"scale_mm": float("nan")}), "fabrication.scale_mm", "nan is not a finite"),
])
def test_nan_and_inf_anywhere_are_invalid_naming_the_field(mutate, field, reason):
    spec = copy.deepcopy(SURFACE)
    mutate(spec)
    with pytest.raises(SpecError, match=rf"^design 'x': field '{re.escape(field)}': {re.escape(reason)}"):
        validate_spec(spec)


@pytest.mark.slow
def test_nan_and_inf_in_a_spec_file_exit_2(tmp_path):
    design_refused(tmp_path, "name: x\nkind: surface\nn: 6\nlayers: 3\nsurface: {radius: '2', z: [0, .nan]}\n",
                   "design 'x': field 'surface.z[1]': nan is not a finite number")
    design_refused(tmp_path, "name: x\nkind: energy\nn: 10\ntargets: [{h1: 0.8, barrier: 1e400}]\n",
                   "design 'x': field 'targets[0].barrier': inf is not a finite number")


@pytest.mark.parametrize("spec, field", [
    ({**ENERGY, "targets": [ENERGY["targets"][0], {"h1": 0.5, "h2": 0.5, "barrier": 1e-3}]}, "targets[1].h2"),
    ({**ENERGY, "targets": [{"h1": 0.5, "h2": 0.7, "barrier": 1e-3}]}, "targets[0].h2"),
    ({**SURFACE, "surface": {"radius": "2", "z": [1, 1]}}, "surface.z"),
    ({**SURFACE, "surface": {"radius": "2", "z": [5, -5]}}, "surface.z"),
    ({**SURFACE, "surface": {"implicit": "rho - 2", "rho_range": [10, 0.5], "z": [0, 1]}}, "surface.rho_range"),
    ({**SURFACE, "surface": {"implicit": "rho - 2", "rho_range": [-1, 5], "z": [0, 1]}}, "surface.rho_range[0]"),
    ({**SURFACE, "heights": {"deployed": [0.5, 0.5, 0.5], "folded": [0.1, 0.6, 0.1]}}, "heights.folded[1]"),
    ({**SURFACE, "heights": {"deployed": 0.5, "folded": 0.5}}, "heights.folded"),
])
def test_orderings_are_invalid_not_infeasible(tmp_path, spec, field):
    with pytest.raises(SpecError, match=rf"^design '[xe]': field '{re.escape(field)}': "):
        validate_spec(spec)
    if field == "targets[1].h2":                          # through the CLI: exit 2, not 4 (infeasible)
        line = design_refused(tmp_path, spec, f"field '{field}'", "must be less than h1 = 0.5")
        assert LINE.match(line), line


# --------------------------------------------------------------------- 4. names
def test_names_are_anchored_capped_and_checked_in_full(tmp_path):
    pattern = schema()["properties"]["name"]["pattern"]
    cases = {"abc": True, "abc\n": False, "\nabc": False, "a" * NAME_MAX: True, "a" * (NAME_MAX + 1): False,
             "a.b-c_D9": True, ".hidden": False, "a/b": False, "a b": False, "": False, "caf\u00e9": False}
    for name, ok in cases.items():
        assert bool(re.search(pattern, name)) is ok, name                 # Python's re, as jsonschema uses it
        assert bool(NAME_RE.fullmatch(name)) is ok, name
        if ok:
            validate_spec({**SURFACE, "name": name})
        else:
            with pytest.raises(SpecError, match="field 'name'"):
                validate_spec({**SURFACE, "name": name})
    if shutil.which("node"):                                             # the ECMA meaning agrees
        js = ("const p = new RegExp(process.argv[1], 'u'); const c = JSON.parse(process.argv[2]);"
              "console.log(JSON.stringify(c.map(s => p.test(s))));")
        out = subprocess.run(["node", "-e", js, pattern, json.dumps(list(cases))], capture_output=True, text=True,
                             timeout=30)
        assert json.loads(out.stdout) == list(cases.values()), out.stderr
    line = design_refused(tmp_path, "name: \"abc\\n\"\nkind: surface\nn: 6\nlayers: 3\n"
                                    "surface: {radius: '2', z: [0, 1]}\n", "field 'name'", "is not a design name")
    assert LINE.match(line) and "'abc\\n'" in line


@pytest.mark.parametrize("name", [*RESERVED, "Logs", "SUMMARY.CSV"])
def test_reserved_names_are_refused_by_the_catalog_loader(name):
    with pytest.raises(SpecError, match=rf"design '{re.escape(name)}': field 'name': .* is reserved"):
        catalog_specs({"designs": {name: {**UNIT, "name": name}}}, source="catalog 'c.yaml'")


def test_names_differing_only_in_case_are_refused():
    u = {k: v for k, v in UNIT.items() if k != "name"}
    with pytest.raises(SpecError, match="design 'Vase': field 'name': differs from design 'vase' only in case"):
        catalog_specs({"designs": {"vase": u, "Vase": u}}, source="catalog 'c.yaml'")


# ------------------------------------------------ 5. one catalog loader (workflow)
@pytest.mark.parametrize("data, needle", [
    (None, "catalog 'c.yaml' is empty; a catalog is a mapping with a non-empty 'designs:'"),
    ([1, 2], "catalog 'c.yaml' is malformed: its top level is a list;"),
    ({"designs": {}}, "catalog 'c.yaml' is malformed: 'designs:' is empty;"),
    ({"designs": None}, "catalog 'c.yaml' is malformed: 'designs:' is empty;"),
    ({"designs": [1]}, "catalog 'c.yaml' is malformed: 'designs:' is a list;"),
    ({"defaults": [1], "designs": {"u": {}}}, "'defaults:' is a list, not a mapping"),
    ({"defaults": {"name": "x"}, "designs": {"u": {}}}, "field 'defaults.name'"),
    ({"designs": {"u": {**UNIT, "name": "v"}}}, "design 'u': field 'name': 'v' differs from its key"),
    ({"designs": {True: UNIT}}, "design True: a design name is a string"),
])
def test_malformed_catalogs_are_refused_in_one_line_by_the_library(data, needle):
    with pytest.raises(SpecError) as info:
        catalog_specs(data, source="catalog 'c.yaml'")
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.slow
def test_the_workflow_loads_catalogs_with_the_library(tmp_path, monkeypatch):
    """``snakemake -n`` refuses what cko.pipeline.catalog refuses, with its one-line message, in bounded time."""
    d = copy_workflow(tmp_path)
    assert "load_catalogs" in (d / "workflow/rules/common.smk").read_text()
    monkeypatch.chdir(d)
    unit = {k: v for k, v in UNIT.items() if k != "name"}
    cases = {
        "bomb.yaml": (CATALOG_BOMB, "line 6: with its aliases followed, the YAML has more than 200000 values"),
        "null.yaml": ("# nothing here\n", "is empty; a catalog is a mapping"),
        "list.yaml": ("- a\n- b\n", "is malformed: its top level is a list"),
        "empty.yaml": ("designs: {}\n", "is malformed: 'designs:' is empty"),
        "renamed.yaml": (yaml.safe_dump({"designs": {"u": {**unit, "name": "v"}}}),
                         "design 'u': field 'name': 'v' differs from its key"),
    }
    for file, (text, needle) in cases.items():
        (d / file).write_text(text)
        with pytest.raises(SpecError) as info:                            # the library's message ...
            load_catalogs(file)
        message = str(info.value)
        assert needle in message and message.startswith(f"catalog '{file}'") and "\n" not in message
        p, seconds = snakemake_dry_run(d, file)                           # ... is the workflow's
        out = p.stdout + p.stderr
        assert p.returncode != 0 and message in out.splitlines(), out[-2000:]
        assert "Traceback" not in out and seconds < 60
    assert not (d / "outputs").exists()


# -------------------------------------------------- 6. relative profile paths
@pytest.mark.slow
def test_a_relative_profile_resolves_next_to_its_catalog_or_spec(tmp_path, monkeypatch):
    folder, elsewhere = tmp_path / "catalogs", tmp_path / "cwd"
    folder.mkdir()
    elsewhere.mkdir()
    (folder / "p.csv").write_text("z,radius\n0,2\n1,2.2\n2,2.4\n")
    entry = {"kind": "surface", "n": 6, "layers": 2, "surface": {"profile": "p.csv", "z": [0, 2]}}
    (folder / "c.yaml").write_text(yaml.safe_dump({"designs": {"p": entry, "abs": {
        **entry, "surface": {"profile": str(folder / "p.csv"), "z": [0, 2]}}}}))
    monkeypatch.chdir(elsewhere)
    specs = load_catalogs(os.path.relpath(folder / "c.yaml"))
    assert specs["p"]["surface"]["profile"] == str(folder / "p.csv") == specs["abs"]["surface"]["profile"]
    assert solve(specs["p"]).passed                                       # from another working directory
    # a spec file: relative to its folder (load_spec's base_dir, used by solve)
    (folder / "s.yaml").write_text(yaml.safe_dump({"name": "s", **entry}))
    assert load_spec(str(folder / "s.yaml"))[1] == str(folder)
    run = run_cko("design", folder / "s.yaml", "--out", tmp_path / "out", cwd=elsewhere)
    assert run.code == 0, run.stderr


# ---------------------------------------------------------------- 7. size limits
def test_sizes_that_would_run_for_minutes_are_refused(tmp_path):
    props = schema()["properties"]
    limits = {"n": props["n"]["maximum"], "layers": props["layers"]["maximum"],
              "targets": props["targets"]["maxItems"]}
    assert limits == {"n": 200, "layers": 200, "targets": 200}
    for key in ("n", "layers", "targets"):                                # the reason, with measured figures
        assert re.search(r"At most 200[:,] .*\d s\b", props[key]["description"]), key
    validate_spec({**SURFACE, "n": 200, "layers": 200})                   # the tests' largest designs stay valid
    validate_spec({**ENERGY, "targets": ENERGY["targets"] * 200})
    for spec, field in (({**SURFACE, "n": 201}, "n"), ({**SURFACE, "layers": 201}, "layers"),
                        ({**ENERGY, "targets": ENERGY["targets"] * 201}, "targets"),
                        ({**SURFACE, "heights": {"deployed": [0.1] * 201}}, "heights.deployed")):
        with pytest.raises(SpecError, match=rf"field '{field}': "):
            validate_spec(spec)
    line = design_refused(tmp_path, {**SURFACE, "n": 10000, "layers": 100000}, "field 'layers'",
                          "greater than the maximum of 200")
    assert LINE.match(line)


# ---------------------------------------------------------- 8. message format
@pytest.mark.parametrize("spec, field", [
    ({**SURFACE, "layers": "six"}, "layers"),
    ({**SURFACE, "colour": "red"}, "colour"),
    ({**SURFACE, "surface": {"radius": "2", "z": [0]}}, "surface.z"),
])
def test_invalid_specs_give_one_line_naming_design_and_field_exit_2(tmp_path, spec, field):
    line = design_refused(tmp_path, spec, f"design 'x': field '{field}': ")
    assert LINE.match(line), line


# ------------------------------------------------------------------ hypothesis
NASTY = st.one_of(
    st.none(), st.booleans(),
    st.integers(min_value=-10**30, max_value=10**30), st.sampled_from([10**400, -(10**5000), 0, 3, 200, 201]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([math.nan, math.inf, -math.inf, 1e308, 5e-324]),
    st.text(max_size=20), st.sampled_from(["x" * 10**6, "abc\n", "logs", "\x00", "__import__('os')", "1e-3"]),
    st.lists(st.floats(allow_nan=True), max_size=5),
    st.integers(min_value=1, max_value=200).map(lambda k: _deep(k)),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def _deep(k):
    v = 1
    for _ in range(k):
        v = [v] if k % 2 else {"k": v}
    return v


def _paths(spec):
    """Every (container, key) of a spec, for mutation."""
    out = []
    if isinstance(spec, dict):
        for k, v in spec.items():
            out.append((spec, k))
            out += _paths(v)
    elif isinstance(spec, list):
        for i, v in enumerate(spec):
            out.append((spec, i))
            out += _paths(v)
    return out


BASES = [SURFACE, ENERGY, UNIT,
         {**SURFACE, "developable": True, "fabrication": {"scale_mm": 10, "sheet": [420, 297], "crease": "line"}},
         {**SURFACE, "surface": {"implicit": "rho - 2", "rho_range": [0.5, 5], "z": [0, 1], "tolerance": 0.1},
          "heights": {"deployed": [0.3, 0.3, 0.4], "folded": 0.1}}]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(base=st.sampled_from(BASES), data=st.data())
def test_validation_of_mutated_specs_returns_or_refuses_in_one_bounded_line(base, data):
    spec = copy.deepcopy(base)
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        places = _paths(spec)
        what = data.draw(st.sampled_from(["replace", "add", "delete"]), label="what")
        if what == "add":
            container = data.draw(st.sampled_from([spec] + [c for c, _ in places if isinstance(c, dict)]))
            key = data.draw(st.one_of(st.sampled_from(["n", "layers", "targets", "heights", "surface", "name",
                                                       "h2", "profile", "z", "extra"]),
                                      st.text(max_size=8), st.just("k" * 10**5)), label="key")
            container[key] = data.draw(NASTY, label="value")
        elif places:
            container, key = data.draw(st.sampled_from(places), label="place")
            if what == "delete" and isinstance(container, dict):
                del container[key]
            else:
                container[key] = data.draw(NASTY, label="value")
    t0 = time.perf_counter()
    try:
        out = validate_spec(spec)
    except SpecError as exc:
        message = str(exc)
        assert "\n" not in message and "\r" not in message, message[:500]
        assert message.startswith("design ") and len(message) <= 400, message[:500]
    else:
        assert isinstance(out, dict) and NAME_RE.fullmatch(out["name"])
        json.dumps(out, allow_nan=False)                                  # finite numbers only
    assert time.perf_counter() - t0 < 5
