"""What must be equal in two runs' copies of an output file (:func:`comparable`): its bytes, except the
fields that legitimately differ between two runs: timings (JSON keys ``seconds``, ``seconds_by_output``;
the summary's ``*_seconds`` columns and ``... s`` cells; benchmark rows; the seconds and the run's
progress in the logs), time stamps (the progress file's ``t``/``start``; a DXF's creation and update
dates, its GUIDs and ezdxf's written-at stamp), random ids (a 3MF's UUIDs) and orders that mean nothing
(the progress file's lines, in finishing order; a DXF's CLASSES records, in an order that changes with
Python's string hashing from process to process).  Used by the SLURM test (a cluster run against a
local one) and the fabrication tests (two workers against one).
"""

import csv
import io
import json
import re
import zipfile
from html.parser import HTMLParser

__all__ = ["comparable"]


def _is_timing(key):
    return key == "seconds" or key.startswith("seconds_") or key.endswith("_seconds")


def _without_timings(value):
    """A JSON value with every timing key (:func:`_is_timing`) dropped, at any depth."""
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if not _is_timing(k)}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


#: DXF header variables that hold the time of writing or random GUIDs.
DXF_VOLATILE = {"$TDCREATE", "$TDUCREATE", "$TDUPDATE", "$TDUUPDATE", "$TDINDWG", "$TDUSRTIMER",
                "$FINGERPRINTGUID", "$VERSIONGUID"}
#: ezdxf's "<version> @ <UTC time>" stamp of when the file was written.
EZDXF_STAMP = re.compile(r"^\d+\.\d+\.\d+\S* @ \d{4}-\d\d-\d\dT[\d:.]+\+00:00$")


def _dxf_tags(data):
    """A DXF's (group code, value) tags, the volatile header variables and ezdxf's stamp masked, and the
    records of its CLASSES section sorted: their order follows Python's string hashing, which differs
    from process to process (``PYTHONHASHSEED``), and means nothing (classes are referred to by name)."""
    lines = data.decode("utf-8").splitlines()
    tags, masked = [], False
    for code, value in zip(lines[0::2], lines[1::2]):
        code, value = code.strip(), value.strip()
        if code == "9":
            masked = value in DXF_VOLATILE
        elif code == "0":
            masked = False
        elif masked or EZDXF_STAMP.match(value):
            value = "<volatile>"
        tags.append((code, value))
    if ("2", "CLASSES") not in tags:
        return tags
    start = tags.index(("2", "CLASSES")) + 1
    end = tags.index(("0", "ENDSEC"), start)
    records = []
    for tag in tags[start:end]:
        if tag == ("0", "CLASS") or not records:
            records.append([])
        records[-1].append(tag)
    return tags[:start] + sorted(records) + tags[end:]


class _Table(HTMLParser):
    """The summary page as a token list, the cells of the timing columns (headers ending in ' s') masked."""

    def __init__(self):
        super().__init__()
        self.tokens, self.headers, self.column, self.cell = [], [], -1, None

    def handle_starttag(self, tag, attrs):
        self.tokens.append(("<", tag, tuple(attrs)))
        if tag == "tr":
            self.column = -1
        elif tag in ("td", "th"):
            self.column += 1
            self.cell = tag

    def handle_endtag(self, tag):
        self.tokens.append((">", tag))
        if tag in ("td", "th"):
            self.cell = None

    def handle_data(self, data):
        if self.cell == "th":
            self.headers.append(data)
        elif self.cell == "td" and 0 <= self.column < len(self.headers) and self.headers[self.column].endswith(" s"):
            data = "<seconds>"
        self.tokens.append(("data", data))


def comparable(path):
    """What must be equal in two runs' copies of ``path``: its bytes, or for the file kinds that hold
    timings, time stamps or random ids, its content with those masked."""
    data = path.read_bytes()
    if path.suffix == ".json":
        return _without_timings(json.loads(data))
    if path.suffix == ".jsonl":                   # the progress file: one line per entry, in finishing order
        lines = [json.loads(line) for line in data.splitlines() if line.strip()]
        return sorted(json.dumps({k: v for k, v in line.items() if k not in ("t", "start")}, sort_keys=True)
                      for line in lines)
    if path.suffix == ".csv":
        rows = csv.DictReader(io.StringIO(data.decode()))
        return [{k: v for k, v in row.items() if not _is_timing(k)} for row in rows]
    if path.suffix == ".html":
        table = _Table()
        table.feed(data.decode())
        return table.tokens
    if path.suffix == ".dxf":
        return _dxf_tags(data)
    if path.suffix == ".3mf":
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            return {n: re.sub(rb'UUID="[0-9a-f-]{36}"', b'UUID=""', z.read(n)) for n in sorted(z.namelist())}
    if path.suffix == ".tsv" and "benchmarks" in path.parts:     # measurements only: the columns, the rows
        lines = data.decode().splitlines()
        return lines[0], len(lines)
    if path.suffix == ".log":                     # seconds and the whole run's progress masked
        return [re.sub(r"\d+(\.\d+)?", "N", line.split("; run:")[0]) for line in data.decode().splitlines()]
    return data
