"""Benchmark of the 3D-printable solids (cko.fabrication.solid).  Not a test: run it by hand.

    python bench/bench_solid.py [--repeat 3] [--sizes 6x10,10x20,20x40] [--json PATH]

For each design ``m x n`` (layers x cells; non-developable surface designs on
the hyperboloid of figure 8a, ``radius = 3 sqrt(1 + 3 z^2 / 25)``,
``-5 <= z <= 5``) and each mode, the median wall time of ``repeat`` calls
of :func:`cko.fabrication.solid.make_solid` (``time.perf_counter``; booleans, mesh
conversion and every verification check included), with default options.
All modes of a design use one scale: the smallest of 10, 20, 40 mm per
design unit at which the default hinge (0.8 mm gap at 1.2 mm panels) fits,
since the creases of many-cell designs are folded so far that a hinge
needs large facets.

Targets: every mode of 20 x 40 under 20 s; shell of 6 x 10 well under 1 s.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from importlib.metadata import version

import numpy as np
import trimesh

import cko
from cko.errors import FabricationError
from cko.design.mesh import facet_mesh
from cko.fabrication.solid import SOLID_MODES, SolidOptions, make_solid, resolve_options

SURFACE = {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}
SCALES = (10.0, 20.0, 40.0)


def design(m, n):
    spec = {"name": f"bench-{m}x{n}", "kind": "surface", "n": n, "layers": m, "developable": False,
            "surface": SURFACE}
    return facet_mesh(cko.solve(spec).tessellation)


def bench_scale(mesh):
    for scale in SCALES:
        try:
            resolve_options(mesh, scale_mm=scale, options=SolidOptions(mode="hinged"))
            return scale
        except FabricationError:
            continue
    return SCALES[-1]


def run(sizes, repeat):
    rows = []
    for m, n in sizes:
        mesh = design(m, n)
        scale = bench_scale(mesh)
        for mode in SOLID_MODES:
            times, solid = [], None
            for _ in range(repeat):
                t0 = time.perf_counter()
                try:
                    solid = make_solid(mesh, scale_mm=scale, options=SolidOptions(mode=mode))
                except FabricationError as e:        # reported, not timed
                    solid = str(e)
                    break
                times.append(time.perf_counter() - t0)
            if isinstance(solid, str):
                rows.append({"mode": mode, "m": m, "n": n, "scale_mm": scale, "facets": len(mesh.faces),
                             "refused": solid})
                continue
            rows.append({"mode": mode, "m": m, "n": n, "scale_mm": scale, "facets": len(mesh.faces),
                         "triangles": solid.triangles, "seconds": statistics.median(times),
                         "runs": times, "volume_mm3": solid.volume, "genus": solid.genus,
                         "expected_genus": solid.expected_genus,
                         "bar_radius_mm": solid.options.bar_radius_mm if mode == "truss" else None})
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--sizes", default="6x10,10x20,20x40", help="comma-separated m x n (layers x cells)")
    p.add_argument("--json", help="also write the rows here")
    a = p.parse_args(argv)
    sizes = [tuple(int(v) for v in s.split("x")) for s in a.sizes.split(",")]
    print(f"python {platform.python_version()}, numpy {np.__version__}, manifold3d {version('manifold3d')}, "
          f"trimesh {trimesh.__version__}, {platform.machine()}, median of {a.repeat}")
    rows = run(sizes, a.repeat)
    head = f"{'mode':7} {'m':>3} {'n':>3} {'scale':>6} {'facets':>6} {'triangles':>9} {'seconds':>8} " \
           f"{'volume mm^3':>12} {'genus':>6}"
    print(head)
    print("-" * len(head))
    for r in rows:
        if "refused" in r:
            print(f"{r['mode']:7} {r['m']:3d} {r['n']:3d} {r['scale_mm']:6g} {r['facets']:6d}  refused: {r['refused']}")
            continue
        print(f"{r['mode']:7} {r['m']:3d} {r['n']:3d} {r['scale_mm']:6g} {r['facets']:6d} {r['triangles']:9d} "
              f"{r['seconds']:8.3f} {r['volume_mm3']:12.1f} {r['genus']:6d}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
