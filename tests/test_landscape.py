import numpy as np
import pytest
from numpy.testing import assert_allclose

from cko import (Units, analyze_unit, energy_bar, energy_gradient, energy_surface, tension_paths,
                 torsion_paths, bar_balance)

FIG5 = (6, 1.0, 2.0, 5.0, 1.5)


def test_energy_surface_grid():
    u = Units(*FIG5)
    s = energy_surface(u, nh=31, nphi=41)
    assert s.energy.shape == (31, 41)
    assert s.phi[-1] == pytest.approx(2 * np.pi / 3) and s.h[0] == 0.0
    assert_allclose(s.energy[7, 9], energy_bar(u, s.h[7], s.phi[9]))


@pytest.mark.parametrize("args", [FIG5, (8, 1.0, 2.0, 3.1, 1.5), (10, 1.0, 2.0, 3.1, 1.5), (13, 1.27, 1.0, 3.94, 1.545)])
def test_tension_path_is_torque_free_and_passes_every_stationary_point(args):
    u = Units(*args)
    paths = tension_paths(u)
    assert len(paths) >= 1
    scale = float(u.n * u.rR / u.c * (1 / u.c + 1 / u.d))
    for p in paths:
        _, gp = energy_gradient(u, p.h, p.phi)
        assert np.max(np.abs(gp)) <= 1e-9 * scale           # dU/dphi = 0 all along
        assert np.all(p.h >= 0) and np.all((p.phi >= 0) & (p.phi <= u.phi_s + 1e-15))
        assert_allclose(p.load, u.c * energy_gradient(u, p.h, p.phi)[0])
    r = analyze_unit(*args)
    pts = np.concatenate([np.c_[p.h, p.phi] for p in paths])
    for s in r.stable_states + ([r.saddle] if r.saddle else []):
        if s.kind == "contact":
            continue                     # constrained minima are not torque free
        d = np.min(np.hypot((pts[:, 0] - s.h) / args[3], pts[:, 1] - s.phi))
        assert d < 0.05                  # the step control keeps points within 0.1 of each other


def test_figure5_maximum_along_both_paths_is_the_saddle_energy():
    # Proofs 2 and 3 of the paper: the maximum energy on each path is at (h0, phi0)
    r = analyze_unit(*FIG5)
    u = Units(*FIG5)
    for paths in (tension_paths(u), torsion_paths(u)):
        (p,) = paths
        assert p.energy.max() <= r.saddle.energy * (1 + 1e-12)
        assert p.energy.max() == pytest.approx(r.saddle.energy, rel=1e-3)
        assert p.energy.min() < 1e-10     # it reaches the zero-energy states' valleys


def test_torsion_path_is_in_axial_balance():
    u = Units(8, 1.0, 2.0, 3.1, 1.5)
    for p in torsion_paths(u):
        assert np.max(np.abs(bar_balance(u, p.h, p.phi))) <= 1e-10 / float(u.c)
        assert_allclose(p.load, energy_gradient(u, p.h, p.phi)[1])


def test_continuation_steps_are_controlled():
    u = Units(*FIG5)
    (p,) = tension_paths(u)
    steps = np.hypot(np.diff(p.h) / float(u.c), np.diff(p.phi))
    assert steps.max() <= 0.1 + 1e-12 and len(p.h) < 2000
