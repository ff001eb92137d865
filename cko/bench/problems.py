"""The paper's surfaces of revolution as the benchmark suites use them, and their design specs."""

from __future__ import annotations

__all__ = ["FIG8A", "FIG10A", "FIG10C", "FIG12A", "FIG12B", "SNAP_BACK", "surface_spec"]

#: Figure 8(a) hyperboloid ``R(z) = 3 sqrt(1 + 3 z^2 / 25)``, ``-5 <= z <= 5``.
FIG8A = {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}
#: Figure 10(a) hyperboloid ``(z + 6) rho = 54``, written explicitly, ``0 <= z <= 12``.
FIG10A = {"radius": "54/(z + 6)", "z": [0, 12]}
#: Figure 10(c) cone ``2 rho + z = 18``, written explicitly, ``0 <= z <= 12``.
FIG10C = {"radius": "(18 - z)/2", "z": [0, 12]}

#: Figure 12(a): the bilayer, n = 10, collapsing bottom layer first (ascending barrier).
FIG12A = {"name": "fig12a", "kind": "energy", "n": 10,
          "targets": [{"h1": 0.6, "h2": 0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0, "barrier": 5e-4}]}
#: Figure 12(b): the trilayer at n = 8 (at n = 10 its bottom layer's barrier is out of reach).
FIG12B = {"name": "fig12b", "kind": "energy", "n": 8,
          "targets": [{"h1": 0.8, "h2": 0, "barrier": 6e-4}, {"h1": 0.6, "h2": 0, "barrier": 1e-3},
                      {"h1": 0.4, "h2": 0, "barrier": 2e-3}]}
#: Five layers in series, n = 6: while the bottom layer snaps the four others unload so much that the top
#: height rises again (a snap-back, 0.055 c_1) before the layer reaches flat.
SNAP_BACK = {"name": "snap-back-5x6", "kind": "energy", "n": 6,
             "targets": [{"h1": 0.3 + 0.1 * i, "h2": 0, "barrier": 1e-4 * (1 + 0.5 * i)} for i in range(5)]}


def surface_spec(name, surface, m, n, developable=False):
    """The design spec of ``surface`` with ``m`` layers of ``n`` cells, named ``name-<m>x<n>``."""
    spec = {"name": f"{name}-{m}x{n}", "kind": "surface", "n": n, "layers": m, "surface": surface}
    if developable:
        spec["developable"] = True
    return spec
