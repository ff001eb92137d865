"""The paper's formulations handed to a generic constrained optimiser (SLSQP).

Kept as the baseline of the speed-against-error benchmark (``method="baseline"``):
the analogue of Matlab's ``fgoalattain`` used in the paper, over the full
variable vector, with the paper's objectives and constraints.

- non-developable (3.2)-(3.7): variables ``b_1..b_{m+1}, c_i, beta_i, phi1_i,
  phi2_i``; minimise ``sum f(R_i, z_i)^2`` subject to (3.2)-(3.5);
- developable (3.2)-(3.7), (3.9): variables as above plus ``h1_i`` (``h2 = 0``);
  minimise ``sum f^2`` subject to (3.2)-(3.6) and (3.9), started from the
  non-developable design with uniform heights, as the paper does;
- energy (4.2): variables ``b, c_i, beta_i, h0_i, phi1_i, phi2_i``; minimise
  ``k sum (Ubar_i(h0, phi0) c_i - target_i)^2`` subject to (3.2)-(3.5), (2.9)
  and ``c_1 = 1``, from a generic start.

``f`` is the surface written as ``rho - R(z)`` (it is the paper's objective;
the project's own solvers measure geometric distance instead).
"""

from __future__ import annotations

import numpy as np

from .. import tolerances as tol
from ..model.energy import energy_bar
from .tessellation import Tessellation
from ..model.unit import Units, alpha_and_convexity
from .nondevelopable import solve_nondevelopable

__all__ = ["baseline_nondevelopable", "baseline_developable", "baseline_energy"]

_OPTIONS = dict(maxiter=2000, ftol=tol.BASELINE_FTOL)


def _split(x, sizes):
    out, k = [], 0
    for s in sizes:
        out.append(x[k:k + s])
        k += s
    return out


def _state_constraints(n, b, c, beta, phi1, phi2, h1, h2):
    """(3.2)-(3.5) residuals of every layer (4m)."""
    s = np.sin(np.pi / n)
    R = b / (2 * s)
    Ri, Rj = R[:-1], R[1:]
    lam = (b[:-1] - 2 * c * np.cos(beta)) * s / b[1:]
    return np.concatenate([
        c * c - Ri * Ri - Rj * Rj + 2 * Ri * Rj * np.cos(phi1) - h1 * h1,       # (3.2)
        np.sin(phi1 + np.pi / n) - lam,                                          # (3.3)
        c * c - Ri * Ri - Rj * Rj + 2 * Ri * Rj * np.cos(phi2) - h2 * h2,       # (3.4)
        np.sin(phi2 + np.pi / n) - lam,                                          # (3.5)
    ])


def _run(fun, x0, constraints, bounds=None):
    from scipy.optimize import minimize

    res = minimize(fun, x0, method="SLSQP", constraints=constraints, bounds=bounds, options=_OPTIONS)
    return res.x, res


def baseline_nondevelopable(surface, n, m, h1=None, h2=0.0):
    """SLSQP on (3.2)-(3.7); returns ``(Tessellation, scipy result)``."""
    span = surface.z2 - surface.z1
    h1 = np.full(m, span / m) if h1 is None else np.broadcast_to(np.asarray(h1, float), (m,)).copy()
    h2 = np.broadcast_to(np.asarray(h2, float), (m,)).copy()
    z = surface.z1 + np.concatenate([[0.0], np.cumsum(h1)])
    s = np.sin(np.pi / n)
    phi0 = np.pi / 2 - np.pi / n
    # generic start: rings at the mean radius, states either side of phi0
    Rm = float(np.mean(surface.radius(np.linspace(surface.z1, surface.z2, 9))))
    x0 = np.concatenate([np.full(m + 1, 2 * Rm * s), np.full(m, np.hypot(h1.mean(), Rm)), np.full(m, np.pi / 2),
                         np.full(m, phi0 - 0.2), np.full(m, phi0 + 0.2)])
    sizes = (m + 1, m, m, m, m)

    def objective(x):
        b = x[:m + 1]
        return float(np.sum((b / (2 * s) - surface.radius(z)) ** 2))

    cons = [{"type": "eq", "fun": lambda x: _state_constraints(n, *_split(x, sizes), h1, h2)}]
    x, res = _run(objective, x0, cons)
    b, c, beta, phi1, phi2 = _split(x, sizes)
    return Tessellation(n=n, b=b, c=c, beta=beta, h1=h1, phi1=phi1, h2=h2, phi2=phi2, z0=surface.z1), res


def baseline_developable(surface, n, m):
    """SLSQP on (3.2)-(3.6) + (3.9) with objective sum f^2 (the paper's section 3b)."""
    start = solve_nondevelopable(surface, n, m)
    span = surface.z2 - surface.z1
    s = np.sin(np.pi / n)
    x0 = np.concatenate([start.b, start.c, start.beta, start.h1, start.phi1, start.phi2])
    sizes = (m + 1, m, m, m, m, m)

    def rings(x):
        b, c, beta, h1, phi1, phi2 = _split(x, sizes)
        return b / (2 * s), surface.z1 + np.concatenate([[0.0], np.cumsum(h1)])

    def objective(x):
        R, z = rings(x)
        return float(np.sum((R - surface.radius(np.clip(z, surface.z1, surface.z2))) ** 2))

    def equalities(x):
        b, c, beta, h1, phi1, phi2 = _split(x, sizes)
        ab = alpha_and_convexity(b[1:], b[:-1], c, beta)[0] + beta          # alpha_i + beta_i (3.10)
        return np.concatenate([_state_constraints(n, b, c, beta, phi1, phi2, h1, np.zeros(m)),
                               [np.sum(h1) - span], np.diff(ab)])

    x, res = _run(objective, x0, [{"type": "eq", "fun": equalities}])
    b, c, beta, h1, phi1, phi2 = _split(x, sizes)
    return Tessellation(n=n, b=b, c=c, beta=beta, h1=h1, phi1=phi1, h2=np.zeros(m), phi2=phi2,
                        z0=surface.z1), res


def baseline_energy(n, targets, k=1e6):
    """SLSQP on (4.2) from a generic start (all layers alike)."""
    m = len(targets)
    h1 = np.array([t["h1"] for t in targets])
    h2 = np.array([t["h2"] for t in targets])
    U = np.array([t["barrier"] for t in targets])
    phi0 = np.pi / 2 - np.pi / n
    s = np.sin(np.pi / n)
    x0 = np.concatenate([np.full(m + 1, 1.0), np.full(m, 1.0), np.full(m, np.pi / 2), 0.5 * (h1 + h2),
                         np.full(m, phi0 - 0.3), np.full(m, phi0 + 0.3)])
    sizes = (m + 1, m, m, m, m, m)

    def units(x):
        b, c, beta, h0, phi1, phi2 = _split(x, sizes)
        u = object.__new__(Units)                 # no validation inside the optimiser's loop
        for name, v in zip(("n", "a", "b", "c", "beta"), (np.full(m, n), b[1:], b[:-1], c, beta)):
            object.__setattr__(u, name, np.asarray(v, float) if name != "n" else np.asarray(v))
        return u, h0

    def objective(x):
        u, h0 = units(x)
        e = energy_bar(u, h0, phi0) * u.c           # U_i / (EA c_1) with c_1 = 1
        return float(k * np.sum((e - U) ** 2))

    def equalities(x):
        b, c, beta, h0, phi1, phi2 = _split(x, sizes)
        R = b / (2 * s)
        d = np.sqrt(b[:-1] ** 2 + c * c - 2 * b[:-1] * c * np.cos(beta))
        ct = np.sqrt(h0 * h0 + R[:-1] ** 2 + R[1:] ** 2 - 2 * R[:-1] * R[1:] * np.cos(phi0))
        dt = np.sqrt(h0 * h0 + R[:-1] ** 2 + R[1:] ** 2 - 2 * R[:-1] * R[1:] * np.cos(phi0 + 2 * np.pi / n))
        return np.concatenate([_state_constraints(n, b, c, beta, phi1, phi2, h1, h2),
                               1 / c - 1 / ct + 1 / d - 1 / dt, [c[0] - 1.0]])   # (2.9), c_1 = 1

    with np.errstate(all="ignore"):
        x, res = _run(objective, x0, [{"type": "eq", "fun": equalities}])
    b, c, beta, h0, phi1, phi2 = _split(x, sizes)
    return Tessellation(n=n, b=b, c=c, beta=beta, h1=h1, phi1=phi1, h2=h2, phi2=phi2), res
