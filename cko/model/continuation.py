"""Pseudo-arclength continuation of a plane curve ``F(x) = 0``.

Used for the quasi-static paths of a unit (tension: ``dU/dphi = 0``; torsion:
the axial balance (2.9)).  Tangent predictor, Newton corrector on
``[F(x) = 0, t . (x - x_pred) = 0]``, and step control: the step halves when
the corrector needs more than a few iterations or the tangent turns by more
than ``max_turn``, and grows by 1.5 after easy steps.  The curve is followed
until it leaves the box ``lo <= x <= hi`` (the end point is placed on the box
edge) or closes on itself.
"""

from __future__ import annotations

import numpy as np

from ..tolerances import CONTINUATION_EXIT_RTOL, CONTINUATION_STEP_RTOL, CONTINUATION_TOL

__all__ = ["trace_curve"]


def _tangent(grad, prev=None):
    t = np.array([-grad[1], grad[0]])
    norm = np.hypot(*t)
    if norm == 0.0:
        return None
    t /= norm
    if prev is not None and t @ prev < 0:
        t = -t
    return t


def _correct(fun, y, t, yp, fscale, iters=8):
    """Newton on [F = 0, t.(y - yp) = 0] from ``yp``; returns (y, iterations) or (None, k)."""
    y = yp.copy()
    for k in range(1, iters + 1):
        f, g = fun(y)
        J = np.array([g, t])
        r = np.array([f, t @ (y - yp)])
        try:
            dy = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return None, k
        y = y + dy
        if (np.hypot(*dy) <= CONTINUATION_STEP_RTOL * (1.0 + np.hypot(*y))
                and abs(fun(y)[0]) <= CONTINUATION_TOL * fscale):
            return y, k
    f, _ = fun(y)
    return (y, iters) if abs(f) <= CONTINUATION_TOL * fscale * 1e3 else (None, iters)


def _exit_point(fun, y, t, step, lo, hi, fscale):
    """Point of the curve on the edge of the box, between ``y`` (inside) and the
    corrected point at arclength ``step`` (outside): bisection on the predictor
    step, each trial corrected onto the curve."""
    def outside(s):
        z, _ = _correct(fun, y, t, y + s * t, fscale)
        if z is None:
            return None, True
        return z, bool(np.any(z < lo) or np.any(z > hi))

    a, b = 0.0, step
    z_in = y
    for _ in range(60):
        m = 0.5 * (a + b)
        z, out = outside(m)
        if out:
            b = m
        else:
            a, z_in = m, z
        if b - a <= CONTINUATION_EXIT_RTOL * step:
            break
    return np.clip(z_in, lo, hi)


def trace_curve(fun, start, lo, hi, *, step=0.02, min_step=1e-6, max_step=0.1,
                max_turn=0.2, max_points=20_000, fscale=1.0, directions=(1, -1)):
    """Trace the branch of ``F = 0`` through ``start`` in both directions.

    Parameters
    ----------
    fun : callable
        ``fun(y) -> (F, gradF)`` with ``y`` of shape (2,) in scaled coordinates.
    start : (2,) array_like
        A point on or near the curve (it is first moved onto it by Newton).
    lo, hi : (2,) array_like
        The box of the domain.
    step, min_step, max_step : float
        Initial, smallest and largest arclength steps (scaled coordinates).
    max_turn : float
        Largest tangent turn per step (radians).
    fscale : float
        Scale of ``F`` for the convergence test.

    Returns
    -------
    (m, 2) ndarray
        Points along the branch, ordered from one end to the other.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    y0 = np.asarray(start, float)
    for _ in range(30):                     # put the start on the curve (minimum-norm Newton)
        f, g = fun(y0)
        gg = g @ g
        if abs(f) <= CONTINUATION_TOL * fscale or gg == 0.0:
            break
        y0 = np.clip(y0 - f * g / gg, lo, hi)
    f, g = fun(y0)
    t0 = _tangent(g)
    if t0 is None:
        return y0[None, :]
    halves = []
    for direction in directions:
        pts = [y0]
        y, t, h = y0, direction * t0, step
        while len(pts) < max_points:
            yp = y + h * t
            ynew, iters = _correct(fun, y, t, yp, fscale)
            tnew = None if ynew is None else _tangent(fun(ynew)[1], t)
            if ynew is None or tnew is None or np.arccos(np.clip(tnew @ t, -1, 1)) > max_turn:
                h *= 0.5
                if h < min_step:
                    break
                continue
            if np.any(ynew < lo) or np.any(ynew > hi):
                pts.append(_exit_point(fun, y, t, h, lo, hi, fscale))
                break
            pts.append(ynew)
            if len(pts) > 10 and np.hypot(*(ynew - y0)) < 0.5 * h and direction == directions[0]:
                pts.append(y0)       # closed loop: one direction is enough
                return np.array(pts)
            y, t = ynew, tnew
            if iters <= 2:
                h = min(1.5 * h, max_step)
        halves.append(np.array(pts))
    if len(halves) == 1:
        return halves[0]
    return np.concatenate([halves[1][::-1], halves[0][1:]])
