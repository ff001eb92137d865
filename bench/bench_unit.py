"""Benchmark of the unit model (issue: core).  Not a test: run it by hand.

    python bench/bench_unit.py [--quick] [--json PATH]

Measures, on this machine, medians of repeated runs:

1. stable-state analysis throughput (``cko.stable_states`` on arrays of random
   valid units), in units per second;
2. a 1000 x 1000 phase diagram over (c, beta) (figure 4, a = 1, b = 2, n = 6);
3. speed against error for one unit: the closed forms against the brute force
   that a generic approach would use (dense (h, phi) grid + local polishing),
   the error being the largest distance of the states found to the closed form.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))

from cko import Units, analyze_unit, energy_bar, is_valid_unit, phase_diagram, stable_states  # noqa: E402
from common import grid_local_minima  # noqa: E402  (the test-suite's grid baseline)


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), times


def random_units(N, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    total = 0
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
    cols = [np.concatenate(x)[:N] for x in zip(*out)]
    return Units(*cols)


def grid_states(args, k):
    """Generic baseline: grid minima on k x k, no closed forms."""
    u = Units(*args)
    hmax = 1.05 * max(args[3], float(u.d))
    H, P = np.meshgrid(np.linspace(0, hmax, k), np.linspace(0, float(u.phi_s), k), indexing="ij")
    m = grid_local_minima(energy_bar(u, H, P))
    return np.c_[H[m], P[m]]


def reference_states(args):
    """Zero-energy states of (2.13) by Newton in np.longdouble from the closed form."""
    n, a, b, c, beta = (np.longdouble(x) for x in args)
    pi = np.longdouble(np.pi) + np.longdouble(1.2246467991473532e-16)   # pi to ~1e-19
    s = np.sin(pi / n)
    R, r = b / (2 * s), a / (2 * s)
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))
    out = []
    for st in analyze_unit(*args).stable_states:
        h, p = np.longdouble(st.h), np.longdouble(st.phi)
        for _ in range(8):
            f = np.array([h * h + r * r + R * R - 2 * r * R * np.cos(p) - c * c,
                          h * h + r * r + R * R - 2 * r * R * np.cos(p + 2 * pi / n) - d * d])
            J = np.array([[2 * h, 2 * r * R * np.sin(p)], [2 * h, 2 * r * R * np.sin(p + 2 * pi / n)]])
            det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
            dh = (f[0] * J[1, 1] - f[1] * J[0, 1]) / det
            dp = (J[0, 0] * f[1] - J[1, 0] * f[0]) / det
            h, p = h - dh, p - dp
        out.append((float(h / c), float(p)))
    return np.array(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args()
    repeat = 3 if args.quick else 5
    report = {"machine": {"python": platform.python_version(), "numpy": np.__version__,
                          "cpu": platform.processor() or platform.machine(), "cores": os.cpu_count()}}

    print(f"machine: {report['machine']}")
    print("\n1. stable-state analysis (cko.stable_states, vectorised)")
    for N in ((10_000, 100_000) if args.quick else (10_000, 100_000, 1_000_000)):
        units = random_units(N)
        stable_states(units[:1000])                       # warm-up
        med, times = median_time(lambda: stable_states(units), repeat)
        rate = N / med
        report[f"states_{N}"] = {"units": N, "median_s": med, "units_per_s": rate, "runs_s": times}
        print(f"   {N:>9,d} units: median {med:.3f} s over {repeat} runs -> {rate:,.0f} units/s")

    print("\n2. phase diagram 1000 x 1000 (figure 4: a = 1, b = 2, n = 6, c in [0.01, 8], beta in (0, pi))")
    c = np.linspace(0.01, 8.0, 1000)
    beta = np.linspace(1e-3, np.pi - 1e-3, 1000)
    med, times = median_time(lambda: phase_diagram(6, 1.0, 2.0, c, beta), max(2, repeat - 2))
    pd = phase_diagram(6, 1.0, 2.0, c, beta)
    valid = int(np.count_nonzero(pd.phase))
    report["phase_diagram_1000x1000"] = {"median_s": med, "runs_s": times, "valid_cells": valid}
    print(f"   median {med:.2f} s ({valid:,d} valid cells of 1,000,000 analysed)")

    print("\n3. speed against error, figure-5 unit (error: largest distance in (h/c, phi) of a")
    print("   zero-energy state to the root of (2.13) polished in extended precision)")
    fig5 = (6, 1.0, 2.0, 5.0, 1.5)
    exact = reference_states(fig5)
    found = np.array([(s.h / 5.0, s.phi) for s in analyze_unit(*fig5).stable_states])
    err_closed = max(np.min(np.hypot(*(found - e).T)) for e in exact)
    med, _ = median_time(lambda: analyze_unit(*fig5), 20)
    rows = [("closed forms (analyze_unit)", med, err_closed)]
    med, _ = median_time(lambda: stable_states(Units(*fig5)), 20)
    rows.append(("closed forms (stable_states)", med, err_closed))
    for k in (101, 301, 1001, 3001):
        t, _ = median_time(lambda: grid_states(fig5, k), 3)
        pts = grid_states(fig5, k)
        pts[:, 0] /= 5.0
        err = max(np.min(np.hypot(*(pts - e).T)) for e in exact)
        rows.append((f"dense grid {k} x {k}", t, err))
    report["speed_vs_error"] = [{"method": m, "seconds": t, "error": e} for m, t, e in rows]
    for m, t, e in rows:
        print(f"   {m:<30s} {t * 1e3:9.3f} ms per unit   error {e:.2e}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
