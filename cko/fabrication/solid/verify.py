"""Verification of a built solid against its facet mesh: the checks behind :func:`~cko.fabrication.solid.solid_checks`."""

from __future__ import annotations

import math

import manifold3d as m3
import numpy as np

from ... import tolerances as tol
from ...check import Check
from ..points import unique_rows
from .facets import _design_bbox
from .options import FIRST_LAYER_MIN_AREA_MM2, FIRST_LAYER_MM, MIN_FEATURE_NOZZLES, wide_enough
from .volume import _VOLUME_SAMPLES_PILOT, _union_volume_quadrature, samples_for_tolerance


def _checks(solid, mesh, scale_mm, plan, volume_lower):
    man, tm = solid.manifold, solid.mesh
    checks = []
    status_ok = man.status() == m3.Error.NoError and not man.is_empty()
    checks.append(Check("manifold3d status NoError and non-empty", status_ok, 0.0 if status_ok else 1.0, 0.0))
    is_volume = bool(tm.is_volume)
    checks.append(Check("closed volume (trimesh is_volume; 0 = yes)", is_volume, 0.0 if is_volume else 1.0, 0.0))
    bodies = len(man.decompose())
    checks.append(Check("one body (number of bodies - 1)", bodies == 1, bodies - 1, 0.0))
    genus = int(man.genus())
    checks.append(Check(f"genus equals {plan.expected_genus} (manifold3d; |genus - expected|)",
                        genus == plan.expected_genus, abs(genus - plan.expected_genus), 0.0))
    tg = 1 - int(tm.euler_number) / 2
    checks.append(Check(f"genus equals {plan.expected_genus} (trimesh 1 - euler/2; |genus - expected|)",
                        tg == plan.expected_genus, abs(tg - plan.expected_genus), 0.0))
    positions = np.asarray(tm.vertices)
    shared = len(positions) - len(unique_rows(positions))
    checks.append(Check("surface never touches itself (vertices sharing a position)", shared == 0, shared, 0.0))
    vol = float(man.volume())
    lo, hi = volume_lower, plan.volume_upper
    rel = max(lo - vol, vol - hi, 0.0) / hi if vol > 0 else math.inf
    bound_tol = tol.SOLID_VOLUME_BOUND_RTOL           # double-precision volumes of exact polytopes
    checks.append(Check("volume positive and within the union bounds (relative violation)",
                        vol > 0 and rel <= bound_tol, rel, bound_tol))
    if plan.bottom is not None:
        # a pilot sizes the estimate so that 6 standard errors fit SOLID_VOLUME_RTOL (the check's tolerance
        # stays max(SOLID_VOLUME_RTOL, 6 se / est), as strict as with the most samples); independent draws
        pilot, _, total = _union_volume_quadrature(plan.groups, plan.slab, samples=_VOLUME_SAMPLES_PILOT, seed=1)
        samples = samples_for_tolerance(total, pilot, tol.SOLID_VOLUME_RTOL)
        est, se, _ = _union_volume_quadrature(plan.groups, plan.slab, samples=samples)   # the plan's parts
        err = abs(vol - est) / est
        vtol = max(tol.SOLID_VOLUME_RTOL, 6 * se / est)
        checks.append(Check("volume equals the quadrature of the parts' union (relative error)",
                            err <= vtol, err, vtol))
    feature, least = printed_feature(solid.options), MIN_FEATURE_NOZZLES * solid.options.nozzle_mm
    checks.append(Check(f"thinnest printed feature at least {MIN_FEATURE_NOZZLES} nozzle widths ({least:g} mm; "
                        f"thinnest, mm)", wide_enough(feature, solid.options.nozzle_mm), feature, least))
    contact = first_layer_contact(man, solid.options.nozzle_mm)
    checks.append(Check(f"first layer ({FIRST_LAYER_MM:g} mm) holds to the bed: contact at least "
                        f"{FIRST_LAYER_MIN_AREA_MM2:g} mm^2 where a nozzle of {solid.options.nozzle_mm:g} mm extrudes "
                        f"(contact area, mm^2)", contact >= FIRST_LAYER_MIN_AREA_MM2, contact,
                        FIRST_LAYER_MIN_AREA_MM2))
    dlo, dhi = _design_bbox(mesh, scale_mm)
    b = np.asarray(man.bounding_box(), float)
    blo, bhi = b[:3], b[3:]
    h = plan.half_thickness
    excursion = float(np.max(np.concatenate([blo - dlo, dlo - h - blo, dhi - bhi, bhi - dhi - h])))
    checks.append(Check(f"bounding box equals the design's within {h:.4g} mm (largest excursion, mm)",
                        excursion <= tol.SOLID_BBOX_ATOL_MM, excursion, tol.SOLID_BBOX_ATOL_MM))
    return checks


def printed_feature(options):
    """The thinnest printed feature of a solid with ``options`` (radii resolved), mm: the panel thickness
    (shell), the thinner of panel and web (hinged), the bars' diameter (truss)."""
    if options.mode == "truss":
        return 2 * options.bar_radius_mm
    return options.thickness_mm if options.mode == "shell" else min(options.thickness_mm, options.web_mm)


def first_layer_contact(man, nozzle_mm):
    """The first layer's contact with the bed, mm^2: the cross-section of ``man`` at half
    :data:`~cko.fabrication.solid.options.FIRST_LAYER_MM` above its lowest point (where a slicer slices the
    first layer), opened by a disc of diameter ``nozzle_mm`` (the parts narrower than one extrusion, where
    no slicer extrudes, removed).

    Examples
    --------
    >>> import manifold3d as m3
    >>> round(first_layer_contact(m3.Manifold.cube((10.0, 4.0, 3.0)), 0.4), 1)   # a 10 x 4 mm foot, corners rounded
    39.9
    >>> round(first_layer_contact(m3.Manifold.sphere(1.0, 32), 0.4), 2)          # a ball of 1 mm touches in a dot
    0.55
    """
    z = float(man.bounding_box()[2]) + FIRST_LAYER_MM / 2
    r = nozzle_mm / 2
    section = man.slice(z)
    opened = section.offset(-r, m3.JoinType.Round).offset(r, m3.JoinType.Round)
    return float(opened.area())
