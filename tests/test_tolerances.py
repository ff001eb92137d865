"""``cko.tolerances`` is the one home of every tolerance: a complete, consistent table, and no tolerance
written as a number anywhere else in ``cko``."""

import ast
import math
import re
from pathlib import Path

import pytest

import cko
from cko import tolerances as tol

ROOT = Path(cko.__file__).resolve().parent

#: Float literals below this are tolerances (or rounding-level settings) when they sit in a comparison, a
#: tolerance keyword or a tolerance's assignment.
SMALL = 1e-3

#: The few small literals allowed in such places outside the table: (module, value) -> reason.
ALLOWED = {
    ("model/roots.py", 1e-300): "a floor that keeps the Newton step's scale from vanishing at 0, not a tolerance",
    ("design/energy_programming.py", 1e-300): "brentq's xtol must be > 0: this means 'no absolute tolerance'",
    ("design/nondevelopable.py", 1e-300): "show_length prints a value unscaled when it is a normal double",
    ("fabrication/solid/facets.py", 1e-300): "a floor that keeps the design's extent from vanishing, not a tolerance",
}

#: Folders not scanned: cko.bench keeps the settings of its own measurements (reporting floors, the
#: accuracy of its reference solutions), which are what it measures against, not cko's rules.
SKIPPED = {"bench"}

#: Names whose assignment holds a tolerance.
TOLERANCE_NAME = re.compile(r"(^|_)(tol|eps)($|_)|tol$", re.I)


def test_every_entry_has_a_kind_a_unit_when_absolute_and_a_reason():
    assert tol.TOLERANCES
    for name, t in tol.TOLERANCES.items():
        assert isinstance(t, tol.Tolerance), name
        assert t.kind in (tol.RELATIVE, tol.ABSOLUTE, tol.COUNT), name
        if t.kind == tol.ABSOLUTE:
            assert t.unit in tol.UNITS, name
        else:
            assert t.unit is None, name
        if t.kind == tol.COUNT:
            assert isinstance(t.value, int) and t.value > 0, name
        else:
            assert isinstance(t.value, float) and math.isfinite(t.value) and t.value > 0, name
        assert isinstance(t.reason, str) and len(t.reason) >= 20 and "\n" not in t.reason, name


def test_every_entry_is_a_constant_in_all_and_every_constant_an_entry():
    for name, t in tol.TOLERANCES.items():
        assert name in tol.__all__, name
        assert getattr(tol, name) == t.value and type(getattr(tol, name)) is type(t.value), name
    constants = {k for k, v in vars(tol).items() if k.isupper() and isinstance(v, (int, float)) and not k.startswith("_")}
    assert constants == set(tol.TOLERANCES)
    assert set(tol.__all__) <= set(dir(tol))


def test_every_constant_has_its_argument_above_it():
    lines = Path(tol.__file__).read_text().splitlines()
    for name in tol.TOLERANCES:
        i = next(k for k, line in enumerate(lines) if line.startswith(f"{name} = "))
        assert lines[i].strip() == f'{name} = TOLERANCES["{name}"].value', name    # the value lives in the table
        assert lines[i - 1].startswith("#: "), name


def test_the_module_docstring_states_both_kinds():
    doc = tol.__doc__
    assert "relative" in doc and "absolute" in doc and "all tolerances are" not in doc.lower()
    kinds = {t.kind for t in tol.TOLERANCES.values()}
    assert kinds == {tol.RELATIVE, tol.ABSOLUTE, tol.COUNT}


def _small_floats(node):
    for n in ast.walk(node):
        if isinstance(n, ast.Constant) and isinstance(n.value, float) and 0 < abs(n.value) < SMALL:
            yield n


def _tolerance_places(tree):
    """``(node, why)``: the sub-trees where a literal is a tolerance."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            yield node, "comparison"
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            if name.endswith(("isclose", "allclose")):
                yield from ((a, name) for a in node.args)
                yield from ((k.value, name) for k in node.keywords)
            yield from ((k.value, f"{k.arg}=") for k in node.keywords if k.arg and k.arg.lower().endswith("tol"))
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and TOLERANCE_NAME.search(t.id) for t in targets):
                yield node.value, "assignment of a tolerance"
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            a = node.args
            pos = a.posonlyargs + a.args
            pairs = list(zip(pos[len(pos) - len(a.defaults):], a.defaults))
            pairs += [(x, d) for x, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
            yield from ((d, f"default of {x.arg}") for x, d in pairs
                        if TOLERANCE_NAME.search(x.arg) or x.arg.endswith(("_deg", "_rad", "_mm")))


def _inline_tolerances(root=ROOT):
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel == "tolerances.py" or rel.split("/")[0] in SKIPPED:
            continue
        seen = set()
        for place, why in _tolerance_places(ast.parse(path.read_text())):
            for c in _small_floats(place):
                if (c.lineno, c.col_offset) not in seen and (rel, c.value) not in ALLOWED:
                    seen.add((c.lineno, c.col_offset))
                    found.append(f"cko/{rel}:{c.lineno}: {c.value!r} in a {why}")
    return found


def test_no_tolerance_is_written_inline():
    assert _inline_tolerances() == []


def test_the_scan_finds_an_inline_tolerance(tmp_path):
    """The scan itself: each kind of place is seen (a scan that finds nothing proves nothing)."""
    code = ("import numpy as np\n"
            "def f(x, y, flat_deg=1e-9, tol=1e-8):\n"
            "    eps = 1e-7 * x\n"
            "    a = np.isclose(x, y, rtol=1e-6)\n"
            "    b = brentq(f, 0, 1, xtol=1e-5)\n"
            "    return x <= 1e-4 * y\n")
    fake = tmp_path / "cko"
    fake.mkdir()
    (fake / "m.py").write_text(code)
    found = _inline_tolerances(fake)
    assert [line.split(": ")[1].split(" in")[0] for line in found] == ["1e-09", "1e-08", "1e-07", "1e-06", "1e-05",
                                                                       "0.0001"], found


@pytest.mark.parametrize("split, used_for", [
    ("CASE_TWIST_ATOL", "the case boundaries: phi_f against phi0 and phi2 (not the edge of the domain)"),
    ("SOLID_FILE_BBOX_ATOL_MM", "a re-read STL/3MF file against the solid (not the solid against the design)"),
])
def test_the_constants_split_from_a_reused_one_have_the_same_value(split, used_for):
    """Splitting a reused constant changed no result: the new entry keeps the old one's value."""
    old = {"CASE_TWIST_ATOL": "ANGLE_ATOL", "SOLID_FILE_BBOX_ATOL_MM": "SOLID_BBOX_ATOL_MM"}[split]
    assert getattr(tol, split) == getattr(tol, old), used_for
    assert tol.TOLERANCES[split].reason != tol.TOLERANCES[old].reason
