"""The nodal bar-and-hinge model (cko.simulation) against finite differences, the reduced model of the
paper and the mechanism counts measured by hand (rank of the compatibility matrix)."""

import numpy as np
import pytest

import cko
from common import random_tessellation
from cko.bench.problems import FIG12A, FIG12B
from cko.model.energy import energy_bar
from cko.model.states import saddle_point
from cko.simulation.bars import bar_energy
from cko.simulation.nodal import Coordinates, NodalModel
from cko.simulation.stability import designed_states, mode_wavenumber, state_stability

BILAYER = {"name": "fig12a-n6", "kind": "energy", "n": 6,
           "targets": [{"h1": 0.6, "h2": 0, "barrier": 1e-4}, {"h1": 0.4, "h2": 0, "barrier": 5e-4}]}
TRILAYER = {"name": "trilayer-n8", "kind": "energy", "n": 8,
            "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1e-3}, {"h1": 0.6, "h2": 0.2, "barrier": 2e-3},
                        {"h1": 0.5, "h2": 0.1, "barrier": 3e-3}]}


@pytest.fixture(scope="module")
def bilayer():
    return cko.solve(BILAYER).tessellation


@pytest.fixture(scope="module")
def trilayer():
    return cko.solve(TRILAYER).tessellation


def _fd_gradient(f, x, step):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = step
        g.flat[i] = (f(x + e) - f(x - e)) / (2 * step)
    return g


# ------------------------------------------------------------------------------------------------ bars
def test_bar_gradient_and_hessian_are_the_derivatives_of_the_energy():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(7, 3))
    bars = np.array([[0, 1], [1, 2], [2, 0], [3, 4], [4, 5], [5, 6], [6, 0], [2, 5], [1, 4]])
    L0 = np.linalg.norm(X[bars[:, 1]] - X[bars[:, 0]], axis=1) * rng.uniform(0.8, 1.2, len(bars))
    w = rng.uniform(0.5, 3.0, len(bars))
    X1 = X + 0.1 * rng.normal(size=X.shape)
    energy = lambda x: bar_energy(x.reshape(-1, 3), bars, L0, w, 1.7, hessian=False)[0]      # noqa: E731
    e, g, H = bar_energy(X1, bars, L0, w, 1.7)
    direct = sum(wi * (np.linalg.norm(X1[q] - X1[p]) - l0) ** 2 / (2 * l0 * 1.7) for (p, q), l0, wi in zip(bars, L0, w))
    assert e == pytest.approx(direct, rel=1e-14)
    np.testing.assert_allclose(g.ravel(), _fd_gradient(energy, X1.ravel(), 1e-6), rtol=1e-7, atol=1e-9)
    grad = lambda x: bar_energy(x.reshape(-1, 3), bars, L0, w, 1.7, hessian=False)[1].ravel()  # noqa: E731
    Hfd = np.stack([(grad(X1.ravel() + s) - grad(X1.ravel() - s)) / 2e-6 for s in 1e-6 * np.eye(X1.size)], axis=1)
    np.testing.assert_allclose(H.toarray(), Hfd, rtol=1e-6, atol=1e-7)
    assert np.allclose(H.toarray(), H.toarray().T)


# ------------------------------------------------------------------------------------------- the model
@pytest.mark.parametrize("seed", range(4))
def test_every_designed_state_has_zero_energy_and_no_force(seed):
    rng = np.random.default_rng(seed)
    t = random_tessellation(rng, int(rng.integers(4, 11)), int(rng.integers(1, 5)))
    M = NodalModel(t)
    for s in [1, 2] + [rng.integers(1, 3, t.m) for _ in range(3)]:
        e, g, _ = M.energy(M.positions(s), hessian=False)
        assert e <= 1e-20 and np.max(np.abs(g)) <= 1e-8 / t.c[0]


def test_the_energy_is_invariant_under_rigid_motions(trilayer):
    M = NodalModel(trilayer, ring_stiffness_ratio=10.0)
    rng = np.random.default_rng(5)
    X = M.positions(1) + 0.05 * rng.normal(size=(M.nodes, 3))
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    e0, g0, H0 = M.energy(X)
    e1, g1, H1 = M.energy(X @ Q.T + rng.normal(size=3))
    assert e1 == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(g1, g0 @ Q.T, atol=1e-12 * np.max(np.abs(g0)))
    # a translation and an infinitesimal rotation are in the Hessian's kernel at an equilibrium
    e, g, H = M.energy(M.positions(1))
    Xd = M.positions(1)
    for u in (np.tile([1.0, 0, 0], M.nodes), np.cross([0, 0, 1.0], Xd).ravel()):
        assert np.linalg.norm(H @ u) <= 1e-10 * np.linalg.norm(u) * abs(H).max()


def test_rigid_rings_are_the_papers_reduced_model(trilayer):
    """With every ring a rigid polygon the nodal energy is the sum of the layers' (2.2), at any state."""
    t = trilayer
    M = NodalModel(t)
    C = Coordinates(M, "rigid")
    rng = np.random.default_rng(11)
    for _ in range(20):
        h = rng.uniform(0.0, 1.2, t.m) * t.c
        phi = rng.uniform(0.0, np.pi - 2 * np.pi / t.n, t.m)
        q = np.empty(2 * t.m)
        q[0::2], q[1::2] = np.cumsum(h), np.cumsum(phi)
        e = C.energy(q, M.positions(1), hessian=False)[0]
        reduced = np.sum(energy_bar(t.units, h, phi) * t.c / t.c[0])
        assert e == pytest.approx(reduced, rel=1e-11, abs=1e-300)


@pytest.mark.parametrize("rings", ["rigid", "free"])
def test_coordinate_gradient_and_hessian_are_the_derivatives(trilayer, rings):
    M = NodalModel(trilayer, ring_stiffness_ratio=20.0)
    for height in (True, False):
        C = Coordinates(M, rings, height=height)
        base = M.positions(1)
        rng = np.random.default_rng(2)
        q = C.from_positions(base) + 0.03 * rng.normal(size=C.size)
        e, g, H = C.energy(q, base)
        f = lambda x: C.energy(x, base, hessian=False)[0]                  # noqa: E731
        np.testing.assert_allclose(g, _fd_gradient(f, q, 1e-6), rtol=1e-6, atol=1e-8)
        gr = lambda x: C.energy(x, base, hessian=False)[1]                  # noqa: E731
        Hfd = np.stack([(gr(q + s) - gr(q - s)) / 2e-6 for s in 1e-6 * np.eye(C.size)], axis=1)
        np.testing.assert_allclose(H.toarray(), Hfd, rtol=1e-5, atol=1e-6)


def test_positions_and_coordinates_round_trip(bilayer):
    M = NodalModel(bilayer)
    for rings in ("rigid", "free"):
        C = Coordinates(M, rings)
        for s in designed_states(bilayer):
            X = M.positions(s)
            np.testing.assert_allclose(C.positions(C.from_positions(X), X), X, atol=1e-13)


# --------------------------------------------------------------------------------- first-order mechanisms
@pytest.mark.parametrize("spec, states, rank", [(BILAYER, 1, 36), (BILAYER, [2, 1], 30), (BILAYER, 2, 24),
                                                (TRILAYER, 1, 72), (TRILAYER, 2, 72)])
def test_mechanisms_are_the_flat_layers(spec, states, rank):
    """Bottom ring fixed, every other node free: full rank deployed, n mechanisms per flat (h = 0) layer."""
    t = cko.solve(spec).tessellation
    M = NodalModel(t)
    C = M.compatibility(M.positions(states)).toarray()[:, 3 * t.n:]
    assert C.shape[1] == 3 * t.m * t.n
    assert np.linalg.matrix_rank(C) == rank


# ------------------------------------------------------------------------------------------------ stability
def test_designed_states_are_the_compression_order(bilayer):
    states = designed_states(bilayer)
    assert [s.tolist() for s in states] == [[1, 1], [2, 1], [2, 2]]       # smaller barrier (bottom) first


@pytest.mark.parametrize("rings", ["rigid", "free"])
def test_deployed_and_non_flat_states_are_stable_at_second_order(trilayer, rings):
    M = NodalModel(trilayer)
    for s in designed_states(trilayer):
        r = state_stability(M, s, rings=rings)
        assert r.verdict == "stable" and r.kernel == 0 and r.lowest_eigenvalues[0] > 1e-4 / trilayer.c[0] ** 2


@pytest.mark.parametrize("rings", ["rigid", "free"])
def test_flat_layers_are_singular_and_never_called_stable_at_second_order(bilayer, rings):
    M = NodalModel(bilayer)
    deployed, one, both = (state_stability(M, s, rings=rings) for s in designed_states(bilayer))
    assert deployed.verdict == "stable" and deployed.kernel == 0
    for r in (one, both):
        assert r.kernel >= 1 and r.verdict == "stable (zero energy)"
        assert r.kernel_quartic > 0                                         # the energy rises at fourth order
    assert both.kernel > one.kernel


def test_the_reduced_models_saddle_is_unstable(bilayer):
    """Layer 0 at its saddle (h0, phi0) of the reduced model, layer 1 deployed: with rigid rings one negative
    eigenvalue, as in the reduced model (its Hessian there has one negative eigenvalue)."""
    t = bilayer
    M = NodalModel(t)
    h0, phi0 = saddle_point(t.units)
    h = np.array([h0[0], t.h1[1]])
    phi = np.array([np.broadcast_to(phi0, (2,))[0], t.phi1[1]])
    C = Coordinates(M, "rigid")
    q = np.empty(4)
    q[0::2], q[1::2] = np.cumsum(h), np.cumsum(phi)
    X = C.positions(q, M.positions(1))
    r = state_stability(M, [1, 1], rings="rigid", positions=X)
    assert r.verdict == "unstable" and r.lowest_eigenvalues[0] < 0 < r.lowest_eigenvalues[1]
    assert r.mode_wavenumber == 0                                           # the snap is axisymmetric
    # the same node positions are no equilibrium with free rings: the stressed creases pull the middle ring
    F = Coordinates(M, "free")
    assert np.max(np.abs(F.energy(F.from_positions(X), X, hessian=False)[1])) > 1e-4 / t.c[0]


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_mode_wavenumber_recovers_a_harmonic(k):
    n, rings = 8, 3
    j = np.arange(n)
    u = np.zeros((rings, n, 3))
    u[1, :, 0] = np.cos(2 * np.pi * k * j / n + 0.3)
    u[2, :, 2] = 0.5 * np.sin(2 * np.pi * k * j / n)
    assert mode_wavenumber(u) == k


# ------------------------------------------------------------------------------------------------ hinges
def test_hinge_springs_enter_the_energy_with_their_derivatives(trilayer):
    M = NodalModel(trilayer, hinge_stiffness=0.05, ring_stiffness_ratio=5.0)
    rng = np.random.default_rng(8)
    X = M.positions(1) + 0.02 * rng.normal(size=(M.nodes, 3))
    e, g, H = M.energy(X)
    bars_only = NodalModel(trilayer, ring_stiffness_ratio=5.0).energy(X, hessian=False)[0]
    from cko.simulation.hinges import dihedral_angles

    theta = dihedral_angles(X, M.hinges, reference=M.rest_angle)
    springs = np.sum(0.05 * M.hinge_length * (theta - M.rest_angle) ** 2) / (2 * trilayer.c[0])
    assert e == pytest.approx(bars_only + springs, rel=1e-12)
    f = lambda x: M.energy(x.reshape(-1, 3), hessian=False)[0]                # noqa: E731
    np.testing.assert_allclose(g.ravel(), _fd_gradient(f, X.ravel(), 1e-6), rtol=1e-6, atol=1e-8)
    # one interior fold line per hinge: every crease and the ring edges between layers
    t = trilayer
    assert len(M.hinges) == 2 * t.m * t.n + (t.m - 1) * t.n
    assert np.all(M.kind[M.hinge_bar][M.kind[M.hinge_bar] == 0] == 0)
    assert set(M.layer[M.hinge_bar][M.kind[M.hinge_bar] == 0]) == set(range(1, t.m))


def test_stiff_hinges_keep_the_deployed_state_and_move_the_folded_one(trilayer):
    soft, stiff = NodalModel(trilayer), NodalModel(trilayer, hinge_stiffness=1e-3)
    for rings in ("rigid", "free"):
        a, b = state_stability(soft, 1, rings=rings), state_stability(stiff, 1, rings=rings)
        assert b.verdict == "stable" and b.energy <= 1e-20
        assert b.lowest_eigenvalues[0] >= a.lowest_eigenvalues[0] * (1 - 1e-9)   # springs at rest only stiffen
        folded = state_stability(stiff, 2, rings=rings)
        assert folded.verdict == "not an equilibrium" and folded.stable is None and folded.force > 1e-6


# -------------------------------------------------------------------------------- hinge stiffness sweep
def test_folded_angles_are_followed_continuously(trilayer):
    from cko.simulation import robustness

    M = NodalModel(trilayer, hinge_stiffness=1e-3)
    np.testing.assert_allclose(robustness.continuous_angles(M, 1), M.rest_angle, atol=1e-12)
    coarse = robustness.continuous_angles(M, 2)
    old = robustness.CONTINUATION_STEPS
    try:
        robustness.CONTINUATION_STEPS = 4 * old
        fine = robustness.continuous_angles(M, 2)
    finally:
        robustness.CONTINUATION_STEPS = old
    np.testing.assert_allclose(coarse, fine, atol=1e-12)                 # the same branch at any resolution
    from cko.simulation.hinges import dihedral_angles

    np.testing.assert_allclose(np.mod(coarse, 2 * np.pi), dihedral_angles(M.positions(2), M.hinges), atol=1e-12)


@pytest.mark.parametrize("rings", ["rigid", "free"])
def test_relaxation_is_an_equilibrium_and_a_local_minimum(trilayer, rings):
    from scipy.optimize import minimize

    from cko.simulation.robustness import relax

    M = NodalModel(trilayer, hinge_stiffness=2e-5)
    r = relax(M, 2, rings=rings)
    assert r.force <= 1e-8 / trilayer.c[0] and r.displacement > 1e-4      # the springs moved the folded state
    C = Coordinates(M, rings, height=True)
    from cko.simulation.robustness import continuous_angles

    ref = continuous_angles(M, 2)
    q = C.from_positions(r.positions)
    rng = np.random.default_rng(4)
    e = C.energy(q, r.positions, hessian=False, reference=ref)[0]
    for _ in range(20):                                                    # a minimum: every nearby point is higher
        dq = 1e-4 * rng.normal(size=C.size)
        assert C.energy(q + dq, r.positions, hessian=False, reference=ref)[0] >= e
    if rings == "rigid":                                                   # a derivative-free reference solve
        f = lambda x: C.energy(x, M.positions(2), hessian=False, reference=ref)[0]     # noqa: E731
        ref_q = minimize(f, C.from_positions(M.positions(2)), method="Nelder-Mead",
                         options={"xatol": 1e-10, "fatol": 1e-16, "maxiter": 20000, "maxfev": 20000}).x
        np.testing.assert_allclose(q, ref_q, atol=1e-5)


def test_relaxation_moves_the_state_in_proportion_to_a_small_stiffness(trilayer):
    from cko.simulation.robustness import relax

    small, ten = (relax(NodalModel(trilayer, hinge_stiffness=k), 2, rings="rigid").displacement for k in (1e-8, 1e-7))
    assert ten / small == pytest.approx(10.0, rel=0.02)                    # linear response: K H^-1 g_hinge


def test_hinge_robustness_brackets_the_loss_of_bistability(trilayer):
    from cko.simulation.robustness import _settles, hinge_robustness

    r = hinge_robustness(trilayer, rings="rigid", refine=2)
    assert r.robust_up_to_k is not None and r.first_failure is not None
    assert r.robust_up_to_k < r.first_failure <= r.robust_up_to_k * np.sqrt(10)
    assert all(ok for k, ok in r.tested if k <= r.robust_up_to_k)
    assert not all(ok for k, ok in r.tested if k >= r.first_failure)
    # beyond the failure the folded state springs back to a deployed layer: bistability is lost
    M = NodalModel(trilayer, hinge_stiffness=10 * r.first_failure)
    assert not all(_settles(M, s, "rigid") for s in designed_states(trilayer))


# -------------------------------------------------------------------------------- the compression path


@pytest.fixture(scope="module")
def fig12_paths():
    from cko.simulation.path import compression, zero_force_states

    out = {}
    for spec in (FIG12A, FIG12B):
        t = cko.solve(spec).tessellation
        M = NodalModel(t)
        for rings in ("rigid", "free"):
            p = compression(M, rings=rings)
            out[spec["name"], rings] = (t, p, zero_force_states(M, p))
    return out


@pytest.mark.parametrize("name", ["fig12a", "fig12b"])
def test_every_rigid_ring_path_point_is_an_equilibrium_of_the_reduced_model(fig12_paths, name):
    """(2.7)-(2.8) layer by layer: no torque, and the same axial force in every layer not held flat."""
    from cko.model.energy import energy_gradient

    t, p, _ = fig12_paths[name, "rigid"]
    assert p.stop == "all layers folded" and np.max(p.residual) <= 1e-8 / t.c[0]
    F = p.force                                              # past every layer's force peak into tension and back
    assert np.sum((F[1:] > 0) & (F[:-1] <= 0)) == t.m and np.sum((F[1:] < 0) & (F[:-1] >= 0)) >= t.m - 1
    u = t.units
    for k in range(1, len(p.height)):
        h, phi = p.layer_heights[k], p.layer_twists[k]
        gh, gphi = energy_gradient(u, np.maximum(h, 0.0), phi)
        np.testing.assert_allclose(gphi, 0.0, atol=1e-7)
        free = [i for i in range(t.m) if i not in p.contact[k]]
        np.testing.assert_allclose(t.c[free] * gh[free], p.force[k], rtol=1e-6, atol=2e-8 * t.c[0])  # the residual
        assert all(abs(h[i]) <= 1e-12 for i in p.contact[k])


@pytest.mark.parametrize("name", ["fig12a", "fig12b"])
def test_rigid_ring_barriers_and_states_are_the_designed_ones(fig12_paths, name):
    from cko.simulation.path import barriers

    t, p, states = fig12_paths[name, "rigid"]
    ref = cko.compression_path(t)
    np.testing.assert_allclose(barriers(states), t.barrier[ref.order], rtol=1e-8)
    stable = [s.height for s in states if s.kind == "stable"]
    np.testing.assert_allclose(stable, ref.stable_heights[1:-1], atol=1e-9 * t.c[0])
    # collapse order: the layer that is held flat first, then the next (figure 12: ascending barrier)
    order = []
    for contact in p.contact:
        order += [i for i in contact if i not in order]
    last = [i for i in range(t.m) if i not in order]
    assert order + last == ref.order == sorted(range(t.m), key=lambda i: t.barrier[i])


@pytest.mark.parametrize("name", ["fig12a", "fig12b"])
def test_free_rings_lower_the_barriers_a_little(fig12_paths, name):
    from cko.simulation.path import barriers

    t, rigid, rs = fig12_paths[name, "rigid"]
    _, free, fs = fig12_paths[name, "free"]
    assert free.stop == "all layers folded" and np.max(free.residual) <= 1e-8 / t.c[0]
    b_rigid, b_free = np.array(barriers(rs)), np.array(barriers(fs))
    assert np.all(b_free < b_rigid) and np.all(b_free > (1 - 1e-3) * b_rigid)   # the rings give way slightly
    assert [s.kind for s in fs] == [s.kind for s in rs]
