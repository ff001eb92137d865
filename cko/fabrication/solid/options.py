"""Options and result of the solids: the modes' constants, :class:`SolidOptions`, :class:`Solid`."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from numbers import Integral

import manifold3d as m3
import trimesh

from ... import tolerances as tol
from ...errors import FabricationError
from ...inputs import positive_number, shorten

#: Solid models, see :mod:`cko.fabrication.solid`.
SOLID_MODES = ("shell", "hinged", "truss")

#: Hinged mode: each panel, cut back from its creases, must keep at least this
#: fraction of its facet's linear size on both skins (the cut-back skin is the
#: facet scaled by ``1 - sum(inset_i / altitude_i)``).  Below a fifth the panel
#: is a sliver that neither stiffens the facet nor prints reliably.
MIN_PANEL_SCALE = 0.2

#: Hinged mode: the panels overhang the boundary edges by this fraction of the
#: web thickness (0.1 mm for the default 0.8 mm web), so that the web's side
#: lies inside the panel: flush, the two sides are coplanar and the union
#: touches itself where the panel ends.  The solid may therefore reach
#: ``hypot(t/2, overhang)`` past the design's bounding box instead of ``t/2``
#: (where the ends are not cut flat).
PANEL_OVERHANG = 0.125

#: Truss mode: the radii must leave at least 20 % of every clearance open:
#: bar and joint radii at most 0.8 x the smallest facet inradius (triangle
#: holes stay open), two bar radii at most 0.8 x the distance between edges
#: that share no vertex, a bar and a joint radius at most 0.8 x the distance
#: of a vertex to an edge not incident on it, two joint radii at most 0.8 x the
#: distance between vertices that share no edge.  Near-touching parts make
#: the union slow and fragile and would print fused.
TRUSS_CLEARANCE_FRACTION = 0.8

#: Smallest length of a solid's part (thickness, gap, web, radii), mm: 10 um
#: is finer than any printer resolves (resin ~25 um in the plane, FDM layers
#: of 50 um and more), and a thinner part is degenerate next to the design
#: (a web of 1e-300 mm has flat hulls that qhull refuses).
MIN_PRINTABLE_MM = 0.01

#: Largest number of circular segments of a truss's cylinders and spheres:
#: at 256 a 10 mm bar deviates from its circle by under 1 um, far below any
#: printer's resolution; more only multiplies the triangles (and a spec's
#: ``segments: 1e9`` would exhaust memory).
MAX_SEGMENTS = 256

#: Every printed feature -- a truss bar's diameter, a shell's or hinged panel's thickness, a hinged web -- must
#: be at least this many nozzle widths (``nozzle_mm``) across: a slicer lays a wall of one extrusion width
#: only where the wall is wider than about one nozzle, and breaks thinner features up (PrusaSlicer 2.5 broke
#: 4 of 9 hinged webs of 0.4 mm per layer with a 0.4 mm nozzle); two widths are two perimeters, which it
#: keeps whole.
MIN_FEATURE_NOZZLES = 2

#: Height of the first printed layer, mm: the slicers' default for a 0.4 mm nozzle (PrusaSlicer's 0.2 mm
#: profiles).  The first layer's contact with the bed is checked in the middle of it, where slicers slice.
FIRST_LAYER_MM = 0.2

#: Least first-layer contact, mm^2: the cross-section in the middle of the first layer (:data:`FIRST_LAYER_MM`)
#: without the parts narrower than a nozzle (no slicer extrudes there) must have this area.  Trusses that
#: stood on their joint spheres touched the bed in 8 dots of 0.2-0.5 mm^2 (1.9-3.8 mm^2 in all): PrusaSlicer
#: 2.5 laid 0.8-3.1 mm^2 of filament there, or warned of an empty first layer, or found the print empty;
#: 10 mm^2 is a line of two 0.4 mm extrusions 12.5 mm long, the least that holds a small part to the bed.
FIRST_LAYER_MIN_AREA_MM2 = 10.0

#: Truss mode: default bar radius (mm), clipped to a third of the smallest
#: facet inradius (so the default joint, 1.5 x the bar, is at most half of
#: it) and to the clearances of :data:`TRUSS_CLEARANCE_FRACTION`.
DEFAULT_BAR_RADIUS_MM = 0.8


@dataclass(frozen=True)
class SolidOptions:
    """Options of :func:`make_solid`; every length in millimetres.

    Parameters
    ----------
    mode : {"shell", "hinged", "truss"}
        Model, see :mod:`cko.fabrication.solid`.
    thickness_mm : float
        Panel thickness ``t`` (shell, hinged).  Default 1.2 mm, the
        conventions' starting point for a rigid panel.  :func:`make_solid`
        refuses more than :data:`cko.tolerances.SOLID_THICKNESS_CLEARANCE_FRACTION`
        of the thickness at which parts that share no vertex touch (hinged:
        panels that share no crease) or the tube's inside closes.
    gap_mm : float or None
        Hinged: smallest clear distance ``g`` between the panels of two faces
        that share a crease.  Default (None) 3 nozzle widths, 1.2 mm.
    web_mm : float or None
        Hinged: web thickness ``w``; in hinged mode less than ``thickness_mm`` (and,
        checked by :func:`make_solid` in hinged mode, less than ``gap_mm``,
        so that a web keeps clear of the panel across its crease).  Default
        (None) :data:`MIN_FEATURE_NOZZLES` nozzle widths, 0.8 mm.
    bar_radius_mm : float or None
        Truss bar radius ``r_b``; None: :data:`DEFAULT_BAR_RADIUS_MM` clipped
        to a third of the smallest facet inradius and to the clearances of
        :data:`TRUSS_CLEARANCE_FRACTION`.
    joint_radius_mm : float or None
        Truss joint (sphere) radius ``r_j >= r_b``; None: ``1.5 r_b``, clipped
        to the clearances (but at least ``r_b``).
    segments : int
        Circular segments of cylinders and spheres (manifold3d rounds a
        sphere's up to a multiple of 4); 3 to :data:`MAX_SEGMENTS`.
    nozzle_mm : float
        The printer's nozzle diameter (default 0.4 mm).  Every printed
        feature is at least :data:`MIN_FEATURE_NOZZLES` nozzle widths across:
        the shell's and the hinged panels' thickness, the hinged webs, the
        truss bars' diameter; :func:`make_solid` refuses less, naming the
        option (and, for the truss, whose radii scale with the design, the
        scale that allows it).

    Every length is checked by :func:`cko.inputs.positive_number`
    (a number of mm, not a bool or string, from :data:`MIN_PRINTABLE_MM` to
    100 m).

    Raises
    ------
    FabricationError
        A field is out of range; the message names the option and its value.
    """

    mode: str = "shell"
    thickness_mm: float = 1.2
    gap_mm: float | None = None
    web_mm: float | None = None
    bar_radius_mm: float | None = None
    joint_radius_mm: float | None = None
    segments: int = 16
    nozzle_mm: float = 0.4

    def __post_init__(self):
        if not isinstance(self.mode, str) or self.mode not in SOLID_MODES:
            raise FabricationError(f"solid option 'mode' must be one of {', '.join(map(repr, SOLID_MODES))}, "
                                   f"got {self.mode!r}")
        object.__setattr__(self, "nozzle_mm", _positive("nozzle_mm", self.nozzle_mm))
        for name, nozzles in (("gap_mm", 3), ("web_mm", MIN_FEATURE_NOZZLES)):   # the defaults: nozzle widths
            if getattr(self, name) is None:
                object.__setattr__(self, name, round(nozzles * self.nozzle_mm, 9))     # to 1 nm: 1.2, not 1.2000000000000002
        for name in ("thickness_mm", "gap_mm", "web_mm"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("bar_radius_mm", "joint_radius_mm"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _positive(name, getattr(self, name)))
        if self.mode == "hinged" and self.web_mm >= self.thickness_mm:
            raise FabricationError(f"solid option 'web_mm' must be less than thickness_mm = {self.thickness_mm:g}, "
                                   f"got {self.web_mm:g}")
        if (self.bar_radius_mm is not None and self.joint_radius_mm is not None
                and self.joint_radius_mm < self.bar_radius_mm):
            raise FabricationError(f"solid option 'joint_radius_mm' must be at least bar_radius_mm = "
                                   f"{self.bar_radius_mm:g}, got {self.joint_radius_mm:g}")
        if isinstance(self.segments, bool) or not isinstance(self.segments, Integral) or self.segments < 3:
            raise FabricationError(f"solid option 'segments' must be an integer >= 3, got {shorten(self.segments)}")
        if self.segments > MAX_SEGMENTS:
            raise FabricationError(f"solid option 'segments' must be at most {MAX_SEGMENTS} (finer circles only "
                                   f"multiply the triangles), got {shorten(self.segments)}")


def _positive(name, value):
    """``value`` as a float: the fabrication options' one validator (a number of mm, from
    :data:`MIN_PRINTABLE_MM` to 100 m)."""
    return positive_number(value, name, at_least=MIN_PRINTABLE_MM, prefix="solid option")


@dataclass
class Solid:
    """A verified solid.

    Attributes
    ----------
    manifold : manifold3d.Manifold
        The solid, in millimetres.
    mesh : trimesh.Trimesh
        The same surface (double precision, ``process=False``).
    mode : str
    expected_genus : int
        ``1 - (V - E + F)`` of the facet mesh for shell and hinged (1 for a
        tube), ``E - V + 1`` for the truss.
    checks : list of cko.check.Check
        :func:`solid_checks`, all passed.
    seconds : float
        Wall time of :func:`make_solid`.
    options : SolidOptions
        The options, with the truss radii resolved to numbers.
    scale_mm : float
        Millimetres per design unit.
    construction : str
        How it was built: shell and hinged ``"n copies of one wedge (n-fold symmetry)"``
        (:mod:`~cko.fabrication.solid.wedge`) or ``"union of every part"``; truss ``"stars or union"``
        (:mod:`~cko.fabrication.solid.truss`).
    """

    manifold: m3.Manifold
    mesh: trimesh.Trimesh
    mode: str
    expected_genus: int
    checks: list = field(default_factory=list)
    seconds: float = 0.0
    options: SolidOptions = field(default_factory=SolidOptions)
    scale_mm: float = 1.0
    construction: str = "union of every part"

    @property
    def volume(self):
        """Volume, mm^3."""
        return float(self.manifold.volume())

    @property
    def genus(self):
        return int(self.manifold.genus())

    @property
    def triangles(self):
        return int(self.manifold.num_tri())


def wide_enough(width_mm, nozzle_mm):
    """Whether a printed feature ``width_mm`` across is at least :data:`MIN_FEATURE_NOZZLES` nozzle widths
    (to :data:`~cko.tolerances.NOZZLE_WIDTH_RTOL`: a default at the limit passes)."""
    return width_mm >= MIN_FEATURE_NOZZLES * nozzle_mm * (1 - tol.NOZZLE_WIDTH_RTOL)


def _round(x, direction, digits=4):
    """``x > 0`` to ``digits`` significant digits, rounded down (``math.floor``) or up (``math.ceil``) and a
    little further, so that the printed number is on the safe side of ``x``."""
    q = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    nudge = tol.ADVICE_ROUNDING_RTOL
    return direction(x * (1 - nudge if direction is math.floor else 1 + nudge) / q) * q
