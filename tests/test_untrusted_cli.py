"""Command-line arguments are untrusted: hypothesis-generated argument lists for every subcommand.

Whatever the arguments, ``cko`` ends with a documented exit code (0 success,
2 invalid input, 3 a failed check with nothing moved into place, 4 infeasible)
and, when it refuses, exactly one line on stderr; it never raises (the
in-process ``main`` returns or exits with a code), never prints a traceback,
and writes nothing outside the directories it is given.
"""

import io
import json
import math
import os
import re
import shutil
import sys
from contextlib import redirect_stderr

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cko.pipeline.cli import main
from untrusted import assert_unchanged, run_cko, snapshot

DOCUMENTED = {0, 2, 3, 4}

#: Progress lines of cko fabricate (stderr), before its one-line verdict.
PROGRESS = re.compile(r"^cko fabricate: (crease pattern|[A-Z0-9]+( and [A-Z0-9]+)* ?[(:])")   # a format's name first

#: Number-like and hostile texts an option may be given.
NUMBER_TEXTS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-10**400, max_value=10**400).map(str),
    st.sampled_from(["", " ", "nan", "-inf", "1e309", "1e-320", "0x10", "1_000", "½", "1,5", "6\n", "--", "-1",
                     "0", "3", "6.0", "1e15", "1e300", "9" * 5000, "1e-3", "\x00", "$(rm -rf /)", "../../x"]),
    st.text(max_size=30),
)


def _call(argv):
    """Run ``main(argv)`` in-process: the exit code and stderr."""
    err = io.StringIO()
    out = io.StringIO()
    with redirect_stderr(err):
        try:
            code = main([a.replace("\x00", "") for a in argv], out=out)
        except SystemExit as exc:                      # argparse: --help, or a usage error (code 2)
            code = exc.code if isinstance(exc.code, int) else 2
    return code, err.getvalue(), out.getvalue()


def _check(code, err):
    assert code in DOCUMENTED, (code, err)
    assert "Traceback" not in err, err
    if code != 0:
        lines = [ln for ln in err.splitlines() if not PROGRESS.match(ln)]
        assert len(lines) == 1, err
        assert len(lines[0]) <= 1200, lines[0][:200]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.fixed_dictionaries({k: NUMBER_TEXTS for k in ("n", "a", "b", "c", "beta")}), st.booleans())
def test_analyze_with_any_numbers(values, as_json):
    argv = ["analyze"] + [x for k, v in values.items() for x in (f"--{k}", v)] + (["--json"] if as_json else [])
    code, err, out = _call(argv)
    _check(code, err)
    if code == 0 and as_json:
        doc = json.loads(out)
        assert doc["n"] >= 3 and all(math.isfinite(s["h"]) for s in doc["stable_states"])


@pytest.fixture(scope="module")
def design_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli") / "d"
    spec = d.parent / "spec.yaml"
    spec.write_text("name: small\nkind: energy\nn: 6\ntargets: [{h1: 0.8, h2: 0.3, barrier: 1.0e-3}]\n"
                    "fabrication: {scale_mm: 40, solid: none}\n")
    assert run_cko("design", spec, "--out", d).code == 0
    return d


FAB_OPTIONS = {
    "--scale-mm": NUMBER_TEXTS, "--kerf-mm": NUMBER_TEXTS, "--tab-mm": NUMBER_TEXTS,
    "--sheet": st.one_of(NUMBER_TEXTS, st.sampled_from(["A3", "a4", "letter", "1x1", "0x0", "-5x5", "1e9x1e9",
                                                        "nanxnan", "420x297", "x", "10x10x10"])),
    "--crease": st.sampled_from(["line", "perforated", "dotted", ""]),
    "--solid": st.sampled_from(["none", "shell", "truss", "cube"]),
    "--colours": st.sampled_from(["standard", "red-cut", "rainbow", ""]),
    "--state": st.sampled_from(["deployed", "folded", "both"]),
    "--jobs": st.one_of(NUMBER_TEXTS, st.sampled_from(["1", "2", " 2 "])),
}


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.dictionaries(st.sampled_from(sorted(FAB_OPTIONS)), st.none(), max_size=4).flatmap(
    lambda keys: st.fixed_dictionaries({k: FAB_OPTIONS[k] for k in keys})))
def test_fabricate_with_any_options(design_dir, options):
    work = design_dir.parent / "work"
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(design_dir, work)
    outside = snapshot(design_dir.parent)
    if "--solid" in options and options["--solid"] in ("shell", "truss"):
        options["--solid"] = "none"                    # solids are fuzzed in tests/test_fabrication_options.py
    argv = ["fabricate", str(work)] + [x for k, v in options.items() for x in (k, v)]
    code, err, _ = _call(argv)
    _check(code, err)
    assert_unchanged(outside, design_dir.parent, inside="work")
    names = set(os.listdir(work))
    assert not any(".cko-tmp" in n for n in names), names
    if code != 0:                                     # refused or failed: nothing new moved into place
        assert names <= set(os.listdir(design_dir)) | {"fabrication.json"}, names


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory):
    return tmp_path_factory.mktemp("sandbox")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.one_of(NUMBER_TEXTS, st.sampled_from(["analyze", "design", "fabricate", "figures", "bench",
                                                         "--out", "--json", "--help", "--n", "--quick",
                                                         "--suites", "--method", "-x"])), max_size=6))
def test_any_argument_list(sandbox, argv):
    if "--help" in argv or any(a in ("figures", "bench") for a in argv):   # slow subcommands are tested elsewhere
        return
    before = os.getcwd()
    os.chdir(sandbox)                                  # relative paths land in the sandbox, never the work tree
    try:
        code, err, _ = _call(argv)
    finally:
        os.chdir(before)
    _check(code, err)
