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

from .tolerances import CONTINUATION_TOL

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
        if np.hypot(*dy) <= 1e-13 * (1.0 + np.hypot(*y)) and abs(fun(y)[0]) <= CONTINUATION_TOL * fscale:
            return y, k
    f, _ = fun(y)
    return (y, iters) if abs(f) <= CONTINUATION_TOL * fscale * 1e3 else (None, iters)


def _clip_to_box(fun, y_in, y_out, lo, hi, fscale):
    """Point where the chord ``y_in -> y_out`` leaves the box, corrected onto the curve
    along that box edge (1-D Newton on the edge)."""
    s_exit, axis, value = 1.0, None, None
    d = y_out - y_in
    for i in range(2):
        for bound in (lo[i], hi[i]):
            if d[i] != 0:
                s = (bound - y_in[i]) / d[i]
                if 0.0 <= s < s_exit:
                    s_exit, axis, value = s, i, bound
    y = y_in + s_exit * d
    if axis is None:
        return y
    free = 1 - axis
    for _ in range(20):
        f, g = fun(y)
        if g[free] == 0 or abs(f) <= CONTINUATION_TOL * fscale:
            break
        y[free] -= f / g[free]
    y[axis] = value
    return np.clip(y, lo, hi)


def trace_curve(fun, start, lo, hi, *, step=0.02, min_step=1e-6, max_step=0.1,
                max_turn=0.2, max_points=20_000, fscale=1.0, directions=(1, -1)):
    """Trace the branch of ``F = 0`` through ``start`` in both directions.

    Parameters
    ----------
    fun : callable
        ``fun(y) -> (F, gradF)`` with ``y`` of shape (2,) in scaled coordinates.
    start : (2,) array_like
        A point on (or near) the curve.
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
    t0 = None
    y0 = np.asarray(start, float)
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
                pts.append(_clip_to_box(fun, y, ynew, lo, hi, fscale))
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
