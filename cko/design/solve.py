"""``cko.solve``: from a design spec to a checked tessellation.

Data flows one way: spec -> solver -> tessellation -> checks.  Solvers know
nothing of files; :func:`solve` returns a :class:`DesignResult` whose
:meth:`~DesignResult.to_dict` is the ``design.json`` of ``cko design``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .checks import design_checks, energy_targets_met, surface_checks
from ..errors import CkoError, SpecError
from .spec import load_spec
from .surface import TargetSurface
from .tessellation import Tessellation
from .baseline import baseline_developable, baseline_energy, baseline_nondevelopable
from .developable import solve_developable
from .energy_programming import solve_energy
from .nondevelopable import natural_exponent, scale_tessellation, scaled_surface, solve_nondevelopable

__all__ = ["DesignResult", "solve", "BASELINE_MAX_LAYERS"]

#: Largest number of layers (or energy targets) ``method="baseline"`` accepts: the largest size the
#: benchmark runs the baseline at (``cko.bench.solvers.LAYERS``).  SLSQP on ~6 m variables has no bound in
#: time beyond its 2000 iterations of O(m^3) each; the project's own solvers take every size the schema allows.
BASELINE_MAX_LAYERS = 100


@dataclass
class DesignResult:
    """A solved design: the tessellation, its checks, fit and solver record."""

    spec: dict
    tessellation: Tessellation
    checks: list
    fit: dict
    solver: dict = field(default_factory=dict)

    @property
    def passed(self):
        """Whether every check passed."""
        return all(c.passed for c in self.checks)

    def compression_path(self):
        """The tessellation under quasi-static axial compression (figure 12):
        see :func:`cko.design.compression.compression_path`."""
        from .compression import compression_path
        return compression_path(self.tessellation)

    def to_dict(self):
        """The ``design.json`` object (lengths in spec units, angles radians, barrier ``U/(EA c_1)``)."""
        t = self.tessellation
        return {
            "name": self.spec["name"], "kind": self.spec["kind"], "n": int(t.n),
            "developable": bool(self.spec.get("developable", False)),
            "layers": t.layer_dicts(), "rings": t.ring_dicts(),
            "checks": [c.to_dict() for c in self.checks],
            "fit": dict(self.fit), "solver": dict(self.solver), "spec": self.spec,
        }


def _heights(spec, m, key, default):
    v = spec.get("heights", {}).get(key, default)
    if v is None:
        return None
    arr = np.atleast_1d(np.asarray(v, float))
    if arr.size not in (1, m):
        raise SpecError(f"design {spec['name']!r}: field 'heights.{key}': {arr.size} values for {m} layers")
    return np.broadcast_to(arr, (m,)).copy()


def solve(spec, method="auto") -> DesignResult:
    """Solve a design spec (a dict or a path to a YAML file).

    Parameters
    ----------
    spec : dict or path
    method : {"auto", "baseline"}
        ``auto``: the closed-form / root-finding solvers; ``baseline``: the
        paper's formulation handed to a generic optimiser (for benchmarks).

    Returns
    -------
    DesignResult

    Raises
    ------
    SpecError
        Invalid spec (names design and field).
    InfeasibleDesignError
        No design satisfies the spec (names layer and condition).

    Examples
    --------
    Two non-developable layers of 6 cells on ``R(z) = 2 + z^2``, ``0 <= z <= 1``:
    the rings lie on the surface at the layers' heights (uniform by default).

    >>> r = solve({"name": "vase", "kind": "surface", "n": 6, "layers": 2,
    ...            "surface": {"radius": "2 + z**2", "z": [0, 1]}})
    >>> r.passed, r.solver["method"]
    (True, 'closed form (3.2)-(3.7)')
    >>> r.tessellation.radii.round(12).tolist()       # R(0), R(0.5), R(1)
    [2.0, 2.25, 3.0]
    >>> r.to_dict()["layers"][0]["h1"]
    0.5

    A layer too tall for its rings is refused, naming the layer and the condition:

    >>> solve({"name": "tall", "kind": "surface", "n": 6, "layers": 2,
    ...        "surface": {"radius": "1", "z": [0, 10]}})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cko.errors.InfeasibleDesignError: design 'tall': layer 1: h1^2 - h2^2 = 25 exceeds 4 R_i R_(i+1) cos^2(pi/n) = 3 ...
    """
    if method not in ("auto", "baseline"):
        raise SpecError(f"method must be 'auto' or 'baseline', got {method!r}")
    spec, base_dir = load_spec(spec)
    if spec["kind"] == "unit":
        raise SpecError(f"design {spec['name']!r}: field 'kind': a unit is analysed, not designed "
                        "(use `cko analyze` or cko.analyze_unit)")
    if spec["kind"] == "energy":
        return _solve_energy(spec, method)
    return _solve_surface(spec, base_dir, method)


def _named(name, fn, *args, **kw):
    """Run a solver; prefix its errors with the design's name."""
    try:
        return fn(*args, **kw)
    except CkoError as exc:
        raise type(exc)(f"design {name!r}: {exc}") from None


def _solve_surface(spec, base_dir, method="auto"):
    name = spec["name"]
    surface = TargetSurface.from_spec(spec["surface"], name=name, base_dir=base_dir)
    m, n = spec["layers"], spec["n"]
    h1 = _heights(spec, m, "deployed", None)
    h2 = _heights(spec, m, "folded", 0.0)
    developable = spec["developable"]
    t0 = time.perf_counter()
    search = {}
    if developable and spec.get("heights"):
        raise SpecError(f"design {name!r}: field 'heights': developable designs solve for their heights "
                        "(h2 = 0); leave heights out")
    if method == "baseline":
        _check_baseline_size(name, "layers", m)
        # the paper's formulation, in the design's natural length unit (exact rescaling, as the solvers do)
        e = _named(name, natural_exponent, surface)
        unit_surface = scaled_surface(surface, e)
        down = lambda x: None if x is None else np.ldexp(x, -e)  # noqa: E731
        if developable:
            t, res = _named(name, baseline_developable, unit_surface, n, m)
        else:
            t, res = _named(name, baseline_nondevelopable, unit_surface, n, m, h1=down(h1), h2=down(h2))
        t = scale_tessellation(t, e)
        label, nbranch = f"baseline: SLSQP on the paper's formulation ({res.message})", 1
    elif developable:
        t, branches, exact = _named(name, solve_developable, surface, n, m, record=search)
        label = ("shooting on the developability constant (3.9), exact" if exact else
                 "no exact developable design: constrained least squares ((3.2)-(3.6), (3.9) exact; "
                 "ring distance to the generator minimised)")
        if not exact and not search["converged"]:
            label += (f"; stopped at its budget of {search['budget']} evaluations before converging: the best "
                      "design found so far, the fit checks say how good it is")
        nbranch = len(branches) if exact else 0
    else:
        t = _named(name, solve_nondevelopable, surface, n, m, h1=h1, h2=h2)
        label, nbranch = "closed form (3.2)-(3.7)", 1
    seconds = time.perf_counter() - t0
    fit_checks, fit = surface_checks(t, surface, spec["surface"].get("tolerance"))
    checks = design_checks(t, developable=developable) + fit_checks
    solver = {"method": label, "seconds": seconds, "residual": fit["max_ring_error"], "branches": nbranch}
    if search:                              # the least-squares search ran: its record against its budget
        solver["least_squares"] = {k: search[k] for k in ("evaluations", "jacobians", "budget", "converged",
                                                           "message")}
    return DesignResult(spec, t, checks, fit, solver)


def _check_baseline_size(name, field, m):
    if m > BASELINE_MAX_LAYERS:
        raise SpecError(f"design {name!r}: field {field!r}: {m} is more than the baseline solver takes "
                        f"(method 'baseline', SLSQP, at most {BASELINE_MAX_LAYERS}: the sizes of the benchmark); "
                        "the default method solves it")


def _solve_energy(spec, method="auto"):
    name, n, targets = spec["name"], spec["n"], spec["targets"]
    t0 = time.perf_counter()
    if method == "baseline":
        _check_baseline_size(name, "targets", len(targets))
        chosen, res = _named(name, baseline_energy, n, targets)
        branches, label = [chosen], f"baseline: SLSQP on (4.2) ({res.message})"
    else:
        chosen, branches = _named(name, solve_energy, n, targets)
        label = "reduction 3: scan + Brent over every branch"
    seconds = time.perf_counter() - t0
    checks = design_checks(chosen) + [energy_targets_met(chosen, targets)]
    records = []
    for b in branches:
        branch_checks = checks if b is chosen else design_checks(b) + [energy_targets_met(b, targets)]
        ok = all(c.passed for c in branch_checks)
        records.append({"radii": [float(x) for x in b.radii], "c": [float(x) for x in b.c],
                        "valid": ok, "chosen": b is chosen})
    solver = {"method": label, "seconds": seconds,
              "residual": checks[-1].value, "branches": records,
              "rule": "least ring-radius variation (max R / min R), then smallest total c, "
                      "then first layer narrowing upward"}
    return DesignResult(spec, chosen, checks, {"max_ring_error": None, "max_facet_error": None}, solver)
