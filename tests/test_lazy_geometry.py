"""Each output builds only the geometry it uses, and nothing is built twice (call counting).

Counted through public names only, so renaming a private builder cannot break
these tests: the 3D geometry of a fabrication run (vertices, fold angles and
facet mesh of each state) by :attr:`cko.design.mesh.LazyGeometry.builds` of the
run's geometry; everything else by wrapping public callables (of ``cko``,
shapely, manifold3d and scipy) wherever a ``cko`` module holds a reference to
them (modules import functions by name), so a call from any module is counted.
"""

import json
import os
import sys
from collections import Counter

import manifold3d as m3
import numpy as np
import pytest
import scipy.spatial
import shapely

import cko
import cko.design.energy_programming
import cko.design.mesh
import cko.design.tessellation
import cko.fabrication.crease_pattern
import cko.fabrication.exchange.fold
import cko.fabrication.fabricate
import cko.fabrication.preview
import cko.fabrication.solid
from cko.design.mesh import LazyGeometry
from cko.fabrication.crease_pattern import crease_pattern
from cko.fabrication.exchange.fold import fold_document
from cko.fabrication.fabricate import FabricationOptions, fabricate, fabricate_design
from cko.fabrication.solid import SolidOptions, solid_parts

SURFACE = {"name": "hyp-3x8", "kind": "surface", "n": 8, "layers": 3,
           "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-2, 2]}}
ENERGY = {"name": "bistable-layer", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1.0e-3}]}

#: label -> the public builder counted: a callable (replaced wherever a cko module holds it) or
#: (owner, attribute) for a method or a function of a library module.
BUILDERS = {
    "vertices": (cko.design.tessellation.Tessellation, "vertices"),
    "fold angles": cko.design.mesh.fold_angles,
    "facet mesh": cko.design.mesh.facet_mesh,
    "crease pattern": cko.fabrication.crease_pattern.crease_pattern,
    "solid": cko.fabrication.solid.make_solid,
    "polygon union": (shapely, "union_all"),            # a piece's outline; the DXF check's re-read shapes
    "convex hull (qhull)": scipy.spatial.ConvexHull,    # the volume check's convex parts
    "hull": (m3.Manifold, "hull_points"),
    "sphere": (m3.Manifold, "sphere"),
    "boolean": (m3.Manifold, "batch_boolean"),
    "mesh64": (m3, "Mesh64"),
}
SOLID_BUILDERS = ("solid", "convex hull (qhull)", "hull", "sphere", "boolean", "mesh64")
FABRICATION_BUILDERS = ("fold angles", "facet mesh", "crease pattern", "polygon union") + SOLID_BUILDERS
#: Every piece of a run's LazyGeometry in both states, each built once.
BOTH_STATES_ONCE = Counter({f"{piece} ({state})": 1 for piece in ("vertices", "fold angles", "facet mesh")
                            for state in ("deployed", "folded")})


class Calls:
    """Counts per builder; per label the states argument and the result of each call; the LazyGeometry made."""

    def __init__(self):
        self.count = Counter()
        self.states = {}
        self.results = {}
        self.geometries = []


def _replace_everywhere(monkeypatch, raw, new):
    """Replace every reference to ``raw`` held by a loaded ``cko`` module with ``new``."""
    for name, mod in list(sys.modules.items()):
        if mod is not None and (name == "cko" or name.startswith("cko.")):
            for key, value in list(vars(mod).items()):
                if value is raw:
                    monkeypatch.setattr(mod, key, new)


def _counting(monkeypatch, builders=BUILDERS):
    calls = Calls()
    for label, target in builders.items():
        owner, attr = target if isinstance(target, tuple) else (None, None)
        raw = target if owner is None else owner.__dict__[attr] if isinstance(owner, type) else getattr(owner, attr)

        def wrapper(*args, _f=raw, _label=label, **kwargs):
            calls.count[_label] += 1
            if _label in ("vertices", "facet mesh"):
                calls.states.setdefault(_label, []).append(args[1] if len(args) > 1 else kwargs.get("states", 1))
            out = _f(*args, **kwargs)
            calls.results.setdefault(_label, []).append(out)
            return out

        if owner is None:
            _replace_everywhere(monkeypatch, raw, wrapper)
        elif isinstance(owner, type):
            monkeypatch.setattr(owner, attr, wrapper if isinstance(raw, type(wrapper)) else staticmethod(wrapper))
        else:
            monkeypatch.setattr(owner, attr, wrapper)

    class Recorded(LazyGeometry):                           # every LazyGeometry a cko module makes
        def __init__(self, t):
            super().__init__(t)
            calls.geometries.append(self)

    _replace_everywhere(monkeypatch, LazyGeometry, Recorded)
    return calls


@pytest.fixture(scope="module")
def surface():
    return cko.solve(SURFACE)


def _design_dir(tmp_path, result):
    d = tmp_path / "design"
    d.mkdir()
    with open(d / "design.json", "w") as f:
        json.dump(result.to_dict(), f, indent=1)
    return d


# ----------------------------------------------------------------- the counter itself
def test_counter_sees_calls_through_every_module_reference(monkeypatch, surface):
    t = surface.tessellation
    calls = _counting(monkeypatch)
    cko.design.mesh.facet_mesh(t)
    crease_pattern(t, scale_mm=5.0)          # the test module's own reference is not wrapped ...
    cko.fabrication.crease_pattern.crease_pattern(t, scale_mm=5.0)       # ... the module's is
    m3.Manifold.hull_points(np.eye(4, 3))
    assert calls.count["facet mesh"] == 1
    assert calls.count["crease pattern"] == 1
    assert calls.count["fold angles"] == 3                  # the mesh's and each pattern's own
    assert calls.count["vertices"] == 3
    assert calls.count["hull"] == 1
    # each pattern without a shared geometry makes its own, and builds from it only the fold angles it draws
    assert len(calls.geometries) == 2
    for g in calls.geometries:
        assert g.builds == Counter({"vertices (deployed)": 1, "fold angles (deployed)": 1})
    assert calls.count["polygon union"] == 2 * len(calls.results["crease pattern"][0].pieces)   # one per outline


def test_builds_counts_each_piece_of_each_state_once(monkeypatch, surface):
    t = surface.tessellation
    calls = _counting(monkeypatch)
    g = LazyGeometry(t)
    assert g.builds == Counter()                            # nothing until asked
    mesh = g.facet_mesh("deployed")
    assert g.facet_mesh(1) is mesh and g.facet_mesh(np.ones(t.m, int)) is mesh
    g.vertices(2), g.vertices([2] * t.m), g.fold_angles(1)
    mixed = [1, 2] + [1] * (t.m - 2)
    g.vertices(mixed)
    assert g.builds == Counter({"vertices (deployed)": 1, "fold angles (deployed)": 1, "facet mesh (deployed)": 1,
                                "vertices (folded)": 1, "vertices (states 1,2,1)": 1})
    # every build is a real one, and nothing else builds: the public builders ran exactly that often
    assert calls.count["vertices"] == sum(c for k, c in g.builds.items() if k.startswith("vertices"))
    assert calls.count["fold angles"] == 1 and calls.count["facet mesh"] == 1
    assert np.array_equal(g.vertices(mixed), t.vertices(mixed))


# ------------------------------------------------------------------------- design
def test_surface_solve_builds_no_fabrication_geometry(monkeypatch):
    calls = _counting(monkeypatch)
    result = cko.solve(SURFACE)
    assert result.passed
    for label in FABRICATION_BUILDERS:
        assert calls.count[label] == 0, label
    assert calls.geometries == []
    # the checks (ring compatibility, facet fit) look at the deployed state only
    assert set(calls.states.get("vertices", [])) <= {1}


def test_energy_solver_uses_only_the_unit_model(monkeypatch):
    calls = _counting(monkeypatch)
    chosen, branches = cko.design.energy_programming.solve_energy(ENERGY["n"], ENERGY["targets"])
    assert branches
    assert sum(calls.count.values()) == 0, dict(calls.count)
    assert calls.geometries == []


def test_energy_solve_builds_no_fabrication_geometry(monkeypatch):
    calls = _counting(monkeypatch)
    result = cko.solve(ENERGY)
    assert result.passed
    for label in FABRICATION_BUILDERS:
        assert calls.count[label] == 0, label
    assert calls.count["vertices"] == 0                     # the checks compare rings, not 3D vertices


# ---------------------------------------------------------------------- fabricate
def _one_run_geometry(calls):
    """The run's own LazyGeometry: one per run, and no 3D geometry built outside it."""
    (g,) = calls.geometries
    for piece in ("vertices", "fold angles", "facet mesh"):
        assert calls.count[piece] == sum(c for k, c in g.builds.items() if k.startswith(piece + " (")), piece
    return g


def _solid_reference(surface):
    """Calls of one build of the default shell's parts (:func:`solid_parts`: the plan and each part, once)."""
    mesh = cko.design.mesh.facet_mesh(surface.tessellation)
    with pytest.MonkeyPatch.context() as mp:
        calls = _counting(mp)
        parts = solid_parts(mesh, scale_mm=5.0, options=SolidOptions(mode="shell"))
    assert calls.count["hull"] == sum(len(v) for v in parts.values())     # one hull per convex part
    return calls.count


def test_fabricate_builds_each_geometry_once(monkeypatch, tmp_path, surface):
    reference = _solid_reference(surface)
    d = _design_dir(tmp_path, surface)
    calls = _counting(monkeypatch)
    result = fabricate(d, scale_mm=5.0, workers=1)          # non-developable: shell solid by default; one process
    assert result.passed
    names = {os.path.basename(p) for p in result.files}
    assert names >= {"model.stl", "pattern.svg", "model.svg", "pattern.fold"}
    # 3D geometry: each piece of each state once, deployed shared by the pattern, model.svg and the solid
    assert _one_run_geometry(calls).builds == BOTH_STATES_ONCE
    assert calls.count["crease pattern"] == 1               # FOLD and the previews reuse it
    # one union per piece's outline (nesting, checks, DXF, preview share it), one per DXF check of what it re-read
    pieces = calls.results["crease pattern"][0].pieces
    assert calls.count["polygon union"] <= len(pieces) + sum(n.startswith("crease_pattern") for n in names)
    # the solid: built once, its plan once (the volume check reuses the plan's parts), at most one hull per
    # convex part (from one wedge of the symmetric design: only the parts that meet it, clipped)
    assert calls.count["solid"] == 1
    assert calls.count["convex hull (qhull)"] == reference["convex hull (qhull)"]
    assert 0 < calls.count["hull"] < reference["hull"]


def test_make_solid_builds_its_plan_and_parts_once(monkeypatch, surface):
    reference = _solid_reference(surface)
    mesh = cko.design.mesh.facet_mesh(surface.tessellation)
    calls = _counting(monkeypatch)
    solid = cko.fabrication.solid.make_solid(mesh, scale_mm=5.0, options=SolidOptions(mode="shell"))
    assert all(c.passed for c in solid.checks)
    assert solid.construction == "8 copies of one wedge (8-fold symmetry)"
    assert 0 < calls.count["hull"] < reference["hull"]           # the parts that meet the wedge, clipped
    assert calls.count["convex hull (qhull)"] == reference["convex hull (qhull)"] > 0
    # without the symmetry: the union of every part, each part's hull once
    calls = _counting(monkeypatch)
    monkeypatch.setattr(cko.fabrication.solid.build, "symmetry_order", lambda points, vertices: 1)
    solid = cko.fabrication.solid.make_solid(mesh, scale_mm=5.0, options=SolidOptions(mode="shell"))
    assert solid.construction == "union of every part" and all(c.passed for c in solid.checks)
    assert calls.count["hull"] == reference["hull"] > 0


def test_outline_built_once_per_piece(monkeypatch, surface):
    calls = _counting(monkeypatch)
    cp = cko.fabrication.crease_pattern.crease_pattern(surface.tessellation, scale_mm=5.0)
    built = calls.count["polygon union"]
    assert built <= len(cp.pieces)                          # at most one union per piece while building
    # nesting, the checks, the DXF and the preview all ask for the outline: the same object, no new union
    for p in cp.pieces:
        assert p.outline() is p.outline()
        p.outline().bounds
    assert calls.count["polygon union"] == built


def test_fabricate_without_solid_builds_no_solid(monkeypatch, tmp_path, surface):
    d = _design_dir(tmp_path, surface)
    calls = _counting(monkeypatch)
    result = fabricate(d, scale_mm=5.0, solid="none")
    assert not any(p.endswith((".stl", ".3mf")) for p in result.files)
    for label in SOLID_BUILDERS:
        assert calls.count[label] == 0, label
    assert calls.count["crease pattern"] == 1
    assert _one_run_geometry(calls).builds == BOTH_STATES_ONCE      # model.svg: deployed and folded


def test_fold_file_reuses_the_pattern_and_the_shared_vertices(monkeypatch, surface):
    t = surface.tessellation
    geometry = LazyGeometry(t)
    cp = crease_pattern(t, scale_mm=5.0, geometry=geometry)
    before = geometry.builds.copy()
    calls = _counting(monkeypatch)
    doc = fold_document(cp, t, geometry=geometry)
    # no pattern, no new 3D vertices or fold angles: the folded tube's facet mesh from the pattern's, shared
    assert dict(calls.count) == {"facet mesh": 1}, dict(calls.count)
    assert geometry.builds - before == Counter({"facet mesh (deployed)": 1})
    assert fold_document(cp, t, geometry=geometry) == doc and geometry.builds - before == Counter(
        {"facet mesh (deployed)": 1})                            # built once, then shared
    assert cko.fabrication.exchange.fold.fold_isometry(doc).passed


def test_previews_use_only_what_they_are_given(monkeypatch, tmp_path, surface):
    t = surface.tessellation
    cp = crease_pattern(t, scale_mm=5.0)
    geometry = LazyGeometry(t)
    geometry.facet_mesh(1), geometry.facet_mesh(2)
    before = geometry.builds.copy()
    calls = _counting(monkeypatch)
    cko.fabrication.preview.pattern_svg(cp)
    cko.fabrication.preview.model_svg(t, scale_mm=5.0, geometry=geometry)
    assert sum(calls.count.values()) == 0, dict(calls.count)
    assert calls.geometries == [] and geometry.builds == before


def test_fabricate_design_shares_the_deployed_mesh_with_the_solid(monkeypatch, tmp_path, surface):
    calls = _counting(monkeypatch)
    fabricate_design(surface.tessellation, tmp_path, options=FabricationOptions(scale_mm=5.0, solid="shell"),
                     workers=1)                              # one process: the counts see every build
    g = _one_run_geometry(calls)
    assert g.builds["facet mesh (deployed)"] == 1 and g.builds["facet mesh (folded)"] == 1
    assert sorted(int(s) for s in calls.states["facet mesh"]) == [1, 2]
    assert calls.results["solid"][0].options.mode == "shell"


# ----------------------------------------------------------------- shared objects
def test_lazy_geometry_is_shared_and_read_only(monkeypatch, surface):
    t = surface.tessellation
    calls = _counting(monkeypatch)
    g = LazyGeometry(t)
    mesh = g.facet_mesh(1)
    assert g.facet_mesh("deployed") is mesh and g.facet_mesh(np.ones(t.m, int)) is mesh
    assert g.fold_angles(1) is g.fold_angles(1)
    assert calls.count["vertices"] == 1 and calls.count["fold angles"] == 1 and calls.count["facet mesh"] == 1
    assert sum(g.builds.values()) == 3
    with pytest.raises(ValueError):
        g.vertices(1)[0, 0, 0] = 1.0
    plain = cko.design.mesh.facet_mesh(t, 1)
    assert np.array_equal(plain.vertices, mesh.vertices)
    assert np.array_equal(plain.fold_angle, mesh.fold_angle, equal_nan=True)


def test_cached_outline_moves_with_its_piece(surface):
    cp = crease_pattern(surface.tessellation, scale_mm=5.0)
    for p in cp.pieces:
        cached = p.outline()
        tri, tabs = p.polygons()                            # a union of its own, from the public pieces
        fresh = shapely.union_all(list(tri) + list(tabs))
        assert cached.geom_type == fresh.geom_type == "Polygon"
        assert cached.symmetric_difference(fresh).area <= 1e-9 * fresh.area      # the same region
        assert abs(cached.length - fresh.length) <= 1e-9 * fresh.length
    p = cp.pieces[0]
    before = p.outline()
    p.tabs = p.tabs[:-1]                                    # new tabs: a new outline
    assert p.outline() is not before
    assert p.outline().area < before.area


def test_volume_lower_bound_trims_only_what_reaches_past_the_ends(surface):
    from cko.fabrication.solid import SolidOptions
    from cko.fabrication.solid.build import _parts, _plan, _trim, _volume_lower_bound

    mesh = cko.design.mesh.facet_mesh(surface.tessellation)
    for mode in ("shell", "hinged"):
        plan = _plan(mesh, 5.0, SolidOptions(mode=mode))
        parts = _parts(plan, mesh, 5.0)
        every = [_trim(p, plan.slab, "panel").volume() for p in parts["panels"]]
        want = float(np.sum(every)) if mode == "hinged" else float(np.max(every))
        assert _volume_lower_bound(plan, parts) == pytest.approx(want, rel=1e-12)


# ------------------------------------------------------------------------ profile
def test_stage_times_are_exclusive_and_cover_the_block(monkeypatch):
    """The profile's attribution on a scripted clock: each interval goes to exactly one stage."""
    import types

    from cko.bench import profile

    now = [0.0]
    monkeypatch.setattr(profile, "time", types.SimpleNamespace(perf_counter=lambda: now[0]))
    inst = profile.GeometryInstrument()
    with inst.frame("outer", "A"):
        now[0] += 1
        with inst.frame("inner"):                           # no output of its own: counts go to A
            now[0] += 2
            inst.count("x")
        now[0] += 3
        inst.progress("step two")                           # a new section of the innermost stage
        now[0] += 4
        inst.count("y")
    assert dict(inst.seconds) == {"outer": 1 + 3, "inner": 2, "step two": 4}
    assert sum(inst.seconds.values()) == now[0]             # the whole block, nothing twice
    assert inst.counts == {"A": Counter({"x": 1}), "step two": Counter({"y": 1})}


def test_profile_refuses_a_builder_that_does_not_exist(monkeypatch):
    from cko.bench import profile

    monkeypatch.setattr(profile, "BUILDERS", profile.BUILDERS + [("cko.design.mesh", "renamed_builder", "x")])
    with pytest.raises(AttributeError, match=r"geometry builder cko\.design\.mesh\.renamed_builder"):
        with profile.instrumented():
            pass
    assert not getattr(cko.design.mesh.facet_mesh, "__wrapped_by_cko_profile__", False)      # all restored


@pytest.mark.slow
def test_profile_section_quick(tmp_path):
    from cko.bench.profile import TITLE, profile_section

    sec = profile_section(str(tmp_path), quick=True)
    assert sec.title == TITLE
    assert sec.markdown.startswith("## Profile: cko design + cko fabricate, 20 x 40")
    assert "6 x 10" in sec.markdown
    assert sec.figures and all(os.path.isfile(f) and f.endswith(".png") for f in sec.figures)
    assert set(os.listdir(tmp_path)) <= {"profile_stages.png", "profile.pstats", "profile.txt"}
    stages = [r for r in sec.records if r.method != "total"]
    total = next(r for r in sec.records if r.method == "total")
    assert {"spec + solve", "checks", "crease pattern", "DXF write", "DXF verify (re-read)",
            "previews: pattern.svg", "previews: model.svg (drawing)", "solid booleans (union, end cut)",
            "solid verification", "STL/3MF write + re-read"} <= {r.method for r in stages}
    attributed = sum(r.seconds for r in stages)
    assert attributed <= total.seconds * (1 + 1e-9)         # exclusive times: nothing counted twice
    assert total.extra["attributed"] == pytest.approx(attributed, rel=1e-12)
    assert all(r.section == "profile" and r.sizes == {"m": 6, "n": 10} and r.seconds >= 0 for r in sec.records)
    assert not total.extra["failed_checks"]
    calls = total.extra["geometry_calls"]
    assert calls["crease pattern (shared)"]["crease pattern"] == 1
    assert "solid" not in calls.get("model.svg", {}) and calls["model.stl + model.3mf"]["solid"] == 1
    assert "facet mesh (deployed)" not in calls["model.stl + model.3mf"]     # shared with model.svg
    assert "No output builds geometry it does not use." in sec.markdown
