"""``cko bench``: speed against error for every solver, and where the time goes.

:func:`run_bench` runs the suites and writes ``bench.json`` (one record per
measurement: problem, method, sizes, seconds, error and the error's
definition) and ``REPORT.md`` (tables, PNG plots, the machine) into one
directory:

- :mod:`cko.bench.solvers`: each inverse-design solver against the generic
  baseline (SLSQP on the paper's formulation) for ``m`` in
  {2, 6, 12, 24, 50, 100} and ``n`` in {4, 6, 10, 20, 40};
- :mod:`cko.bench.units`: unit analysis by closed forms and continuation
  against dense grids;
- :mod:`cko.bench.surfaces`: surface fit error against ``m`` and ``n``;
- :mod:`cko.bench.fabrication`: seconds per output against design size;
- :mod:`cko.bench.conditioning`: the better-conditioned forms against the
  textbook ones;
- :mod:`cko.bench.simulation`: the nodal simulation against the reduced
  model, its path's seconds against degrees of freedom, the paper's catalog
  in the free-ring model;
- :mod:`cko.bench.profile`: a profile of ``cko design`` + ``cko fabricate``.

Timings are medians of repeated runs on this machine; tests never assert
them.
"""

from .report import SUITES, run_bench

__all__ = ["run_bench", "SUITES"]
