"""Untrusted surfaces: expressions and profile tables of a design spec, refused within bounds.

Every case runs ``cko design SPEC --out DIR`` in a subprocess bounded in time
and memory (:mod:`untrusted`) and requires exit code 2, one line on stderr
naming the design and the field, no traceback or warning, and no
``design.json``; the grammar is also fuzzed in-process with hypothesis.
"""

from __future__ import annotations

import os
import time
import warnings

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from untrusted import EXIT_INVALID, assert_no_partial, assert_refused, run_cko

from cko import SpecError
from cko.design.expr import FUNCTIONS, MAX_DEPTH, MAX_NODES, compile_expression
from cko.design.surface import TargetSurface

MARKER = "SECRET-7f3a"


def write_spec(folder, surface, name="x"):
    path = os.path.join(folder, f"{name}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump({"name": name, "kind": "surface", "n": 6, "layers": 3, "surface": surface}, f)
    return path


def refused(tmp_path, surface, field, *contains, cwd=None):
    """Run ``cko design`` on a spec with ``surface``; check the refusal and that nothing was written."""
    spec = write_spec(str(tmp_path), surface)
    out = tmp_path / "out"
    run = run_cko("design", spec, "--out", out, cwd=cwd or tmp_path)
    line = assert_refused(run, EXIT_INVALID, "design 'x'", field, *contains)
    assert not (out / "design.json").exists()
    assert_no_partial(out)
    return line, run


# ------------------------------------------------------------------ expressions
DEEP_SUM = "3" + "+0" * 999                     # 1999 characters, 999 levels
HOSTILE = [
    ("radius", "1" + "0" * 400, "not a finite double"),                  # OverflowError converting the int
    ("radius", DEEP_SUM, f"nested more than {MAX_DEPTH} levels"),          # RecursionError in the checker
    ("radius", "-" * 1998 + "1", f"nested more than {MAX_DEPTH} levels"),   # 1998 unary minuses
    ("radius", "9**9**9", "nested powers"),
    ("radius", "9**(9**9)", "nested powers"),
    ("radius", "z**1e308", "too large"),
    ("radius", "z**-(1" + "0" * 400 + ")", "too large"),
    ("radius", "1e999", "is not a finite"),
    ("radius", "z*10**400", "too large"),
    ("radius", "sqrt(" * 70 + "z" + ")" * 70, "nested more than"),         # nested calls
    ("radius", "sqrt(" * 300 + "z" + ")" * 300, "not a valid expression"),  # the parser's own bound
    ("radius", "+".join(["(z*z*z*z*z)"] * 40), f"more than {MAX_NODES} terms"),
    ("radius", "(" + "-" * 1900 + "z)(1)", "nested more than"),            # a deep callee, never unparsed
    ("radius", "lambda:" * 280 + "0", "nested more than"),
    ("radius", "z" + "[0]" * 600, "nested more than"),
    ("radius", "1if 1 else 2", "IfExp is not allowed"),                     # a SyntaxWarning of the parser, silenced
    ("radius", "'\\d' + z", "is not a number"),                            # a DeprecationWarning, silenced
    ("radius", "z\x00", "not a valid expression"),
    ("radius", "z" * 1999, "unknown name"),
    ("radius", int("1" + "0" * 400), "is not a finite"),               # a YAML integer, not text
    ("implicit", "rho - 1" + "+0" * 996, "nested more than"),
    ("implicit", "rho**2 + z**2 - 1e400", "not a finite double"),
    ("implicit", "rho - " + "-" * 1990 + "z", "nested more than"),
]


@pytest.mark.slow
@pytest.mark.parametrize("field, text, needle", HOSTILE, ids=lambda v: repr(v)[:30])
def test_hostile_expressions_are_refused_in_one_line_by_the_cli(tmp_path, field, text, needle):
    surface = {field: text, "z": [0, 2]}
    line, run = refused(tmp_path, surface, f"surface.{field}", needle)
    assert run.seconds < 30


@pytest.mark.parametrize("field, text, needle", HOSTILE, ids=lambda v: repr(v)[:30])
def test_hostile_expressions_are_refused_in_process_quickly(field, text, needle):
    variables = ("z",) if field == "radius" else ("rho", "z")
    t0 = time.perf_counter()
    with pytest.raises(SpecError) as info:
        compile_expression(text, variables, field=f"design 'x': surface.{field}")
    assert time.perf_counter() - t0 < 0.5
    message = str(info.value)
    assert message.startswith(f"design 'x': surface.{field}: ") and needle in message
    assert "\n" not in message and len(message) <= 300


def test_the_bounds_admit_a_long_sum_and_a_wide_expression():
    chain = "+".join(["z"] * MAX_DEPTH)                             # MAX_DEPTH - 1 additions: MAX_DEPTH levels
    assert compile_expression(chain, ("z",), field="f")(z=1.0) == MAX_DEPTH
    with pytest.raises(SpecError, match="nested more than"):
        compile_expression(chain + "+z", ("z",), field="f")
    wide = "+".join(["0*sin(cos(rho*z))"] * 25) + "+rho - 1"       # 251 nodes, evaluated on the implicit grid
    g = compile_expression(wide, ("rho", "z"), field="f")
    t0 = time.perf_counter()
    G = g(rho=np.linspace(0, 2, 400)[None, :], z=np.linspace(0, 2, 2049)[:, None])
    assert G.shape == (2049, 400) and time.perf_counter() - t0 < 5


# Non-finite or non-positive radii on the generator samples: one SpecError, no RuntimeWarning.
BAD_VALUES = [
    {"radius": "-1", "z": [0, 2]},
    {"radius": "sqrt(z - 10)", "z": [0, 2]},                   # invalid value (nan)
    {"radius": "1/(z - 1)", "z": [0, 2]},                      # division by zero at a sample
    {"radius": "log(z)", "z": [0, 2]},                         # -inf at z = 0
    {"radius": "exp(1000*z)", "z": [0, 2]},                    # overflow
    {"radius": "(2**64)**64*z", "z": [0, 2]},                  # big intermediates: float64, inf
    {"radius": "1e308*10", "z": [0, 2]},
    {"radius": "arccosh(z - 5) + 1", "z": [0, 2]},
    {"implicit": "rho - sqrt(z - 10)", "z": [0, 2]},
    {"implicit": "rho - 1/(z - 1)", "rho_range": [0.1, 5], "z": [0, 2]},
    {"implicit": "exp(1000*rho) - exp(1000*z)", "z": [0, 2]},
]


@pytest.mark.parametrize("surface", BAD_VALUES, ids=lambda s: next(iter(s.values())))
def test_non_finite_or_non_positive_radii_are_one_spec_error_without_warnings(surface):
    field = "radius" if "radius" in surface else "implicit"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SpecError) as info:
            TargetSurface.from_spec(surface, name="x")
    assert str(info.value).startswith("design 'x': surface")


@pytest.mark.slow
@pytest.mark.parametrize("surface", BAD_VALUES[:6:2] + BAD_VALUES[-3:-1], ids=lambda s: next(iter(s.values())))
def test_non_finite_radii_give_one_line_in_the_cli(tmp_path, surface):
    refused(tmp_path, surface, "surface")


# --------------------------------------------------------------- profile tables
@pytest.fixture
def secret(tmp_path):
    path = tmp_path / "secret.txt"
    path.write_text(f"{MARKER}\npassword=hunter2-{MARKER}\n")
    return path


def assert_marker_nowhere(run, root, inputs=("secret.txt", "p.csv")):
    """The marker is in no output of ``run`` and in no file under ``root`` but the ``inputs`` that hold it."""
    assert MARKER not in run.stdout and MARKER not in run.stderr
    for base, _, files in os.walk(root):
        for name in files:
            path = os.path.join(base, name)
            if name not in inputs and os.path.isfile(path):
                with open(path, "rb") as f:
                    assert MARKER.encode() not in f.read(), path


def test_a_secret_file_as_profile_is_refused_without_echoing_it(tmp_path, secret):
    line, run = refused(tmp_path, {"profile": str(secret), "z": [0, 2]}, "surface.profile", "line 1", "z,radius")
    assert_marker_nowhere(run, tmp_path)


@pytest.mark.parametrize("content, needle", [
    (f"z,radius\n0,1\n1,{MARKER}\n", "line 3: the radius value is not a number"),
    (f"z,radius\n0,1\n{MARKER},2\n", "line 3: the z value is not a number"),
    (f"z,radius\n0,1\n1,2,{MARKER}\n", "line 3: expected 2 comma-separated values"),
    (f"{MARKER},radius\n0,1\n1,2\n", "line 1: expected the header line z,radius"),
    (f"0,1\n1,2\n# {MARKER}\n", "line 1: expected the header line z,radius"),
])
def test_bad_profile_rows_name_the_line_never_the_content(tmp_path, content, needle):
    (tmp_path / "p.csv").write_text(content)
    line, run = refused(tmp_path, {"profile": "p.csv", "z": [0, 1]}, "surface.profile", needle)
    assert_marker_nowhere(run, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("content, needle", [
    ("", "no header line z,radius"),
    ("\n\n# only a comment\n", "no header line z,radius"),
    ("z,radius\n", "0 data rows after the header (line 1)"),
    ("# z,radius\n0,1\n", "1 data row after the header (line 1)"),
    ("z,radius\n0,1\n1,nan\n", "line 3: the radius value is not a finite number"),
    ("z,radius\n0,1\ninf,2\n", "line 3: the z value is not a finite number"),
    ("z,radius\n0,1\n1,-2\n", "line 3: the radius must be > 0"),
    ("z,radius\n0,1\n2,2\n1,3\n", "line 4: z must increase strictly"),
    ("z,radius\n0,1\n0,3\n", "line 3: z must increase strictly"),
    ("z,radius\n0,1\n1," + "9" * 500 + "\n", "line 3: the radius value is not a number"),
    ("z,radius\n" + "," * 4_000_000, "line 2: expected 2 comma-separated values (z,radius), got 4000001"),
    ("z,radius\n0.5,1\n2,1\n", "z1 = 0 is below the table's first z (line 2)"),
    ("z,radius\n0,1\n1.5,1\n", "z2 = 2 is above the table's last z (line 3)"),
])
def test_malformed_profiles_are_refused_naming_design_field_and_line(tmp_path, content, needle):
    (tmp_path / "p.csv").write_text(content)
    refused(tmp_path, {"profile": "p.csv", "z": [0, 2]}, "surface.profile", needle)


def test_a_latin1_profile_is_refused_without_its_content(tmp_path):
    (tmp_path / "p.csv").write_bytes(b"z,radius\n0,1\n1,2 # caf\xe9 " + MARKER.encode() + b"\n")
    line, run = refused(tmp_path, {"profile": "p.csv", "z": [0, 1]}, "surface.profile", "not UTF-8")
    assert_marker_nowhere(run, tmp_path)


@pytest.mark.slow
def test_special_files_as_profile_are_refused_without_hanging(tmp_path):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)                                     # nobody writes: an open() would block forever
    (tmp_path / "folder.csv").mkdir()
    huge = tmp_path / "huge.csv"
    with open(huge, "wb") as f:                         # sparse: 17 MiB on paper, no blocks on disk
        f.truncate(17 << 20)
    for path, needle in [("/dev/zero", "not a regular file"), (fifo, "not a regular file"),
                         ("folder.csv", "is a directory"), ("missing.csv", "cannot read"),
                         (huge, "more than the"), ("", "expected the path of a CSV file")]:
        line, run = refused(tmp_path, {"profile": str(path), "z": [0, 2]}, "surface.profile", needle)
        assert run.seconds < 30


@pytest.mark.slow
def test_a_relative_profile_path_resolves_next_to_the_spec_not_the_working_directory(tmp_path):
    spec_dir, elsewhere = tmp_path / "specs", tmp_path / "cwd"
    spec_dir.mkdir()
    elsewhere.mkdir()
    table = "z,radius\n0,2\n1,2.5\n2,3\n"
    (elsewhere / "p.csv").write_text(table)             # only in the working directory: not found
    spec = write_spec(str(spec_dir), {"profile": "p.csv", "z": [0, 2]})
    out = tmp_path / "out"
    run = run_cko("design", spec, "--out", out, cwd=elsewhere)
    assert_refused(run, EXIT_INVALID, "design 'x'", "surface.profile", "cannot read", str(spec_dir / "p.csv"))
    assert not out.exists()
    (spec_dir / "p.csv").write_text(table)              # next to the spec: used
    run = run_cko("design", os.path.relpath(spec, elsewhere), "--out", out, cwd=elsewhere)
    assert run.code == 0, run.stderr
    assert (out / "design.json").is_file()
    s = TargetSurface.from_spec({"profile": "p.csv", "z": [0, 2]}, name="x", base_dir=str(spec_dir))
    assert s.radius(np.array([0.0, 1.0, 2.0])) == pytest.approx([2, 2.5, 3])
    s = TargetSurface.from_spec({"profile": str(spec_dir / "p.csv"), "z": [0, 2]}, name="x", base_dir=str(elsewhere))
    assert s.radius(1.0) == pytest.approx(2.5)          # an absolute path ignores base_dir


def test_commented_header_blank_lines_and_comments_are_accepted(tmp_path):
    (tmp_path / "p.csv").write_text("# made by numpy.savetxt\n\n# z,radius\n0,2 # first\r\n\n1, 2.5\n2 ,3\n")
    s = TargetSurface.from_spec({"profile": "p.csv", "z": [0, 2]}, name="x", base_dir=str(tmp_path))
    assert s.radius(np.array([0.0, 1.0, 2.0])) == pytest.approx([2, 2.5, 3])


# ---------------------------------------------------------------------- fuzzing
NUMBERS = st.one_of(
    st.integers(0, 10 ** 6).map(str),
    st.floats(allow_nan=False, allow_infinity=False, width=64).map(lambda x: repr(abs(x))),
    st.sampled_from(["1e999", "1e308", "1e-400", "1" + "0" * 400, "0x1F", "1_000", "9" * 30, ".5", "5.", "0"]),
)
ATOMS = st.one_of(NUMBERS, st.sampled_from(["z", "pi", "e", "rho", "x", "True", "None", "'s'"]))
BINARY = ["+", "-", "*", "/", "**", "%", "//", "<", "==", " and ", "@"]
NAMES = sorted(FUNCTIONS) + ["print", "__import__", "eval", "getattr"]


def _grow(children):
    return st.one_of(
        st.tuples(children, st.sampled_from(BINARY), children).map(lambda t: f"{t[0]}{t[1]}{t[2]}"),
        st.tuples(children, st.sampled_from(BINARY), children).map(lambda t: f"({t[0]}{t[1]}{t[2]})"),
        st.tuples(st.sampled_from(["-", "+", "~", "not "]), children).map("".join),
        st.tuples(st.sampled_from(NAMES), children).map(lambda t: f"{t[0]}({t[1]})"),
        st.tuples(st.sampled_from(NAMES), children, children).map(lambda t: f"{t[0]}({t[1]}, {t[2]})"),
        st.tuples(children, st.sampled_from(["+", "*", "-", "**"]), st.integers(1, 700))
        .map(lambda t: t[1].join([t[0]] * t[2])[:2100]),                     # long chains
        st.tuples(st.sampled_from(NAMES + [""]), children, st.integers(1, 300))
        .map(lambda t: f"{t[0]}(" * t[2] + t[1] + ")" * t[2]),               # deep nesting
        st.tuples(st.sampled_from(["-", "+", "--"]), children, st.integers(1, 1000))
        .map(lambda t: t[0] * t[2] + t[1]),                                  # unary chains
    )


EXPRESSIONS = st.one_of(
    st.recursive(ATOMS, _grow, max_leaves=12),
    st.lists(st.one_of(ATOMS, st.sampled_from(BINARY + NAMES + ["(", ")", ",", " ", "."])), max_size=60)
    .map("".join),                                                           # token soup
)


@settings(max_examples=200, deadline=2000, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(EXPRESSIONS)
def test_random_expressions_compile_to_total_functions_or_are_refused(text):
    z = np.linspace(-2.0, 2.0, 7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                  # no warning of the parser or of numpy escapes
        try:
            f = compile_expression(text, ("z",), field="f")
        except SpecError as exc:
            assert str(exc).startswith("f: ") and "\n" not in str(exc) and len(str(exc)) <= 300
            event("refused")
            return
        y = f(z=z)
    event("accepted, finite" if np.all(np.isfinite(y)) else "accepted, not finite")
    assert isinstance(y, np.ndarray) and y.dtype == np.float64 and y.shape == z.shape
