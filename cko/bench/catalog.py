"""A seeded catalog of mixed designs, like the paper's, for throughput benchmarks.

:func:`mixed_catalog` draws ``count`` entries of the four kinds the paper
designs, in proportions and sizes like its figures:

- units (section 2, figures 3-5): ``n`` in 5-8, ``a = 1``, ``b`` in 1.5-2.5,
  ``c`` and ``beta`` around figure 5's; 10 %;
- non-developable surfaces (section 3, figure 8): hyperboloids, sinusoids
  and vases, ``m`` in 3-8 layers of ``n`` in 6-12 cells; 35 %;
- developable surfaces (figure 10): cones, hyperboloids and paraboloids
  scaled from figure 10's, ``m`` in 3-8, ``n`` in 6-12; 25 %;
- energy targets (section 4, figures 11-12): one to three layers, heights
  in 0-0.9 and barriers in 5e-4-4e-3 (c_1 = 1), ``n`` in 6-10; 30 %.

Some draws are infeasible on purpose (a barrier out of reach, a surface no
sheet can make): a real catalog has them and the summary must say why.
The same ``seed`` gives the same catalog on every machine (numpy's PCG64).

Examples
--------
>>> cat = mixed_catalog(20, seed=1)
>>> len(cat["designs"]), sorted({e["kind"] for e in cat["designs"].values()})
(20, ['energy', 'surface', 'unit'])
>>> mixed_catalog(20, seed=1) == cat
True
"""

from __future__ import annotations

import numpy as np

__all__ = ["mixed_catalog", "KIND_SHARES"]

#: Share of each kind of entry (drawn independently per entry).
KIND_SHARES = {"unit": 0.10, "surface": 0.35, "developable": 0.25, "energy": 0.30}


def _unit(rng):
    return {"kind": "unit", "n": int(rng.integers(5, 9)), "a": 1.0, "b": round(float(rng.uniform(1.5, 2.5)), 3),
            "c": round(float(rng.uniform(3.5, 5.5)), 3), "beta": round(float(rng.uniform(1.3, 1.55)), 4)}


def _surface(rng):
    shape = rng.integers(3)
    if shape == 0:                                    # figure 8(a)'s hyperboloid, scaled
        r0, k = rng.uniform(2.5, 3.5), rng.uniform(0.06, 0.16)
        radius = f"{r0:.3f}*sqrt(1 + {k:.3f}*z**2)"
    elif shape == 1:                                  # figure 8(c)'s sinusoid
        amp, w, r0 = rng.uniform(0.5, 2.0), rng.uniform(0.3, 0.7), rng.uniform(4.0, 5.0)
        radius = f"{amp:.3f}*sin(-{w:.3f}*z) + {r0:.3f}"
    else:                                             # a vase
        r0, amp = rng.uniform(3.0, 4.0), rng.uniform(0.3, 0.8)
        radius = f"{r0:.3f} + {amp:.3f}*cos(0.5*z)"
    return {"kind": "surface", "n": int(rng.integers(6, 13)), "layers": int(rng.integers(3, 9)),
            "surface": {"radius": radius, "z": [-5, 5]}}


def _developable(rng):
    shape, s = rng.integers(3), rng.uniform(0.95, 1.25)
    if shape == 0:                                    # figure 10(c)'s cone 2 rho + z = 18
        surface = {"implicit": f"2*rho + z - {18 * s:.3f}", "rho_range": [0.1, 50], "z": [0, 12]}
    elif shape == 1:                                  # figure 10(a)'s hyperboloid (z + 6) rho = 54
        surface = {"implicit": f"(z + 6)*rho - {54 * s:.3f}", "rho_range": [0.1, 50], "z": [0, 12]}
    else:                                             # figure 10(b)'s paraboloid rho^2 + 6 z = 81
        surface = {"implicit": f"rho**2 + 6*z - {81 * s:.3f}", "rho_range": [0.1, 50], "z": [0, 12]}
    return {"kind": "surface", "developable": True, "n": int(rng.integers(6, 13)), "layers": int(rng.integers(3, 9)),
            "surface": surface}


def _energy(rng):
    layers = int(rng.choice([1, 1, 2, 3]))
    if layers == 1:
        h1 = rng.uniform(0.5, 0.9)
        targets = [{"h1": round(float(h1), 3), "h2": round(float(rng.uniform(0.0, h1 - 0.3)), 3),
                    "barrier": float(f"{10 ** rng.uniform(-3.1, np.log10(4e-3)):.2e}")}]
    else:                                             # figure 12: collapsing in order of barrier
        heights = np.sort(rng.uniform(0.4, 0.9, layers))[::-1]
        barriers = np.sort(10 ** rng.uniform(-3.3, np.log10(3e-3), layers))
        targets = [{"h1": round(float(h), 3), "h2": 0, "barrier": float(f"{u:.2e}")} for h, u in zip(heights, barriers)]
    return {"kind": "energy", "n": int(rng.choice([6, 8, 10])), "targets": targets,
            "fabrication": {"scale_mm": 40}}


_DRAW = {"unit": _unit, "surface": _surface, "developable": _developable, "energy": _energy}


def mixed_catalog(count=200, seed=0):
    """A catalog document (``{"defaults", "designs"}``, as in ``config/catalogs/``) of ``count`` mixed entries.

    Parameters
    ----------
    count : int
        Number of entries (>= 1).
    seed : int
        Seed of the draw: the same seed, the same catalog.

    Returns
    -------
    dict
        ``{"defaults": {"fabrication": {"scale_mm": 5}}, "designs": {name: spec}}``; names are
        ``<kind>-<index>`` (``surface-0003``, ``developable-0007``, ...), in draw order.
    """
    count = int(count)
    if count < 1:
        raise ValueError(f"count: need at least 1 entry, got {count}")
    rng = np.random.default_rng(seed)
    kinds, shares = list(KIND_SHARES), np.array(list(KIND_SHARES.values()))
    designs = {}
    for i, kind in enumerate(rng.choice(kinds, size=count, p=shares / shares.sum())):
        designs[f"{kind}-{i:04d}"] = _DRAW[str(kind)](rng)
    return {"defaults": {"fabrication": {"scale_mm": 5}}, "designs": designs}
