"""Vectorised bracketed scalar root finding used by the state solvers.

Every root of the unit model is found inside a bracket that is proven to hold
it (the bracket and its proof are given where the function is called), and
polished by Chandrupatla's method (``scipy.optimize.elementwise.find_root``)
for arrays, or Brent's method for a few scalars; both never leave their
bracket: no blind Newton, no initial guess.
"""

from __future__ import annotations

import numpy as np

from ..tolerances import ROOT_XRTOL

__all__ = ["bracketed_root", "balance_root_sq", "golden_section_min"]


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

    Each iteration shrinks every bracket by 0.618; 60 iterations reach the
    rounding level of any bracket.  Returns the midpoints of the final brackets.
    """
    g = (np.sqrt(5.0) - 1.0) / 2.0
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iters):
        left = f1 < f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = fun(x1), fun(x2)
    return 0.5 * (lo + hi)
