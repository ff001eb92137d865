"""Every numerical tolerance of ``cko``, each with the reason for its value.

All tolerances are *relative*: they are multiplied by the natural scale of the
quantity they compare (stated for each), so results do not change when all
lengths are scaled by 1e-6 or 1e6.
"""

from __future__ import annotations

__all__ = [
    "GEOMETRY_RTOL",
    "LAMBDA_ATOL",
    "GRADIENT_RTOL",
    "CURVATURE_RTOL",
    "ENERGY_ATOL",
    "STATE_MERGE_RTOL",
    "ANGLE_ATOL",
    "ROOT_XRTOL",
    "EDGE_SCAN_POINTS",
    "CONTINUATION_TOL",
    "DESIGN_RTOL",
]

#: Relative tolerance for identities between squared lengths, e.g. the test
#: ``c == c_fs`` (flat-foldable) or ``h_k**2 == 0`` (a zero-energy state lying
#: exactly on the folded-flat plane).  Scale: the magnitudes that cancel --
#: ``c**2 + r**2 + R**2`` for ``c**2`` against ``c_fs**2``; for ``h_k**2``,
#: evaluated as ``(c - |R - r|)(c + |R - r|) - 4 r R sin^2(phi_k / 2)``, only
#: ``c**2`` (both terms are at most ``c**2``; the larger scale would flatten
#: every state of a short crease on wide rings, ``c << R``, onto ``h = 0``).
#: Inputs are doubles (1e-16) and the cancellation costs at most a few
#: hundred ulps for ``n <= 1000``; 1e-11 leaves three orders of safety while a
#: user who types ``sqrt(7)`` to 12 significant digits is still told the unit
#: is flat-foldable.
GEOMETRY_RTOL = 1e-11

#: Absolute tolerance on ``lambda`` (dimensionless) for ``lambda == 1`` (the
#: two zero-energy states merge, (2.18)) and ``lambda == sin(pi/n)``
#: (isosceles trapezoid, remark 2.1).  ``lambda`` is a ratio of inputs
#: computed to ~1e-15; states closer than ``sqrt(2e-11) ~ 4e-6`` rad are
#: separated by an energy barrier below 1e-21 (double precision noise of
#: ``Ubar``), so calling them one state is the only meaningful answer.
LAMBDA_ATOL = 1e-11

#: Relative tolerance for "this gradient component is zero": a constrained
#: minimum on a wall ``phi = 0`` or ``phi = phi_s`` must push into the wall by
#: more than this.  Scale: the size of the two crease terms whose difference
#: forms ``dUbar/dphi``.  The terms are computed to ~1e-15 relative; 1e-9
#: keeps contact states that coincide with zero-energy states from being
#: reported twice.
GRADIENT_RTOL = 1e-9

#: Relative tolerance for "this curvature is positive" when classifying a
#: stationary point on the folded-flat plane by its Hessian.  Scale: the sum
#: of absolute values of the terms of the Hessian entry, each computed to
#: ~1e-15 relative; 1e-12 leaves three orders.  Degenerate points (curvature
#: zero within this) are boundary points of the phase diagram, which the paper
#: assigns to the monostable side (figure 4: boundaries BF and EF), so they are
#: not reported as minima.  (The point ``(h0, phi0)`` needs no tolerance: its
#: type is an exact sign test, see ``states._saddle_point_type``.)
CURVATURE_RTOL = 1e-12

#: Absolute tolerance on the dimensionless energy ``Ubar = U/(EA c)`` below
#: which a state is *zero-energy*.  Closed-form zero-energy states evaluate to
#: ~1e-30; the smallest genuine prestress of interest (figure 11 barriers are
#: 1e-4) is 18 orders larger.
ENERGY_ATOL = 1e-20

#: Relative distance (in ``h / c`` and ``phi`` in radians) below which two
#: candidate stationary points are the same state.  Larger than the root
#: solver's accuracy (``ROOT_XRTOL``) by four orders; smaller than any
#: separation that a barrier above ``ENERGY_ATOL`` can produce.
STATE_MERGE_RTOL = 1e-8

#: Absolute tolerance (radians) for an angle to lie on the edge of the domain
#: ``0 <= phi <= phi_s`` (2.6); a closed-form angle that is outside by less
#: than this is clipped onto the edge.  Angles are computed to ~1e-15.
ANGLE_ATOL = 1e-12

#: Relative tolerance of the bracketed scalar root solves (Chandrupatla for
#: arrays, Brent for a few scalars): four ulps, the smallest Brent accepts,
#: since every root polishes a closed-form state.
ROOT_XRTOL = 4 * 2.220446049250313e-16

#: Number of sample points used to bracket the folded-flat stationary points
#: (roots of (2.10) at ``h = 0``) inside the interval where they can lie.
#: Pairs of roots closer than one sample spacing are still found because the
#: scan also brackets the extrema of (2.10).  Against a 6000-point reference
#: scan of 2.8e5 random units (up to three roots each) 8 points missed none;
#: 12 leaves a margin.
EDGE_SCAN_POINTS = 12

#: Newton tolerance of the pseudo-arclength continuation of the quasi-static
#: paths, relative to the natural scale of the residual.
CONTINUATION_TOL = 1e-12

#: Relative tolerance of the design checks (ring positions, state positions,
#: angle sums): exact designs are closed forms or roots polished to ~1e-15,
#: so 1e-9 separates "exact" from "approximate" with six orders to spare.
DESIGN_RTOL = 1e-9

# ------------------------------------------------------------------ fabrication
#: Crease lengths re-read from a DXF must equal the design's ``c``, ``d`` or
#: ring edge times the scale to this many millimetres (the issue's figure).
#: DXF stores doubles written with full precision by ezdxf, so the only loss
#: is the layout's rounding, ~1e-13 mm for sheets under a metre.
DXF_LENGTH_ATOL_MM = 1e-6

#: FOLD isometry: every edge has the same length in the crease-pattern and
#: folded frames to this relative tolerance.  Both frames come from the same
#: design in double precision; the flat layout accumulates ~n eps of rounding
#: along a row of n cells, far below 1e-9 for any n up to 10^4.
FOLD_ISOMETRY_RTOL = 1e-9

#: Closure of the flat layout: the rigid motion that maps one column of a
#: developable sheet to the next must carry every ring's edge exactly (3.9).
#: Relative to the largest edge; the layout is exact up to ~m n eps.
FLAT_CLOSURE_RTOL = 1e-9

#: Two flat pieces (or a piece and itself) overlap when their intersection
#: area exceeds this fraction of the smaller face's area.  Neighbouring faces
#: share edges, and shapely reports rounding-level areas for touching faces.
OVERLAP_AREA_RTOL = 1e-9

#: A solid's bounding box must match the design's scaled bounding box to the
#: panel's half thickness plus this many millimetres (manifold3d computes in
#: double precision; 1e-6 mm leaves room for the hull's rounding).
SOLID_BBOX_ATOL_MM = 1e-6

#: A shell or hinged solid's volume must equal the Monte-Carlo quadrature of
#: the union of its parts (``cko.fabrication.solid``) to this relative error.  The
#: quadrature (2**16 samples) has a standard error below 0.5 % of the volume
#: (``Var(1/k) <= 1/4``, parts overlapping to at most half their total
#: volume), so 3 % is six standard errors; a wrong thickness, a lost group of
#: panels or a filled cavity moves the volume by far more.
SOLID_VOLUME_RTOL = 0.03

#: Two skin edges of a solid's facet prisms (shell panels, hinged webs) that
#: pass within this fraction of the prisms' half thickness of each other
#: cross (``cko.fabrication.solid``), and a crossing point covered by no other part
#: deeper than this is on the surface, where the union would touch itself:
#: rotational symmetry makes the skin edges along a ring cross exactly.
#: 1e-3 of a half thickness (0.6 um for 1.2 mm panels) is far above double
#: rounding and above the float32 rounding of an STL file (~1e-5 mm at 100 mm).
SOLID_SKIN_CROSSING_RTOL = 1e-3

#: Relative precision of every manifold3d part of a solid (manifold3d >= 4:
#: ``Manifold.with_precision``; manifold3d 3 makes its hulls at double
#: precision already): the finest manifold3d accepts
#: (``MIN_RELATIVE_PRECISION``).  The default of manifold3d 4, float epsilon
#: 1.2e-7 of a part's size, is coarser than the distances at which the skins
#: of neighbouring hinged webs meet along a ring, and the union then leaves
#: inverted slivers (separate bodies of volume -4e-6 mm^3).  Every part is an
#: exact polytope computed in double precision, so double precision is right.
SOLID_RELATIVE_PRECISION = 1e-12


# ------------------------------------------------------------------ length range
#: Range of every length given to the unit model (``a``, ``b``, ``c``; the
#: ring radii and heights of designs), in the caller's unit.  The solvers run
#: in each unit's natural length unit (a power of two near ``c``, an exact
#: rescaling: :attr:`cko.model.unit.Units.normalized`), so results do not depend on
#: the unit anywhere in this range; its ends keep the lengths derived in the
#: caller's unit finite and full-precision: ring radii ``b / (2 sin(pi/n))``
#: (up to ~1600 b for n <= 10^4), ``d < a + c``, and no subnormal number
#: (below 2.2e-308, fewer than 53 bits).  Beyond it, a unit is refused
#: (InvalidUnitError), never analysed with overflowed numbers.
LENGTH_MIN = 1e-300
LENGTH_MAX = 1e300

# ------------------------------------------------------------------ design.json integrity
#: Relative tolerance of the consistency checks of a design.json read by
#: ``cko fabricate`` (:mod:`cko.design.record`): ``a_i == b_{i+1}`` (relative
#: to the larger edge), ring radii ``ring_radius(b, n)`` (relative to the
#: radius), ring heights ``z0 + cumsum(h1)`` (relative to the largest height
#: or the total height) and twists ``cumsum(phi1)`` (relative to the largest
#: twist or pi).  cko writes every number with ``repr`` (exact round trip)
#: from these very formulas, so an untouched file agrees to the rounding of
#: a cumulative sum (~m eps, 2e-12 for 10^4 layers); 1e-9 is far above that
#: and far below any deliberate edit (1 um on a 1 km design).
DESIGN_RECORD_RTOL = 1e-9

#: Largest relative crease strain ``|c~ - c| / c``, ``|d~ - d| / d`` of a
#: design.json's designed states ``(h1, phi1)`` and ``(h2, phi2)`` accepted by
#: ``cko fabricate``: every designed state is a zero-energy state of its
#: layer's cell.  The closed-form solvers place them to ~4e-16 (the paper's
#: designs), the baseline optimiser (``--method baseline``) to ~5e-11; 1e-6
#: leaves room for both and still refuses an edited ``c``, ``beta``, ``h2``
#: or ``phi2`` that would change a part by more than 1 um per metre.
DESIGN_RECORD_STRAIN_RTOL = 1e-6

# ------------------------------------------------------------------ solid clearances
#: Shell and hinged solids: the panel thickness may be at most this fraction
#: of the *touching thickness*, the smallest ``t`` at which two parts of
#: facets that share no vertex (panels ``facet +- (t/2) n``, vertex joints)
#: touch or a part reaches the tube's axis (its inside closes up), exact by
#: separating axes (``cko.fabrication.solid.build._touching_thickness``); hinged, also
#: the thickness at which panels that share no crease (only a vertex) touch.
#: Measured (shell), the union keeps its genus up to 0.99 x the touching
#: thickness on the paper's designs and 24 random bistable tessellations,
#: and often loses it right beyond: at 1.0 to 1.05 x where the panels reach
#: the axis (n = 3), at 1.1 x on figures 11a and 12a and 14 of the 24; so
#: the touching thickness itself leaves no margin.  0.9 keeps a tenth of it open
#: (parts that nearly touch make the union fragile and print fused) and
#: still fits the default 1.2 mm on every design the tests fabricate; the
#: tightest, the profiled 20 x 40 design at 40 mm per unit, touches from
#: 1.455 mm, so the truss's 0.8 would refuse it.
SOLID_THICKNESS_CLEARANCE_FRACTION = 0.9

#: Parts of facets that share no vertex which already touch at zero thickness
#: (closer than this fraction of the design's extent: coplanar facets of a
#: state folded flat overlap) touch whatever the thickness; they are the
#: design's own contacts, not the thickness's, and set no limit.  1e-9 is far
#: above the rounding of exact geometry (~1e-15 of the extent) and far below
#: any real clearance.
SOLID_DESIGN_CONTACT_RTOL = 1e-9
