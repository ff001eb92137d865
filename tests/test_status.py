"""One enumeration of the statuses (``cko.status.Status``): records keep the plain strings they always held."""

import csv
import io
import json
from pathlib import Path

import pytest

import cko
from cko.design.record import NOT_MADE, not_made
from cko.files import write_json
from cko.pipeline.batch import STATUSES
from cko.pipeline.summary import write_summary_csv, write_summary_html
from cko.status import Status

ROOT = Path(cko.__file__).resolve().parent

#: The strings of the records before the enumeration, in the summary's order.
STRINGS = ("ok", "check failed", "infeasible", "invalid", "fabrication refused", "error", "skipped")


def test_the_members_are_the_strings_in_the_summary_order():
    assert [s.value for s in Status] == list(STRINGS) == list(STATUSES)
    assert all(isinstance(s, str) and s == s.value and Status(s.value) is s for s in Status)
    assert set(NOT_MADE) == {Status.INFEASIBLE, Status.INVALID, Status.ERROR}
    assert not_made({"status": "infeasible"}) and not not_made({"status": "ok"})


@pytest.mark.parametrize("status", list(Status))
def test_every_rendering_is_the_plain_string(status):
    plain = status.value
    assert json.dumps(status) == json.dumps(plain)
    assert json.dumps({"status": status}, indent=1) == json.dumps({"status": plain}, indent=1)
    assert str(status) == f"{status}" == format(status) == plain and repr(status) == repr(plain)
    assert hash(status) == hash(plain) and {plain: 1}[status] == 1
    a, b = io.StringIO(), io.StringIO()
    csv.writer(a).writerow([status])
    csv.writer(b).writerow([plain])
    assert a.getvalue() == b.getvalue() == f"{plain}\r\n"


def test_records_and_summaries_are_byte_identical(tmp_path):
    members = {"name": "x", "status": Status.CHECK_FAILED, "reason": "r"}
    strings = {"name": "x", "status": "check failed", "reason": "r"}
    write_json(tmp_path / "a.json", members)
    write_json(tmp_path / "b.json", strings)
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    row = {"design": "x", "kind": "energy", "reason": "", "layers": 1, "cells_per_layer": 6, "cells": 6,
           "developable": False, "max_ring_error": "", "max_facet_error": "", "barriers": "", "solve_seconds": "",
           "fabricate_seconds": "", "files": "design.json", "thumbnail": "pattern.svg"}
    for kind in ("csv", "html"):
        write = write_summary_csv if kind == "csv" else write_summary_html
        write([{**row, "status": Status.FABRICATION_REFUSED}], tmp_path / f"a.{kind}")
        write([{**row, "status": "fabrication refused"}], tmp_path / f"b.{kind}")
        assert (tmp_path / f"a.{kind}").read_bytes() == (tmp_path / f"b.{kind}").read_bytes(), kind


def test_no_status_is_written_as_a_bare_string():
    """The modules that set or compare statuses name them by the enumeration."""
    for rel in ("pipeline/batch.py", "pipeline/summary.py", "design/record.py"):
        text = (ROOT / rel).read_text()
        for s in STRINGS:
            for quoted in (f'status="{s}"', f'"status": "{s}"', f'== "{s}"', f'!= "{s}"'):
                assert quoted not in text, (rel, quoted)
