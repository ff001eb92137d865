import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cko import SpecError
from cko.design.expr import FUNCTIONS, compile_expression


@pytest.mark.parametrize("text, value", [
    ("3*sqrt(1 + 3*z**2/25)", 3 * np.sqrt(1 + 3 * 0.25 / 25)),
    ("2*sin(-0.6*z) + 4", 2 * np.sin(-0.3) + 4),
    ("(18 - z)/2", 8.75),
    ("exp(-z) + log(2) - abs(-z) + pi + e", np.exp(-0.5) + np.log(2) - 0.5 + np.pi + np.e),
    ("-z**2", -0.25),
    ("2.5e1", 25.0),
    (7, 7.0),
])
def test_allowed_expressions_evaluate_with_numpy(text, value):
    f = compile_expression(text, ("z",), field="surface.radius")
    assert f(z=0.5) == pytest.approx(value, rel=1e-15)
    assert f(z=np.array([0.5, 0.5])).shape == (2,)


@pytest.mark.parametrize("text, needle", [
    ("__import__('os').system('true')", "not allowed"),
    ("z.__class__", "attribute access"),
    ("os", "unknown name 'os'"),
    ("rho", "unknown name 'rho'"),
    ("open('x')", "call of 'open'"),
    ("'abc'", "not a number"),
    ("9**9**9", "nested powers"),
    ("z**100000", "too large"),
    ("z**-1000", "too large"),
    ("sqrt(z, 2)", "exactly one argument"),
    ("sqrt(x=z)", "exactly one argument"),
    ("[z][0]", "not allowed"),
    ("z if z > 0 else 1", "not allowed"),
    ("lambda: 0", "not allowed"),
    ("z < 1", "not allowed"),
    ("2*", "not a valid expression"),
    ("z" * 3000, "longer than"),
    ("True", "not a number"),
])
def test_hostile_or_malformed_expressions_are_refused_naming_the_field(text, needle):
    with pytest.raises(SpecError) as info:
        compile_expression(text, ("z",), field="surface.radius")
    assert str(info.value).startswith("surface.radius: ") and needle in str(info.value)
    assert isinstance(info.value, ValueError)


def test_overflow_gives_inf_not_an_exception():
    f = compile_expression("(2**64)**64 + exp(1000*z)", ("z",), field="f")
    assert np.isinf(f(z=1.0))


# ------------------------------------------------------------------------ one point and many points agree
ATOMS = st.one_of(st.sampled_from(["rho", "z", "pi", "e"]),
                  st.floats(-50, 50, allow_nan=False).map(lambda x: repr(round(x, 3))))
FUNCTION_NAMES = sorted(FUNCTIONS)


def _grow(children):
    return st.one_of(
        st.tuples(children, st.sampled_from(["+", "-", "*", "/"]), children).map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(children, st.sampled_from(["2", "3", "0.5", "-1", "1.7", "-2.5", "z", "rho"]))
        .map(lambda t: f"({t[0]})**{t[1]}"),
        st.tuples(st.sampled_from(FUNCTION_NAMES), children).map(lambda t: f"{t[0]}({t[1]})"),
        children.map(lambda c: f"-{c}"),
    )


VALID = st.recursive(ATOMS, _grow, max_leaves=10)
POINTS = st.lists(st.tuples(st.floats(-1e3, 1e3, allow_nan=False), st.floats(-1e3, 1e3, allow_nan=False)),
                  min_size=1, max_size=12)


@settings(max_examples=300, deadline=None)
@given(VALID, POINTS)
def test_one_point_gives_bit_for_bit_its_value_in_an_array(text, points):
    # the reference is the array evaluation (numpy's loops over 1-D arrays); a point goes through numpy
    # scalars (the fast path) or f.point (Python floats out): the same operations, so the same bits,
    # also where the value overflows or is not a number
    f = compile_expression(text, ("rho", "z"), field="f")
    rho, z = (np.array(v) for v in zip(*points))
    many = f(rho=rho, z=z)
    assert many.shape == rho.shape and many.dtype == np.float64
    one = np.array([f(rho=r, z=h) for r, h in points])
    assert all(np.shape(f(rho=r, z=h)) == () for r, h in points[:1])
    assert np.array_equal(one, many, equal_nan=True)
    assert np.array_equal(np.array([f.point(r, h) for r, h in points]), many, equal_nan=True)
    assert np.array_equal(f(rho=np.float64(points[0][0]), z=np.array(points[0][1])), many[0], equal_nan=True)


def test_powers_of_numpy_scalars_are_the_arrays_powers():
    # operands where C's pow(x, 2) (numpy's scalar math) misses the correctly rounded x*x that numpy's
    # array loop gives, found by a search over random doubles
    z = np.array([29.59925689479566, 18.30037053524464, 35.7931155688297, 34015611432985.184])
    for text in ("z**2", "(z + 0)**2"):
        f = compile_expression(text, ("z",), field="f")
        assert np.array_equal(f(z=z), z * z)
        assert np.array_equal(np.array([f(z=v) for v in z]), z * z)
        assert np.array_equal(np.array([f.point(v) for v in z]), z * z)


def test_the_result_is_a_new_array_of_the_broadcast_shape():
    z = np.array([1.0, 2.0, 3.0])
    for text in ("z", "+z", "z*1", "2"):
        out = compile_expression(text, ("z",), field="f")(z=z)
        out[...] = -7.0                                    # writing the result never writes the input
        assert list(z) == [1.0, 2.0, 3.0] and out.shape == (3,)
    g = compile_expression("rho + 0*z", ("rho", "z"), field="f")
    assert g(rho=np.ones((3, 1)), z=np.ones(4)).shape == (3, 4)
    assert compile_expression("rho", ("rho", "z"), field="f")(rho=np.ones((3, 1)), z=np.ones(4)).shape == (3, 4)
    assert isinstance(g(rho=1.0, z=2.0), np.ndarray) and g(rho=1.0, z=2.0).shape == ()


def test_unknown_variables_and_a_wrong_number_of_values_are_errors():
    f = compile_expression("rho*z", ("rho", "z"), field="f")
    with pytest.raises(TypeError, match="unexpected variables"):
        f(rho=1.0, x=2.0)
    with pytest.raises(ValueError):
        f.point(1.0)
    assert f.point(2.0, 3.5) == 7.0 and type(f.point(2.0, 3.5)) is float
