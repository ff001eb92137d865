"""The shell and hinged solids of n-fold symmetric designs built from one wedge (:mod:`cko.fabrication.solid.wedge`).

Each is compared with the solid it replaces, manifold3d's union of every part
(the construction ``make_solid`` falls back to), by their symmetric
difference; the symmetry test and the fallbacks against designs that are not
symmetric or seams that do not match.
"""

import dataclasses
import math

import numpy as np
import pytest

import cko
from common import PAPER_DESIGNS, random_tessellation
from cko import tolerances as tol
from cko.design.mesh import facet_mesh
from cko.errors import FabricationError
from cko.fabrication.solid import SolidOptions, make_solid
from cko.fabrication.solid import build as B
from cko.fabrication.solid import wedge as W

SURFACE = {"name": "s", "kind": "surface", "n": 10, "layers": 6, "developable": False,
           "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}}


def _union_of_every_part(monkeypatch, mesh, scale, mode):
    with monkeypatch.context() as m:
        m.setattr(B, "symmetry_order", lambda points, vertices: 1)
        solid = make_solid(mesh, scale_mm=scale, options=SolidOptions(mode=mode))
    assert solid.construction == "union of every part"
    return solid


def _assert_same_solid(a, b):
    """Two solids are one: the symmetric difference, volume, genus, bodies and bounding box."""
    va, vb = a.manifold.volume(), b.manifold.volume()
    assert abs(va - vb) <= 1e-12 * vb
    assert (a.manifold - b.manifold).volume() <= 1e-10 * vb
    assert (b.manifold - a.manifold).volume() <= 1e-10 * vb
    assert a.manifold.genus() == b.manifold.genus() == a.expected_genus
    assert len(a.manifold.decompose()) == 1
    np.testing.assert_allclose(a.manifold.bounding_box(), b.manifold.bounding_box(), rtol=0, atol=1e-9)


def _meshes():
    spec = dict(SURFACE)
    yield "fig8a 6 x 10", facet_mesh(cko.solve(spec).tessellation), 10
    yield "fig12b (corner cuts)", facet_mesh(cko.solve(PAPER_DESIGNS["fig12b"]).tessellation), 8
    rng = np.random.default_rng(9001)
    yield "random bistable", facet_mesh(random_tessellation(rng, int(rng.integers(4, 9)), int(rng.integers(1, 5)))), None


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["shell", "hinged"])
def test_wedge_copies_stitch_into_the_union_of_every_part(monkeypatch, mode):
    """On a surface design, the corner-cut fig 12b trilayer and a random bistable one, shell and hinged: the
    solid from one wedge is the union of every part (symmetric difference ~0), and passes every check."""
    for name, mesh, n in _meshes():
        scale = 40.0
        try:
            solid = make_solid(mesh, scale_mm=scale, options=SolidOptions(mode=mode))
        except FabricationError:
            assert mode == "hinged"                  # a hinge too large for a sharp crease: refused
            continue
        k = n or int(np.sum(np.isclose(mesh.vertices[:, 2], mesh.vertices[:, 2].min())))  # cells a ring
        assert solid.construction == f"{k} copies of one wedge ({k}-fold symmetry)", name
        assert all(c.passed for c in solid.checks), (name, [c for c in solid.checks if not c.passed])
        _assert_same_solid(solid, _union_of_every_part(monkeypatch, mesh, scale, mode))


def test_symmetry_order_of_a_tessellations_parts_and_of_broken_copies():
    """The parts of a 10-cell design are 10-fold symmetric; moving one part by 1e-7 of the design, dropping
    one, or moving one vertex of the design breaks it."""
    mesh = facet_mesh(cko.solve(dict(SURFACE)).tessellation)
    plan = B._plan(mesh, 10.0, SolidOptions(mode="shell"))
    points, V = B._part_points(plan), np.asarray(mesh.vertices) * 10.0
    assert W.symmetry_order(points, V) == 10
    size = float(np.max(np.ptp(V, axis=0)))
    moved = list(points)
    moved[7] = moved[7] + [1e-7 * size, 0.0, 0.0]
    assert W.symmetry_order(moved, V) == 1
    inside = list(points)                           # within the tolerance: still symmetric
    inside[7] = inside[7] + [0.1 * tol.SOLID_SYMMETRY_RTOL * size, 0.0, 0.0]
    assert W.symmetry_order(inside, V) == 10
    assert W.symmetry_order(points[:-1], V) == 1
    V2 = V.copy()
    V2[3, 0] += 1e-7 * size
    assert W.symmetry_order(points, V2) == 1


def test_an_asymmetric_design_is_built_as_the_union_of_every_part():
    """One vertex moved by 1e-4 of the design: no symmetry, the union of every part, every check passed."""
    mesh = facet_mesh(cko.solve(dict(SURFACE)).tessellation)
    V = np.array(mesh.vertices, float)
    V[12] += 1e-4 * float(np.max(np.ptp(V, axis=0))) * np.array([1.0, 0.5, 0.0])
    solid = make_solid(dataclasses.replace(mesh, vertices=V), scale_mm=10.0, options=SolidOptions(mode="shell"))
    assert solid.construction == "union of every part"
    assert all(c.passed for c in solid.checks)


def test_seams_that_do_not_match_fall_back_to_the_union(monkeypatch):
    """With a snap distance below the seams' rounding the loops cannot be matched: :class:`WedgeFailed`, and
    make_solid builds the union of every part instead (the same solid)."""
    mesh = facet_mesh(cko.solve(dict(SURFACE)).tessellation)
    plan = B._plan(mesh, 10.0, SolidOptions(mode="shell"))
    points = B._part_points(plan)
    assert W.wedge_solid(points, 10, plan.slab, "shell").genus() == 1
    monkeypatch.setattr(tol, "SOLID_SEAM_SNAP_ATOL_MM", 1e-300)
    with pytest.raises(W.WedgeFailed):
        W.wedge_solid(points, 10, plan.slab, "shell")
    solid = make_solid(mesh, scale_mm=10.0, options=SolidOptions(mode="shell"))
    assert solid.construction == "union of every part"
    monkeypatch.undo()
    _assert_same_solid(make_solid(mesh, scale_mm=10.0, options=SolidOptions(mode="shell")), solid)


def test_a_wedge_needs_three_cells_and_parts_clear_of_the_axis():
    mesh = facet_mesh(cko.solve(dict(SURFACE)).tessellation)
    plan = B._plan(mesh, 10.0, SolidOptions(mode="shell"))
    points = B._part_points(plan)
    with pytest.raises(W.WedgeFailed, match="n >= 3"):
        W.wedge_solid(points, 2, plan.slab, "shell")
    across = points + [np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])]
    with pytest.raises(W.WedgeFailed, match="axis"):
        W.wedge_solid(across, 10, plan.slab, "shell")


def test_clipped_part_is_the_part_cut_by_the_half_space():
    """The hull of :func:`_clip`'s points is the convex part cut by the half-space: its volume against the
    exact cut of a unit cube by a plane at 30 degrees through its centre (half the cube)."""
    cube = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)]) - 0.5
    a = math.radians(30)
    normal = np.array([-math.sin(a), math.cos(a), 0.0])
    p = W._clip(cube, normal)
    assert np.all(p @ normal >= -1e-15)
    from scipy.spatial import ConvexHull
    assert ConvexHull(p).volume == pytest.approx(0.5, rel=1e-12)
    assert W._clip(cube, np.array([0.0, 0.0, 1.0])).shape[0] >= 8     # the cut face's 4 corners and the top 4
    np.testing.assert_array_equal(W._clip(cube + [0, 0, 1.0], np.array([0.0, 0.0, 1.0])), cube + [0, 0, 1.0])


@pytest.mark.parametrize("scale", [10.0, 40.0])
def test_touching_thickness_of_a_symmetric_design_from_one_orbit_of_parts(monkeypatch, scale):
    """The thickness at which parts that share no vertex touch, tested from one facet and one vertex of each
    orbit, equals the one tested over every pair (to rounding), on a surface design and a random bistable
    one; without symmetry every pair is tested."""
    from cko.fabrication.solid.facets import _facets
    rng = np.random.default_rng(9003)
    for mesh in (facet_mesh(cko.solve(dict(SURFACE, n=12, layers=8)).tessellation),
                 facet_mesh(random_tessellation(rng, int(rng.integers(4, 9)), int(rng.integers(1, 5))))):
        fc, V = _facets(mesh, scale), np.asarray(mesh.vertices) * scale
        args = (fc.normal, V, np.asarray(mesh.faces), np.asarray(mesh.edges), fc.P, 1e9)
        calls = []
        real = B._touching_below
        monkeypatch.setattr(B, "_touching_below", lambda *a: calls.append(len(a[-1][0])) or real(*a))
        some, _ = B._touching_thickness(*args)
        monkeypatch.setattr(B, "symmetry_order", lambda points, vertices: 1)
        every, _ = B._touching_thickness(*args)
        monkeypatch.undo()
        assert math.isfinite(every) and abs(some - every) <= 1e-12 * every
        assert calls[0] * W.symmetry_order(list(fc.P), V) == len(fc.P) and calls[-1] == len(fc.P)


def test_symmetric_joints_hulled_one_orbit_at_a_time_are_the_joints_hulls():
    """The joints' quadrature hulls from one orbit, rotated (:func:`orbits`), hold the same points as the
    hulls of every joint: volumes to 1e-9 and, at points near each joint, the same inside/outside verdict
    (points closer than 1e-9 of the joint to its faces aside); an asymmetric family is hulled one by one."""
    from cko.fabrication.solid import volume as Vm
    mesh = facet_mesh(cko.solve(dict(SURFACE, n=12, layers=8)).tessellation)
    plan = B._plan(mesh, 10.0, SolidOptions(mode="shell"))
    V = np.asarray(mesh.vertices) * 10.0
    n, rep, k = W.orbits(plan.joints, V)
    assert n == 12 and np.unique(rep).size * 12 == len(plan.joints) and np.all(np.bincount(k) == np.unique(rep).size)
    every, some = Vm._hulls_of(plan.joints), Vm._hulls_of(plan.joints, V)
    np.testing.assert_allclose(some.volumes, every.volumes, rtol=1e-9)
    rng = np.random.default_rng(5)
    for j in rng.choice(len(plan.joints), 20, replace=False):
        p = plan.joints[j]
        x = p.mean(axis=0) + (rng.random((500, 3)) - 0.5) * 2 * np.ptp(p, axis=0)
        depth = [np.min(g.offsets[j] - x @ g.normals[j].T, axis=1) for g in (every, some)]
        clear = np.abs(depth[0]) > 1e-9 * float(np.max(np.ptp(p, axis=0)))
        np.testing.assert_array_equal(depth[0][clear] > 0, depth[1][clear] > 0)
        assert (depth[0] > 0).any() and (depth[0] <= 0).any()
    moved = list(plan.joints)
    moved[3] = moved[3] + 1e-6
    assert W.orbits(moved, V) is None


def test_a_wedge_whose_seams_are_empty_falls_back(monkeypatch):
    """A wedge solid that does not reach its half-planes (its cut faces made empty here) raises WedgeFailed,
    not an indexing error, and make_solid builds the union of every part."""
    mesh = facet_mesh(cko.solve(dict(SURFACE)).tessellation)
    monkeypatch.setattr(W, "_cut_faces", lambda P, T, theta0, step: (np.zeros(len(P), bool),) * 2
                        + (np.zeros(len(T), bool),) * 2)
    plan = B._plan(mesh, 10.0, SolidOptions(mode="shell"))
    with pytest.raises(W.WedgeFailed, match="boundary loop"):
        W.wedge_solid(B._part_points(plan), 10, plan.slab, "shell")
    solid = make_solid(mesh, scale_mm=10.0, options=SolidOptions(mode="shell"))
    assert solid.construction == "union of every part" and all(c.passed for c in solid.checks)
