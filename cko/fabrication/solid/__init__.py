"""3D-printable solids of a tessellation (manifold3d), written as STL (trimesh).

Three models of a :class:`cko.design.mesh.FacetMesh`, all in millimetres (design
coordinates times ``scale_mm``):

``"shell"``
    A rigid wall: every triangular facet a panel of thickness ``t`` centred
    on the facet (the hull of its three vertices offset by ``+-t/2`` along
    the facet's unit normal), all panels unioned.  Closed tube: genus 1.
    Where two panels' skin edges would cross on the surface (the union
    would touch itself), a corner of one panel is cut back (see
    :mod:`~cko.fabrication.solid.facets`).
``"hinged"``
    Print-in-place: rigid panels of thickness ``t`` separated by a clear gap
    of at least ``g`` across every crease, joined by a thin web of thickness
    ``w`` (``w < g``, ``w < t``) that bends along the crease.  Genus 1.
``"truss"``
    The bar-and-hinge truss of the paper (sections 2 and 4): a cylinder of
    radius ``r_b`` along every edge (rings and creases) and a sphere of
    radius ``r_j`` at every vertex.  Genus ``E - V + 1``, the cycle rank of
    the edge graph: every triangle is a hole.

Every solid is verified (:func:`solid_checks`) before it is returned; a
failed check is an error.

Submodules, one job each:

* :mod:`~cko.fabrication.solid.options`: the constants, :class:`SolidOptions` and :class:`Solid`;
* :mod:`~cko.fabrication.solid.facets`: per-facet geometry of the facet mesh, vertex joints, flat ends and
  corner cuts (why the shell and hinged wall need them);
* :mod:`~cko.fabrication.solid.manifolds`: checked manifold3d operations (hulls, union, end cut);
* :mod:`~cko.fabrication.solid.hinged`: the hinged panels and webs (the 3D gap across a folded crease);
* :mod:`~cko.fabrication.solid.truss`: truss clearances and radii, bars, and the stitched stars;
* :mod:`~cko.fabrication.solid.wedge`: the shell or hinged wall of an n-fold symmetric design from one wedge;
* :mod:`~cko.fabrication.solid.volume`: the Monte-Carlo volume of a union of convex parts;
* :mod:`~cko.fabrication.solid.verify`: the checks of a built solid;
* :mod:`~cko.fabrication.solid.build`: :func:`make_solid`, :func:`solid_parts`, :func:`resolve_options`,
  :func:`solid_checks`;
"""

from .options import (
    DEFAULT_BAR_RADIUS_MM,
    MIN_PANEL_SCALE,
    PANEL_OVERHANG,
    SOLID_MODES,
    TRUSS_CLEARANCE_FRACTION,
    Solid,
    SolidOptions,
)
from .build import make_solid, resolve_options, solid_checks, solid_parts

__all__ = [
    "DEFAULT_BAR_RADIUS_MM",
    "MIN_PANEL_SCALE",
    "PANEL_OVERHANG",
    "SOLID_MODES",
    "TRUSS_CLEARANCE_FRACTION",
    "Solid",
    "SolidOptions",
    "make_solid",
    "resolve_options",
    "solid_checks",
    "solid_parts",
]
