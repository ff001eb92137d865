"""Shared helpers of the test-suite: an independent stable-state finder.

``brute_force_minima`` knows nothing of the closed forms of ``cko.model.states``: it
samples ``Ubar`` densely on the domain ``h >= 0, 0 <= phi <= phi_s``, takes
every local minimum of the samples (and of their minimum over ``h`` per
twist), and polishes it by bounded quasi-Newton minimisation (scipy
L-BFGS-B, then projected Newton) of the energy.  It uses only ``energy_bar``,
``energy_gradient`` and ``energy_hessian``, which ``test_energy.py`` checks
against the paper's formulas and finite differences.

``paper_energy`` and ``valley_barrier`` use no cko code at all: the energy
(2.2) written from (2.1)-(2.5), and the barrier as the highest point of the
valley between the two stable states, found by brute force; they are the
references of the barriers the tests expect (e.g. the unit of figure 5).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from cko.model.energy import energy_bar, energy_gradient, energy_hessian
from cko.model.landscape import grid_local_minima
from cko.model.states import zero_energy_states
from cko.design.tessellation import Tessellation
from cko.model.unit import Units, is_valid_unit


def assert_matches_brute_force(result, args, grid=241):
    """The stable states of an :class:`cko.UnitAnalysis` are those of :func:`brute_force_minima`:
    same kinds in order, positions to 1e-6 (relative to ``c`` for ``h``, radians for ``phi``)."""
    ref = brute_force_minima(*args, grid=grid)
    assert [s.kind for s in result.stable_states] == [k for *_, k in ref], (result.stable_states, ref)
    for s, (h, p, e, k) in zip(result.stable_states, ref):
        assert abs(s.h - h) <= 1e-6 * args[3] and abs(s.phi - p) <= 1e-6, (result.stable_states, ref)


def _newton_polish(u, h, p, hmax, iters=60):
    """Projected Newton steps with backtracking on the energy (coordinates on a
    bound stay there): quadratic convergence where quasi-Newton crawls along
    narrow valleys."""
    c = float(u.c)
    lo, hi = np.array([0.0, 0.0]), np.array([hmax, float(u.phi_s)])
    x = np.array([h, p])
    for _ in range(iters):
        g = np.array([float(v) for v in energy_gradient(u, x[0], x[1])])
        hh, hp, pp = (float(v) for v in energy_hessian(u, x[0], x[1]))
        Hm = np.array([[hh, hp], [hp, pp]])
        free = ~(((x <= lo) & (g > 0)) | ((x >= hi) & (g < 0)))
        if not free.any():
            break
        Hf = Hm[np.ix_(free, free)]
        if not np.all(np.isfinite(Hf)) or np.any(np.linalg.eigvalsh(Hf) <= 0):
            break
        step = np.zeros(2)
        step[free] = -np.linalg.solve(Hf, g[free])
        e0, t = float(energy_bar(u, x[0], x[1])), 1.0
        while t > 1e-12:
            y = np.clip(x + t * step, lo, hi)
            if float(energy_bar(u, y[0], y[1])) <= e0:
                break
            t *= 0.5
        else:
            break
        moved = np.abs(y - x)
        x = y
        if moved[0] <= 1e-15 * c and moved[1] <= 1e-15:
            break
    return x[0], x[1]


def brute_force_minima(n, a, b, c, beta, grid=241):
    """Local minima of ``Ubar`` on the domain, found by dense sampling + L-BFGS-B.

    Returns a list of ``(h, phi, energy, kind)`` sorted by ``phi``; kinds are
    assigned from the position and energy alone.
    """
    u = Units(n, a, b, c, beta)
    phi_s = float(u.phi_s)
    hmax = 1.05 * max(c, float(u.d))
    H, P = np.meshgrid(np.linspace(0.0, hmax, grid), np.linspace(0.0, phi_s, grid), indexing="ij")
    E = energy_bar(u, H, P)
    is_min = grid_local_minima(E)
    scale = [1.0]

    def fun(x):
        h, p = x[0] * c, x[1]
        gh, gp = energy_gradient(u, h, p)
        return float(energy_bar(u, h, p)) * scale[0], np.array([float(gh) * c, float(gp)]) * scale[0]

    # Narrow valleys (c much longer than the ring radii) can slip between the
    # grid nodes; the minima of the column-wise minimum over h seed them too.
    col = np.argmin(E, axis=0)
    prof = E[col, np.arange(grid)]
    padp = np.pad(prof, 1, constant_values=np.inf)
    jj = np.nonzero((prof <= padp[:-2]) & (prof <= padp[2:]))[0]
    seeds = set(zip(*np.nonzero(is_min))) | set(zip(col[jj], jj))
    found = []
    for i, j in sorted(seeds):
        # Start off the plane h = 0: there dU/dh vanishes by symmetry, and a
        # quasi-Newton method started on it would never leave it (it would
        # stop on a folded-flat saddle).
        x0 = np.array([max(H[i, j], 1e-3 * hmax) / c, P[i, j]])
        # scale the energy by its value at the seed, so that L-BFGS-B's
        # absolute stopping tests sit far below the energies that matter here
        scale[0] = 1.0 / max(float(energy_bar(u, x0[0] * c, x0[1])), 1e-300)
        # Restart until the point stops moving: a line-search failure of one
        # run otherwise leaves a non-stationary point in a flat valley.  A run
        # that ends on h = 0 is probed off the plane (dU/dh = 0 there, so a
        # folded-flat saddle looks converged to a first-order method).
        for _ in range(12):
            res = minimize(fun, x0, jac=True, method="L-BFGS-B",
                           bounds=[(0.0, hmax / c), (0.0, phi_s)],
                           options=dict(ftol=1e-300, gtol=1e-15, maxiter=10_000, maxfun=20_000))
            moved = np.max(np.abs(res.x - x0))
            x0 = res.x
            if x0[0] == 0.0:
                probe = np.array([1e-4 * hmax / c, x0[1]])
                if fun(probe)[0] < fun(x0)[0]:
                    x0 = probe
                    continue
            if moved <= 1e-13:
                break
        h, p = _newton_polish(u, res.x[0] * c, res.x[1], hmax)
        if any(abs(h - f[0]) <= 1e-6 * c and abs(p - f[1]) <= 1e-6 for f in found):
            continue
        found.append((h, p, float(energy_bar(u, h, p))))
    out = []
    for h, p, e in sorted(found, key=lambda t: t[1]):
        if e <= 1e-14:
            kind = "zero-energy"
        elif p <= 1e-9 or p >= phi_s - 1e-9:
            kind = "contact"
        elif h <= 1e-6 * c:
            kind = "folded-flat"
        else:
            kind = "prestressed"
        out.append((h, p, e, kind))
    return out


def grid_mountain_pass(n, a, b, c, beta, state_a, state_b, grid=801):
    """Lowest energy level at which two states are joined inside the domain.

    Independent of ``cko.model.states``: the domain is sampled on a ``grid x grid``
    lattice, nodes are added in order of increasing energy and merged with
    their already-added 4-neighbours (union-find); the pass is the energy of
    the node whose addition first joins the nodes nearest to the two states.
    """
    u = Units(n, a, b, c, beta)
    hmax = 1.05 * max(c, float(u.d))
    hs = np.linspace(0.0, hmax, grid)
    ps = np.linspace(0.0, float(u.phi_s), grid)
    E = energy_bar(u, *np.meshgrid(hs, ps, indexing="ij")).ravel()
    parent = np.arange(E.size)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    def node(state):
        return int(np.argmin(np.abs(hs - state[0]))) * grid + int(np.argmin(np.abs(ps - state[1])))

    na, nb = node(state_a), node(state_b)
    added = np.zeros(E.size, dtype=bool)
    for i in np.argsort(E, kind="stable"):
        added[i] = True
        r, col = divmod(int(i), grid)
        for rr, cc in ((r - 1, col), (r + 1, col), (r, col - 1), (r, col + 1)):
            if 0 <= rr < grid and 0 <= cc < grid and added[rr * grid + cc]:
                parent[find(rr * grid + cc)] = find(int(i))
        if added[na] and added[nb] and find(na) == find(nb):
            return float(E[i])
    return float("nan")


def paper_energy(n, a, b, c, beta, h, phi):
    """``Ubar = U / (EA c)`` of (2.2) written from (2.1)-(2.5) alone (no cko code), broadcasting ``h``, ``phi``."""
    s = np.sin(np.pi / n)
    r, R = a / (2 * s), b / (2 * s)                                      # (2.3)
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))               # (2.1)
    ct = np.sqrt(h * h + r * r + R * R - 2 * r * R * np.cos(phi))      # (2.4)
    dt = np.sqrt(h * h + r * r + R * R - 2 * r * R * np.cos(phi + 2 * np.pi / n))      # (2.5)
    return n / 2 * ((ct - c) ** 2 / c ** 2 + (dt - d) ** 2 / (c * d))  # (2.2) with k_m = EA/c, k_v = EA/d


def valley_barrier(n, a, b, c, beta, grid=1001):
    """Energy barrier of a bistable unit by brute force on :func:`paper_energy`: ``(barrier, phi)``.

    Along the valley ``E(phi) = min_h Ubar(h, phi)`` (the curve ``dU/dh = 0`` of section 2b), the largest
    value between its two lowest minima (the stable states).  Minima over ``h`` on a ``grid``-point lattice
    of ``[0, c + d]``, polished by bounded Brent; the valley sampled on ``grid`` twists of ``[0, phi_s]``, its
    maximum located on 201 polished samples and polished by bounded Brent.  Knows nothing of the closed
    form ``phi0 = pi/2 - pi/n`` (the paper's saddle), so it checks it; relative accuracy ~1e-12.
    """
    d = np.sqrt(b * b + c * c - 2 * b * c * np.cos(beta))
    hs = np.linspace(0.0, c + d, grid)

    def valley(phi):
        E = paper_energy(n, a, b, c, beta, hs, phi)
        k = int(np.argmin(E))
        res = minimize_scalar(lambda h: paper_energy(n, a, b, c, beta, h, phi), method="bounded",
                              bounds=(hs[max(k - 1, 0)], hs[min(k + 1, grid - 1)]), options={"xatol": 1e-14})
        return min(float(res.fun), float(E[k]))

    phis = np.linspace(0.0, np.pi - 2 * np.pi / n, grid)
    E = paper_energy(n, a, b, c, beta, hs[None, :], phis[:, None]).min(axis=1)
    inner = np.nonzero((E[1:-1] <= E[:-2]) & (E[1:-1] <= E[2:]))[0] + 1
    assert len(inner) >= 2, "not bistable: the valley has fewer than two minima"
    i, j = sorted(inner[np.argsort(E[inner])[:2]])
    fine = np.linspace(phis[i], phis[j], 201)
    k = int(np.argmax([valley(p) for p in fine]))
    res = minimize_scalar(lambda p: -valley(p), method="bounded", bounds=(fine[k - 1], fine[k + 1]),
                          options={"xatol": 1e-13})
    return -float(res.fun), float(res.x)


def random_bistable_layers(rng, n, m, draws=20_000):
    """Random rings ``b (m + 1,)`` and cells ``c, beta (m,)``, each layer bistable with two zero-energy states."""
    while True:
        b = rng.uniform(1.0, 2.0, m + 1)
        c, beta = np.empty(m), np.empty(m)
        for i in range(m):
            ci, bi = rng.uniform(0.5, 4.0, draws), rng.uniform(0.3, 2.8, draws)
            ok = is_valid_unit(n, b[i + 1], b[i], ci, bi)
            ci, bi = ci[ok], bi[ok]
            h, _ = zero_energy_states(Units(n, b[i + 1], b[i], ci, bi))
            good = np.nonzero(np.all(np.isfinite(h), axis=1) & np.all(h > 0.05 * ci[:, None], axis=1))[0]
            if good.size == 0:
                break
            c[i], beta[i] = ci[good[0]], bi[good[0]]
        else:
            return b, c, beta


def random_tessellation(rng, n, m):
    """A random tessellation of bistable layers in their two zero-energy states (non-developable in general)."""
    b, c, beta = random_bistable_layers(rng, n, m)
    h, phi = zero_energy_states(Units(n, b[1:], b[:-1], c, beta))
    return Tessellation(n, b, c, beta, h[:, 0], phi[:, 0], h[:, 1], phi[:, 1])


def _surface(name, n, m, developable, surface, scale):
    return {"name": name, "kind": "surface", "n": n, "layers": m, "developable": developable,
            "surface": surface, "fabrication": {"scale_mm": scale}}


def _energy(name, n, targets, scale):
    return {"name": name, "kind": "energy", "n": n, "fabrication": {"scale_mm": scale},
            "targets": [dict(zip(("h1", "h2", "barrier"), t)) for t in targets]}


#: The paper's designs of the inverse-design figures, with scales that fit A3.
PAPER_DESIGNS = {
    "fig8a": _surface("fig8a", 10, 6, False, {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}, 5.0),
    "fig8b": _surface("fig8b", 10, 6, False, {"implicit": "rho**2/36 + 3*z**2/100 - 1", "rho_range": [0.5, 10],
                                              "z": [-5, 5]}, 5.0),
    "fig8c": _surface("fig8c", 10, 6, False, {"radius": "2*sin(-0.6*z) + 4", "z": [-5, 5]}, 5.0),
    "fig10a": _surface("fig10a", 10, 6, True, {"implicit": "(z + 6)*rho - 54", "rho_range": [0.1, 50],
                                               "z": [0, 12]}, 5.0),
    "fig10b": _surface("fig10b", 10, 6, True, {"implicit": "rho**2 + 6*z - 81", "rho_range": [0.1, 50],
                                               "z": [0, 12]}, 5.0),
    "fig10c": _surface("fig10c", 10, 6, True, {"implicit": "2*rho + z - 18", "rho_range": [0.1, 50],
                                               "z": [0, 12]}, 5.0),
    "fig11a": _energy("fig11a", 10, [(0.8, 0.2, 1e-3)], 40.0),
    "fig11d": _energy("fig11d", 6, [(0.6, 0.2, 1e-4)], 40.0),
    "fig12a": _energy("fig12a", 10, [(0.6, 0.0, 1e-4), (0.4, 0.0, 5e-4)], 40.0),
    "fig12b": _energy("fig12b", 8, [(0.8, 0.0, 6e-4), (0.6, 0.0, 1e-3), (0.4, 0.0, 2e-3)], 40.0),
}


def svg_texts(path):
    """The words of every ``<text>`` of the SVG file ``path``, read with an XML parser (raises if it is not XML)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(path).getroot()
    assert root.tag == "{http://www.w3.org/2000/svg}svg", root.tag
    return " ".join(t.text or "" for t in root.iter("{http://www.w3.org/2000/svg}text"))
