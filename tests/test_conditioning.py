"""``cko.bench.conditioning``: the better-conditioned forms really are better (the test can fail)."""

import numpy as np
import pytest

from cko.bench.conditioning import FORMS, conditioning_section
from cko.bench.records import Record, Section

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    return conditioning_section(str(tmp_path_factory.mktemp("bench")))


def _by_form(section):
    out = {}
    for r in section.records:
        out.setdefault(r.extra["form"], {}).setdefault(r.method, []).append(r)
    return out


@pytest.mark.slow
def test_section_shape_markdown_and_plot(section):
    """Expected: a Section titled as specified, Markdown headed '## Conditioning: ...' with one
    table per form, and a PNG written into out_dir."""
    assert isinstance(section, Section) and section.title == "Conditioning: better-conditioned forms"
    assert section.markdown.startswith("## Conditioning: better-conditioned forms\n")
    assert section.markdown.count("| naive error | cko error | digits gained |") == len(FORMS)
    assert "conditioning.png" in section.markdown
    assert len(section.headlines) == len(FORMS) and all(h.startswith("Conditioning, ") for h in section.headlines)
    (png,) = section.figures
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert all(isinstance(r, Record) and r.section == "conditioning" and "closeness" in r.sizes
               and r.method in ("naive", "cko") and np.isfinite(r.error) for r in section.records)


@pytest.mark.parametrize("form", [f[0] for f in FORMS if f[0] != "phi1-lambda-1"])
def test_cko_form_is_at_machine_precision_where_the_textbook_form_is_not(section, form):
    """Expected, for every form but the lambda -> 1 one: cko's error below 1e-13 (relative, or
    rad for alpha) at every closeness, and the textbook form's worst error at least 1e4 times
    cko's worst (the gain the report claims)."""
    rec = _by_form(section)[form]
    cko = np.array([r.error for r in rec["cko"]])
    naive = np.array([r.error for r in rec["naive"]])
    assert np.all(cko < 1e-13), cko
    assert np.max(naive) > 1e4 * max(np.max(cko), 1e-18)


def test_phi1_near_lambda_1_is_at_the_problems_conditioning(section):
    """lambda -> 1: no double-precision form beats the rounding of lambda amplified by
    1 / sqrt(2 (1 - lambda)).  Expected: cko's relative error of phi_1 below
    8 eps / sqrt(1 - lambda) at every closeness (and it does grow: the bound is not slack)."""
    rec = _by_form(section)["phi1-lambda-1"]["cko"]
    om = np.array([r.sizes["closeness"] for r in rec])
    err = np.array([r.error for r in rec])
    assert np.all(om > 0) and np.all(err <= 8 * EPS / np.sqrt(om))
    assert err[np.argmin(om)] > 1e3 * err[np.argmax(om)]


@pytest.mark.slow
def test_quick_mode_keeps_the_extremes(tmp_path):
    s = conditioning_section(str(tmp_path), quick=True)
    full = {f[0]: f[3] for f in FORMS}
    for form, methods in _by_form(s).items():
        asked = [r.extra["closeness_requested"] for r in methods["cko"]]
        assert asked[0] == full[form][0] and asked[-1] == full[form][-1] and len(asked) < len(full[form])
