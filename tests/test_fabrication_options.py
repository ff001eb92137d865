"""Fabrication options are untrusted input: a bad one is exit 2 with one line naming it and what would work.

Never a "verification failed" (exit 3), never a traceback, never advice that
does not work: the advised scale, sheet, kerf or vertex margin is fabricated
and succeeds, and a little beyond it is refused.  Every numeric option goes
through one validator (:func:`cko.inputs.positive_number`).
"""

import json
import math
import os
import re
import tempfile
from fractions import Fraction

import numpy as np
import pytest
import yaml
from common import PAPER_DESIGNS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from untrusted import EXIT_INVALID, Run, assert_refused, run_cko

import cko.fabrication.exchange.dxf
import cko.fabrication.solid.options
from cko import FabricationError, VerificationError
from cko.pipeline.cli import main
from cko.fabrication.crease_pattern import MIN_FEATURE_MM, crease_pattern, scale_range, smallest_feature
from cko.inputs import MAX_LENGTH_MM, positive_number
from cko.fabrication.exchange.dxf import DxfOptions, write_dxf
from cko.fabrication.fabricate import FabricationOptions, fabricate_design, parse_sheet
from cko.fabrication.solid import SolidOptions
from cko.design.tessellation import Tessellation

#: Progress lines of cko fabricate on stderr, before its one-line verdict.
PROGRESS = re.compile(r"^cko fabricate: (crease pattern|[A-Z0-9]+( and [A-Z0-9]+)* ?[(:])")   # a format's name first

#: The small design of the fuzzing: n = 6, 2 layers (non-developable: one strip per layer).
SMALL = {"name": "small", "kind": "energy", "n": 6, "fabrication": {"scale_mm": 40.0, "solid": "none"},
         "targets": [{"h1": 0.6, "h2": 0.0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0.0, "barrier": 5e-4}]}

OUTPUTS = re.compile(r"\.(dxf|fold|png|stl|3mf)$|^fabrication\.json$")


def _design(root, spec):
    (root / f"{spec['name']}.yaml").write_text(yaml.safe_dump(spec))
    out = root / spec["name"]
    assert main(["design", str(root / f"{spec['name']}.yaml"), "--out", str(out)], out=open("/dev/null", "w")) == 0
    return out


@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    root = tmp_path_factory.mktemp("designs")
    return {"small": _design(root, SMALL), "fig10a": _design(root, PAPER_DESIGNS["fig10a"])}


def _tessellation(d):
    return Tessellation.from_dict(json.loads((d / "design.json").read_text()))


@pytest.fixture(scope="module")
def small(designs):
    return _tessellation(designs["small"])


@pytest.fixture(scope="module")
def fig10a(designs):
    return _tessellation(designs["fig10a"])


def _state(d):
    return sorted(p.name for p in d.iterdir() if p.name != ".cko.lock"), (d / "design.json").read_bytes()


def fabricate_cli(d, *args):
    """``cko fabricate d *args`` in a bounded subprocess; the progress lines dropped from stderr."""
    r = run_cko("fabricate", d, *args)
    return Run(r.code, r.stdout, "\n".join(ln for ln in r.stderr.splitlines() if not PROGRESS.match(ln)),
               r.seconds)


def refused(d, args, *needles):
    """Exit 2, one line naming each of ``needles``, no traceback, nothing written; returns the line."""
    before = _state(d)
    line = assert_refused(fabricate_cli(d, *args), EXIT_INVALID, *needles)
    assert _state(d) == before, "a refused run wrote or changed files"
    assert not re.search(r"(?<![\w.])-\d", line), f"negative advice: {line}"
    return line


def _number(pattern, line):
    return float(re.search(pattern, line).group(1))


# ---------------------------------------------------------------- 1. a sheet smaller than any piece
@pytest.mark.slow
@pytest.mark.parametrize("sheet", ["1x1", "12x12"])
def test_a_sheet_smaller_than_any_piece_is_refused_with_the_sheet_that_fits(designs, fig10a, sheet):
    line = refused(designs["fig10a"], ["--sheet", sheet], "'sheet_mm'", f"{sheet.replace('x', ' x ')} mm sheet")
    w, h = (float(x) for x in re.search(r"at least ([0-9.]+) x ([0-9.]+) mm$", line).groups())
    smallest = _number(r"at the smallest, ([0-9.]+) mm per unit", line)
    assert smallest >= scale_range(fig10a)[0] and w > 10 and h > 10          # the margins and more
    cp = crease_pattern(fig10a, scale_mm=smallest, sheet_mm=(w, h))         # the advice works
    assert cp.sheets == 1 and all(c.passed for c in cp.checks)


# ------------------------------------------------------------------------ 2. the real limits
@pytest.mark.slow
def test_a_scale_too_small_to_cut_is_refused_with_the_smallest_that_is_not(designs, small):
    line = refused(designs["small"], ["--scale-mm", "1e-9"], "'scale_mm'", "at least")
    lo = _number(r"at least ([0-9.e-]+) mm per unit", line)
    feature, _ = smallest_feature(small)
    assert lo * feature >= MIN_FEATURE_MM and lo == pytest.approx(scale_range(small)[0], rel=1e-3)
    with tempfile.TemporaryDirectory() as work:
        assert fabricate_design(small, work, options=FabricationOptions(scale_mm=lo, solid="none")).passed
        with pytest.raises(FabricationError, match="'scale_mm' = .* is too small"):
            fabricate_design(small, work, options=FabricationOptions(scale_mm=0.99 * lo, solid="none"))


@pytest.mark.slow
def test_a_scale_beyond_100_m_is_refused(designs):
    refused(designs["small"], ["--scale-mm", "1e12"], "'scale_mm'", "more than 100 m", "at most")


@pytest.mark.slow
def test_a_kerf_too_wide_is_refused_with_the_widest_that_fits(designs, fig10a):
    line = refused(designs["fig10a"], ["--kerf-mm", "10"], "'kerf_mm'", "at most")
    best = _number(r"kerf of at most ([0-9.]+) mm", line)
    assert 0 < best < 10
    cp = crease_pattern(fig10a, scale_mm=5.0)
    with tempfile.TemporaryDirectory() as work:
        assert all(c.passed for c in write_dxf(cp, f"{work}/a.dxf", options=DxfOptions(kerf_mm=best)).checks)
        with pytest.raises(FabricationError, match="'kerf_mm' = .* is too wide"):
            write_dxf(cp, f"{work}/b.dxf", options=DxfOptions(kerf_mm=1.01 * best))
        assert os.listdir(work) == ["a.dxf"]                              # the refused file was not written


def test_a_kerf_wider_than_the_shortest_cut_edge_is_refused(fig10a, tmp_path):
    cp = crease_pattern(fig10a, scale_mm=0.5, sheet_mm=(100, 100))
    shortest = min(float(np.min(np.linalg.norm(np.diff(np.asarray(p.outline().exterior.coords), axis=0), axis=1)))
                   for p in cp.pieces)
    with pytest.raises(FabricationError, match=r"wider than the shortest cut edge .*use a kerf of at most") as e:
        write_dxf(cp, tmp_path / "a.dxf", options=DxfOptions(kerf_mm=1.5 * shortest))
    best = _number(r"at most ([0-9.]+) mm", str(e.value))
    assert best <= shortest and all(c.passed for c in write_dxf(cp, tmp_path / "a.dxf",
                                                                 options=DxfOptions(kerf_mm=best)).checks)


def test_perforation_too_long_for_the_shortest_crease_says_which_margin_or_scale_works(small, tmp_path):
    opts = DxfOptions(crease="perforated", vertex_margin_mm=1.0)
    cp = crease_pattern(small, scale_mm=1.0, sheet_mm=(200, 200))
    with pytest.raises(FabricationError, match="'vertex_margin_mm' = 1: the shortest crease") as e:
        write_dxf(cp, tmp_path / "a.dxf", options=opts)
    margin = _number(r"vertex margin of at most ([0-9.]+) mm", str(e.value))
    scale = _number(r"scale of at least ([0-9.]+) mm per unit", str(e.value))
    assert all(c.passed for c in write_dxf(cp, tmp_path / "a.dxf",
                                           options=DxfOptions(crease="perforated", vertex_margin_mm=margin)).checks)
    cp = crease_pattern(small, scale_mm=scale, sheet_mm=(200, 200))
    assert all(c.passed for c in write_dxf(cp, tmp_path / "b.dxf", options=opts).checks)


def test_bridges_narrower_than_the_kerf_are_refused():
    with pytest.raises(FabricationError, match="'bridge_mm' = 0.3 is not wider than the kerf"):
        DxfOptions(crease="perforated", bridge_mm=0.3, kerf_mm=0.3)
    DxfOptions(crease="perforated", bridge_mm=0.3, kerf_mm=0.2)
    DxfOptions(crease="line", bridge_mm=0.3, kerf_mm=0.5)                   # no perforation: no bridges


@pytest.mark.slow
@pytest.mark.parametrize("args, needles", [
    (["--tab-mm", "nan"], ["'tab_mm' must be positive, got nan"]),
    (["--tab-mm", "1e-3"], ["'tab_mm' must be at least 0.1 mm"]),
    (["--kerf-mm", "inf"], ["'kerf_mm' must be a non-negative number, got inf"]),
    (["--scale-mm", "0"], ["'scale_mm' must be positive, got 0.0"]),
    (["--sheet", "1e400x300"], ["'sheet width' must be positive, got inf"]),
    (["--sheet", "420x1e6"], ["'sheet height' must be at most 100000 mm"]),
])
def test_absurd_values_are_refused_through_the_cli(designs, args, needles):
    refused(designs["small"], args, *needles)


# ------------------------------------------------------------------ 3. the advice for a piece too big
@pytest.mark.slow
def test_the_advised_scale_for_a_piece_too_big_fits_and_a_little_more_does_not(designs):
    d = designs["fig10a"]
    line = refused(d, ["--scale-mm", "9"], "piece 'sheet' is", "does not fit a 420 x 297 mm sheet")
    advice = _number(r"at most ([0-9.]+) mm per unit", line)
    ok = fabricate_cli(d, "--scale-mm", advice)
    assert ok.code == 0, ok.stderr
    assert f"(scale {advice:g} mm per unit)" in ok.stdout
    again = refused(d, ["--scale-mm", f"{1.01 * advice:.6g}"], "does not fit")
    assert _number(r"at most ([0-9.]+) mm per unit", again) == advice


@pytest.mark.slow
@pytest.mark.parametrize("sheet", [(420.0, 297.0), (297.0, 210.0), (100.0, 80.0), (60.0, 200.0)])
def test_the_advice_is_the_same_from_any_scale_and_exact(fig10a, sheet):
    advice = set()
    for scale in (9.0, 40.0, 1e3):
        with pytest.raises(FabricationError, match="use a scale of at most") as e:
            crease_pattern(fig10a, scale_mm=scale, sheet_mm=sheet)
        advice.add(_number(r"at most ([0-9.]+) mm per unit", str(e.value)))
    assert len(advice) == 1
    best = advice.pop()
    assert crease_pattern(fig10a, scale_mm=best, sheet_mm=sheet).sheets >= 1
    with pytest.raises(FabricationError, match="does not fit"):
        crease_pattern(fig10a, scale_mm=1.005 * best, sheet_mm=sheet)


# ----------------------------------------------------------------------------- the validator
@pytest.mark.parametrize("value", [1, 2.5, np.float64(3.0), np.int64(4), Fraction(1, 2), 1e5])
def test_the_validator_accepts_numbers(value):
    assert positive_number(value, "x") == float(value) and type(positive_number(value, "x")) is float


@pytest.mark.parametrize("value, needle", [
    ("10", "must be positive, got '10' (a str"), (True, "got True (a bool"), (None, "got None"),
    ([1.0], "got [1.0] (a list"), (math.nan, "got nan"), (math.inf, "got inf"), (-math.inf, "got -inf"),
    (-1, "got -1"), (0, "got 0"), (1e5 * (1 + 1e-12), "must be at most 100000 mm"),
    (10 ** 400, "must be at most 100000 mm"), ("1" * 10 ** 6, "..."),
])
def test_the_validator_refuses_anything_else_in_one_line(value, needle):
    with pytest.raises(FabricationError) as e:
        positive_number(value, "x_mm")
    msg = str(e.value)
    assert msg.startswith("fabrication option 'x_mm' must be") and needle in msg
    assert "\n" not in msg and len(msg) <= 300


def test_zero_and_bounds_are_options_of_the_validator():
    assert positive_number(0, "k", allow_zero=True) == 0.0
    assert positive_number(1e9, "s", at_most=None) == 1e9
    with pytest.raises(FabricationError, match="'t' must be at least 0.1 mm"):
        positive_number(0.05, "t", at_least=MIN_FEATURE_MM)
    assert MAX_LENGTH_MM == 1e5


def test_every_module_uses_the_one_validator(small):
    assert cko.fabrication.exchange.dxf.positive_number is positive_number is cko.fabrication.solid.options.positive_number
    for make, needle in [
        (lambda: crease_pattern(small, scale_mm="10"), "fabrication option 'scale_mm' must be positive, got '10'"),
        (lambda: FabricationOptions(scale_mm="10"), "fabrication option 'scale_mm' must be positive, got '10'"),
        (lambda: FabricationOptions(tab_mm="5"), "fabrication option 'tab_mm' must be positive, got '5'"),
        (lambda: FabricationOptions(sheet_mm=("420", 297)), "'sheet width' must be positive, got '420'"),
        (lambda: parse_sheet([1.0, 2.0, 3.0]), "'sheet_mm': sheet size must be WxH"),
        (lambda: parse_sheet(420), "'sheet_mm': sheet size must be WxH"),
        (lambda: DxfOptions(kerf_mm="0.1"), "DXF option 'kerf_mm' must be a non-negative number, got '0.1'"),
        (lambda: DxfOptions(cut_mm=0.01), "DXF option 'cut_mm' must be at least 0.1 mm"),
        (lambda: DxfOptions(colours=[1, 2]), "DXF option 'colours' must be one of"),
        (lambda: SolidOptions(thickness_mm="1.2"), "solid option 'thickness_mm' must be positive, got '1.2'"),
        (lambda: SolidOptions(gap_mm=1e6), "solid option 'gap_mm' must be at most 100000 mm"),
        (lambda: SolidOptions(segments=10 ** 9), "solid option 'segments' must be at most 256"),
        (lambda: FabricationOptions(solid_parameters={"web_mm": "0.4"}), "solid option 'web_mm' must be positive"),
        (lambda: FabricationOptions(solid_parameters={"size": 1}), "unknown solid option"),
        (lambda: FabricationOptions.from_spec({"fabrication": [1, 2]}), "'fabrication' must be a mapping"),
        (lambda: FabricationOptions.from_spec({"fabrication": {1: 2}}), "unknown fabrication option(s): 1"),
    ]:
        with pytest.raises(FabricationError) as e:
            make()
        assert needle in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_options_keep_numbers_as_floats():
    o = FabricationOptions(scale_mm=3, tab_mm=np.float64(4), sheet_mm=[300, 200])
    assert (o.scale_mm, o.tab_mm, o.sheet_mm) == (3.0, 4.0, (300.0, 200.0))
    assert f"{o.scale_mm:g}" == "3" and type(o.sheet_mm[0]) is float


# ----------------------------------------------------------------------------- fuzzing
PLAUSIBLE = st.floats(min_value=-2.0, max_value=3.0).map(lambda e: 10.0 ** e)   # 0.01 .. 1000, log-uniform
NUMBERS = st.one_of(
    PLAUSIBLE, PLAUSIBLE, PLAUSIBLE,
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 0.0, -0.0, -1, 1e-300, 5e-324, 1e300, 1e5, 1e5 + 1e-9, 10 ** 400, MIN_FEATURE_MM]),
    st.integers(min_value=-10 ** 6, max_value=10 ** 6),
)
VALUES = st.one_of(*[NUMBERS] * 6, st.text(max_size=6), st.booleans(), st.none(),
                   st.lists(NUMBERS, max_size=3), st.tuples(NUMBERS, NUMBERS),
                   st.sampled_from(["10", "A4", "1x1", "420x297", "nanx1", "30x2000", "1e5x1e5"]))
#: Every numeric option of the pattern and the DXF, with the crease style it matters under.
PATTERN_OPTIONS = {"scale_mm": "line", "tab_mm": "line", "sheet_mm": "line", "kerf_mm": "line",
                   "cut_mm": "perforated", "bridge_mm": "perforated", "vertex_margin_mm": "perforated"}
#: Every numeric option of the solids, with the mode that uses it.
SOLID_OPTIONS = {"thickness_mm": "hinged", "gap_mm": "hinged", "web_mm": "hinged", "bar_radius_mm": "truss",
                 "joint_radius_mm": "truss"}


def _fabricate_any(t, fabrication):
    """Options from a spec block, then fabricate_design: succeeds (every check passed) or one-line FabricationError."""
    with tempfile.TemporaryDirectory() as work:
        try:
            result = fabricate_design(t, work, options=FabricationOptions.from_spec({"fabrication": fabrication}))
        except FabricationError as exc:
            msg = str(exc)
            assert msg and "\n" not in msg and len(msg) <= 400, msg
            return None
        except VerificationError as exc:           # a bad option must be refused before anything is verified
            raise AssertionError(f"{fabrication}: verification failed: {exc}") from None
        assert result.passed
        return result


@pytest.mark.slow
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(st.sampled_from(sorted(PATTERN_OPTIONS)), VALUES, st.booleans())
def test_any_value_of_a_pattern_option_is_made_or_refused_in_one_line(small, name, value, scaled):
    fab = {"solid": "none", "crease": PATTERN_OPTIONS[name], name: value}
    if scaled and name != "scale_mm":
        fab["scale_mm"] = 10.0                    # a smaller pattern: the tab, kerf and margin limits bite
    result = _fabricate_any(small, fab)
    if result is not None and name != "sheet_mm":
        assert result.options[name] == float(value if name != "scale_mm" or value is not None else 10.0)


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.sampled_from(sorted(SOLID_OPTIONS)), st.one_of(NUMBERS, st.floats(min_value=0.05, max_value=5.0),
                                                         st.sampled_from(["1", True, None])))
def test_any_value_of_a_solid_option_is_made_or_refused_in_one_line(small, name, value):
    _fabricate_any(small, {"solid": SOLID_OPTIONS[name], name: value, "scale_mm": 40.0})


def test_a_shell_thicker_than_the_tube_is_a_bad_option(small):
    _fabricate_any(small, {"solid": "shell", "thickness_mm": 20.0, "scale_mm": 40.0})
