"""Vectorised bracketed scalar root finding used by the state solvers.

Every root of the unit model is found inside a bracket that is proven to hold
it (the bracket and its proof are given where the function is called), and
polished by Chandrupatla's method (``scipy.optimize.elementwise.find_root``)
for arrays, or Brent's method for a few scalars; both never leave their
bracket: no blind Newton, no initial guess.  :func:`polish_roots` runs the
same Chandrupatla iteration without scipy's set-up, for callers that proved
their brackets by evaluating the ends (the ends are not evaluated again) and
call cheap functions many times, one root at a time or many.
"""

from __future__ import annotations

import math

import numpy as np

from ..tolerances import ROOT_XRTOL

__all__ = ["bracketed_root", "polish_roots", "balance_root_sq", "golden_section_min"]


def bracketed_root(f, lo, hi, args=(), vectorized=False):
    """Roots of ``f`` on brackets ``[lo, hi]`` (arrays), elementwise.

    Requires ``sign(f(lo)) == -sign(f(hi))`` or a zero at an end; ends where
    ``f`` is exactly zero are returned as they are.  Empty input is allowed.

    With ``vectorized=True`` the array solver is used however few the roots
    (for functions whose cost is per call, not per element).

    Returns
    -------
    x : ndarray
        Roots, same shape as ``lo``.
    """
    from scipy.optimize import brentq                     # imported on use: 0.4 s that fabrication jobs skip
    from scipy.optimize.elementwise import find_root

    lo, hi = np.broadcast_arrays(np.asarray(lo, float), np.asarray(hi, float))
    if lo.size == 0:
        return np.empty(lo.shape)
    args = tuple(np.broadcast_to(np.asarray(a), lo.shape) for a in args)
    flo, fhi = f(lo, *args), f(hi, *args)
    out = np.where(flo == 0.0, lo, np.where(fhi == 0.0, hi, np.nan))
    todo = np.isnan(out) & (lo < hi) & (np.sign(flo) != np.sign(fhi))
    # A bracket whose end values came out with equal signs (the caller's scan
    # and this evaluation differ in the last bits, right next to a root):
    # the end with the smaller residual is the root to that accuracy.
    out = np.where(~todo & np.isnan(out), np.where(np.abs(flo) <= np.abs(fhi), lo, hi), out)
    if vectorized or np.count_nonzero(todo) > _SCALAR_LIMIT:
        sub = tuple(a[todo] for a in args)
        res = find_root(f, (lo[todo], hi[todo]), args=sub,
                        tolerances=dict(xrtol=ROOT_XRTOL, xatol=0.0, fatol=0.0, frtol=0.0))
        out[todo] = res.x
    else:
        # a handful of roots (one unit): Brent's method, without the set-up
        # cost of the vectorised solver (~1 ms a call)
        for i in zip(*np.nonzero(todo)):
            xtol = ROOT_XRTOL * max(abs(lo[i]), abs(hi[i]))     # roots near 0: relative to the bracket
            scalar_args = tuple(a[i] for a in args)
            out[i] = brentq(lambda x, sa=scalar_args: np.asarray(f(np.float64(x), *sa)).item(),
                            lo[i], hi[i], xtol=xtol, rtol=ROOT_XRTOL, maxiter=500)
    return out


#: Up to this many roots are solved one by one with Brent's method.
_SCALAR_LIMIT = 8

#: Most steps of :func:`polish_roots` (scipy's default for Chandrupatla's method): bisection alone
#: narrows the widest bracket of doubles to ``ROOT_XRTOL`` of its root in fewer.
_POLISH_MAXITER = 2046


def polish_roots(f, x1, x2, f1, f2, args=()):
    """Roots of ``f`` on proven brackets ``[x1, x2]`` whose end values ``f1 = f(x1)``, ``f2 = f(x2)`` are known.

    Chandrupatla's method as :func:`bracketed_root` runs it for arrays
    (``scipy.optimize.elementwise.find_root``): a bisection, then inverse
    quadratic interpolation through the last three points where it is safe,
    else bisection, every new point at least half the tolerance inside the
    bracket; it stops when the bracket is narrower than ``ROOT_XRTOL * |x|``
    or ``f(x) == 0`` and returns the end with the smaller ``|f|``.  Without
    scipy's set-up (~1 ms a call) and without evaluating the ends again.

    Parameters
    ----------
    f : callable
        ``f(x, *args)``.  One bracket: called with a float, returns a number.
        Arrays: called with a 1-D array of the points of the brackets still
        open and the matching elements of ``args``, returns an array of its shape.
    x1, x2, f1, f2 : float or ndarray
        The brackets and ``f`` at their ends, in either order.  Numbers (one
        bracket, solved in Python floats) or arrays of one shape.
    args : tuple
        Extra arguments of ``f``: numbers, or arrays broadcasting to the brackets' shape.

    Returns
    -------
    x : float or ndarray
        The roots (a float for one bracket, else the brackets' shape).  Ends
        where ``f`` is exactly zero are returned as they are (``x1`` first),
        and a pair without a sign change gives the end with the smaller
        ``|f|``, as in :func:`bracketed_root`; NaN where the iteration fails
        as scipy's does (a point not finite, or ``f`` NaN at both ends of the
        bracket).  One bracket gives bit for bit the root it gets in an array.
    """
    if np.ndim(x1) == 0:
        return _polish_one(f, float(x1), float(x2), float(f1), float(f2), args)
    ends = [np.asarray(v, dtype=float).ravel() for v in (x1, x2, f1, f2)]
    args = tuple(np.broadcast_to(np.asarray(a), np.shape(x1)).ravel() for a in args)
    return _polish_many(f, *ends, args).reshape(np.shape(x1))


def _same_sign(u, v):
    """``sign(u) == sign(v)`` for floats, as numpy's (NaN has no sign, 0 is its own)."""
    return (u > 0.0 and v > 0.0) or (u < 0.0 and v < 0.0) or (u == 0.0 and v == 0.0)


def _polish_one(f, x1, x2, f1, f2, args):
    """:func:`polish_roots` of one bracket, in Python floats."""
    if f1 == 0.0 or f2 == 0.0:
        return x1 if f1 == 0.0 else x2
    if _same_sign(f1, f2):
        return x1 if abs(f1) <= abs(f2) else x2                # bracketed_root's settled ends
    x3 = f3 = None
    for step in range(_POLISH_MAXITER + 1):
        xm, fm = (x1, f1) if abs(f1) < abs(f2) else (x2, f2)
        if fm == 0.0:
            return xm
        if _same_sign(f1, f2) or not (math.isfinite(x1) and math.isfinite(x2)) or (math.isnan(f1) and math.isnan(f2)):
            return math.nan
        dx, tol = abs(x2 - x1), abs(xm) * ROOT_XRTOL
        if dx < tol or dx == 0.0 or step == _POLISH_MAXITER:   # dx == 0: a sign change between 0.0 and -0.0
            return xm
        t = 0.5 if x3 is None else _interpolation_step(x1, x2, x3, f1, f2, f3, tol, dx)
        xt = x1 + t * (x2 - x1)
        ft = float(f(xt, *args))
        if _same_sign(ft, f1):
            x3, f3 = x1, f1
        else:
            x3, f3, x2, f2 = x2, f2, x1, f1
        x1, f1 = xt, ft


def _interpolation_step(x1, x2, x3, f1, f2, f3, tol, dx):
    """Chandrupatla's fraction ``t`` of the next step from ``x1`` towards ``x2`` (floats, ``x1 != x2``)."""
    t = 0.5
    if x3 != x2 and f3 != f2:
        xi, phi = (x1 - x2) / (x3 - x2), (f1 - f2) / (f3 - f2)
        if 0.0 <= xi <= 1.0 and 1 - math.sqrt(1 - xi) < phi < math.sqrt(xi):     # then f1, f2, f3 differ
            alpha = (x3 - x1) / (x2 - x1)
            t = f1 / (f1 - f2) * f3 / (f3 - f2) - alpha * f1 / (f3 - f1) * f2 / (f2 - f3)
    tl = 0.5 * tol / dx
    return min(max(t, tl), 1 - tl)


def _polish_many(f, x1, x2, f1, f2, args):
    """:func:`polish_roots` of 1-D arrays of brackets, vectorised over the brackets still open.

    The steps of :func:`_polish_one`, with two of its checks made once: after
    the ends are settled, ``sign(f1) != sign(f2)`` holds at every step (a new
    point replaces the end of its own sign), and ``x2`` is always a point
    that was checked finite as ``x1``.
    """
    out = np.where(f1 == 0.0, x1, np.where(f2 == 0.0, x2, np.nan))
    settled = ~np.isnan(out) | (np.sign(f1) == np.sign(f2))
    out = np.where(settled & np.isnan(out), np.where(np.abs(f1) <= np.abs(f2), x1, x2), out)
    hopeless = ~settled & ~(np.isfinite(x1) & np.isfinite(x2))
    out[hopeless] = np.nan
    open_ = np.flatnonzero(~(settled | hopeless))
    x1, x2, f1, f2 = x1[open_], x2[open_], f1[open_], f2[open_]
    args = tuple(a[open_] for a in args)
    x3 = f3 = None
    with np.errstate(all="ignore"):
        for step in range(_POLISH_MAXITER + 1):
            d21 = x2 - x1
            dx = np.abs(d21)
            first = np.abs(f1) < np.abs(f2)
            xm = np.where(first, x1, x2)
            tol = np.abs(xm) * ROOT_XRTOL
            zero = np.where(first, f1, f2) == 0.0
            failed = ~np.isfinite(x1) | (np.isnan(f1) & np.isnan(f2))
            done = zero | failed | (dx < tol) | (dx == 0.0)
            if step == _POLISH_MAXITER:
                done[:] = True
            if done.any():
                out[open_[done]] = np.where(failed & ~zero, np.nan, xm)[done]
                keep = ~done
                open_, x1, x2, f1, f2, d21, dx, tol = (v[keep] for v in (open_, x1, x2, f1, f2, d21, dx, tol))
                x3, f3 = (None, None) if x3 is None else (x3[keep], f3[keep])
                args = tuple(a[keep] for a in args)
            if open_.size == 0:
                return out
            t = 0.5 if x3 is None else _interpolation_steps(x1, x2, x3, f1, f2, f3, d21, tol, dx)
            xt = x1 + t * d21
            ft = np.asarray(f(xt, *args), dtype=float)
            same = np.sign(ft) == np.sign(f1)
            x3, f3 = np.where(same, x1, x2), np.where(same, f1, f2)
            x2, f2 = np.where(same, x2, x1), np.where(same, f2, f1)
            x1, f1 = xt, ft
    return out


def _interpolation_steps(x1, x2, x3, f1, f2, f3, d21, tol, dx):
    """:func:`_interpolation_step` elementwise (the same operations, so the same steps); ``d21 = x2 - x1``."""
    d12, d32 = f1 - f2, f3 - f2
    xi, phi = (x1 - x2) / (x3 - x2), d12 / d32
    safe = (1 - np.sqrt(1 - xi) < phi) & (phi < np.sqrt(xi))
    t = np.where(safe, f1 / d12 * f3 / d32 - (x3 - x1) / d21 * f1 / (f3 - f1) * f2 / (f2 - f3), 0.5)
    tl = 0.5 * tol / dx
    return np.minimum(np.maximum(t, tl), 1 - tl)


def _balance_residual(s, A, B, K):
    # K - 1/sqrt(s + A) - 1/sqrt(s + B), increasing and concave in s.
    with np.errstate(divide="ignore"):
        return K - 1.0 / np.sqrt(s + A) - 1.0 / np.sqrt(s + B)


def balance_root_sq(A, B, K):
    """Root ``s >= 0`` of ``K - (s + A)^(-1/2) - (s + B)^(-1/2) = 0``.

    This is the axial balance (2.9) on a line ``phi = const`` with
    ``s = h^2``, ``A = c~^2(0, phi)``, ``B = d~^2(0, phi)`` and
    ``K = 1/c + 1/d``.  The residual increases strictly with ``s``, so there is
    at most one root, and one exactly when the residual at ``s = 0`` is
    negative.  Bracket: with ``m = min(A, B)``, ``M = max(A, B)`` the residual
    is ``<= 0`` at ``4/K^2 - M`` and ``>= 0`` at ``4/K^2 - m``.

    The residual is also concave in ``s``, so Newton's method started from the
    lower end of the bracket (residual ``<= 0``) never overshoots: its iterates
    increase monotonically to the root and stay inside the bracket, converging
    quadratically at the end.  (Where the lower end is ``s = 0`` and ``A`` or
    ``B`` vanishes, the start is moved to ``1e-12`` of the bracket, still on
    the left of the root.)  Vectorised, no solver set-up cost.

    Returns
    -------
    s : ndarray
        The root, or 0 where the residual is ``>= 0`` at ``s = 0`` (then the
        energy along the line increases from ``h = 0`` on).
    has_root : ndarray of bool
    """
    A, B, K = np.broadcast_arrays(*(np.asarray(x, float) for x in (A, B, K)))
    shape = A.shape
    A, B, K = (np.ravel(v) for v in (A, B, K))
    with np.errstate(divide="ignore"):
        has_root = _balance_residual(0.0, A, B, K) < 0.0
    q = 4.0 / (K * K)
    lo = np.maximum(q - np.maximum(A, B), 0.0)
    hi = np.maximum(q - np.minimum(A, B), 0.0)
    x = np.where((lo == 0.0) & (np.minimum(A, B) == 0.0), 1e-12 * hi, lo)
    x = np.where(has_root, x, 0.0)
    active = has_root.copy()
    for _ in range(200):
        if not active.any():
            break
        xa, Aa, Ba = x[active], A[active], B[active]
        ua, ub = 1.0 / np.sqrt(xa + Aa), 1.0 / np.sqrt(xa + Ba)
        f = K[active] - ua - ub
        df = 0.5 * (ua ** 3 + ub ** 3)
        step = np.where(f < 0.0, -f / df, 0.0)            # f >= 0 only at the root (rounding)
        xn = np.minimum(xa + step, hi[active])
        x[active] = xn
        still = step > ROOT_XRTOL * np.maximum(xn, 1e-300)
        idx = np.flatnonzero(active)
        active[idx[~still]] = False
    return x.reshape(shape), has_root.reshape(shape)


def golden_section_min(fun, lo, hi, iters=60):
    """Elementwise minimiser of unimodal ``fun`` on brackets ``[lo, hi]`` (golden section).

    Each iteration shrinks every bracket by 0.618 and evaluates ``fun`` once
    (the interior point kept from the previous bracket is reused); 60
    iterations reach the rounding level of any bracket.  Returns the
    midpoints of the final brackets.
    """
    g = (np.sqrt(5.0) - 1.0) / 2.0
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iters):
        left = f1 < f2                                   # the minimum is in [lo, x2]: x1 becomes the new x2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        new = np.where(left, hi - g * (hi - lo), lo + g * (hi - lo))
        fn = fun(new)
        x1, x2 = np.where(left, new, x2), np.where(left, x1, new)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    return 0.5 * (lo + hi)
