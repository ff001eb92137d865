"""Benchmark of the inverse-design solvers against the paper-style baseline.

    python bench/bench_design.py [--quick]

For each problem, in the same run: the project's solver (median of repeated
runs) and ``method="baseline"`` (SLSQP on the paper's formulation, median of
fewer runs), the time ratio and each one's error:

- non-developable / developable surfaces: largest ring distance to the target
  generator, relative to the largest radius, and (developable) the largest
  angle-sum defect of (3.9);
- energy targets: largest relative error of the barriers.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from cko import solve


def timed(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return out, statistics.median(times)


def surface_error(r):
    t = r.tessellation
    ring = r.fit["max_ring_error"] / float(np.max(t.radii))
    dev = float(np.ptp(t.units.alpha + t.beta)) if r.spec["developable"] else 0.0
    return max(ring, dev)


def energy_error(r):
    t = r.tessellation
    target = np.array([x["barrier"] for x in r.spec["targets"]])
    return float(np.max(np.abs(t.barrier - target) / target))


PROBLEMS = [
    ("non-developable hyperboloid (fig 8a), m=6, n=10", {"name": "f8a", "kind": "surface", "n": 10, "layers": 6,
     "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}}, surface_error),
    ("developable hyperboloid (fig 10a), m=6, n=10", {"name": "f10a", "kind": "surface", "n": 10, "layers": 6,
     "developable": True, "surface": {"radius": "54/(z + 6)", "z": [0, 12]}}, surface_error),
    ("developable cone (fig 10c), m=6, n=10", {"name": "f10c", "kind": "surface", "n": 10, "layers": 6,
     "developable": True, "surface": {"radius": "(18 - z)/2", "z": [0, 12]}}, surface_error),
    ("energy, one layer (fig 11a), n=10", {"name": "f11", "kind": "energy", "n": 10,
     "targets": [{"h1": 0.8, "h2": 0.2, "barrier": 1e-3}]}, energy_error),
    ("energy, bilayer (fig 12a), n=10", {"name": "f12", "kind": "energy", "n": 10,
     "targets": [{"h1": 0.6, "h2": 0.0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0.0, "barrier": 5e-4}]}, energy_error),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    fast_rep, base_rep = (5, 1) if args.quick else (21, 3)
    print("solver time = solver.seconds (medians); full = cko.solve incl. spec, surface, checks, fit")
    print(f"{'problem':<48s} {'ours':>9s} {'(full)':>9s} {'error':>8s} {'baseline':>9s} {'error':>8s} {'ratio':>7s}")
    for label, spec, err in PROBLEMS:
        runs = [solve(spec) for _ in range(fast_rep)]
        t_full = timed(lambda: solve(spec), fast_rep)[1]
        t_ours = statistics.median(r.solver["seconds"] for r in runs)
        bases = [solve(spec, method="baseline") for _ in range(base_rep)]
        t_base = statistics.median(r.solver["seconds"] for r in bases)
        print(f"{label:<48s} {t_ours * 1e3:7.2f}ms {t_full * 1e3:7.1f}ms {err(runs[0]):8.1e} "
              f"{t_base * 1e3:7.0f}ms {err(bases[0]):8.1e} {t_base / t_ours:6.0f}x")
    for m in (6, 100):
        spec = {"name": "nd", "kind": "surface", "n": 10, "layers": m, "surface": {"radius": "3*sqrt(1 + 3*z**2/25)",
                "z": [-5, 5]}}
        from cko.design.nondevelopable import solve_nondevelopable
        from cko.surface import TargetSurface
        surf = TargetSurface.from_spec(spec["surface"])
        _, t = timed(lambda: solve_nondevelopable(surf, 10, m), 51)
        print(f"non-developable solver alone (no checks), m={m}: {t * 1e3:.3f} ms per design")
    spec = {"name": "c100", "kind": "surface", "n": 10, "layers": 100, "developable": True,
            "surface": {"radius": "(18 - z)/2", "z": [0, 12]}}
    r, t = timed(lambda: solve(spec), 1 if args.quick else 3)
    print(f"developable cone, m=100: {t:.2f} s, error {surface_error(r):.1e}, checks passed: {r.passed}")


if __name__ == "__main__":
    main()
