"""Stage 3, fabrication: from a solved tessellation to the files a maker takes to a machine.

* :mod:`~cko.fabrication.crease_pattern`: the flat pattern (pieces, glue tabs, labels, sheets);
* :mod:`~cko.fabrication.solid`: 3D-printable solids (manifold3d): shell, hinged, truss;
* :mod:`~cko.fabrication.preview`: the drawings of the pattern and of the model;
* :mod:`~cko.fabrication.exchange`: one module per file format and the registry of formats;
* :mod:`~cko.fabrication.fabricate`: :func:`fabricate` and :func:`fabricate_design`, a loop over
  the requested formats that moves files into place only when every check passed.

Fabrication never solves: it takes a :class:`~cko.design.tessellation.Tessellation`
(or a ``design.json``).
"""
