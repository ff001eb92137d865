"""cko.design.surface: target surfaces from an expression, an implicit equation or a profile table, against
their analytic radius and distance; refusals of bad profiles naming the design, the field and the line."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cko import SpecError
from cko.design.expr import compile_expression
from cko.design.surface import SCALAR_HEIGHTS, TargetSurface, _Guide, _implicit_radius, read_profile
from cko.model.roots import bracketed_root
from cko.tolerances import ROOT_XRTOL

Z = np.linspace(-5.0, 5.0, 101)


def hyperboloid(z):
    return 3 * np.sqrt(1 + 3 * np.asarray(z) ** 2 / 25)


def write_profile(path, text):
    path.write_text(text)
    return str(path)


# ----------------------------------------------------------------------------------------- the three sources
def test_expression_radius_is_the_formula():
    s = TargetSurface.from_spec({"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]})
    np.testing.assert_allclose(s.radius(Z), hyperboloid(Z), rtol=1e-15)
    assert (s.z1, s.z2) == (-5.0, 5.0) and "3*sqrt" in s.description
    assert s.radius(np.zeros((2, 3))).shape == (2, 3)                  # elementwise, any shape


def test_implicit_radius_is_the_root_of_the_equation():
    # figure 8(b): rho^2/36 + 3 z^2/100 = 1, so R(z) = 6 sqrt(1 - 3 z^2/100)
    s = TargetSurface.from_spec({"implicit": "rho**2/36 + 3*z**2/100 - 1", "rho_range": [0.5, 10], "z": [-5, 5]})
    np.testing.assert_allclose(s.radius(Z), 6 * np.sqrt(1 - 3 * Z ** 2 / 100), rtol=1e-13)
    zs = np.linspace(-5, 5, 7)                                          # later calls: the same roots
    np.testing.assert_allclose(s.radius(zs), 6 * np.sqrt(1 - 3 * zs ** 2 / 100), rtol=1e-13)


def test_implicit_and_explicit_forms_agree():
    a = TargetSurface.from_spec({"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]})
    b = TargetSurface.from_spec({"implicit": "rho**2/9 - 3*z**2/25 - 1", "z": [-5, 5]})
    np.testing.assert_allclose(b.radius(Z), a.radius(Z), rtol=1e-13)


def test_profile_passes_through_its_knots_and_interpolates_a_smooth_generator(tmp_path):
    knots = np.linspace(-5, 5, 81)
    rows = "\n".join(f"{float(z)!r},{float(r)!r}" for z, r in zip(knots, hyperboloid(knots)))
    path = write_profile(tmp_path / "p.csv", "z,radius\n" + rows + "\n")
    s = TargetSurface.from_spec({"profile": path, "z": [-5, 5]})
    np.testing.assert_allclose(s.radius(knots), hyperboloid(knots), rtol=1e-14)
    # between knots: PCHIP's error is O(h^3) here (spacing 1/8): below 1e-4 of the radius
    mid = 0.5 * (knots[1:] + knots[:-1])
    assert np.max(np.abs(s.radius(mid) / hyperboloid(mid) - 1)) < 1e-4
    assert s.description == f"profile {path}"


def test_profile_relative_to_the_spec_directory(tmp_path):
    write_profile(tmp_path / "p.csv", "# z,radius\n0,1\n1,2\n")          # numpy.savetxt's commented header
    s = TargetSurface.from_spec({"profile": "p.csv", "z": [0, 1]}, base_dir=str(tmp_path))
    np.testing.assert_allclose(s.radius([0.0, 1.0]), [1.0, 2.0])


def test_a_monotone_profile_gives_a_monotone_radius(tmp_path):
    # PCHIP keeps the monotonicity of the data (remark 3.2: developable designs need it)
    path = write_profile(tmp_path / "p.csv", "z,radius\n0,1\n1,1.1\n2,3\n3,3.05\n4,6\n")
    s = TargetSurface.from_spec({"profile": path, "z": [0, 4]})
    assert s.is_monotone() and np.all(np.diff(s.radius(np.linspace(0, 4, 4001))) >= 0)
    assert not TargetSurface.from_spec({"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]}).is_monotone()


# -------------------------------------------------------------------------------------------------- distance
def test_distance_to_a_cylinder_and_to_a_cone():
    cyl = TargetSurface.from_spec({"radius": "2", "z": [0, 4]})
    rho = np.array([0.5, 2.0, 3.7])
    np.testing.assert_allclose(cyl.distance(rho, np.full(3, 1.0)), np.abs(rho - 2), atol=1e-12)
    # cone R = 1 + z on [0, 2]: the distance of (rho, z) to the line rho - z - 1 = 0 where the foot is inside
    cone = TargetSurface.from_spec({"radius": "1 + z", "z": [0, 2]})
    rho, z = np.array([1.5, 3.0, 2.0]), np.array([1.0, 1.0, 0.5])
    want = np.abs(rho - z - 1) / np.sqrt(2)
    np.testing.assert_allclose(cone.distance(rho, z), want, atol=1e-12)
    np.testing.assert_allclose(cone.distance(rho, z, refine=True), want, atol=1e-14)
    # past the end: the distance to the end point of the generator
    assert float(cone.distance(np.array([5.0]), np.array([3.0]))[0]) == pytest.approx(np.hypot(2.0, 1.0), rel=1e-12)


def test_refined_distance_to_a_curved_generator_is_the_true_foot_distance():
    s = TargetSurface.from_spec({"radius": "3*sqrt(1 + 3*z**2/25)", "z": [-5, 5]})
    zf = np.array([-3.0, 0.5, 2.0])                                     # foot points on the generator
    R = hyperboloid(zf)
    dR = 3 * (3 * zf / 25) / np.sqrt(1 + 3 * zf ** 2 / 25)              # R'(z)
    normal = np.stack([1 / np.sqrt(1 + dR ** 2), -dR / np.sqrt(1 + dR ** 2)])   # unit normal (rho, z)
    off = np.array([0.05, -0.02, 0.1])                                   # small offsets: the foot stays the same
    rho, z = R + off * normal[0], zf + off * normal[1]
    np.testing.assert_allclose(s.distance(rho, z, refine=True), np.abs(off), rtol=1e-9)
    np.testing.assert_allclose(s.distance(rho, z), np.abs(off), rtol=1e-6)


# ------------------------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("surface, needle", [
    ({"radius": "1", "z": [1, 1]}, r"surface\.z must be \[z1, z2\] with z1 < z2"),
    ({"radius": "1", "implicit": "rho - 1", "z": [0, 1]}, "give exactly one of radius, implicit, profile"),
    ({"z": [0, 1]}, r"exactly one of radius, implicit, profile \(got none\)"),
    ({"radius": "1 - z", "z": [0, 2]}, r"the radius must be finite and > 0 on \[z1, z2\]; at z = 1"),
    ({"implicit": "(rho - 1)*(rho - 2)", "z": [0, 1]}, r"surface\.implicit: 2 roots in rho at z = 0"),
    ({"implicit": "rho - 1", "rho_range": [3, 2], "z": [0, 1]}, r"surface\.rho_range must be \[lo, hi\]"),
])
def test_bad_surfaces_are_refused_naming_design_and_field(surface, needle):
    with pytest.raises(SpecError, match=needle) as info:
        TargetSurface.from_spec(surface, name="bad")
    assert str(info.value).startswith("design 'bad': surface")


@pytest.mark.parametrize("text, needle", [
    ("", r"no header line z,radius"),
    ("1,2\n3,4\n", r"line 1: expected the header line z,radius"),
    ("z,radius\n0,1\n1,2,3\n", r"line 3: expected 2 comma-separated values \(z,radius\), got 3"),
    ("z,radius\n0,1\n1\n", r"line 3: expected 2 comma-separated values \(z,radius\), got 1"),
    ("z,radius\n0,one\n1,2\n", r"line 2: the radius value is not a number"),
    ("z,radius\nzero,1\n1,2\n", r"line 2: the z value is not a number"),
    ("z,radius\n0,1\n1,inf\n", r"line 3: the radius value is not a finite number"),
    ("z,radius\n0,1\n1,-2\n", r"line 3: the radius must be > 0"),
    ("z,radius\n0,1\n\n# a comment\n0,2\n", r"line 5: z must increase strictly \(it does not exceed z on line 2\)"),
    ("z,radius\n0,1\n", r"1 data row after the header \(line 1\); at least two are needed"),
    ("z,radius\n0,1\n1," + "1" * 200 + "\n", r"line 3: the radius value is not a number"),
])
def test_bad_profile_tables_are_refused_naming_field_and_line(tmp_path, text, needle):
    path = write_profile(tmp_path / "p.csv", text)
    with pytest.raises(SpecError, match=needle) as info:
        read_profile(path, "design 'x': surface.profile")
    assert str(info.value).startswith(f"design 'x': surface.profile: '{path}': ")


def test_a_profile_must_cover_the_surface_heights(tmp_path):
    path = write_profile(tmp_path / "p.csv", "z,radius\n0,1\n1,2\n2,2.5\n")
    with pytest.raises(SpecError, match=r"z1 = -1 is below the table's first z \(line 2\)"):
        TargetSurface.from_spec({"profile": path, "z": [-1, 2]}, name="x")
    with pytest.raises(SpecError, match=r"z2 = 3 is above the table's last z \(line 4\)"):
        TargetSurface.from_spec({"profile": path, "z": [0, 3]}, name="x")


def test_a_missing_profile_is_refused_naming_the_field(tmp_path):
    with pytest.raises(SpecError, match=r"design 'x': surface\.profile: cannot read .*missing\.csv"):
        TargetSurface.from_spec({"profile": str(tmp_path / "missing.csv"), "z": [0, 1]}, name="x")


def test_refusals_never_echo_the_table(tmp_path):
    secret = "TOPSECRET"
    path = write_profile(tmp_path / "p.csv", f"z,radius\n0,1\n1,{secret}\n")
    with pytest.raises(SpecError) as info:
        read_profile(path, "surface.profile")
    assert secret not in str(info.value)


# ------------------------------------------------------------------- implicit surfaces: the guided roots
#: The paper's figure-10 families (c scaled around 18, 54, 81) with their closed-form radii.
FAMILIES = {
    "cone": ("2*rho + z - {c}", 18.0, lambda c, z: (c - z) / 2),
    "hyperboloid": ("(z + 6)*rho - {c}", 54.0, lambda c, z: c / (z + 6)),
    "paraboloid": ("rho**2 + 6*z - {c}", 81.0, lambda c, z: np.sqrt(c - 6 * z)),
}
#: Radii are polished to ROOT_XRTOL (four ulps) of the exact root; the closed forms round once or twice more.
ROOT_RTOL = 2 * ROOT_XRTOL


def family_surface(family, scale, rho_range=(0.1, 50)):
    text, c0, exact = FAMILIES[family]
    c = round(c0 * scale, 6)
    spec = {"implicit": text.format(c=c), "z": [0, 12]}
    if rho_range is not None:
        spec["rho_range"] = list(rho_range)
    return TargetSurface.from_spec(spec), (lambda z: exact(c, np.asarray(z, float)))


@settings(max_examples=40, deadline=None)
@given(family=st.sampled_from(sorted(FAMILIES)), scale=st.floats(0.95, 1.25),
       heights=st.lists(st.floats(0, 12), min_size=1, max_size=3 * SCALAR_HEIGHTS), default_range=st.booleans())
def test_implicit_radii_are_the_closed_form_roots_one_at_a_time_or_many(family, scale, heights, default_range):
    s, exact = family_surface(family, scale, None if default_range else (0.1, 50))
    z = np.array(heights)
    many = s.radius(z)
    np.testing.assert_allclose(many, exact(z), rtol=ROOT_RTOL, atol=0)
    one = np.array([float(s.radius(h)) for h in heights])
    assert np.array_equal(one, many)                               # the same steps: the same bits
    assert np.array_equal(s.radius(z.reshape(1, -1)), many.reshape(1, -1))
    assert np.array_equal(s.radius(z[:1]), many[:1]) and s.radius(z[0]).shape == ()


def test_implicit_radii_agree_with_the_generic_bracketed_solver():
    # the reference: a 2000-point scan of rho and scipy's Chandrupatla (bracketed_root), independent of the guide
    s = TargetSurface.from_spec({"implicit": "rho - 3 - sin(z) + 0.1*exp(-rho)", "rho_range": [0.5, 20], "z": [0, 6]})
    z = np.random.default_rng(4).uniform(0, 6, 300)
    grid = np.linspace(0.5, 20, 2000)
    g = lambda r, z: r - 3 - np.sin(z) + 0.1 * np.exp(-r)  # noqa: E731
    k = np.argmax(np.diff(np.sign(g(grid[None, :], z[:, None])), axis=1) != 0, axis=1)
    ref = bracketed_root(g, grid[k], grid[k + 1], args=(z,))
    np.testing.assert_allclose(s.radius(z), ref, rtol=ROOT_RTOL, atol=0)
    np.testing.assert_allclose([float(s.radius(h)) for h in z[:20]], ref[:20], rtol=ROOT_RTOL, atol=0)


def test_the_guide_is_scipys_pchip():
    from scipy.interpolate import PchipInterpolator

    rng = np.random.default_rng(8)
    for size in (2, 3, 40):
        zs, rs = np.sort(rng.uniform(-5, 5, size)), rng.uniform(1, 5, size)
        guide, ref = _Guide(zs, rs), PchipInterpolator(zs, rs)
        z = np.concatenate([zs, rng.uniform(zs[0], zs[-1], 500)])
        np.testing.assert_allclose(guide(z), ref(z), rtol=1e-14, atol=0)
        assert np.array_equal([guide.at(v) for v in z.tolist()], guide(z))
        assert list(guide.holds(np.array([zs[0], zs[-1], zs[0] - 1, zs[-1] + 1]))) == [True, True, False, False]


def test_a_guide_far_from_the_roots_widens_its_brackets_then_scans():
    # the first call has two heights: the guide is a straight line, up to 1 off a radius 3 + sin(3 z), more
    # than 2 % of rho_range: brackets widen, and the farthest heights are scanned; every root stays exact
    g = compile_expression("rho - 3 - sin(3*z)", ("rho", "z"), field="f")
    radius = _implicit_radius(g, 0.5, 20.0, "f")
    np.testing.assert_allclose(radius(np.array([0.0, 6.0])), 3 + np.sin([0.0, 18.0]), rtol=ROOT_RTOL)
    z = np.linspace(0, 6, 61)
    exact = 3 + np.sin(3 * z)
    np.testing.assert_allclose(radius(z), exact, rtol=ROOT_RTOL, atol=0)
    np.testing.assert_allclose([float(radius(h)) for h in z], exact, rtol=ROOT_RTOL, atol=0)


def test_heights_beyond_the_guide_are_scanned_and_refused_like_the_first_call():
    # a second root, 12 - z, enters rho_range [0.5, 10] beyond z = 2: within [0, 1] the surface is rho = 3
    s = TargetSurface.from_spec({"implicit": "(rho - 3)*(rho - 12 + z)", "rho_range": [0.5, 10], "z": [0, 1]}, name="x")
    assert float(s.radius(1.5)) == pytest.approx(3.0, rel=ROOT_RTOL)          # beyond the guide, one root
    for z in (5.0, np.array([0.5, 5.0]), np.array([5.0] * (2 * SCALAR_HEIGHTS))):
        with pytest.raises(SpecError, match=r"^design 'x': surface\.implicit: 2 roots in rho at z = 5 within "
                                            r"rho_range \[0\.5, 10\]; give a rho_range that holds exactly one$"):
            s.radius(z)
