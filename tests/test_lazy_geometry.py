"""Each output builds only the geometry it uses, and nothing is built twice (call counting).

The builders are wrapped wherever a ``cko`` module holds a reference to them
(modules import functions by name), so a call from any module is counted.
"""

import json
import os
import sys
from collections import Counter

import manifold3d as m3
import numpy as np
import pytest
import shapely

import cko
import cko.fabrication.crease_pattern
import cko.design.energy_programming
import cko.fabrication.fabricate
import cko.fabrication.exchange.fold
import cko.design.mesh
import cko.fabrication.preview
import cko.fabrication.solid.build
import cko.fabrication.solid.volume
import cko.design.tessellation
from cko.fabrication.crease_pattern import crease_pattern
from cko.fabrication.fabricate import FabricationOptions, fabricate, fabricate_design
from cko.fabrication.exchange.fold import fold_document
from cko.design.mesh import LazyGeometry

SURFACE = {"name": "hyp-3x8", "kind": "surface", "n": 8, "layers": 3,
           "surface": {"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-2, 2]}}
ENERGY = {"name": "bistable-layer", "kind": "energy", "n": 8, "targets": [{"h1": 0.8, "h2": 0.3, "barrier": 1.0e-3}]}

#: label -> (owner, attribute): the geometry builders.
BUILDERS = {
    "vertices": (cko.design.tessellation.Tessellation, "vertices"),
    "fold angles": (cko.design.mesh, "fold_angles"),
    "facet mesh": (cko.design.mesh, "facet_mesh"),
    "crease pattern": (cko.fabrication.crease_pattern, "crease_pattern"),
    "flat fans": (cko.fabrication.crease_pattern, "_block_layout"),
    "outline unions": (cko.fabrication.crease_pattern.Piece, "_union_outline"),
    "solid": (cko.fabrication.solid.build, "make_solid"),
    "solid plan": (cko.fabrication.solid.build, "_plan"),
    "quadrature groups": (cko.fabrication.solid.volume, "_part_groups"),
    "hull": (m3.Manifold, "hull_points"),
    "sphere": (m3.Manifold, "sphere"),
    "boolean": (m3.Manifold, "batch_boolean"),
    "mesh64": (m3, "Mesh64"),
}
SOLID_BUILDERS = ("solid", "solid plan", "quadrature groups", "hull", "sphere", "boolean", "mesh64")
FABRICATION_BUILDERS = ("fold angles", "facet mesh", "crease pattern", "flat fans", "outline unions") + SOLID_BUILDERS


class Calls:
    """Counts per builder; per label the states argument, the calling function and the result of each call."""

    def __init__(self):
        self.count = Counter()
        self.states = {}
        self.callers = {}
        self.results = {}


def _counting(monkeypatch, builders=BUILDERS):
    calls = Calls()
    for label, (owner, attr) in builders.items():
        raw = owner.__dict__[attr] if isinstance(owner, type) else getattr(owner, attr)

        def wrapper(*args, _f=raw, _label=label, **kwargs):
            calls.count[_label] += 1
            calls.callers.setdefault(_label, []).append(sys._getframe(1).f_code.co_name)
            if _label in ("vertices", "facet mesh"):
                calls.states.setdefault(_label, []).append(args[1] if len(args) > 1 else kwargs.get("states", 1))
            out = _f(*args, **kwargs)
            calls.results.setdefault(_label, []).append(out)
            return out

        if isinstance(owner, type):
            monkeypatch.setattr(owner, attr, wrapper if isinstance(raw, type(wrapper)) else staticmethod(wrapper))
        elif owner is m3:
            monkeypatch.setattr(owner, attr, wrapper)
        else:
            for name, mod in list(sys.modules.items()):
                if mod is not None and (name == "cko" or name.startswith("cko.")):
                    for key, value in list(vars(mod).items()):
                        if value is raw:
                            monkeypatch.setattr(mod, key, wrapper)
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
    assert calls.count["flat fans"] == 2 * t.m              # one fan per layer (non-developable), two patterns
    assert calls.count["fold angles"] == 3                  # the mesh's and each pattern's own
    assert calls.count["hull"] == 1


# ------------------------------------------------------------------------- design
def test_surface_solve_builds_no_fabrication_geometry(monkeypatch):
    calls = _counting(monkeypatch)
    result = cko.solve(SURFACE)
    assert result.passed
    for label in FABRICATION_BUILDERS:
        assert calls.count[label] == 0, label
    # the checks (ring compatibility, facet fit) look at the deployed state only
    assert set(calls.states.get("vertices", [])) <= {1}


def test_energy_solver_uses_only_the_unit_model(monkeypatch):
    calls = _counting(monkeypatch)
    chosen, branches = cko.design.energy_programming.solve_energy(ENERGY["n"], ENERGY["targets"])
    assert branches
    assert sum(calls.count.values()) == 0, dict(calls.count)


def test_energy_solve_builds_no_fabrication_geometry(monkeypatch):
    calls = _counting(monkeypatch)
    result = cko.solve(ENERGY)
    assert result.passed
    for label in FABRICATION_BUILDERS:
        assert calls.count[label] == 0, label
    assert calls.count["vertices"] == 0                     # the checks compare rings, not 3D vertices


# ---------------------------------------------------------------------- fabricate
def _assert_each_state_once(calls, label):
    states = [{"deployed": 1, "folded": 2}[s] if isinstance(s, str) else int(s) for s in calls.states.get(label, [])]
    assert len(states) == len(set(states)), (label, states)


def test_fabricate_builds_each_geometry_once(monkeypatch, tmp_path, surface):
    d = _design_dir(tmp_path, surface)
    calls = _counting(monkeypatch)
    result = fabricate(d, scale_mm=5.0)                     # non-developable: shell solid by default
    assert result.passed
    assert {os.path.basename(p) for p in result.files} >= {"model.stl", "pattern.png", "model.png", "pattern.fold"}
    t = surface.tessellation
    assert calls.count["crease pattern"] == 1
    assert calls.count["flat fans"] == t.m                  # FOLD and the previews reuse the layout
    assert calls.count["facet mesh"] == 2                   # deployed (model.png and the solid) and folded
    _assert_each_state_once(calls, "facet mesh")
    _assert_each_state_once(calls, "vertices")
    assert calls.count["fold angles"] == 2                  # one per state: crease pattern = model.png = solid
    assert calls.count["outline unions"] == len(calls.results["crease pattern"][0].pieces)   # one per piece
    assert calls.count["solid"] == 1
    assert calls.count["solid plan"] == 1
    assert calls.count["quadrature groups"] == 1           # the volume check reuses the plan's parts


def test_outline_built_once_per_piece(monkeypatch, surface):
    calls = _counting(monkeypatch)
    cp = cko.fabrication.crease_pattern.crease_pattern(surface.tessellation, scale_mm=5.0)
    # nesting, the checks, the DXF and the preview all ask for the outline
    for p in cp.pieces:
        p.outline(), p.outline().bounds
    assert calls.count["outline unions"] == len(cp.pieces)


def test_fabricate_without_solid_builds_no_solid(monkeypatch, tmp_path, surface):
    d = _design_dir(tmp_path, surface)
    calls = _counting(monkeypatch)
    result = fabricate(d, scale_mm=5.0, solid="none")
    assert not any(p.endswith((".stl", ".3mf")) for p in result.files)
    for label in SOLID_BUILDERS:
        assert calls.count[label] == 0, label
    assert calls.count["crease pattern"] == 1
    assert calls.count["facet mesh"] == 2                   # model.png only: deployed and folded
    _assert_each_state_once(calls, "facet mesh")


def test_fold_file_reuses_the_pattern_and_the_shared_vertices(monkeypatch, surface):
    t = surface.tessellation
    geometry = LazyGeometry(t)
    cp = crease_pattern(t, scale_mm=5.0, geometry=geometry)
    calls = _counting(monkeypatch)
    doc = fold_document(cp, t, geometry=geometry)
    assert sum(calls.count.values()) == 0, dict(calls.count)     # no layout, no new 3D vertices
    assert cko.fabrication.exchange.fold.fold_isometry(doc).passed


def test_previews_use_only_what_they_are_given(monkeypatch, tmp_path, surface):
    t = surface.tessellation
    cp = crease_pattern(t, scale_mm=5.0)
    geometry = LazyGeometry(t)
    geometry.facet_mesh(1), geometry.facet_mesh(2)
    calls = _counting(monkeypatch)
    cko.fabrication.preview.plot_pattern(cp, tmp_path / "p.png")
    cko.fabrication.preview.plot_model(t, tmp_path / "m.png", scale_mm=5.0, geometry=geometry)
    assert sum(calls.count.values()) == 0, dict(calls.count)


def test_fabricate_design_shares_the_deployed_mesh_with_the_solid(monkeypatch, tmp_path, surface):
    calls = _counting(monkeypatch)
    fabricate_design(surface.tessellation, tmp_path, options=FabricationOptions(scale_mm=5.0, solid="shell"))
    assert calls.count["facet mesh"] == 2
    assert sorted(int(s) for s in calls.states["facet mesh"]) == [1, 2]


# ----------------------------------------------------------------- shared objects
def test_lazy_geometry_is_shared_and_read_only(monkeypatch, surface):
    t = surface.tessellation
    calls = _counting(monkeypatch)
    g = LazyGeometry(t)
    mesh = g.facet_mesh(1)
    assert g.facet_mesh("deployed") is mesh and g.facet_mesh(np.ones(t.m, int)) is mesh
    assert g.fold_angles(1) is g.fold_angles(1)
    assert calls.count["vertices"] == 1 and calls.count["fold angles"] == 1 and calls.count["facet mesh"] == 1
    with pytest.raises(ValueError):
        g.vertices(1)[0, 0, 0] = 1.0
    plain = cko.design.mesh.facet_mesh(t, 1)
    assert np.array_equal(plain.vertices, mesh.vertices)
    assert np.array_equal(plain.fold_angle, mesh.fold_angle, equal_nan=True)


def test_cached_outline_moves_with_its_piece(surface):
    cp = crease_pattern(surface.tessellation, scale_mm=5.0)
    for p in cp.pieces:
        cached = p.outline()
        fresh = p._union_outline()
        assert shapely.equals_exact(shapely.normalize(cached), shapely.normalize(fresh), 1e-9)
        assert abs(cached.area - fresh.area) <= 1e-9 * fresh.area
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
            "previews: pattern.png", "previews: model.png (drawing)", "solid booleans (union, end cut)",
            "solid verification", "STL/3MF write + re-read"} <= {r.method for r in stages}
    attributed = sum(r.seconds for r in stages)
    assert 0.9 * total.seconds <= attributed <= total.seconds * (1 + 1e-9)
    assert all(r.section == "profile" and r.sizes == {"m": 6, "n": 10} and r.seconds >= 0 for r in sec.records)
    assert not total.extra["failed_checks"]
    calls = total.extra["geometry_calls"]
    assert calls["crease pattern (shared)"]["crease pattern"] == 1
    assert "solid" not in calls.get("model.png", {}) and calls["model.stl + model.3mf"]["solid"] == 1
    assert "facet mesh (deployed)" not in calls["model.stl + model.3mf"]     # shared with model.png
    assert "No output builds geometry it does not use." in sec.markdown
