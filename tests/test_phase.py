import numpy as np
import pytest

from cko import Units, analyze_unit, barrier_map, phase_diagram
from cko.model.classify import PHASES


def test_phase_diagram_regions_and_consistency_with_single_units():
    c = np.linspace(0.2, 8.0, 60)
    beta = np.linspace(0.02, np.pi - 0.02, 50)
    pd = phase_diagram(6, 1.0, 2.0, c, beta)
    assert pd.phase.shape == (50, 60)
    assert set(np.unique(pd.phase)) >= {0, 1, 2, 3, 5}
    for i, j in [(25, 20), (23, 40), (20, 10), (30, 5), (24, 59)]:
        code = pd.phase[i, j]
        if code == 0:
            with pytest.raises(ValueError):
                Units(6, 1.0, 2.0, c[j], beta[i])
            continue
        r = analyze_unit(6, 1.0, 2.0, c[j], beta[i])
        kinds = [s.kind for s in r.stable_states]
        expected = {1: ["zero-energy"], 2: ["zero-energy", "zero-energy"]}.get(int(code))
        if expected:
            assert kinds == expected
        if r.barrier is not None:
            assert pd.barrier[i, j] == pytest.approx(r.barrier, rel=1e-12)


def test_figure4_boundary_points():
    # isosceles trapezoid with c = c_fs (point C of figure 4): bistable, two zero-energy states
    pd = phase_diagram(6, 1.0, 2.0, [np.sqrt(7.0)], [np.arccos(1 / (2 * np.sqrt(7.0)))])
    assert PHASES[pd.phase[0, 0]] == "bistable (two zero-energy states)"


def test_barrier_map_units_have_the_requested_heights_and_barrier():
    bm = barrier_map(6, 1.0, 0.0, np.linspace(0.1, 0.9, 9), np.linspace(0.1, 0.9, 9))
    found = np.argwhere(~np.isnan(bm.barrier))
    assert len(found) > 40
    for i, j in found[::5]:
        r = analyze_unit(6, bm.ratio[j] * bm.b[i, j], bm.b[i, j], 1.0, bm.beta[i, j])
        hs = sorted(s.h for s in r.stable_states if s.kind == "zero-energy")
        assert hs[0] == pytest.approx(0.0, abs=1e-7) and hs[-1] == pytest.approx(bm.h1[i], rel=1e-9)
        assert r.barrier == pytest.approx(bm.barrier[i, j], rel=1e-9)
    # figure 7: barrier falls with a/b and grows with h1
    row = bm.barrier[6]
    ok = ~np.isnan(row)
    assert np.all(np.diff(row[ok]) < 0)
    col = bm.barrier[:, 2]
    ok = ~np.isnan(col)
    assert np.all(np.diff(col[ok]) > 0)
