import numpy as np
import pytest

from cko import SpecError
from cko.design.expr import compile_expression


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
