"""Stage 2, design (sections 3 and 4 of the paper): from a spec to a solved tessellation.

* :mod:`~cko.design.spec`, :mod:`~cko.design.expr`, :mod:`~cko.design.surface`: the design spec
  (validated against ``cko/schemas/design.schema.json``), its bounded expressions, the target surface;
* :mod:`~cko.design.tessellation`: :class:`Tessellation`, ``m`` units stacked ring on ring;
* :mod:`~cko.design.nondevelopable`, :mod:`~cko.design.developable`: curvature programming
  (section 3), closed forms per layer and the developable chain;
* :mod:`~cko.design.energy_programming`: energy programming (section 4), every branch of the closed form;
* :mod:`~cko.design.baseline`: the generic-optimiser reference the benchmarks compare against;
* :mod:`~cko.design.solve`: :func:`solve`, spec -> :class:`DesignResult`;
* :mod:`~cko.design.checks`: the design's checks; :mod:`~cko.design.compression`: the
  tessellation's compression path; :mod:`~cko.design.mesh`: its 3D facets and fold angles;
* :mod:`~cko.design.record`: ``design.json``, written and read back (untrusted).
"""

from .solve import DesignResult, solve

__all__ = ["DesignResult", "solve"]
