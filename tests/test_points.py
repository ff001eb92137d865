"""unique_rows against numpy's own np.unique(axis=0): the merge every solid file and check relies on."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cko.fabrication.points import unique_rows


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 400), st.integers(1, 4), st.integers(1, 6), st.integers(0, 2 ** 32 - 1),
       st.sampled_from([np.float64, np.float32, np.int64]))
def test_unique_rows_equals_numpy_unique_along_rows(n, d, levels, seed, dtype):
    rng = np.random.default_rng(seed)
    # few distinct values per coordinate, so rows repeat; signed zeros compare equal as in numpy
    values = np.array([0.0, -0.0, 1.5, -2.25, 1e-300, 3e5])[:levels] if dtype is not np.int64 else np.arange(levels)
    pts = rng.choice(values, size=(n, d)).astype(dtype)
    u, inv = unique_rows(pts, return_inverse=True)
    ru, rinv = np.unique(pts, axis=0, return_inverse=True)
    assert u.dtype == pts.dtype and u.shape == ru.shape
    assert np.array_equal(u, ru)
    assert np.array_equal(inv, rinv.reshape(-1))
    assert np.array_equal(u[inv], pts)
    assert np.array_equal(unique_rows(pts), ru)


def test_unique_rows_of_a_solid_sized_cloud_merges_exact_duplicates_only():
    rng = np.random.default_rng(3)
    base = rng.normal(size=(20000, 3))
    pts = np.concatenate([base, base[::7], np.nextafter(base[:5], np.inf)])    # nextafter: distinct points
    u = unique_rows(pts)
    assert len(u) == 20000 + 5
    assert np.array_equal(u, np.unique(pts, axis=0))


@pytest.mark.parametrize("shape", [(0, 3), (1, 3)])
def test_unique_rows_of_tiny_inputs(shape):
    pts = np.ones(shape)
    u, inv = unique_rows(pts, return_inverse=True)
    assert u.shape == np.unique(pts, axis=0).shape and len(inv) == shape[0]
