"""Benchmark suite: unit analysis by closed forms and continuation against dense grids.

A generic approach samples ``Ubar(h, phi)`` (2.2) on a ``k x k`` grid over
the domain ``0 <= h <= 1.1 max(c, d)``, ``0 <= phi <= phi_s``, takes the
grid's local minima as stable states, the lowest level at which the two
minima's basins connect (sub-level sets, 8-connected) as the barrier, and
each row's minimum over ``phi`` as the tension path.  ``cko`` uses the
closed forms of section 2 (:func:`cko.analyze_unit`) and the
pseudo-arclength continuation of :func:`cko.tension_paths`.

Errors are measured against references polished in extended precision
(``np.longdouble``) from the equations themselves:

- states: largest distance in ``(h / c, phi)`` of a reference zero-energy
  state of (2.13) to the nearest state found (a state missed counts as the
  distance to the nearest one found);
- barrier: relative error against ``Ubar(h0, phi0)`` with ``h0`` the root
  of (2.9) at ``phi0 = pi/2 - pi/n`` (2.12);
- tension path: largest first-order distance ``|dU/dphi| / |grad dU/dphi|``
  of the path's points to the curve ``dU/dphi = 0``, in ``(h / c, phi)``.
"""

from __future__ import annotations

import os

import numpy as np

from ..model.analysis import analyze_unit
from ..model.phase import phase_diagram
from ..model.states import stable_states
from ..model.unit import is_valid_unit
from ..model.energy import energy_bar, energy_gradient, energy_hessian
from ..model.landscape import energy_surface, grid_local_minima, tension_paths
from ..model.unit import Units
from .records import Record, Section, median_time
from .plots import loglog_plot

__all__ = ["units_section", "UNIT_PROBLEMS", "grid_analysis", "reference_analysis"]

#: (label, (n, a, b, c, beta)): bistable units with two zero-energy states.
UNIT_PROBLEMS = [
    ("figure 5 unit (n 6, a 1, b 2, c 5, beta 1.5)", (6, 1.0, 2.0, 5.0, 1.5)),
    ("close states, lambda 0.98 (n 10, a 1, b 1.1, c 3, beta 1.92327)", (10, 1.0, 1.1, 3.0, 1.923274239900712)),
]

STATE_ERROR = "largest distance in (h/c, phi [rad]) of a reference zero-energy state to the nearest state found"
BARRIER_ERROR = "relative error of the barrier Ubar(h0, phi0) (dimensionless U/(EA c))"
PATH_ERROR = "largest first-order distance in (h/c, phi [rad]) of path points to the curve dU/dphi = 0"


def _ld_pi():
    return np.longdouble(np.pi) + np.longdouble(1.2246467991473532e-16)      # pi to ~1e-19


def reference_analysis(args):
    """Zero-energy states of (2.13) and the barrier ``Ubar(h0, phi0)``, Newton-polished in ``np.longdouble``.

    Started from :func:`cko.analyze_unit`'s answer (the polishing converges
    quadratically in extended precision, so the reference is independent of
    the closed forms' rounding).

    Returns
    -------
    states : ndarray, shape (k, 2)
        ``(h / c, phi)`` of every zero-energy state.
    barrier : float
    """
    n, a, b, c, beta = (np.longdouble(x) for x in args)
    pi = _ld_pi()
    s = np.sin(pi / n)
    R, r = b / (2 * s), a / (2 * s)
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))

    def lengths(h, p):
        base = h * h + r * r + R * R
        return np.sqrt(base - 2 * r * R * np.cos(p)), np.sqrt(base - 2 * r * R * np.cos(p + 2 * pi / n))

    res = analyze_unit(*args)
    states = []
    for st in res.stable_states:
        h, p = np.longdouble(st.h), np.longdouble(st.phi)
        for _ in range(10):
            f0 = h * h + r * r + R * R - 2 * r * R * np.cos(p) - c * c
            f1 = h * h + r * r + R * R - 2 * r * R * np.cos(p + 2 * pi / n) - d * d
            j00, j01, j10, j11 = 2 * h, 2 * r * R * np.sin(p), 2 * h, 2 * r * R * np.sin(p + 2 * pi / n)
            det = j00 * j11 - j01 * j10
            h, p = h - (f0 * j11 - f1 * j01) / det, p - (j00 * f1 - j10 * f0) / det
        states.append((float(h / c), float(p)))
    phi0 = pi / 2 - pi / n
    h0 = np.longdouble(res.saddle.h)
    for _ in range(10):                                   # (2.9) at phi0, Newton in h
        ct, dt = lengths(h0, phi0)
        g = 1 / c - 1 / ct + 1 / d - 1 / dt
        gh = h0 * (1 / ct ** 3 + 1 / dt ** 3)
        h0 = h0 - g / gh
    ct, dt = lengths(h0, phi0)
    barrier = n / 2 * ((ct - c) ** 2 / c ** 2 + (dt - d) ** 2 / (c * d))
    return np.array(states), float(barrier)


def _grid_barrier(E, i1, i2):
    """Lowest level at which grid minima ``i1``, ``i2`` (flat indices) are joined by
    8-connected samples at or below it: bisection on the level, ~60 labellings."""
    from scipy import ndimage

    lo, hi = max(E.flat[i1], E.flat[i2]), float(np.max(E))
    structure = np.ones((3, 3), bool)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lab, _ = ndimage.label(E <= mid, structure=structure)
        if lab.flat[i1] == lab.flat[i2]:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-14 * hi:
            break
    return hi


def grid_analysis(args, k):
    """The generic baseline: stable states and barrier from a ``k x k`` grid of ``Ubar``.

    Returns
    -------
    states : ndarray, shape (j, 2)
        ``(h / c, phi)`` of the grid's local minima (lowest ``j`` first).
    barrier : float or None
        Sub-level connection level of the two lowest minima above the higher
        one's energy; ``None`` with fewer than two minima.
    """
    u = Units(*args)
    surf = energy_surface(u, k, k)
    E = surf.energy
    idx = np.flatnonzero(grid_local_minima(E))
    idx = idx[np.argsort(E.flat[idx])]
    ih, ip = np.unravel_index(idx, E.shape)
    states = np.c_[surf.h[ih] / args[3], surf.phi[ip]]
    if len(idx) < 2:
        return states, None
    # the two lowest minima of distinct basins: drop plateau neighbours of the first
    first = states[0]
    far = np.flatnonzero(np.hypot(*(states - first).T) > 3.0 / k)
    if not len(far):
        return states[:1], None
    j = far[0]
    return states, _grid_barrier(E, idx[0], idx[j]) - max(E.flat[idx[0]], E.flat[idx[j]])


def _state_error(found, exact):
    if not len(found):
        return float("inf")
    return float(max(np.min(np.hypot(*(found - e).T)) for e in exact))


def _tension_distance(u, h, phi):
    """First-order distance of points to ``dU/dphi = 0`` in ``(h/c, phi)``."""
    c = float(u.c)
    _, gp = energy_gradient(u, h, phi)
    _, hp, pp = energy_hessian(u, h, phi)
    return np.abs(gp) / np.hypot(hp * c, pp)


def _grid_tension_path(u, k):
    """Each grid row's minimum over ``phi`` (the generic tension path)."""
    surf = energy_surface(u, k, k)
    j = np.argmin(surf.energy, axis=1)
    return surf.h, surf.phi[j]


def random_units(N, seed=0):
    """``N`` random valid units: ``n`` in 3..60, lengths over six decades, angles in (0.02, pi - 0.02)."""
    rng = np.random.default_rng(seed)
    out, total = [], 0
    while total < N:
        n = rng.integers(3, 61, 2 * N)
        b = 10.0 ** rng.uniform(-3, 3, 2 * N)
        c = b * 10.0 ** rng.uniform(-1.3, 1.3, 2 * N)
        beta = rng.uniform(0.02, np.pi - 0.02, 2 * N)
        alpha = rng.uniform(0.02, np.pi - 0.02, 2 * N)
        a = np.hypot(b - c * np.cos(alpha) - c * np.cos(beta), c * np.sin(alpha) - c * np.sin(beta))
        ok = is_valid_unit(n, a, b, c, beta)
        out.append((n[ok], a[ok], b[ok], c[ok], beta[ok]))
        total += int(ok.sum())
    return Units(*(np.concatenate(x)[:N] for x in zip(*out)))


THROUGHPUT_ERROR = "largest Ubar (2.2) of the zero-energy states found (dimensionless; exact: 0)"


def _throughput_records(quick, say):
    """Vectorised analysis of many units, and the 1000 x 1000 phase diagram of figure 4."""
    records = []
    N = 10_000 if quick else 100_000
    say(f"units: stable states of {N:,d} random units")
    units = random_units(N)
    stable_states(units[:100])                                    # warm-up
    s, t, runs = median_time(lambda: stable_states(units), 2 if quick else 5)
    zero = s.kind == 0
    energies = energy_bar(units.expand(), np.where(zero, s.h, 0.0), np.where(zero, s.phi, 0.0))
    resid = float(np.max(energies[zero])) if zero.any() else None
    records.append(Record("units", f"{N:,d} random valid units (n 3..60, six decades of lengths)",
                          "cko: stable_states, vectorised", {"units": N}, t, runs, resid, THROUGHPUT_ERROR,
                          {"quantity": "throughput", "units_per_second": N / t,
                           "zero_energy_states": int(zero.sum())}))
    k = 200 if quick else 1000
    say(f"units: phase diagram {k} x {k}")
    c = np.linspace(0.01, 8.0, k)
    beta = np.linspace(1e-3, np.pi - 1e-3, k)
    pd, t, runs = median_time(lambda: phase_diagram(6, 1.0, 2.0, c, beta), 1 if quick else 3)
    records.append(Record("units", f"phase diagram of figure 4 (a 1, b 2, n 6), {k} x {k} (c, beta)",
                          "cko: phase_diagram", {"grid": k}, t, runs, None, "", {
                              "quantity": "phase diagram", "valid_cells": int(np.count_nonzero(pd.phase)),
                              "cells_per_second": k * k / t}))
    return records


def units_section(out_dir, quick=False, progress=None):
    """Closed forms and continuation against dense grids: error against time.

    Parameters
    ----------
    out_dir : path
        Where the plots are written.
    quick : bool
        Grids up to 401 x 401 (full: 1601 x 1601) and fewer repeats (for CI).

    Returns
    -------
    Section
    """
    say = progress or (lambda msg: None)
    grids = (51, 101, 201, 401) if quick else (51, 101, 201, 401, 801, 1601)
    repeat_fast, repeat_grid = (5, 1) if quick else (21, 3)
    records = []
    for label, args in UNIT_PROBLEMS:
        say(f"units: {label}")
        exact, barrier = reference_analysis(args)
        grid_analysis(args, 21)                        # warm-up: imports outside the timings
        res, t, runs = median_time(lambda: analyze_unit(*args), repeat_fast)
        found = np.array([(s.h / args[3], s.phi) for s in res.stable_states])
        sizes = {"n": args[0]}
        records.append(Record("units", label, "cko: closed forms (analyze_unit)", sizes, t, runs,
                              _state_error(found, exact), STATE_ERROR, {"quantity": "states"}))
        records.append(Record("units", label, "cko: closed forms (analyze_unit)", sizes, t, runs,
                              abs(res.barrier - barrier) / barrier, BARRIER_ERROR, {"quantity": "barrier"}))
        for k in grids:
            (states, gb), t, runs = median_time(lambda: grid_analysis(args, k), repeat_grid)
            records.append(Record("units", label, "baseline: dense grid", {**sizes, "grid": k}, t, runs,
                                  _state_error(states, exact), STATE_ERROR,
                                  {"quantity": "states", "minima_found": int(len(states))}))
            records.append(Record("units", label, "baseline: dense grid", {**sizes, "grid": k}, t, runs,
                                  None if gb is None else abs(gb - barrier) / barrier, BARRIER_ERROR,
                                  {"quantity": "barrier"}))
        u = Units(*args)
        paths, t, runs = median_time(lambda: tension_paths(u), max(3, repeat_fast // 3))
        err = max(float(np.max(_tension_distance(u, p.h, p.phi))) for p in paths)
        records.append(Record("units", label, "cko: continuation (tension_paths)", sizes, t, runs, err, PATH_ERROR,
                              {"quantity": "tension path", "points": int(sum(len(p.h) for p in paths))}))
        for k in grids:
            (h, phi), t, runs = median_time(lambda: _grid_tension_path(u, k), repeat_grid)
            inside = (h > 0) & (phi > 0) & (phi < float(u.phi_s))        # interior: on the curve
            err = float(np.max(_tension_distance(u, h[inside], phi[inside])))
            records.append(Record("units", label, "baseline: grid row minima", {**sizes, "grid": k}, t, runs, err,
                                  PATH_ERROR, {"quantity": "tension path"}))
    records += _throughput_records(quick, say)
    figures = [_plot(records, out_dir)]
    return Section("Unit analysis: closed forms and continuation against dense grids", records,
                   _markdown(records, figures), figures, _headlines(records))


def _headlines(records):
    from .tables import fmt

    out = []
    label = UNIT_PROBLEMS[0][0]
    for quantity, target in (("barrier", 1e-2), ("states", 1e-2)):
        ours = next(r for r in records if r.problem == label and r.extra.get("quantity") == quantity
                    and r.method.startswith("cko"))
        grid = sorted((r for r in records if r.problem == label and r.extra.get("quantity") == quantity
                       and not r.method.startswith("cko")), key=lambda r: r.sizes["grid"])
        hit = next((r for r in grid if r.error is not None and r.error <= target), None)
        finest = grid[-1]
        text = (f"Unit analysis ({label}), {quantity}: closed forms {fmt(ours.error)} error in "
                f"{fmt(ours.seconds * 1e3)} ms; ")
        if hit is not None:
            text += (f"a dense grid needs {hit.sizes['grid']} x {hit.sizes['grid']} for {fmt(target)} "
                     f"({fmt(hit.seconds * 1e3)} ms, {fmt(hit.seconds / ours.seconds)}x the time), ")
        else:
            text += f"no grid of the sweep reaches {fmt(target)}; "
        if finest is not hit:
            text += (f"and the finest, {finest.sizes['grid']} x {finest.sizes['grid']}, is still "
                     f"{fmt(finest.error)} off ({fmt(finest.seconds / ours.seconds)}x the time).")
        else:
            text = text.rstrip(", ") + "."
        out.append(text)
    return out


def _plot(records, out_dir):
    series = []
    for quantity in ("states", "barrier", "tension path"):
        for label, _ in UNIT_PROBLEMS[:1]:
            for method in sorted({r.method for r in records if r.extra.get("quantity") == quantity}):
                rs = [r for r in records if r.problem == label and r.method == method
                      and r.extra.get("quantity") == quantity and r.error is not None]
                if rs:
                    series.append((f"{quantity}: {method}", [r.seconds for r in rs], [r.error for r in rs],
                                   "o-" if "grid" in method else "*"))
    path = os.path.join(out_dir, "units_error_vs_time.png")
    loglog_plot(path, series, "seconds per unit (median)", "error (see definitions)",
                f"Unit analysis, {UNIT_PROBLEMS[0][0]}: error against time")
    return path


def _markdown(records, figures):
    from .tables import fmt, md_table

    lines = ["## Unit analysis: closed forms and continuation against dense grids", "",
             "Baseline: `Ubar` (2.2) sampled on a k x k grid over the domain; local minima as states, the "
             "sub-level connection level of the two lowest minima as the barrier, each row's minimum over phi "
             "as the tension path.  cko: the closed forms of section 2 and pseudo-arclength continuation.",
             "", "Errors: states — " + STATE_ERROR + "; barrier — " + BARRIER_ERROR + "; tension path — "
             + PATH_ERROR + ".  References are polished in extended precision.", ""]
    for label, _ in UNIT_PROBLEMS:
        rows = []
        for quantity in ("states", "barrier", "tension path"):
            ours = [r for r in records if r.problem == label and r.extra.get("quantity") == quantity
                    and r.method.startswith("cko")]
            grid = [r for r in records if r.problem == label and r.extra.get("quantity") == quantity
                    and not r.method.startswith("cko")]
            for r in ours + grid:
                speed = "" if r.method.startswith("cko") else fmt(r.seconds / ours[0].seconds) + "x"
                rows.append([quantity, r.method + (f" {r.sizes['grid']} x {r.sizes['grid']}" if "grid" in r.sizes
                                                   else ""), fmt(r.seconds * 1e3), fmt(r.error), speed])
        lines += [f"### {label}", "", md_table(["quantity", "method", "ms (median)", "error",
                                                "time / cko's"], rows), ""]
    lines += [f"![unit analysis error against time]({os.path.basename(figures[0])})", ""]
    rows = []
    for r in records:
        if r.extra.get("quantity") == "throughput":
            rows.append([r.problem, r.method, fmt(r.seconds), f"{fmt(r.extra['units_per_second'])} units/s",
                         f"{fmt(r.error)} (largest Ubar of {fmt(r.extra['zero_energy_states'])} zero-energy states)"])
        elif r.extra.get("quantity") == "phase diagram":
            rows.append([r.problem, r.method, fmt(r.seconds), f"{fmt(r.extra['cells_per_second'])} cells/s",
                         f"{fmt(r.extra['valid_cells'])} valid cells classified"])
    lines += ["### Many units at once", "", md_table(["problem", "method", "seconds (median)", "rate", "check"],
                                                    rows), ""]
    return "\n".join(lines)
