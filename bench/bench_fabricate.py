"""Benchmark of fabrication: seconds per output type against design size m x n.

    python bench/bench_fabricate.py [--quick] [--repeat K]

Designs: the figure 8(a) hyperboloid R(z) = 3 sqrt(1 + 3 z^2 / 25) solved
non-developably with m layers of n cells (a strip per layer), and the
figure 10(a) hyperboloid solved developably (one sheet).  For each size, the
median over ``--repeat`` runs of every step of ``cko.fabricate_design``
(crease pattern, DXF with line and perforated creases, FOLD, previews, each
solid mode), all verifications included, and the total of one default
``cko fabricate`` (line creases, shell solid for non-developable designs).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time

import numpy as np

from cko import solve
from cko.crease_pattern import crease_pattern
from cko.dxf import DxfOptions, write_dxf
from cko.fabricate import FabricationOptions, fabricate_design
from cko.fold import fold_document, write_fold
from cko.mesh import facet_mesh
from cko.preview import plot_model, plot_pattern

SIZES = [(6, 10), (10, 20), (20, 40)]


def spec(m, n, developable):
    if developable:
        return {"name": "f10a", "kind": "surface", "n": n, "layers": m, "developable": True,
                "surface": {"radius": "54/(z + 6)", "z": [0, 12]}}
    return {"name": "f8a", "kind": "surface", "n": n, "layers": m,
            "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}}


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_size(m, n, developable, repeat, solids, out):
    from cko.solid import SolidOptions, make_solid

    from cko.errors import FabricationError
    from cko.solid import resolve_options

    t = solve(spec(m, n, developable)).tessellation
    mesh = facet_mesh(t)
    scale = 5.0
    for scale in (5.0, 10.0, 20.0, 40.0, 80.0):      # the smallest scale at which every solid mode fits
        try:
            [resolve_options(mesh, scale_mm=scale, options=SolidOptions(mode=mode)) for mode in solids]
            break
        except FabricationError:
            continue
    sheet = (4000.0, 3000.0)
    rows = {"scale (mm per unit)": scale}
    rows["crease pattern"] = median_time(lambda: crease_pattern(t, scale_mm=scale, sheet_mm=sheet), repeat)
    cp = crease_pattern(t, scale_mm=scale, sheet_mm=sheet)
    for style in ("line", "perforated"):
        opts = DxfOptions(crease=style)
        rows[f"dxf ({style})"] = median_time(
            lambda: [write_dxf(cp, os.path.join(out, f"s{s}.dxf"), sheet=s, options=opts) for s in range(cp.sheets)],
            repeat)
    rows["fold"] = median_time(lambda: write_fold(fold_document(cp, t), os.path.join(out, "p.fold")), repeat)
    rows["previews"] = median_time(lambda: (plot_pattern(cp, os.path.join(out, "p.png")),
                                            plot_model(t, os.path.join(out, "m.png"), scale_mm=scale)), repeat)
    for mode in solids:
        rows[f"solid ({mode})"] = median_time(lambda: make_solid(mesh, scale_mm=scale,
                                                                 options=SolidOptions(mode=mode)), repeat)
    opts = FabricationOptions(scale_mm=scale, sheet_mm=sheet)
    rows["total: default cko fabricate"] = median_time(
        lambda: fabricate_design(t, os.path.join(out, "all"), developable=developable, options=opts), repeat)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="6 x 10 and 10 x 20 only, one run each")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    sizes = SIZES[:2] if args.quick else SIZES
    repeat = 1 if args.quick else args.repeat
    print(f"# fabrication benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {sys.version.split()[0]}, numpy {np.__version__}; medians of {repeat} run(s), seconds")
    with tempfile.TemporaryDirectory() as out:
        for developable in (False, True):
            kind = "developable fig 10a (one sheet)" if developable else "non-developable fig 8a (strips)"
            solids = () if developable else ("shell", "hinged", "truss")
            results = {(m, n): bench_size(m, n, developable, repeat, solids, out) for m, n in sizes}
            steps = list(next(iter(results.values())))
            timed = [step for step in steps if not step.startswith("scale")]
            print(f"\n## {kind}\n")
            print("| step | " + " | ".join(f"{m} x {n}" for m, n in sizes) + " |")
            print("|---|" + "---:|" * len(sizes))
            for step in steps:
                print(f"| {step} | " + " | ".join(f"{results[s][step]:.3g}" for s in sizes) + " |")
            # growth exponent of each step in the number of cells m n
            cells = np.array([m * n for m, n in sizes], float)
            print("\ngrowth with m x n (least-squares exponent of seconds ~ (m n)^k): " + ", ".join(
                f"{step} k = {np.polyfit(np.log(cells), np.log([results[s][step] for s in sizes]), 1)[0]:.2f}"
                for step in timed))


if __name__ == "__main__":
    main()
