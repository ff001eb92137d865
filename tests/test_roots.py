"""cko.model.roots: bracketed roots, the axial balance (2.9) and golden-section minima, against known answers."""

import numpy as np
import pytest
from common import paper_energy
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar
from scipy.optimize.elementwise import find_root

from cko.model.roots import balance_root_sq, bracketed_root, golden_section_min, polish_roots
from cko.tolerances import ROOT_XRTOL

#: Roots polished to ROOT_XRTOL (four ulps) land within a few of it of the exact value.
RTOL = 16 * ROOT_XRTOL


# ------------------------------------------------------------------------------------------ bracketed_root
@pytest.mark.parametrize("f, lo, hi, root", [
    (np.cos, 0.0, 3.0, np.pi / 2),
    (lambda x: x * x - 2.0, 0.0, 2.0, np.sqrt(2.0)),
    (lambda x: np.exp(x) - 10.0, 0.0, 5.0, np.log(10.0)),
    (lambda x: 1.0 - x, 0.5, 3.0, 1.0),                       # decreasing
    (np.tan, 3.0, 3.3, np.pi),
])
def test_known_scalar_roots(f, lo, hi, root):
    x = bracketed_root(f, np.array([lo]), np.array([hi]))
    assert x.shape == (1,)
    assert_allclose(x, root, rtol=RTOL)


@pytest.mark.parametrize("count", [3, 8, 9, 200])               # Brent one by one (<= 8) and the array solver
def test_array_of_roots_with_per_element_arguments(count):
    k = np.linspace(0.5, 1000.0, count)
    x = bracketed_root(lambda x, k: x ** 3 - k, np.zeros(count), np.full(count, 11.0), args=(k,))
    assert_allclose(x, np.cbrt(k), rtol=RTOL)


def test_vectorized_flag_gives_the_same_roots():
    k = np.array([2.0, 3.0, 5.0])
    f = lambda x, k: x * x - k  # noqa: E731
    one_by_one = bracketed_root(f, np.zeros(3), np.full(3, 3.0), args=(k,))
    array = bracketed_root(f, np.zeros(3), np.full(3, 3.0), args=(k,), vectorized=True)
    assert_allclose(one_by_one, np.sqrt(k), rtol=RTOL)
    assert_allclose(array, np.sqrt(k), rtol=RTOL)


def test_shape_of_the_brackets_is_kept_and_arguments_broadcast():
    lo, hi = np.zeros((2, 3)), np.full((2, 3), 4.0)
    k = np.array([1.0, 4.0, 9.0])                              # broadcast against (2, 3)
    x = bracketed_root(lambda x, k: x * x - k, lo, hi, args=(k,))
    assert x.shape == (2, 3)
    assert_allclose(x, np.broadcast_to(np.sqrt(k), (2, 3)), rtol=RTOL)


def test_zero_at_an_end_is_returned_exactly():
    f = lambda x: x * (x - 1.0)  # noqa: E731
    x = bracketed_root(f, np.array([0.0, -0.5, 0.5]), np.array([0.5, 0.0, 1.0]))
    assert list(x) == [0.0, 0.0, 1.0]


def test_empty_input_gives_empty_output():
    for shape in ((0,), (0, 3)):
        calls = []
        x = bracketed_root(lambda x: calls.append(1) or x, np.empty(shape), np.empty(shape))
        assert x.shape == shape and not calls                  # f is not even called


def test_a_bracket_without_a_sign_change_returns_the_end_nearer_to_zero():
    # the caller's proof of a root and this evaluation disagree in the last bits: the smaller residual wins
    f = lambda x: (x - 1.0) ** 2 + 1e-300  # noqa: E731
    x = bracketed_root(f, np.array([0.9, 0.5]), np.array([1.2, 1.05]))
    assert list(x) == [0.9, 1.05]


def test_roots_near_zero_are_accurate_relative_to_the_root():
    roots = np.array([1e-200, 3e-12, 0.7])
    x = bracketed_root(lambda x, r: x - r, np.zeros(3), 10 * roots, args=(roots,))
    assert_allclose(x, roots, rtol=RTOL)


def test_roots_never_leave_their_brackets():
    rng = np.random.default_rng(1)
    lo = rng.uniform(-3.0, 0.0, 50)
    hi = rng.uniform(0.0, 3.0, 50)
    x = bracketed_root(lambda x: x ** 3 + 0.1 * x, lo, hi)     # a single root at 0
    assert np.all((lo <= x) & (x <= hi))
    assert np.max(np.abs(x)) < 1e-12


# -------------------------------------------------------------------------------------------- polish_roots
def _cubic(x, k, a):
    # increasing for x > 0, only + - * (correctly rounded: one point and an array agree to the bit)
    return (x * x + a * x) * x - k


def _cubic_brackets(seed, count):
    rng = np.random.default_rng(seed)
    k, a = rng.uniform(0.01, 1e3, count), rng.uniform(0.0, 5.0, count)
    lo, hi = rng.uniform(0.0, 0.1, count) * np.cbrt(k), rng.uniform(1.0, 30.0, count) * np.cbrt(k)
    return lo, hi, k, a


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), count=st.integers(1, 30))
def test_polished_roots_agree_with_scipys_chandrupatla(seed, count):
    # the reference is scipy.optimize.elementwise.find_root, what bracketed_root runs for arrays: both stop on
    # a bracket narrower than ROOT_XRTOL * |x| around the root and return one of its ends
    lo, hi, k, a = _cubic_brackets(seed, count)
    ref = find_root(_cubic, (lo, hi), args=(k, a), tolerances=dict(xrtol=ROOT_XRTOL, xatol=0.0, fatol=0.0,
                                                                   frtol=0.0)).x
    x = polish_roots(_cubic, lo, hi, _cubic(lo, k, a), _cubic(hi, k, a), args=(k, a))
    assert_allclose(x, ref, rtol=2 * ROOT_XRTOL, atol=0)
    assert np.all((lo <= x) & (x <= hi))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), count=st.integers(1, 30))
def test_one_bracket_gives_the_root_it_gets_in_an_array(seed, count):
    lo, hi, k, a = _cubic_brackets(seed, count)
    flo, fhi = _cubic(lo, k, a), _cubic(hi, k, a)
    many = polish_roots(_cubic, lo, hi, flo, fhi, args=(k, a))
    one = [polish_roots(_cubic, lo[i], hi[i], flo[i], fhi[i], args=(k[i], a[i])) for i in range(count)]
    assert all(type(x) is float for x in one)
    assert np.array_equal(np.array(one), many)                         # bit for bit, the same steps


def test_polished_roots_are_the_known_roots():
    k = np.geomspace(1e-6, 1e6, 200)
    for f, root in [(lambda x, k: x * x - k, np.sqrt(k)), (lambda x, k: np.log(x / k), k),
                    (lambda x, k: 1.0 / x - 1.0 / k, k)]:                  # decreasing too
        lo, hi = 0.3 * root, 4.0 * root
        x = polish_roots(f, lo, hi, f(lo, k), f(hi, k), args=(k,))
        assert_allclose(x, root, rtol=RTOL)
        one = polish_roots(lambda x: float(f(x, k[7])), hi[7], lo[7], f(hi[7], k[7]), f(lo[7], k[7]))
        assert one == pytest.approx(root[7], rel=RTOL)                 # ends in either order


def test_polished_roots_near_zero_are_accurate_relative_to_the_root():
    roots = np.array([1e-200, 3e-12, 0.7])
    x = polish_roots(lambda x, r: x - r, np.zeros(3), 10 * roots, -roots, 9 * roots, args=(roots,))
    assert_allclose(x, roots, rtol=RTOL)


def test_polish_settles_the_ends_like_bracketed_root():
    f = lambda x: x * (x - 1.0) + np.where(x > 2.0, 1.0, 0.0)  # noqa: E731  zeros at 0 and 1; > 0 beyond 2
    lo, hi = np.array([0.0, -0.5, 0.5, 2.5, 1.5]), np.array([0.5, 0.0, 1.0, 3.0, 3.0])
    x = polish_roots(f, lo, hi, f(lo), f(hi))
    assert np.array_equal(x, bracketed_root(f, lo, hi))                # zeros at an end; no sign change
    assert list(x[:3]) == [0.0, 0.0, 1.0] and x[3] == 2.5 and x[4] == 1.5
    for i in range(5):
        assert polish_roots(lambda v: float(f(v)), lo[i], hi[i], f(lo[i]), f(hi[i])) == x[i]


def test_polish_of_no_brackets_calls_nothing_and_keeps_the_shape():
    calls = []
    f = lambda x: calls.append(1) or x  # noqa: E731
    assert polish_roots(f, np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3)), np.empty((0, 3))).shape == (0, 3)
    assert not calls
    lo, hi = np.zeros((2, 3)), np.full((2, 3), 4.0)
    k = np.array([1.0, 4.0, 9.0])                                       # broadcast against (2, 3)
    flo, fhi = np.broadcast_to(-k, (2, 3)), np.broadcast_to(16.0 - k, (2, 3))
    x = polish_roots(lambda x, k: x * x - k, lo, hi, flo, fhi, args=(k,))
    assert x.shape == (2, 3)
    assert_allclose(x, np.broadcast_to(np.sqrt(k), (2, 3)), rtol=RTOL)


def test_polish_fails_with_nan_as_scipy_does():
    # f NaN on a whole stretch of the bracket: the iteration ends where scipy's ends, one bracket or many
    def f(x):
        return np.where(np.abs(np.asarray(x) - 0.5) < 0.1, np.nan, np.asarray(x) - 0.45)

    lo, hi = np.zeros(3), np.array([1.0, 0.52, 3.0])
    ref = find_root(f, (lo, hi), tolerances=dict(xrtol=ROOT_XRTOL, xatol=0.0, fatol=0.0, frtol=0.0)).x
    x = polish_roots(f, lo, hi, f(lo), f(hi))
    assert np.array_equal(x, ref, equal_nan=True) and np.isnan(x[:2]).all()
    one = [polish_roots(lambda v: float(f(v)), lo[i], hi[i], float(f(lo[i])), float(f(hi[i]))) for i in range(3)]
    assert np.array_equal(np.array(one), x, equal_nan=True)
    assert np.isnan(polish_roots(lambda v: v, -np.inf, 1.0, -np.inf, 1.0))     # a point that is not finite


# ---------------------------------------------------------------------------------------- balance_root_sq
def _residual(s, A, B, K):
    return K - 1 / np.sqrt(s + A) - 1 / np.sqrt(s + B)


def test_balance_root_recovers_a_planted_root():
    rng = np.random.default_rng(7)
    A, B, s_true = rng.uniform(0.01, 5.0, (3, 500))
    K = 1 / np.sqrt(s_true + A) + 1 / np.sqrt(s_true + B)      # so the root is s_true
    s, has_root = balance_root_sq(A, B, K)
    assert has_root.all()
    assert_allclose(s, s_true, rtol=1e-12)
    assert np.max(np.abs(_residual(s, A, B, K)) * np.sqrt(A + s)) < 1e-13


def test_balance_without_a_root_gives_zero_and_false():
    A, B = np.array([1.0, 4.0]), np.array([2.0, 9.0])
    K = 1 / np.sqrt(A) + 1 / np.sqrt(B) + np.array([0.0, 0.1])  # residual at s = 0: exactly 0, then > 0
    s, has_root = balance_root_sq(A, B, K)
    assert list(has_root) == [False, False] and list(s) == [0.0, 0.0]


def test_balance_with_a_crease_of_zero_length_at_h_zero():
    # A = 0: the residual is -inf at s = 0 (a root exists); the start is moved inside the bracket
    s, has_root = balance_root_sq(0.0, 1.0, 1 / np.sqrt(0.25) + 1 / np.sqrt(1.25))
    assert bool(has_root) and s.shape == ()
    assert float(s) == pytest.approx(0.25, rel=1e-12)


def test_balance_is_the_paper_axial_balance_of_the_figure5_unit():
    """(2.9) on the line phi0 = pi/2 - pi/n: h0^2 is where the paper's energy is least over h."""
    n, a, b, c, beta = 6, 1.0, 2.0, 5.0, 1.5
    phi = np.pi / 2 - np.pi / n
    s = np.sin(np.pi / n)
    r, R = a / (2 * s), b / (2 * s)
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))
    A = r * r + R * R - 2 * r * R * np.cos(phi)                # c~^2 at h = 0, (2.4)
    B = r * r + R * R - 2 * r * R * np.cos(phi + 2 * np.pi / n)  # d~^2 at h = 0, (2.5)
    h2, has_root = balance_root_sq(A, B, 1 / c + 1 / d)
    best = minimize_scalar(lambda h: paper_energy(n, a, b, c, beta, h, phi), bounds=(0.0, c + d),
                           method="bounded", options={"xatol": 1e-12})
    assert bool(has_root)
    assert np.sqrt(h2) == pytest.approx(best.x, rel=1e-9)


# ------------------------------------------------------------------------------------- golden_section_min
def test_golden_section_finds_known_minima_elementwise():
    centres = np.array([0.3, -2.0, 7.5])
    x = golden_section_min(lambda x: (x - centres) ** 2 + 1.0, centres - 1.0, centres + 3.0)
    # a smooth minimum is located to ~sqrt(eps) of the bracket: the values agree to rounding there
    assert_allclose(x, centres, atol=1e-7)
    assert golden_section_min(np.cos, 2.0, 4.0) == pytest.approx(np.pi, abs=1e-7)


def test_golden_section_bracket_shrinks_by_the_golden_ratio():
    g = (np.sqrt(5.0) - 1.0) / 2.0
    for iters in (5, 10, 20):
        x = golden_section_min(lambda x: np.abs(x - 0.123), 0.0, 1.0, iters=iters)   # a kink: no rounding limit
        assert abs(x - 0.123) <= 0.5 * g ** iters + 1e-15


def test_golden_section_on_a_monotone_function_goes_to_the_lower_end():
    x = golden_section_min(lambda x: x, np.array([1.0, -5.0]), np.array([2.0, 5.0]))
    assert_allclose(x, [1.0, -5.0], atol=1e-10)
