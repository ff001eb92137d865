"""The paper's surfaces of revolution as the benchmark suites use them, and their design specs."""

from __future__ import annotations

__all__ = ["FIG8A", "FIG10A", "FIG10C", "surface_spec"]

#: Figure 8(a) hyperboloid ``R(z) = 3 sqrt(1 + 3 z^2 / 25)``, ``-5 <= z <= 5``.
FIG8A = {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}
#: Figure 10(a) hyperboloid ``(z + 6) rho = 54``, written explicitly, ``0 <= z <= 12``.
FIG10A = {"radius": "54/(z + 6)", "z": [0, 12]}
#: Figure 10(c) cone ``2 rho + z = 18``, written explicitly, ``0 <= z <= 12``.
FIG10C = {"radius": "(18 - z)/2", "z": [0, 12]}


def surface_spec(name, surface, m, n, developable=False):
    """The design spec of ``surface`` with ``m`` layers of ``n`` cells, named ``name-<m>x<n>``."""
    spec = {"name": f"{name}-{m}x{n}", "kind": "surface", "n": n, "layers": m, "surface": surface}
    if developable:
        spec["developable"] = True
    return spec
