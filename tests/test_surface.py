"""cko.design.surface: target surfaces from an expression, an implicit equation or a profile table, against
their analytic radius and distance; refusals of bad profiles naming the design, the field and the line."""

import numpy as np
import pytest

from cko import SpecError
from cko.design.surface import TargetSurface, read_profile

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
