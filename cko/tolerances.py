"""Every numerical tolerance of ``cko`` in one table, each with its kind, unit and reason.

:data:`TOLERANCES` maps each name to a :class:`Tolerance`: its value, its
kind and the reason for its value (a line in the table; the comment above the
module-level constant of the same name, which is what the code imports, gives
the longer argument).  Kinds:

* ``relative`` -- multiplied by the natural scale of the quantity compared
  (the reason names it: ``c**2``, the largest radius, the design's extent,
  the bracket, ...), so results do not change when all lengths are scaled by
  1e-6 or 1e6.  Finite-difference steps, stopping rules of iterations and
  the resolutions of bisections are of this kind too.
* ``absolute`` -- in the stated ``unit``: ``mm`` (a fabricated part: a laser
  or a printer works in millimetres whatever the design's unit), ``design
  length`` (the caller's length unit, or the solvers' natural one), ``rad``
  and ``deg`` (angles), ``1`` (a dimensionless number such as ``lambda`` or
  ``h / c``) or ``U/(EA c)`` (the dimensionless energy).
* ``count`` -- a number of samples.

Nothing else in ``cko`` writes a tolerance as a number
(``tests/test_tolerances.py`` scans the source); ``cko.bench`` keeps the
settings of its own measurements.

Examples
--------
>>> TOLERANCES["DXF_LENGTH_ATOL_MM"]
Tolerance(value=1e-06, kind='absolute', unit='mm', reason="crease lengths re-read from a DXF equal the design's")
>>> TOLERANCES["FOLD_ISOMETRY_RTOL"].kind, TOLERANCES["FOLD_ISOMETRY_RTOL"].unit
('relative', None)
>>> DXF_LENGTH_ATOL_MM == TOLERANCES["DXF_LENGTH_ATOL_MM"].value
True
"""

from __future__ import annotations

from typing import NamedTuple

#: Kinds of :class:`Tolerance`.
RELATIVE, ABSOLUTE, COUNT = "relative", "absolute", "count"

#: Units of an ``absolute`` tolerance.
UNITS = ("mm", "design length", "design length, rad", "rad", "deg", "1", "U/(EA c)", "pt")


class Tolerance(NamedTuple):
    """One entry of :data:`TOLERANCES`: ``value``, ``kind`` (:data:`RELATIVE`, :data:`ABSOLUTE`,
    :data:`COUNT`), ``unit`` (one of :data:`UNITS` for an absolute tolerance, else None) and ``reason``
    (what it compares, and for a relative one the scale it multiplies)."""

    value: float
    kind: str
    unit: str | None
    reason: str


_EPS = 2.220446049250313e-16                   # the double's machine epsilon, 2**-52

#: Every tolerance of cko: name -> :class:`Tolerance`.  Grouped by stage; the
#: comment above each constant below argues for its value.
TOLERANCES = {
    # ---------------------------------------------------------------- the unit model (cko.model)
    "GEOMETRY_RTOL": Tolerance(1e-11, RELATIVE, None, "identities between squared lengths (c == c_fs, h_k**2 == 0), "
                               "of the squared lengths that cancel"),
    "LAMBDA_ATOL": Tolerance(1e-11, ABSOLUTE, "1", "lambda == 1 (the zero-energy states merge) and "
                             "lambda == sin(pi/n) (isosceles trapezoid)"),
    "GRADIENT_RTOL": Tolerance(1e-9, RELATIVE, None, "a minimum on a wall pushes into it, of the crease terms of "
                               "dUbar/dphi"),
    "CURVATURE_RTOL": Tolerance(1e-12, RELATIVE, None, "a positive curvature (Hessian) of a folded-flat stationary "
                                "point, of the sum of the absolute terms"),
    "ENERGY_ATOL": Tolerance(1e-20, ABSOLUTE, "U/(EA c)", "a state of at most this energy is zero-energy"),
    "STATE_MERGE_RTOL": Tolerance(1e-8, RELATIVE, None, "two stationary points are one state, of c for h and of "
                                  "1 rad for phi"),
    "ANGLE_ATOL": Tolerance(1e-12, ABSOLUTE, "rad", "an angle on the edge of the domain 0 <= phi <= phi_s "
                            "(clipped onto it)"),
    "CASE_TWIST_ATOL": Tolerance(1e-12, ABSOLUTE, "rad", "the folded-flat twist phi_f equal to phi0 or phi2 (the "
                                 "boundaries of the cases of section 2b)"),
    "ROOT_XRTOL": Tolerance(4 * _EPS, RELATIVE, None, "bracketed scalar root solves (Chandrupatla, Brent, the "
                            "Newton iterations that polish roots), of the root"),
    "EDGE_SCAN_POINTS": Tolerance(12, COUNT, None, "samples bracketing the folded-flat stationary points"),
    "CONTINUATION_TOL": Tolerance(1e-12, RELATIVE, None, "Newton residual of the path continuation, of the "
                                  "residual's natural scale"),
    "CONTINUATION_STEP_RTOL": Tolerance(1e-13, RELATIVE, None, "Newton step of the path continuation, of 1 + |y|"),
    "CONTINUATION_EXIT_RTOL": Tolerance(1e-15, RELATIVE, None, "bisection of the point where a path leaves its box, "
                                        "of the continuation step"),
    "LANDSCAPE_SEED_ATOL": Tolerance(1e-4, ABSOLUTE, "1", "a seed within this of a traced branch, in (h/c, phi), "
                                     "is on it"),
    # ---------------------------------------------------------------- design (cko.design)
    "DESIGN_RTOL": Tolerance(1e-9, RELATIVE, None, "the design checks: ring positions (of the largest radius), "
                             "state positions (of c), angle sums (of 1 rad), barriers"),
    "HEIGHT_SUM_RTOL": Tolerance(1e-12, RELATIVE, None, "the deployed heights sum to z2 - z1 (3.6), of z2 - z1"),
    "MONOTONE_RTOL": Tolerance(1e-12, RELATIVE, None, "a monotone radius R(z) (remark 3.2), of the largest |R|"),
    "CYLINDER_RTOL": Tolerance(1e-12, RELATIVE, None, "a cylinder: the spread of R(z), of the largest R"),
    "IMPLICIT_GUIDE_RTOL": Tolerance(1e-6, RELATIVE, None, "half-width of the first bracket of an implicit "
                                     "surface's root around its guide, of the guide's radius"),
    "DEVELOPABLE_ROOT_MERGE": Tolerance(1e-10, RELATIVE, None, "two polished developability constants are one root, "
                                        "of the constant"),
    "DEVELOPABLE_FD_STEP": Tolerance(1e-7, RELATIVE, None, "forward-difference step of the developable Newton polish, "
                                     "of max(|unknown|, DEVELOPABLE_FD_FLOOR)"),
    "DEVELOPABLE_FD_FLOOR": Tolerance(1e-3, ABSOLUTE, "design length, rad", "smallest scale of an unknown (a height "
                                      "in the natural length unit, or the angle sum) for its difference step"),
    "DEVELOPABLE_NEWTON_RTOL": Tolerance(1e-14, RELATIVE, None, "the developable Newton polish has converged: its "
                                         "step, of max(|unknown|, DEVELOPABLE_NEWTON_FLOOR)"),
    "DEVELOPABLE_NEWTON_FLOOR": Tolerance(1e-12, ABSOLUTE, "design length, rad", "smallest scale of an unknown for "
                                          "the Newton polish's stopping rule"),
    "DEVELOPABLE_RESIDUAL_ATOL": Tolerance(1e-13, ABSOLUTE, "rad", "largest angle-sum residual of a polished "
                                           "developable design"),
    "DEVELOPABLE_LSQ_TOL": Tolerance(1e-15, RELATIVE, None, "xtol, ftol and gtol of the least-squares developable "
                                     "fit (scipy's relative measures)"),
    "DEVELOPABLE_SLOPE_STEP": Tolerance(1e-6, RELATIVE, None, "central-difference step of dR/dz in the least-squares "
                                        "fit's residual, of z2 - z1"),
    "BARRIER_FD_STEP": Tolerance(1e-7, RELATIVE, None, "forward-difference step of the barrier Newton iteration, "
                                 "of the unknown"),
    "BARRIER_NEWTON_RTOL": Tolerance(1e-13, RELATIVE, None, "the barrier Newton iteration has converged: its step, "
                                     "of the unknown"),
    "TOP_RADII_MERGE_RTOL": Tolerance(1e-12, RELATIVE, None, "two energy-programming roots (R1, R2) are one, of R1 "
                                      "and of R2"),
    "BASELINE_FTOL": Tolerance(1e-16, RELATIVE, None, "SLSQP's ftol of the baseline optimiser (a reference method)"),
    "FLAT_FOLD_ANGLE_ATOL_DEG": Tolerance(1e-9, ABSOLUTE, "deg", "a crease whose fold angle is within this of 0 is "
                                          "flat (FOLD 'F')"),
    "FOLDED_FLAT_ANGLE_ATOL_DEG": Tolerance(1e-6, ABSOLUTE, "deg", "a crease whose fold angle is within this of "
                                            "+-180 has its faces folded onto each other: the sign is rounding's "
                                            "(rounding moves it by ~1e-14 deg), so it is taken from the deployed "
                                            "state (the assignment does not change between stable states)"),
    # ---------------------------------------------------------------- flat pattern and exchange files
    "DXF_LENGTH_ATOL_MM": Tolerance(1e-6, ABSOLUTE, "mm", "crease lengths re-read from a DXF equal the design's"),
    "DXF_AREA_RTOL": Tolerance(1e-9, RELATIVE, None, "outline areas re-read from a DXF equal the pattern's, of the "
                               "area"),
    "PRINT_PDF_ATOL_PT": Tolerance(1e-3, ABSOLUTE, "pt", "page sizes, calibration squares and the 1:1 scale "
                                   "(over a page) re-read from the print-and-fold PDF"),
    "FOLD_ISOMETRY_RTOL": Tolerance(1e-9, RELATIVE, None, "edge lengths of the flat layout and the folded form "
                                    "equal the design's, of the length"),
    "FLAT_CLOSURE_RTOL": Tolerance(1e-9, RELATIVE, None, "the flat layout closes, of the largest edge"),
    "OVERLAP_AREA_RTOL": Tolerance(1e-9, RELATIVE, None, "two flat pieces overlap, of the smaller face's area"),
    "NEST_FIT_ATOL_MM": Tolerance(1e-9, ABSOLUTE, "mm", "a piece fits the free area of its sheet despite "
                                  "rounding"),
    "SCALE_RANGE_RTOL": Tolerance(1e-12, RELATIVE, None, "a scale at an end of its range (scale_range) is accepted "
                                  "despite rounding, of the end"),
    "SCALE_ADVICE_RTOL": Tolerance(1e-4, RELATIVE, None, "resolution of the bisection for the largest scale at which "
                                   "the pieces fit a sheet, of the scale"),
    "KERF_ADVICE_RTOL": Tolerance(1e-4, RELATIVE, None, "resolution of the bisection for the largest kerf that can "
                                  "be cut, of the kerf"),
    # ---------------------------------------------------------------- solids (cko.fabrication.solid)
    "SOLID_BBOX_ATOL_MM": Tolerance(1e-6, ABSOLUTE, "mm", "a solid's bounding box equals the design's (plus the "
                                    "half thickness)"),
    "SOLID_FILE_BBOX_ATOL_MM": Tolerance(1e-6, ABSOLUTE, "mm", "a re-read STL/3MF file's bounding box equals the "
                                         "solid's (plus the float32 rounding)"),
    "SOLID_VOLUME_RTOL": Tolerance(0.03, RELATIVE, None, "a solid's volume equals the quadrature of its parts' "
                                   "union, of the volume"),
    "SOLID_VOLUME_BOUND_RTOL": Tolerance(1e-9, RELATIVE, None, "a solid's volume lies within the bounds of its "
                                         "parts' union, of the upper bound"),
    "NOZZLE_WIDTH_RTOL": Tolerance(1e-9, RELATIVE, None, "a printed feature is at least two nozzle widths across, "
                                   "of that width"),
    "SOLID_SKIN_CROSSING_RTOL": Tolerance(1e-3, RELATIVE, None, "two skin edges of facet prisms cross, of the "
                                          "prisms' half thickness"),
    "SOLID_RELATIVE_PRECISION": Tolerance(1e-12, RELATIVE, None, "precision of every manifold3d part, of its size"),
    "SOLID_QUADRATURE_PRETEST_RTOL": Tolerance(1e-9, RELATIVE, None, "a quadrature sample is dropped before the "
                                               "exact test when outside a face plane by more, of |n.x| + |offset|"),
    "SOLID_SYMMETRY_RTOL": Tolerance(1e-9, RELATIVE, None, "a solid's parts are n-fold symmetric, and a vertex lies "
                                     "in a wedge's half-plane, of the design's extent"),
    "SOLID_SEAM_SNAP_ATOL_MM": Tolerance(1e-6, ABSOLUTE, "mm", "two seam vertices of a wedge's copies are one (at "
                                         "most a quarter of the shortest seam edge)"),
    "SOLID_THICKNESS_CLEARANCE_FRACTION": Tolerance(0.9, RELATIVE, None, "largest shell or hinged thickness, of the "
                                                    "touching thickness"),
    "SOLID_DESIGN_CONTACT_RTOL": Tolerance(1e-9, RELATIVE, None, "parts that touch at zero thickness are the "
                                           "design's own contacts, of the design's extent"),
    "FACET_DEGENERATE_RTOL": Tolerance(1e-12, RELATIVE, None, "a degenerate facet: twice its area, of its longest "
                                       "edge squared"),
    "SEGMENT_PARALLEL_RTOL": Tolerance(1e-12, RELATIVE, None, "two segments are parallel: |d1 x d2|^2, of "
                                       "|d1|^2 |d2|^2"),
    "JOINT_NORMALS_RTOL": Tolerance(1e-6, RELATIVE, None, "the facet normals at a vertex span 3D: their smallest "
                                    "singular value, of 1 (unit normals)"),
    "END_SLAB_RTOL": Tolerance(1e-9, RELATIVE, None, "a boundary vertex lies in an end plane, of the design's "
                               "extent"),
    "THICKNESS_ADVICE_RTOL": Tolerance(1e-5, RELATIVE, None, "resolution of the bisection for the largest hinged "
                                       "thickness that fits, of the thickness"),
    "ADVICE_ROUNDING_RTOL": Tolerance(1e-9, RELATIVE, None, "an advised limit is rounded this much further, to "
                                      "the safe side, of the limit"),
    "TRUSS_LIMIT_RTOL": Tolerance(1e-9, RELATIVE, None, "a truss radius at its limit passes despite rounding, of "
                                  "the limit"),
    # ---------------------------------------------------------------- the nodal model (cko.simulation)
    "SIMULATION_EIGEN_RTOL": Tolerance(1e-8, RELATIVE, None, "an eigenvalue of the nodal Hessian is zero (a "
                                       "first-order mechanism), of the crease stiffness 1/c_1**2"),
    "SIMULATION_CONSTRAINT_RTOL": Tolerance(1e-12, RELATIVE, None, "the contact equations of the path hold, of "
                                            "c_1"),
    "SIMULATION_ARCLENGTH_RTOL": Tolerance(1e-6, RELATIVE, None, "a path point is at its arc-length step, of the "
                                           "step (the condition only places points along the path)"),
    "SIMULATION_LANDING_RTOL": Tolerance(1e-6, RELATIVE, None, "a layer folding flat on the path is close enough "
                                         "to flat to be held there, of c_1"),
    "SIMULATION_MIRROR_RTOL": Tolerance(1e-8, RELATIVE, None, "two branches leaving a branch point have equal "
                                        "energies (mirror images), of the energy"),
    "SIMULATION_FORCE_RTOL": Tolerance(1e-8, RELATIVE, None, "a state of the nodal model is an equilibrium (its "
                                       "largest residual force F/EA), of the crease stiffness times c_1, 1/c_1"),
    # ---------------------------------------------------------------- the range of lengths
    "LENGTH_MIN": Tolerance(1e-300, ABSOLUTE, "design length", "the shortest length of a unit or design"),
    "LENGTH_MAX": Tolerance(1e300, ABSOLUTE, "design length", "the longest length of a unit or design"),
    # ---------------------------------------------------------------- design.json integrity (cko.design.record)
    "DESIGN_RECORD_RTOL": Tolerance(1e-9, RELATIVE, None, "a design.json's rings, radii, heights and twists agree, "
                                    "of the larger quantity"),
    "DESIGN_RECORD_STRAIN_RTOL": Tolerance(1e-6, RELATIVE, None, "largest crease strain of a design.json's designed "
                                           "states, of the crease length"),
}

__all__ = ["Tolerance", "TOLERANCES", "RELATIVE", "ABSOLUTE", "COUNT", "UNITS", *TOLERANCES]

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
GEOMETRY_RTOL = TOLERANCES["GEOMETRY_RTOL"].value

#: Absolute tolerance on ``lambda`` (dimensionless) for ``lambda == 1`` (the
#: two zero-energy states merge, (2.18)) and ``lambda == sin(pi/n)``
#: (isosceles trapezoid, remark 2.1).  ``lambda`` is a ratio of inputs
#: computed to ~1e-15; states closer than ``sqrt(2e-11) ~ 4e-6`` rad are
#: separated by an energy barrier below 1e-21 (double precision noise of
#: ``Ubar``), so calling them one state is the only meaningful answer.
LAMBDA_ATOL = TOLERANCES["LAMBDA_ATOL"].value

#: Relative tolerance for "this gradient component is zero": a constrained
#: minimum on a wall ``phi = 0`` or ``phi = phi_s`` must push into the wall by
#: more than this.  Scale: the size of the two crease terms whose difference
#: forms ``dUbar/dphi``.  The terms are computed to ~1e-15 relative; 1e-9
#: keeps contact states that coincide with zero-energy states from being
#: reported twice.
GRADIENT_RTOL = TOLERANCES["GRADIENT_RTOL"].value

#: Relative tolerance for "this curvature is positive" when classifying a
#: stationary point on the folded-flat plane by its Hessian.  Scale: the sum
#: of absolute values of the terms of the Hessian entry, each computed to
#: ~1e-15 relative; 1e-12 leaves three orders.  Degenerate points (curvature
#: zero within this) are boundary points of the phase diagram, which the paper
#: assigns to the monostable side (figure 4: boundaries BF and EF), so they are
#: not reported as minima.  (The point ``(h0, phi0)`` needs no tolerance: its
#: type is an exact sign test, see ``states._saddle_point_type``.)
CURVATURE_RTOL = TOLERANCES["CURVATURE_RTOL"].value

#: Absolute tolerance on the dimensionless energy ``Ubar = U/(EA c)`` below
#: which a state is *zero-energy*.  Closed-form zero-energy states evaluate to
#: ~1e-30; the smallest genuine prestress of interest (figure 11 barriers are
#: 1e-4) is 18 orders larger.
ENERGY_ATOL = TOLERANCES["ENERGY_ATOL"].value

#: Relative distance (in ``h / c`` and ``phi`` in radians) below which two
#: candidate stationary points are the same state.  Larger than the root
#: solver's accuracy (``ROOT_XRTOL``) by four orders; smaller than any
#: separation that a barrier above ``ENERGY_ATOL`` can produce.
STATE_MERGE_RTOL = TOLERANCES["STATE_MERGE_RTOL"].value

#: Absolute tolerance (radians) for an angle to lie on the edge of the domain
#: ``0 <= phi <= phi_s`` (2.6); a closed-form angle that is outside by less
#: than this is clipped onto the edge.  Angles are computed to ~1e-15.
ANGLE_ATOL = TOLERANCES["ANGLE_ATOL"].value

#: Absolute tolerance (radians) of the case boundaries of section 2b
#: (:func:`cko.model.classify.case_code`): the folded-flat twist ``phi_f``
#: equals ``phi2`` (cases 3(i) / 3(ii)) or ``phi0`` (3(ii) / 3(iii)) within
#: this, and a tie goes to 3(i) and to 3(iii).  Not :data:`ANGLE_ATOL`: these
#: are two angles computed by different routes (``phi_f`` a root polished to
#: :data:`ROOT_XRTOL`, ``phi0`` and ``phi2`` closed forms, both ~1e-15), not
#: an angle at the edge of the domain; the same three orders of margin.
CASE_TWIST_ATOL = TOLERANCES["CASE_TWIST_ATOL"].value

#: Relative tolerance of the bracketed scalar root solves (Chandrupatla for
#: arrays, Brent for a few scalars): four ulps, the smallest Brent accepts,
#: since every root polishes a closed-form state.
ROOT_XRTOL = TOLERANCES["ROOT_XRTOL"].value

#: Number of sample points used to bracket the folded-flat stationary points
#: (roots of (2.10) at ``h = 0``) inside the interval where they can lie.
#: Pairs of roots closer than one sample spacing are still found because the
#: scan also brackets the extrema of (2.10).  Against a 6000-point reference
#: scan of 2.8e5 random units (up to three roots each) 8 points missed none;
#: 12 leaves a margin.
EDGE_SCAN_POINTS = TOLERANCES["EDGE_SCAN_POINTS"].value

#: Newton tolerance of the pseudo-arclength continuation of the quasi-static
#: paths, relative to the natural scale of the residual.
CONTINUATION_TOL = TOLERANCES["CONTINUATION_TOL"].value

#: Newton step, relative to ``1 + |y|`` (``y = (h/c, phi)``, of order 1),
#: below which a continuation corrector has converged (with its residual
#: below :data:`CONTINUATION_TOL`): ~500 ulps, what a 2 x 2 solve of a
#: residual at rounding level moves.
CONTINUATION_STEP_RTOL = TOLERANCES["CONTINUATION_STEP_RTOL"].value

#: The bisection for the point where a path leaves the domain stops when its
#: interval is this fraction of the continuation step: the step is at least
#: ``min_step`` (1e-6) in ``(h/c, phi)``, so the exit is located to ~1e-21,
#: at rounding level.
CONTINUATION_EXIT_RTOL = TOLERANCES["CONTINUATION_EXIT_RTOL"].value

#: A seed of the energy landscape's paths within this distance, in
#: ``(h/c, phi)`` (dimensionless, phi in rad), of a path already traced is
#: on that path and not traced again: the chord error of a continuation step
#: is below 1e-4, distinct paths are farther apart.
LANDSCAPE_SEED_ATOL = TOLERANCES["LANDSCAPE_SEED_ATOL"].value

#: Relative tolerance of the design checks (ring positions, state positions,
#: angle sums): exact designs are closed forms or roots polished to ~1e-15,
#: so 1e-9 separates "exact" from "approximate" with six orders to spare.
DESIGN_RTOL = TOLERANCES["DESIGN_RTOL"].value

#: The deployed heights given to the non-developable solver must sum to
#: ``z2 - z1`` (3.6) to this fraction of ``z2 - z1``: a sum of ``m`` doubles
#: carries ~``m`` eps (2e-12 for 10^4 layers).
HEIGHT_SUM_RTOL = TOLERANCES["HEIGHT_SUM_RTOL"].value

#: ``R(z)`` is monotone (remark 3.2: developable designs need it) when no
#: step of its samples goes the other way by more than this fraction of the
#: largest ``|R|``: the samples are computed to ~1e-15, so a flat stretch
#: (a cylinder's rounding) is not a change of direction.
MONOTONE_RTOL = TOLERANCES["MONOTONE_RTOL"].value

#: A surface is a cylinder (every developable layer a parallelogram, heights
#: free) when its sampled radii spread by at most this fraction of the
#: largest: the rounding of a constant expression.
CYLINDER_RTOL = TOLERANCES["CYLINDER_RTOL"].value

#: Half-width of the first bracket of an implicit surface's root ``g(rho, z) = 0``
#: around its guide (a PCHIP through the roots at 2049 heights,
#: ``cko.design.surface``), relative to the guide's radius.  The guide misses
#: the roots of the paper's implicit surfaces by at most 2.6e-8 of the radius
#: (figure 8b; 1.2e-9 for figure 10b, 2.8e-10 for 10a, rounding for the cone
#: 10c), so 1e-6 holds them with a margin of ~40.  The width hardly changes
#: the polish (Chandrupatla: two or three evaluations of ``g`` inside the
#: bracket from 1e-5 down to 1e-9); where it holds no sign change the bracket
#: is widened, 16 times wider five times, up to 2 % of ``rho_range`` (the
#: only bracket tried before), so a narrow first bracket costs time, never a
#: root.
IMPLICIT_GUIDE_RTOL = TOLERANCES["IMPLICIT_GUIDE_RTOL"].value

#: Two polished developability constants closer than this (relative) are one
#: root reached from neighbouring scan cells: Newton polishes them to ~1e-15.
DEVELOPABLE_ROOT_MERGE = TOLERANCES["DEVELOPABLE_ROOT_MERGE"].value

#: Forward-difference step of the Jacobian of the developable Newton polish,
#: relative to each unknown (heights in the natural length unit, the angle
#: sum in rad) floored at :data:`DEVELOPABLE_FD_FLOOR`: ~sqrt(eps), the step
#: that balances truncation and rounding for a forward difference.
DEVELOPABLE_FD_STEP = TOLERANCES["DEVELOPABLE_FD_STEP"].value

#: Smallest scale of an unknown of the developable Newton polish for its
#: difference step: the unknowns are of order 1 in the natural length unit
#: (and the angle sum near pi), so a thousandth keeps the step of a tiny
#: height above rounding.
DEVELOPABLE_FD_FLOOR = TOLERANCES["DEVELOPABLE_FD_FLOOR"].value

#: The developable Newton polish stops when its step is below this fraction
#: of every unknown (floored at :data:`DEVELOPABLE_NEWTON_FLOOR`): ~45 ulps,
#: quadratic convergence has then reached rounding.
DEVELOPABLE_NEWTON_RTOL = TOLERANCES["DEVELOPABLE_NEWTON_RTOL"].value

#: Smallest scale of an unknown in the stopping rule of the developable
#: Newton polish (natural length unit, rad): an unknown near zero does not
#: keep the iteration going on rounding.
DEVELOPABLE_NEWTON_FLOOR = TOLERANCES["DEVELOPABLE_NEWTON_FLOOR"].value

#: A polished developable design is accepted when every layer's angle sum
#: equals the common one to this many radians: the residual of a converged
#: polish is at rounding (~1e-15 for angle sums near pi), and the design
#: check (:data:`DESIGN_RTOL`) then passes with four orders to spare.
DEVELOPABLE_RESIDUAL_ATOL = TOLERANCES["DEVELOPABLE_RESIDUAL_ATOL"].value

#: ``xtol``, ``ftol`` and ``gtol`` of the least-squares developable fit
#: (``scipy.optimize.least_squares``, relative measures): at rounding, so the
#: fit stops on its evaluation budget or at the best fit doubles can tell.
DEVELOPABLE_LSQ_TOL = TOLERANCES["DEVELOPABLE_LSQ_TOL"].value

#: Half step, relative to ``z2 - z1``, of the central difference of ``dR/dz``
#: in the least-squares fit's residual (the distance of a ring to the
#: generator along its normal): the slope only scales the residual, so
#: ~eps**(1/3) is more than enough.
DEVELOPABLE_SLOPE_STEP = TOLERANCES["DEVELOPABLE_SLOPE_STEP"].value

#: Forward-difference step of the barrier Newton iteration of energy
#: programming, relative to the unknown: ~sqrt(eps).
BARRIER_FD_STEP = TOLERANCES["BARRIER_FD_STEP"].value

#: The barrier Newton iteration of energy programming has converged when its
#: step is below this fraction of the unknown: the barrier itself is good to
#: ~1e-15, and a root that does not settle is redone by the bracketed solver.
BARRIER_NEWTON_RTOL = TOLERANCES["BARRIER_NEWTON_RTOL"].value

#: Two roots ``(R1, R2)`` of energy programming within this fraction of
#: ``R1`` and of ``R2`` are the same design reached from two branches: the
#: roots are polished to ~1e-15.
TOP_RADII_MERGE_RTOL = TOLERANCES["TOP_RADII_MERGE_RTOL"].value

#: ``ftol`` of the SLSQP optimiser of the baseline designs (the reference
#: method of ``--method baseline``): below a double's resolution of the
#: objective, so it stops on ``maxiter`` or at the best it can tell.
BASELINE_FTOL = TOLERANCES["BASELINE_FTOL"].value

#: A crease whose fold angle (degrees) is within this of zero is flat (FOLD
#: assignment ``"F"``): fold angles of exact geometry are computed to
#: ~1e-13 degrees.
FLAT_FOLD_ANGLE_ATOL_DEG = TOLERANCES["FLAT_FOLD_ANGLE_ATOL_DEG"].value
#: A crease whose fold angle (degrees) is within this of +-180 is folded flat,
#: its two faces on each other: the sign of the angle is rounding's (~1e-14
#: degrees there), so :func:`cko.design.mesh.fold_angles` takes the deployed
#: state's (a crease's assignment does not change between stable states).
FOLDED_FLAT_ANGLE_ATOL_DEG = TOLERANCES["FOLDED_FLAT_ANGLE_ATOL_DEG"].value

# ------------------------------------------------------------------ fabrication
#: Crease lengths re-read from a DXF must equal the design's ``c``, ``d`` or
#: ring edge times the scale to this many millimetres (the issue's figure).
#: DXF stores doubles written with full precision by ezdxf, so the only loss
#: is the layout's rounding, ~1e-13 mm for sheets under a metre.
DXF_LENGTH_ATOL_MM = TOLERANCES["DXF_LENGTH_ATOL_MM"].value

#: FOLD isometry: every edge has the same length in the crease-pattern and
#: folded frames to this relative tolerance.  Both frames come from the same
#: design in double precision; the flat layout accumulates ~n eps of rounding
#: along a row of n cells, far below 1e-9 for any n up to 10^4.
FOLD_ISOMETRY_RTOL = TOLERANCES["FOLD_ISOMETRY_RTOL"].value

#: Closure of the flat layout: the rigid motion that maps one column of a
#: developable sheet to the next must carry every ring's edge exactly (3.9).
#: Relative to the largest edge; the layout is exact up to ~m n eps.
FLAT_CLOSURE_RTOL = TOLERANCES["FLAT_CLOSURE_RTOL"].value

#: Two flat pieces (or a piece and itself) overlap when their intersection
#: area exceeds this fraction of the smaller face's area.  Neighbouring faces
#: share edges, and shapely reports rounding-level areas for touching faces.
OVERLAP_AREA_RTOL = TOLERANCES["OVERLAP_AREA_RTOL"].value

#: Outline areas re-read from a DXF must equal the pattern's to this fraction
#: of the area: ezdxf writes the doubles in full, so only the rounding of the
#: shoelace sums (~n eps) differs.
DXF_AREA_RTOL = TOLERANCES["DXF_AREA_RTOL"].value

#: Page sizes, the calibration squares' sides and the drawing's scale (its
#: error times the page's diagonal) re-read from the print-and-fold PDF, pt:
#: 1e-3 pt is 0.35 um, a hundredth of a 600 dpi printer's dot, and far above
#: the writing's rounding (the numbers are written with the shortest digits
#: that read back as the same double: ~1e-13 pt).
PRINT_PDF_ATOL_PT = TOLERANCES["PRINT_PDF_ATOL_PT"].value

#: A piece fits the free area of its sheet when it is at most this many
#: millimetres larger: its outline is rotated and shifted in double
#: precision (~1e-13 mm for a metre), and a piece that exactly fits stays on
#: its sheet.
NEST_FIT_ATOL_MM = TOLERANCES["NEST_FIT_ATOL_MM"].value

#: A scale at an end of the range that can be cut
#: (:func:`cko.fabrication.crease_pattern.scale_range`) is accepted when it
#: is outside by at most this fraction: the advice "use a scale of at least
#: X" must work when X is typed back, whatever the rounding of the range.
SCALE_RANGE_RTOL = TOLERANCES["SCALE_RANGE_RTOL"].value

#: Resolution of the bisection for the largest scale at which the pieces
#: fit a sheet (the advice of a refusal): the advice is then rounded down to
#: four significant digits and checked again.
SCALE_ADVICE_RTOL = TOLERANCES["SCALE_ADVICE_RTOL"].value

#: Resolution of the bisection for the largest kerf that can be cut (the
#: advice of a refusal), rounded down to three digits and checked again.
KERF_ADVICE_RTOL = TOLERANCES["KERF_ADVICE_RTOL"].value

#: A solid's bounding box must match the design's scaled bounding box to the
#: panel's half thickness plus this many millimetres (manifold3d computes in
#: double precision; 1e-6 mm leaves room for the hull's rounding).
SOLID_BBOX_ATOL_MM = TOLERANCES["SOLID_BBOX_ATOL_MM"].value

#: A printed feature (a panel's thickness, a web, a bar's diameter) counts as at least two nozzle widths
#: (``cko.fabrication.solid.options.MIN_FEATURE_NOZZLES``) when it falls short of them by at most this
#: fraction: a default equal to the limit (a web of 2 x 0.4 mm) must pass despite the rounding of ``2 * 0.4``.
NOZZLE_WIDTH_RTOL = TOLERANCES["NOZZLE_WIDTH_RTOL"].value

#: A re-read STL or 3MF file's bounding box must equal the solid's to its
#: float32 rounding (``|x| 2**-23``, added separately) plus this many
#: millimetres.  Not :data:`SOLID_BBOX_ATOL_MM` (the solid against the
#: design): this compares a file with the mesh it was written from, exact up
#: to the float32 rounding; the margin only keeps a value at rounding level
#: from failing.
SOLID_FILE_BBOX_ATOL_MM = TOLERANCES["SOLID_FILE_BBOX_ATOL_MM"].value

#: A shell or hinged solid's volume must equal the Monte-Carlo quadrature of
#: the union of its parts (``cko.fabrication.solid``) to this relative error.  The
#: quadrature (2**16 samples) has a standard error below 0.5 % of the volume
#: (``Var(1/k) <= 1/4``, parts overlapping to at most half their total
#: volume), so 3 % is six standard errors; a wrong thickness, a lost group of
#: panels or a filled cavity moves the volume by far more.
SOLID_VOLUME_RTOL = TOLERANCES["SOLID_VOLUME_RTOL"].value

#: A solid's volume must lie within the lower and upper bounds of the union
#: of its parts (exact volumes of polytopes) to this fraction of the upper
#: bound: both are computed in double precision from the same parts.
SOLID_VOLUME_BOUND_RTOL = TOLERANCES["SOLID_VOLUME_BOUND_RTOL"].value

#: Two skin edges of a solid's facet prisms (shell panels, hinged webs) that
#: pass within this fraction of the prisms' half thickness of each other
#: cross (``cko.fabrication.solid``), and a crossing point covered by no other part
#: deeper than this is on the surface, where the union would touch itself:
#: rotational symmetry makes the skin edges along a ring cross exactly.
#: 1e-3 of a half thickness (0.6 um for 1.2 mm panels) is far above double
#: rounding and above the float32 rounding of an STL file (~1e-5 mm at 100 mm).
SOLID_SKIN_CROSSING_RTOL = TOLERANCES["SOLID_SKIN_CROSSING_RTOL"].value

#: Relative precision of every manifold3d part of a solid (manifold3d >= 4:
#: ``Manifold.with_precision``; manifold3d 3 makes its hulls at double
#: precision already): the finest manifold3d accepts
#: (``MIN_RELATIVE_PRECISION``).  The default of manifold3d 4, float epsilon
#: 1.2e-7 of a part's size, is coarser than the distances at which the skins
#: of neighbouring hinged webs meet along a ring, and the union then leaves
#: inverted slivers (separate bodies of volume -4e-6 mm^3).  Every part is an
#: exact polytope computed in double precision, so double precision is right.
SOLID_RELATIVE_PRECISION = TOLERANCES["SOLID_RELATIVE_PRECISION"].value

#: The volume quadrature's pre-test (:func:`~cko.fabrication.solid.volume._containing_counts`) drops a sample
#: outside one of a part's face planes by more than this fraction of a bound on ``|n . x| + |offset|``
#: (~1e-15 rounding between the pre-test's products and the exact test's einsum; 1e-9 leaves six orders of
#: margin), so a dropped sample always fails the exact test: the counts stay bitwise those of testing every
#: sample (tests/test_solid.py; with a margin of 0 the samples on shared faces are counted differently).
SOLID_QUADRATURE_PRETEST_RTOL = TOLERANCES["SOLID_QUADRATURE_PRETEST_RTOL"].value

#: An n-fold symmetric solid is built from one wedge (:mod:`cko.fabrication.solid.wedge`) when its parts
#: are invariant under the rotation by ``2 pi / n`` to this fraction of the design's extent (0.1 nm on a
#: 100 mm design; the solver's rings are symmetric to rounding, ~1e-16), and a vertex of the wedge's
#: solid within it of a half-plane lies in the cut face there (measured: cut vertices within 1.2e-13 mm of
#: the half-plane on a 20 x 40 design, every other vertex at least 7.6e-4 mm away).
SOLID_SYMMETRY_RTOL = TOLERANCES["SOLID_SYMMETRY_RTOL"].value

#: Seam vertices of two consecutive wedge copies are one vertex within this distance (and a quarter of the
#: shortest seam edge): the two loops are one polygon up to rounding, measured at most 3.1e-10 mm apart on
#: random bistable designs and 8e-13 mm on the benchmark designs, while distinct seam vertices were at
#: least 3.7e-3 mm apart (2 x 10^3 margin on each side; a snap of 1e-14 mm leaves vertices unmatched).
SOLID_SEAM_SNAP_ATOL_MM = TOLERANCES["SOLID_SEAM_SNAP_ATOL_MM"].value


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
LENGTH_MIN = TOLERANCES["LENGTH_MIN"].value
#: The upper end of that range (see :data:`LENGTH_MIN`).
LENGTH_MAX = TOLERANCES["LENGTH_MAX"].value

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
DESIGN_RECORD_RTOL = TOLERANCES["DESIGN_RECORD_RTOL"].value

#: Largest relative crease strain ``|c~ - c| / c``, ``|d~ - d| / d`` of a
#: design.json's designed states ``(h1, phi1)`` and ``(h2, phi2)`` accepted by
#: ``cko fabricate``: every designed state is a zero-energy state of its
#: layer's cell.  The closed-form solvers place them to ~4e-16 (the paper's
#: designs), the baseline optimiser (``--method baseline``) to ~5e-11; 1e-6
#: leaves room for both and still refuses an edited ``c``, ``beta``, ``h2``
#: or ``phi2`` that would change a part by more than 1 um per metre.
DESIGN_RECORD_STRAIN_RTOL = TOLERANCES["DESIGN_RECORD_STRAIN_RTOL"].value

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
SOLID_THICKNESS_CLEARANCE_FRACTION = TOLERANCES["SOLID_THICKNESS_CLEARANCE_FRACTION"].value

#: Parts of facets that share no vertex which already touch at zero thickness
#: (closer than this fraction of the design's extent: coplanar facets of a
#: state folded flat overlap) touch whatever the thickness; they are the
#: design's own contacts, not the thickness's, and set no limit.  1e-9 is far
#: above the rounding of exact geometry (~1e-15 of the extent) and far below
#: any real clearance.
SOLID_DESIGN_CONTACT_RTOL = TOLERANCES["SOLID_DESIGN_CONTACT_RTOL"].value

#: A facet of the mesh is degenerate (refused) when twice its area is at
#: most this fraction of its longest edge squared (the sine of its smallest
#: angle, roughly): a sliver no solid can be built on.
FACET_DEGENERATE_RTOL = TOLERANCES["FACET_DEGENERATE_RTOL"].value

#: Two segments (truss bars, skin edges of facet prisms) are parallel for the
#: closest-point formulas when ``|d1 x d2|^2 = a e - b^2`` is at most this
#: fraction of ``|d1|^2 |d2|^2 = a e``, the squared sine of the angle between
#: them: below it the formula's denominator is rounding.
SEGMENT_PARALLEL_RTOL = TOLERANCES["SEGMENT_PARALLEL_RTOL"].value

#: The unit normals of the facets at a vertex span 3D (the vertex gets a
#: joint) when their smallest singular value exceeds this: normals computed
#: to ~1e-15 that lie in a plane (a vertex on a flat ring) stay far below it.
JOINT_NORMALS_RTOL = TOLERANCES["JOINT_NORMALS_RTOL"].value

#: A boundary vertex lies in the plane of an end of the solid (the end is
#: cut flat) when its height is within this fraction of the design's extent
#: of the lowest or highest vertex: exact rings are planar to ~1e-15.
END_SLAB_RTOL = TOLERANCES["END_SLAB_RTOL"].value

#: Resolution of the bisection for the largest hinged thickness that fits
#: (the advice of a refusal): the advice is printed to four digits, rounded
#: down, so a tenth of the last digit.
THICKNESS_ADVICE_RTOL = TOLERANCES["THICKNESS_ADVICE_RTOL"].value

#: An advised limit (a thickness that fits) is rounded to four digits and
#: this much further to its safe side, so that the printed number keeps on
#: that side of the limit whatever the rounding of the limit.
ADVICE_ROUNDING_RTOL = TOLERANCES["ADVICE_ROUNDING_RTOL"].value

#: A truss radius above its limit by at most this fraction passes: a default
#: radius computed as the limit itself must not be refused for its rounding.
TRUSS_LIMIT_RTOL = TOLERANCES["TRUSS_LIMIT_RTOL"].value

#: An eigenvalue of the nodal model's Hessian (twists scaled by their ring's
#: radius, so every eigenvalue is per length squared) within this fraction of
#: the crease stiffness ``1 / c_1**2`` of zero is a first-order mechanism.
#: Round-off puts the exact zeros at ~1e-13 of the largest eigenvalue (the
#: ring edges, 1e3 times a crease by default): ~1e-10 of the crease stiffness;
#: genuine curvatures of the paper's designs are above 1e-4 of it.
SIMULATION_EIGEN_RTOL = TOLERANCES["SIMULATION_EIGEN_RTOL"].value

#: A state of the nodal model is an equilibrium when no residual force
#: component ``F / EA`` exceeds this fraction of ``1 / c_1`` (a crease's
#: stiffness times its length): the designed states of cko's closed forms
#: leave ~1e-12 of it; a state off equilibrium by more gets no stability verdict.
SIMULATION_FORCE_RTOL = TOLERANCES["SIMULATION_FORCE_RTOL"].value

#: The contact equations of the continuation (layers held flat) hold to this
#: fraction of ``c_1``: they are linear, so Newton meets them to round-off (~1e-15).
SIMULATION_CONSTRAINT_RTOL = TOLERANCES["SIMULATION_CONSTRAINT_RTOL"].value

#: A path point's arc-length condition holds to this fraction of its step: the
#: condition only says where along the path the point lies (an error moves the
#: point along the path, never off it), so the chord iterations, which meet the
#: equilibrium quickly but this condition slowly, need not drive it to round-off.
SIMULATION_ARCLENGTH_RTOL = TOLERANCES["SIMULATION_ARCLENGTH_RTOL"].value

#: A layer folding flat on the path is landed (by a secant on the step) within
#: this fraction of ``c_1`` of zero height before contact holds it there: the
#: correction that then pulls it exactly flat is that small, so it converges.
SIMULATION_LANDING_RTOL = TOLERANCES["SIMULATION_LANDING_RTOL"].value

#: The two branches leaving a branch point are mirror images (identical
#: layers exchanged) when their first points' energies agree to this fraction:
#: they are then ordered by which layer folds first, not by energy.
SIMULATION_MIRROR_RTOL = TOLERANCES["SIMULATION_MIRROR_RTOL"].value
