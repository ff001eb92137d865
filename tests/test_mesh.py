"""cko.design.mesh: grid topology, the facet mesh and its signed fold angles, against independent counts and geometry."""

import numpy as np
import pytest
from common import random_tessellation

from cko import solve
from cko.design.mesh import EDGE_KINDS, assignment_from_fold_angle, facet_mesh, fold_angles, grid_topology
from cko.tolerances import FLAT_FOLD_ANGLE_ATOL_DEG

RING, MOUNTAIN, VALLEY = (EDGE_KINDS.index(k) for k in ("ring", "mountain", "valley"))


@pytest.fixture(scope="module")
def hyperboloid():
    spec = {"name": "h", "kind": "surface", "n": 8, "layers": 3,
            "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-2, 2]}}
    return solve(spec).tessellation


# ------------------------------------------------------------------------------------------------ topology
@pytest.mark.parametrize("rows, cols", [(1, 3), (3, 8), (5, 13)])
def test_closed_grid_counts_and_euler_characteristic_of_a_tube(rows, cols):
    g = grid_topology(rows, cols, closed=True)
    V, E, F = len(g.ring), len(g.edges), len(g.faces)
    assert V == (rows + 1) * cols and F == 2 * rows * cols
    assert np.bincount(g.kind, minlength=3).tolist() == [(rows + 1) * cols, rows * cols, rows * cols]
    assert V - E + F == 0                                              # a tube (annulus)
    assert g.ring.max() == rows and g.column.max() == cols - 1


@pytest.mark.parametrize("rows, cols", [(1, 1), (2, 5), (4, 9)])
def test_open_grid_counts_and_euler_characteristic_of_a_strip(rows, cols):
    g = grid_topology(rows, cols, closed=False)
    V, E, F = len(g.ring), len(g.edges), len(g.faces)
    assert V == (rows + 1) * (cols + 1) and F == 2 * rows * cols
    assert np.bincount(g.kind, minlength=3).tolist() == [(rows + 1) * cols, rows * (cols + 1), rows * cols]
    assert V - E + F == 1                                              # a disc


@pytest.mark.parametrize("closed", [True, False])
def test_faces_are_consistently_oriented_and_use_exactly_the_edges(closed):
    rows, cols = 3, 7
    g = grid_topology(rows, cols, closed=closed)
    directed = [(f[i], f[(i + 1) % 3]) for f in g.faces for i in range(3)]
    assert len(set(directed)) == len(directed)                         # no directed edge twice: oriented
    undirected = {frozenset(e) for e in directed}
    assert undirected == {frozenset(e) for e in g.edges.tolist()} and len(undirected) == len(g.edges)
    # interior edges bound two faces, boundary edges one: the boundary is the two end rings (+ the seams, open)
    uses = {frozenset(e): 0 for e in g.edges.tolist()}
    for e in directed:
        uses[frozenset(e)] += 1
    boundary = [e for e, k in zip(g.edges.tolist(), g.kind) if uses[frozenset(e)] == 1]
    end_rings = 2 * cols
    assert len(boundary) == end_rings + (0 if closed else 2 * rows)


def test_edges_join_the_documented_corners():
    rows, cols = 2, 5
    g = grid_topology(rows, cols, closed=True)
    vid = lambda i, k: i * cols + k % cols  # noqa: E731
    for (p, q), kind, i, k in zip(g.edges, g.kind, g.edge_ring, g.edge_column):
        want = {RING: (vid(i, k), vid(i, k + 1)), MOUNTAIN: (vid(i, k), vid(i + 1, k)),
                VALLEY: (vid(i, k), vid(i + 1, k + 1))}[kind]
        assert {p, q} == set(want)
        assert (g.ring[p], g.column[p]) == divmod(p, cols)


# ------------------------------------------------------------------------------------------- facet mesh
@pytest.mark.parametrize("states", [1, 2])
def test_zero_energy_states_keep_every_edge_length(hyperboloid, states):
    """(2.13): in a zero-energy state the creases keep their lengths c and d (2.1); the rings are b."""
    t = hyperboloid
    mesh = facet_mesh(t, states)
    L = np.linalg.norm(mesh.vertices[mesh.edges[:, 0]] - mesh.vertices[mesh.edges[:, 1]], axis=1)
    g = grid_topology(t.m, t.n, closed=True)
    d = np.sqrt(t.b[:-1] ** 2 + t.c ** 2 - 2 * t.b[:-1] * t.c * np.cos(t.beta))
    want = np.where(g.kind == RING, t.b[np.minimum(g.edge_ring, t.m)],
                    np.where(g.kind == MOUNTAIN, t.c[np.minimum(g.edge_ring, t.m - 1)],
                             d[np.minimum(g.edge_ring, t.m - 1)]))
    np.testing.assert_allclose(L, want, rtol=1e-12)
    assert mesh.vertices.shape == ((t.m + 1) * t.n, 3) and mesh.faces.shape == (2 * t.m * t.n, 3)


def test_face_normals_point_out_of_the_tube(hyperboloid):
    mesh = facet_mesh(hyperboloid)
    T = mesh.vertices[mesh.faces]
    normal = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    centre = T.mean(axis=1)
    radial = centre * np.array([1.0, 1.0, 0.0])                       # from the axis (z) to the facet
    assert np.all(np.einsum("ij,ij->i", normal, radial) > 0)


def _reference_fold_angles(vertices, faces, edges):
    """Fold angle of every edge from the two faces on it, by another route than cko's: the unsigned angle
    between their normals (``arccos``), valley (positive) when the far corner of the second face lies on the
    top side (outward normal) of the first, i.e. the top surfaces turn towards each other.  NaN on the
    boundary."""
    faces_of = {}
    for f, tri in enumerate(faces):
        for i in range(3):
            faces_of.setdefault(frozenset((tri[i], tri[(i + 1) % 3])), []).append(f)
    out = np.full(len(edges), np.nan)
    for j, (p, q) in enumerate(edges):
        fs = faces_of[frozenset((p, q))]
        if len(fs) != 2:
            continue
        P = [vertices[faces[f]] for f in fs]
        n1, n2 = (np.cross(X[1] - X[0], X[2] - X[0]) for X in P)
        n1, n2 = n1 / np.linalg.norm(n1), n2 / np.linalg.norm(n2)
        far = next(v for v in faces[fs[1]] if v not in (p, q))
        magnitude = np.degrees(np.arccos(np.clip(n1 @ n2, -1.0, 1.0)))
        out[j] = magnitude if n1 @ (vertices[far] - vertices[p]) > 0 else -magnitude
    return out


@pytest.mark.parametrize("seed, states", [(0, 1), (0, 2), (3, 1), (5, 2)])
def test_fold_angles_match_an_independent_dihedral_computation(seed, states):
    t = random_tessellation(np.random.default_rng(seed), int(np.random.default_rng(seed).integers(4, 9)), 3)
    mesh = facet_mesh(t, states)
    ref = _reference_fold_angles(mesh.vertices, mesh.faces, mesh.edges)
    assert np.array_equal(np.isnan(mesh.fold_angle), np.isnan(ref))
    ok = ~np.isnan(ref)
    # arccos loses ~sqrt(eps) near 0 and 180 degrees: 1e-5 degrees is far below any design difference
    np.testing.assert_allclose(mesh.fold_angle[ok], ref[ok], atol=1e-5)


def test_boundary_rings_have_no_fold_angle_and_creases_all_have_one(hyperboloid):
    t = hyperboloid
    a = fold_angles(t.vertices(1))
    assert a["mountain"].shape == a["valley"].shape == (t.m, t.n) and a["ring"].shape == (t.m + 1, t.n)
    assert np.all(np.isnan(a["ring"][[0, -1]])) and not np.any(np.isnan(a["ring"][1:-1]))
    assert np.all(np.isfinite(a["mountain"])) and np.all(np.isfinite(a["valley"]))


@pytest.mark.parametrize("design, states", [("hyperboloid", 1), ("random", 1), ("random", 2)])
def test_mountain_creases_fold_mountain_and_valley_creases_valley(hyperboloid, design, states):
    """The paper's names: c is a mountain, d a valley, seen from outside the tube (the top of the paper).

    In both zero-energy states of layers that are not folded flat (the random layers have h > 0.05 c); a
    folded-flat state (the hyperboloid's h2 = 0) has its creases at +-180 degrees, where the sign is moot."""
    t = hyperboloid if design == "hyperboloid" else random_tessellation(np.random.default_rng(11), 7, 4)
    mesh = facet_mesh(t, states)
    assign = mesh.assignment
    assert set(assign[mesh.kind == MOUNTAIN]) == {"M"} and set(assign[mesh.kind == VALLEY]) == {"V"}
    assert np.all(mesh.fold_angle[mesh.kind == MOUNTAIN] < 0) and np.all(mesh.fold_angle[mesh.kind == VALLEY] > 0)
    ring = assign[mesh.kind == RING]
    assert np.count_nonzero(ring == "B") == 2 * t.n                    # the two end rings are the boundary


def test_a_folded_flat_state_folds_its_creases_through_180_degrees(hyperboloid):
    mesh = facet_mesh(hyperboloid, 2)                                  # h2 = 0: every layer flat
    crease = mesh.kind != RING
    np.testing.assert_allclose(np.abs(mesh.fold_angle[crease]), 180.0, atol=1e-6)


def test_a_flat_sheet_has_flat_creases():
    # vertex k of ring i at (k, i, 0): a planar grid, except the cell that closes the tube (columns 3 -> 0),
    # which lies in the plane upside down, so the creases beside it fold through 180 degrees
    V = np.zeros((3, 4, 3))
    V[..., 1], V[..., 0] = np.meshgrid(np.arange(3.0), np.arange(4.0), indexing="ij")
    a = fold_angles(V)
    assert np.allclose(a["valley"], 0.0, atol=1e-12)
    assert np.allclose(a["mountain"][:, 1:-1], 0.0, atol=1e-12)
    assert np.allclose(np.abs(a["mountain"][:, [0, -1]]), 180.0, atol=1e-12)
    assert set(assignment_from_fold_angle(a["valley"]).ravel()) == {"F"}


# ---------------------------------------------------------------------------------------------- assignment
def test_assignment_signs_threshold_and_boundary():
    flat = FLAT_FOLD_ANGLE_ATOL_DEG                                    # the default threshold
    angle = np.array([[90.0, -90.0, 0.0], [0.1 * flat, -0.1 * flat, np.nan], [2 * flat, -2 * flat, 180.0]])
    got = assignment_from_fold_angle(angle)
    assert got.shape == angle.shape
    assert got.tolist() == [["V", "M", "F"], ["F", "F", "B"], ["V", "M", "V"]]
    assert assignment_from_fold_angle([0.5, -0.5], flat_deg=1.0).tolist() == ["F", "F"]
