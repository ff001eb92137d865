"""The compression path of the nodal model (cko.simulation.path) through what makes continuation hard: a
snap-back (the path folds back in height), branch points (mirror layers), contact, against the reduced
model of the paper (cko.compression_path, cko.analyze_unit) as the independent reference."""

import numpy as np
import pytest

import cko
import cko.design.compression as reduced
from cko.design.tessellation import Tessellation
from cko.errors import CkoError
from cko.model.energy import energy_gradient
from cko.pipeline.catalog import load_catalogs
from cko.simulation.nodal import NodalModel
from cko.simulation.path import compression, zero_force_states, barriers
from cko.bench.problems import FIG12A, FIG12B, SNAP_BACK
from cko.simulation.simulate import max_path_deviation_reduced, simulate

@pytest.fixture(scope="module")
def snap_back():
    t = cko.solve(SNAP_BACK).tessellation
    return t, compression(NodalModel(t), rings="rigid")


def _assert_reduced_equilibrium(t, p):
    """(2.7)-(2.8) layer by layer at every point: no torque, one axial force in every layer not held flat."""
    for k in range(1, len(p.height)):
        h, phi = p.layer_heights[k], p.layer_twists[k]
        gh, gphi = energy_gradient(t.units, np.maximum(h, 0.0), phi)
        np.testing.assert_allclose(gphi, 0.0, atol=1e-7)
        free = [i for i in range(t.m) if i not in p.contact[k]]
        np.testing.assert_allclose(t.c[free] * gh[free], p.force[k], rtol=1e-6, atol=2e-8 * t.c[0])


def test_the_path_passes_a_snap_back_point_by_point_in_equilibrium(snap_back):
    t, p = snap_back
    assert p.stop == "all layers folded" and np.max(p.residual) <= 1e-8 / t.c[0]
    _assert_reduced_equilibrium(t, p)
    before = np.flatnonzero([0 not in c for c in p.contact])          # the bottom layer's snap
    H = p.height[before]
    fold = int(np.argmin(H[:np.argmax(H[1:] > H[:-1]) + 2]))
    assert H[fold + 1] > H[fold] and np.max(H[fold:]) - H[fold] > 0.05 * t.c[0]    # it comes back up


def test_the_snap_backs_limit_point_is_the_reduced_models(snap_back, monkeypatch):
    """The reduced model's path of the first stage, sampled 40001 times, turns at the same height with the
    same energy: there the energy is stationary along the path, the peak a force-controlled test would see."""
    t, p = snap_back
    monkeypatch.setattr(reduced, "H_SAMPLES", 40001)
    ref = reduced.compression_path(t)
    stage = ref.stage == ref.order[0]
    H, E = ref.height[stage], ref.energy[stage]
    i = next(i for i in range(1, len(H) - 1) if H[i] < H[i - 1] and H[i] <= H[i + 1])
    first = p.limit_points[0]
    assert abs(first["tangent_z"]) < 1e-5
    assert first["height"] == pytest.approx(H[i], abs=1e-5 * t.c[0])
    assert first["energy"] == pytest.approx(E[i], rel=1e-5)
    assert first["energy"] > 1.5 * t.barrier[0]                     # the peak is not the barrier


def test_a_snap_back_leaves_the_barriers_as_designed_and_reports_the_peaks_apart(snap_back):
    t, _ = snap_back
    s = simulate(t, rings="rigid", robustness=False)
    np.testing.assert_allclose(s.barriers_full, t.barrier, rtol=1e-8)
    assert s.collapse_order == s.designed_order == [0, 1, 2, 3, 4]
    peaks = np.array(s.path_peaks)
    # along the path dU/ds = F dH/ds: the bottom layer's saddle lies on the part that comes back up, a
    # minimum of the energy between two limit points, and both peak above its barrier
    assert peaks[0] > 1.5 * t.barrier[0] and peaks[1] > t.barrier[0]
    assert np.min(np.abs(peaks - t.barrier[-1])) <= 1e-8 * t.barrier[-1]    # the last layer unloads nothing
    assert s.max_path_deviation_reduced <= 1e-9


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_multilayer_energy_designs_have_their_designed_barriers(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        m, n = int(rng.integers(2, 5)), int(rng.integers(6, 11))
        targets = [{"h1": float(rng.uniform(0.3, 0.8)), "h2": 0.0, "barrier": float(rng.uniform(1e-4, 2e-3))}
                   for _ in range(m)]
        try:
            t = cko.solve({"name": f"random-{seed}", "kind": "energy", "n": n, "targets": targets}).tessellation
        except CkoError:                                            # an infeasible draw: draw again
            continue
        break
    else:
        pytest.fail("no feasible random design in 20 draws")
    s = simulate(t, rings="rigid", robustness=False)
    ref = cko.compression_path(t)
    np.testing.assert_allclose(s.barriers_full, t.barrier, rtol=1e-8)
    assert s.collapse_order == ref.order
    stable = [x["height"] for x in s.states]
    np.testing.assert_allclose(sorted(stable), sorted(ref.stable_heights), atol=1e-9 * t.c[0])
    assert max(s.path["residual"]) <= 1e-8 / t.c[0] and s.max_path_deviation_reduced <= 1e-9


def test_a_single_unit_has_the_stable_states_and_barrier_of_analyze_unit():
    r = cko.analyze_unit(6, 1.0, 2.0, 5.0, 1.5)                       # figure 5
    hi, lo = sorted(r.stable_states, key=lambda s: -s.h)
    t = Tessellation(6, np.array([2.0, 1.0]), np.array([5.0]), np.array([1.5]), np.array([hi.h]),
                     np.array([hi.phi]), np.array([lo.h]), np.array([lo.phi]))
    s = simulate(t, rings="rigid", robustness=False)
    assert [x["height"] for x in s.states] == pytest.approx([hi.h, lo.h], abs=1e-9)
    assert s.barriers_full[0] == pytest.approx(r.barrier, rel=1e-8)
    zero = zero_force_states(NodalModel(t), compression(NodalModel(t), rings="rigid"))
    saddle = [z for z in zero if z.kind == "saddle"]
    assert len(saddle) == 1 and saddle[0].height == pytest.approx(r.saddle.h, abs=1e-8)


def _hyperboloid():
    return cko.solve(load_catalogs(["config/catalogs/paper.yaml"])["fig8a-hyperboloid"]).tessellation


def test_mirror_layers_leave_the_symmetric_branch_for_the_lowest_energy_one():
    """Figure 8a is symmetric: layers i and m - 1 - i have equal force peaks, a branch point of the path.
    Leaving it for the branch where one of them folds first gives each layer its own barrier, the designed
    one (rigid rings); staying on it folds the pair together."""
    t = _hyperboloid()
    s = simulate(t, rings="rigid", robustness=False)
    assert len(s.bifurcations) == t.m // 2
    for b, note in zip(s.bifurcations, s.notes):
        a, c = b["layers"]
        assert a + c == t.m - 1 and b["first"] in (a, c)              # mirror pairs part there
        first = min((a, c), key=s.collapse_order.index)               # the note names the one folded first
        assert f"on which layer {first + 1} folds first" in note
    assert all("branch point" in note for note in s.notes) and len(s.notes) == t.m // 2
    np.testing.assert_allclose(s.barriers_full, t.barrier, rtol=1e-7)
    assert sorted(s.collapse_order) == list(range(t.m))
    p = compression(NodalModel(t), rings="rigid", branches=False)
    assert not p.bifurcations
    assert len(barriers(zero_force_states(NodalModel(t), p))) == t.m // 2    # pairs fold together


def test_free_rings_depart_from_the_reduced_model_by_a_measured_amount():
    t = cko.solve(FIG12A).tessellation
    rigid = compression(NodalModel(t), rings="rigid")
    free = compression(NodalModel(t), rings="free")
    assert max_path_deviation_reduced(t, rigid) <= 1e-9
    assert 1e-7 < max_path_deviation_reduced(t, free) < 1e-2       # the rings give way, a little


def test_a_tiny_hinge_stiffness_moves_the_barriers_a_tiny_amount():
    """Continuity in K: springs of K = 1e-8 hold each folded layer a little open, and contact then takes
    over from them; neither may pass for a layer's snap (it did once: a 5e-9 'barrier')."""
    t = cko.solve(FIG12B).tessellation
    soft = simulate(t, rings="free", hinge_stiffness=1e-8, robustness=False)
    assert soft.collapse_order == [0, 1, 2] and not soft.notes
    np.testing.assert_allclose(soft.barriers_full, t.barrier, rtol=1e-4)
    assert all(s["stable_full"] is True and s["kernel"] == 0 for s in soft.states)   # the springs remove the kernel
