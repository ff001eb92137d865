"""Measurement records and report sections of ``cko bench``.

One :class:`Record` per measurement (a row of ``bench.json``); each suite of
the benchmark returns a :class:`Section` (its records, its part of
``REPORT.md`` and the plots it wrote).
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from dataclasses import asdict, dataclass, field

__all__ = ["Record", "Section", "median_time", "machine_info"]


@dataclass
class Record:
    """One measurement.

    Parameters
    ----------
    section : str
        Suite that made it (``"solvers"``, ``"units"``, ``"surfaces"``,
        ``"fabrication"``, ``"conditioning"``, ``"profile"``).
    problem : str
        What was solved, in words (e.g. ``"fig 8a hyperboloid, non-developable"``).
    method : str
        How (``"auto"``, ``"baseline"``, ``"grid 301 x 301"``, ...).
    sizes : dict
        Problem sizes (``{"m": layers, "n": cells}``, ``{"grid": k}``, ...).
    seconds : float or None
        Median wall time (s) of ``runs``; ``None`` when not timed.
    runs : list of float
        Every timed run (s).
    error : float or None
        The error of the answer; ``None`` when the method gave no answer.
    error_definition : str
        What ``error`` measures, with its unit.
    extra : dict
        Anything else (status, reason a run was skipped, counts).
    """

    section: str
    problem: str
    method: str
    sizes: dict
    seconds: float | None
    runs: list
    error: float | None
    error_definition: str
    extra: dict = field(default_factory=dict)

    def to_dict(self):
        return asdict(self)


@dataclass
class Section:
    """A suite's part of the report: records, Markdown (headed ``## title``), plot files and
    headline sentences (each a measured figure, for the report's summary)."""

    title: str
    records: list
    markdown: str
    figures: list = field(default_factory=list)
    headlines: list = field(default_factory=list)


def median_time(fn, repeat):
    """Call ``fn`` ``repeat`` times; return ``(last result, median seconds, all seconds)``."""
    out, runs = None, []
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        out = fn()
        runs.append(time.perf_counter() - t0)
    return out, statistics.median(runs), runs


def machine_info():
    """The machine and library versions the figures were measured with."""
    from importlib.metadata import PackageNotFoundError, version

    libs = {}
    for name in ("numpy", "scipy", "shapely", "ezdxf", "trimesh", "manifold3d", "matplotlib", "cko"):
        try:
            libs[name] = version(name)
        except PackageNotFoundError:
            libs[name] = None
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "python": platform.python_version(), "libraries": libs}
