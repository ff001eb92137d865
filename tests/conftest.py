"""Test configuration.

Under CI (``CI`` set in the environment) hypothesis runs derandomised, so a
submission is judged on the same examples every time; locally it explores new
random examples on every run (and keeps failures in ``.hypothesis/``).
"""

import os

import pytest
from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def strips():
    """Three non-developable strips (figure 8(a), 3 x 8) on two 200 x 150 mm sheets: join tabs, rotated labels
    (the cutting files' tests)."""
    import cko
    from cko.bench.problems import FIG8A, surface_spec

    t = cko.solve(surface_spec("f8a", FIG8A, 3, 8)).tessellation
    cp = cko.crease_pattern(t, scale_mm=5.0, sheet_mm=(200.0, 150.0))
    assert cp.sheets == 2
    return cp
