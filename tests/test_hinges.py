"""cko.simulation.hinges: dihedral angles of bar-and-hinge models, their closed-form derivatives and the
sparse assembly of the hinge energy, against independent constructions and finite differences."""

import numpy as np
import pytest
import scipy.sparse

from cko.errors import InvalidParameterError
from cko.simulation.hinges import dihedral_angles, dihedral_derivatives, hinge_energy

TWO_PI = 2.0 * np.pi


def _rotate(v, axis, angle):
    """Rodrigues' formula: the vectors v (H, 3) turned by ``angle`` (H,) about the unit ``axis`` (H, 3)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(axis, v) * s + axis * np.sum(axis * v, axis=1)[:, None] * (1.0 - c)


def _built_hinges(rng, angles):
    """Hinges with known dihedral angles, each on nodes of its own: ``(X (4H, 3), hinges (H, 4))``.

    The axis runs from x_j to x_k; wing i lies in the half-plane of a unit direction ``a`` normal to the
    axis; wing l lies in the half-plane of ``a`` turned by ``angle`` about the axis (right-hand rule,
    j to k).  Positions along the axis, distances from it and the axis length are random but bounded
    away from degeneracy (wing heights >= 0.5, axis length >= 0.5).
    """
    angles = np.asarray(angles, float)
    H = angles.size
    xj = rng.uniform(-2.0, 2.0, (H, 3))
    axis = rng.normal(size=(H, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    length = rng.uniform(0.5, 2.0, H)[:, None]
    a = np.cross(axis, rng.normal(size=(H, 3)))
    a /= np.linalg.norm(a, axis=1)[:, None]
    xi = xj + rng.uniform(-0.5, 1.5, (H, 1)) * length * axis + rng.uniform(0.5, 2.0, (H, 1)) * a
    xl = (xj + rng.uniform(-0.5, 1.5, (H, 1)) * length * axis
          + rng.uniform(0.5, 2.0, (H, 1)) * _rotate(a, axis, angles))
    X = np.stack([xi, xj, xj + length * axis, xl], axis=1).reshape(-1, 3)
    return X, np.arange(4 * H).reshape(H, 4)


def _random_hinges(seed, H=300):
    rng = np.random.default_rng(seed)
    angles = rng.uniform(0.05, TWO_PI - 0.05, H)
    return (*_built_hinges(rng, angles), angles)


def _liu_paulino(X, hinges):
    """Liu & Paulino (2017): theta = mod(sign(m . r_kl) arccos(m . n / (|m||n|)), 2 pi)."""
    xi, xj, xk, xl = (X[hinges[:, a]] for a in range(4))
    rij, rkj, rkl = xi - xj, xk - xj, xk - xl
    m, n = np.cross(rij, rkj), np.cross(rkj, rkl)
    eta = np.where(np.sum(m * rkl, axis=1) >= 0.0, 1.0, -1.0)
    cos = np.sum(m * n, axis=1) / (np.linalg.norm(m, axis=1) * np.linalg.norm(n, axis=1))
    return np.mod(eta * np.arccos(np.clip(cos, -1.0, 1.0)), TWO_PI)


def _per_coordinate_differences(f, X, hinges, step):
    """Central differences of ``f(X)`` (H, ...) for each of the 12 coordinates of every hinge at once
    (each hinge has nodes of its own): shape (H, ..., 12)."""
    columns = []
    for a in range(4):
        for c in range(3):
            Xp, Xm = X.copy(), X.copy()
            Xp[hinges[:, a], c] += step
            Xm[hinges[:, a], c] -= step
            columns.append((f(Xp) - f(Xm)) / (2.0 * step))
    return np.stack(columns, axis=-1)


def _relative_errors(approx, exact):
    """Per-hinge relative error in the Frobenius norm."""
    axes = tuple(range(1, exact.ndim))
    return np.linalg.norm(approx - exact, axis=axes) / np.linalg.norm(exact, axis=axes)


# --- the angle ---------------------------------------------------------------------------------------

def test_flat_hinge_is_pi_and_the_angle_is_the_turn_of_wing_i_onto_wing_l():
    X = np.array([[0.5, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, -1.0, 0.0]])
    assert dihedral_angles(X, [[0, 1, 2, 3]])[0] == pytest.approx(np.pi, abs=1e-15)
    X[3] = [0.5, 0.0, 1.0]  # wing l at +z: +y turned by +90 degrees about +x
    assert dihedral_angles(X, [[0, 1, 2, 3]])[0] == pytest.approx(np.pi / 2, abs=1e-15)
    X[3] = [0.5, 0.0, -1.0]
    assert dihedral_angles(X, [[0, 1, 2, 3]])[0] == pytest.approx(3 * np.pi / 2, abs=1e-15)


def test_angle_recovers_a_rodrigues_rotation_over_the_whole_circle_and_to_rounding_near_pi():
    rng = np.random.default_rng(1)
    near_pi = np.pi + np.array([-1e-3, -1e-6, -1e-9, -1e-12, 0.0, 1e-12, 1e-9, 1e-6, 1e-3])
    angles = np.concatenate([np.linspace(0.01, TWO_PI - 0.01, 400), near_pi])
    X, hinges = _built_hinges(rng, angles)
    theta = dihedral_angles(X, hinges)
    # 1e-13 rad: rounding of the construction; arccos would be off by ~1e-8 at pi - 1e-9
    np.testing.assert_allclose(theta, angles, rtol=0.0, atol=1e-13)
    assert np.all(np.diff(theta[-len(near_pi):]) > 0.0)


def test_angle_near_the_flat_fold_takes_the_branch_of_the_reference():
    rng = np.random.default_rng(2)
    small = np.array([1e-12, 1e-9, 1e-6, 1e-3, 0.3])
    angles = np.concatenate([small, TWO_PI - small])
    X, hinges = _built_hinges(rng, angles)
    theta = dihedral_angles(X, hinges)
    assert np.all((theta >= 0.0) & (theta < TWO_PI))
    np.testing.assert_allclose(theta, angles, rtol=0.0, atol=1e-13)
    below = np.concatenate([small, -small])  # the same hinges seen from reference 0
    np.testing.assert_allclose(dihedral_angles(X, hinges, reference=0.0), below, rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(dihedral_angles(X, hinges, reference=np.full(10, TWO_PI)), below + TWO_PI,
                               rtol=0.0, atol=1e-13)
    # far references: the branch within (reference - pi, reference + pi]
    np.testing.assert_allclose(dihedral_angles(X, hinges, reference=-5 * TWO_PI + 0.1),
                               below - 5 * TWO_PI, rtol=0.0, atol=1e-12)


def test_angle_equals_the_liu_paulino_arccos_definition_away_from_its_singular_points():
    X, hinges, angles = _random_hinges(3)
    regular = np.abs(np.sin(angles)) > 0.05
    assert regular.sum() > 250
    theta = dihedral_angles(X, hinges)
    np.testing.assert_allclose(theta[regular], _liu_paulino(X, hinges)[regular], rtol=0.0, atol=1e-12)


def test_rigid_motions_leave_the_angle_and_rotate_the_gradient_and_reflections_reverse_it():
    X, hinges, angles = _random_hinges(4)
    rng = np.random.default_rng(40)
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    moved = X @ Q.T + rng.normal(size=3) * 10.0
    theta, grad, hess = dihedral_derivatives(X, hinges)
    theta_m, grad_m, hess_m = dihedral_derivatives(moved, hinges)
    np.testing.assert_allclose(theta_m, theta, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(grad_m, grad @ Q.T, rtol=0.0, atol=1e-10 * np.abs(grad).max())
    big = np.kron(np.eye(4), Q)
    np.testing.assert_allclose(hess_m, big @ hess @ big.T, rtol=0.0, atol=1e-10 * np.abs(hess).max())
    mirrored = X * np.array([1.0, 1.0, -1.0])
    np.testing.assert_allclose(dihedral_angles(mirrored, hinges), TWO_PI - theta, rtol=0.0, atol=1e-12)
    # a change of length unit: the angle is unchanged, the derivatives scale as 1/length and 1/length^2
    theta_s, grad_s, hess_s = dihedral_derivatives(X * 1e3, hinges)
    np.testing.assert_allclose(theta_s, theta, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(grad_s * 1e3, grad, rtol=1e-12, atol=1e-12 * np.abs(grad).max())
    np.testing.assert_allclose(hess_s * 1e6, hess, rtol=1e-11, atol=1e-11 * np.abs(hess).max())


def test_hinge_orientation_reversed_is_the_same_hinge_and_a_swap_of_wings_or_axis_reverses_the_angle():
    X, hinges, angles = _random_hinges(5)
    theta, grad, hess = dihedral_derivatives(X, hinges)
    theta_r, grad_r, hess_r = dihedral_derivatives(X, hinges[:, ::-1])  # (l, k, j, i)
    np.testing.assert_allclose(theta_r, theta, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(grad_r, grad[:, ::-1], rtol=0.0, atol=1e-10 * np.abs(grad).max())
    order = (3 * np.array([3, 2, 1, 0])[:, None] + np.arange(3)).ravel()
    np.testing.assert_allclose(hess_r, hess[:, order][:, :, order], rtol=0.0, atol=1e-9 * np.abs(hess).max())
    for swapped in ([3, 1, 2, 0], [0, 2, 1, 3]):  # wings swapped; axis reversed
        theta_s, grad_s, _ = dihedral_derivatives(X, hinges[:, swapped])
        np.testing.assert_allclose(theta_s, TWO_PI - theta, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(grad_s, -grad[:, swapped], rtol=0.0, atol=1e-10 * np.abs(grad).max())


def test_branch_following_goes_continuously_through_the_flat_fold_both_ways():
    rng = np.random.default_rng(6)
    path = np.concatenate([np.linspace(5.5, 7.5, 81), np.linspace(7.5, -1.0, 341)[1:]])  # through 2 pi, then 0
    base = _built_hinges(rng, [0.0])[0]
    j, k = base[1], base[2]
    axis = (k - j) / np.linalg.norm(k - j)
    previous, followed, raw = None, [], []
    for angle in path:
        X = base.copy()
        X[3] = j + _rotate((base[3] - j)[None], axis[None], np.array([angle]))[0]
        theta = dihedral_angles(X, [[0, 1, 2, 3]], reference=previous)
        assert dihedral_derivatives(X, [[0, 1, 2, 3]], reference=previous)[0][0] == theta[0]
        previous = theta
        followed.append(theta[0])
        raw.append(dihedral_angles(X, [[0, 1, 2, 3]])[0])
    followed = np.array(followed)
    np.testing.assert_allclose(followed, path, rtol=0.0, atol=1e-12)
    steps = np.diff(followed)
    assert np.all(steps[:80] > 0.0) and np.all(steps[80:] < 0.0)  # up to 7.5, then down to -1
    assert followed.max() > TWO_PI + 1.0 and followed.min() < -0.9
    assert np.abs(np.diff(raw)).max() > 6.0  # without a reference the angle jumps at the fold


# --- the derivatives ---------------------------------------------------------------------------------

STEP = 1e-5  # central differences: truncation ~ STEP^2, rounding ~ 1e-16 / STEP, both far below the bounds


def test_gradient_matches_central_differences():
    X, hinges, angles = _random_hinges(7)
    theta, grad, _ = dihedral_derivatives(X, hinges)
    fd = _per_coordinate_differences(lambda Y: dihedral_angles(Y, hinges, reference=theta), X, hinges, STEP)
    errors = _relative_errors(fd, grad.reshape(-1, 12))
    assert errors.max() < 1e-6, errors.max()


def test_hessian_matches_central_differences_of_the_gradient_and_is_symmetric():
    X, hinges, angles = _random_hinges(8)
    _, _, hess = dihedral_derivatives(X, hinges)
    np.testing.assert_allclose(hess, hess.transpose(0, 2, 1), rtol=0.0, atol=1e-12 * np.abs(hess).max())
    fd = _per_coordinate_differences(lambda Y: dihedral_derivatives(Y, hinges)[1].reshape(-1, 12),
                                     X, hinges, STEP)
    errors = _relative_errors(fd, hess)
    assert errors.max() < 1e-5, errors.max()


def test_gradient_and_hessian_are_free_of_force_and_moment():
    X, hinges, angles = _random_hinges(9)
    _, grad, hess = dihedral_derivatives(X, hinges)
    scale = np.abs(grad).max(axis=(1, 2))[:, None]
    nodes = X[hinges]
    np.testing.assert_allclose(grad.sum(axis=1), 0.0, rtol=0.0, atol=1e-12 * scale.max())
    np.testing.assert_allclose(np.cross(nodes, grad).sum(axis=1) / (scale * np.abs(nodes).max()), 0.0,
                               rtol=0.0, atol=1e-12)
    # the Hessian of a translation-invariant function: every row sums to zero over the four nodes
    rows = hess.reshape(-1, 12, 4, 3).sum(axis=2)
    np.testing.assert_allclose(rows, 0.0, rtol=0.0, atol=1e-11 * np.abs(hess).max())


def test_degenerate_wing_gives_non_finite_derivatives_without_a_warning():
    X = np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, -1.0, 0.0]])  # i on the axis
    theta, grad, hess = dihedral_derivatives(X, [[0, 1, 2, 3]])  # RuntimeWarnings are errors here
    assert np.isfinite(theta).all()
    assert not np.isfinite(grad).all() and not np.isfinite(hess).all()
    _, g, K = hinge_energy(X, [[0, 1, 2, 3]], np.pi, 0.0)
    assert not np.isfinite(g).all() and not np.isfinite(K.data).all()


# --- the energy and its sparse assembly --------------------------------------------------------------

def _mesh(rng):
    """A 3 x 3 grid of nodes, perturbed in 3D, cut into 8 triangles; a hinge on every interior edge
    (8, each node in several), plus a repeated hinge so that the assembly sums duplicates."""
    a, b = np.meshgrid(np.arange(3.0), np.arange(3.0), indexing="ij")
    X = np.stack([a.ravel(), b.ravel(), np.zeros(9)], axis=1) + rng.uniform(-0.15, 0.15, (9, 3))
    X[:, 2] += rng.uniform(-0.4, 0.4, 9)
    node = lambda i, j: 3 * i + j  # noqa: E731
    triangles = []
    for i in range(2):
        for j in range(2):
            triangles += [(node(i, j), node(i + 1, j), node(i + 1, j + 1)),
                          (node(i, j), node(i + 1, j + 1), node(i, j + 1))]
    by_edge = {}
    for t in triangles:
        for s in range(3):
            edge = tuple(sorted((t[s], t[(s + 1) % 3])))
            by_edge.setdefault(edge, []).append(t[(s + 2) % 3])
    hinges = [(w[0], j, k, w[1]) for (j, k), w in by_edge.items() if len(w) == 2]
    assert len(hinges) == 8
    return X, np.array(hinges + hinges[:1])


def test_hinge_energy_gradient_and_sparse_hessian_match_finite_differences():
    rng = np.random.default_rng(10)
    X, hinges = _mesh(rng)
    H, N = len(hinges), len(X)
    theta = dihedral_angles(X, hinges)
    rest = theta + rng.uniform(-0.8, 0.8, H)  # far from rest: both terms of the Hessian count
    k = rng.uniform(0.5, 2.0, H)
    energy, grad, hess = hinge_energy(X, hinges, rest, k, reference=theta)
    assert isinstance(hess, scipy.sparse.csr_matrix) and hess.shape == (3 * N, 3 * N)
    assert energy == pytest.approx(0.5 * np.sum(k * (theta - rest) ** 2), rel=1e-14)
    K = hess.toarray()
    np.testing.assert_allclose(K, K.T, rtol=0.0, atol=1e-12 * np.abs(K).max())
    fd_grad, fd_hess = np.zeros(3 * N), np.zeros((3 * N, 3 * N))
    for d in range(3 * N):
        Xp, Xm = X.copy(), X.copy()
        Xp.flat[d] += STEP
        Xm.flat[d] -= STEP
        Ep, gp, _ = hinge_energy(Xp, hinges, rest, k, reference=theta)
        Em, gm, _ = hinge_energy(Xm, hinges, rest, k, reference=theta)
        fd_grad[d] = (Ep - Em) / (2.0 * STEP)
        fd_hess[:, d] = (gp - gm).ravel() / (2.0 * STEP)
    assert np.linalg.norm(fd_grad - grad.ravel()) / np.linalg.norm(grad) < 1e-6
    assert np.linalg.norm(fd_hess - K) / np.linalg.norm(K) < 1e-5
    # the repeated hinge (same nodes, its own rest angle and stiffness) adds on top of the others
    parts = [hinge_energy(X, hinges[s], rest[s], k[s], reference=theta[s]) for s in (slice(0, -1), slice(-1, None))]
    assert energy == pytest.approx(parts[0][0] + parts[1][0], rel=1e-14)
    np.testing.assert_allclose(grad, parts[0][1] + parts[1][1], rtol=0.0, atol=1e-14 * np.abs(grad).max())
    np.testing.assert_allclose(K, parts[0][2].toarray() + parts[1][2].toarray(), rtol=0.0,
                               atol=1e-14 * np.abs(K).max())


def test_hinge_energy_takes_scalars_and_handles_no_hinges():
    X = np.array([[0.5, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 1.0]])
    energy, grad, hess = hinge_energy(X, [[0, 1, 2, 3]], np.pi, 2.0)
    assert energy == pytest.approx((np.pi / 2) ** 2, rel=1e-14)
    energy, grad, hess = hinge_energy(X, np.zeros((0, 4), int), [], [])
    assert energy == 0.0 and grad.shape == (4, 3) and not grad.any() and hess.shape == (12, 12) and hess.nnz == 0
    theta, g, h = dihedral_derivatives(X, np.zeros((0, 4), int))
    assert theta.shape == (0,) and g.shape == (0, 4, 3) and h.shape == (0, 12, 12)


@pytest.mark.parametrize("call", [
    lambda: dihedral_angles(np.zeros((4, 2)), [[0, 1, 2, 3]]),
    lambda: dihedral_angles(np.zeros(12), [[0, 1, 2, 3]]),
    lambda: dihedral_angles(np.zeros((4, 3)), [[0, 1, 2]]),
    lambda: dihedral_angles(np.zeros((4, 3)), [0, 1, 2, 3]),
    lambda: dihedral_angles(np.zeros((4, 3)), [[0.0, 1.0, 2.0, 3.0]]),
    lambda: dihedral_angles(np.zeros((4, 3)), [[0, 1, 2, 4]]),
    lambda: dihedral_angles(np.zeros((4, 3)), [[-1, 1, 2, 3]]),
    lambda: dihedral_angles(np.zeros((4, 3)), [[0, 1, 2, 3]], reference=[1.0, 2.0]),
    lambda: dihedral_derivatives(np.zeros((4, 3)), [[0, 1, 2, 3]], reference=np.zeros((1, 1))),
    lambda: hinge_energy(np.zeros((4, 3)), [[0, 1, 2, 3]], [1.0, 2.0], 1.0),
    lambda: hinge_energy(np.zeros((4, 3)), [[0, 1, 2, 3]], 1.0, np.ones((1, 1))),
])
def test_bad_shapes_raise_a_value_error_that_says_what_is_wrong(call):
    with pytest.raises(InvalidParameterError, match="must"):
        call()
    assert issubclass(InvalidParameterError, ValueError)
