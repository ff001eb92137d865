"""Truss model of a CKO unit: crease lengths, energy, gradient and Hessian.

Section 2(a) of the paper.  A state is ``(h, phi)``: height and relative twist
of the top ring.  The energy (2.2) is ``U = n k_m (c~ - c)^2 / 2 + n k_v (d~ - d)^2 / 2``
with ``k_m = EA/c``, ``k_v = EA/d``; this module returns the dimensionless
``Ubar = U / (EA c)`` (figure 5), and its derivatives with respect to ``h``
(per unit length) and ``phi`` (per radian).

Squared crease lengths are written as sums of non-negative terms,
``c~^2 = h^2 + (R - r)^2 + 4 r R sin^2(phi/2)``, equivalent to (2.4) and (2.5)
but free of cancellation.  With ``s = L^2`` for either crease, each crease
contributes ``f(s)`` with ``f' = (1/L0 - 1/L) / c`` and
``f'' = 1 / (2 c L^3)``; the chain rule with ``s_h = 2 h``,
``s_phi = 2 r R sin(psi)``, ``s_phiphi = 2 r R cos(psi)`` gives the analytic
gradient and Hessian.

All functions broadcast ``h`` and ``phi`` against the shape of ``units``.

Scale: every function evaluates in each unit's natural length unit
(:attr:`cko.model.unit.Units.normalized`, an exact power-of-two rescaling) and
returns its result in the caller's unit, so ``(r R)^2`` or ``1/c~^3`` never
overflow or underflow (lengths of 1e150 or 1e-150 give the same ``Ubar`` as
lengths of 1); only a result that itself lies beyond the double range (e.g.
``c~^2`` for lengths beyond 1e154) is inf.
"""

from __future__ import annotations

import numpy as np

from .unit import Units

__all__ = [
    "crease_lengths_sq",
    "crease_lengths",
    "energy",
    "energy_bar",
    "energy_gradient",
    "energy_hessian",
    "bar_balance",
]


def _natural(units: Units, h):
    """``(u, h_u, e)``: the units and ``h`` in the natural length unit ``2**e``; ``e`` None if that is the caller's."""
    u = units.normalized
    if u is units:
        return u, h, None
    e = units.length_exponent
    return u, np.ldexp(np.asarray(h, float), -e), e


def _angles(units: Units, phi):
    """Twist of the mountain crease (``phi``) and of the valley crease (``phi + 2 pi/n``)."""
    phi = np.asarray(phi, float)
    return phi, phi + 2.0 * np.pi / units.n


def crease_lengths_sq(units: Units, h, phi):
    """Squared crease lengths ``(c~^2, d~^2)``, (2.4) and (2.5).

    Parameters
    ----------
    units : Units
    h : array_like
        Height of the top ring (length units), broadcast against ``units.shape``.
    phi : array_like
        Relative twist (radians).

    Returns
    -------
    cs, ds : ndarray
        ``c~^2 = h^2 + r^2 + R^2 - 2 r R cos(phi)`` and
        ``d~^2 = h^2 + r^2 + R^2 - 2 r R cos(phi + 2 pi/n)``.
    """
    u, h, e = _natural(units, h)
    if e is not None:
        cs, ds = crease_lengths_sq(u, h, phi)
        return np.ldexp(cs, 2 * e), np.ldexp(ds, 2 * e)
    h = np.asarray(h, float)
    psi_c, psi_d = _angles(units, phi)
    base = h * h + units.ring_offset_sq
    four_rR = 4.0 * units.rR
    return base + four_rR * np.sin(0.5 * psi_c) ** 2, base + four_rR * np.sin(0.5 * psi_d) ** 2


def crease_lengths(units: Units, h, phi):
    """Crease lengths ``(c~, d~)`` of the folded state ``(h, phi)``, (2.4) and (2.5)."""
    u, h, e = _natural(units, h)
    cs, ds = crease_lengths_sq(u, h, phi)
    if e is not None:
        return np.ldexp(np.sqrt(cs), e), np.ldexp(np.sqrt(ds), e)
    return np.sqrt(cs), np.sqrt(ds)


def _strains(units: Units, h, phi):
    """``(c~ - c, d~ - d)`` computed as ``(c~^2 - c^2) / (c~ + c)``."""
    cs, ds = crease_lengths_sq(units, h, phi)
    ct, dt = np.sqrt(cs), np.sqrt(ds)
    c, d = units.c, units.d
    return ct, dt, (cs - c * c) / (ct + c), (ds - d * d) / (dt + d)


def energy_bar(units: Units, h, phi):
    """Dimensionless elastic energy ``Ubar = U / (EA c)`` of (2.2).

    ``Ubar = n/2 [ (c~ - c)^2 / c^2 + (d~ - d)^2 / (c d) ]``.

    Parameters
    ----------
    units : Units
    h, phi : array_like
        State (length units, radians), broadcast against ``units.shape``.

    Returns
    -------
    ndarray
        ``Ubar``, dimensionless, >= 0.

    Examples
    --------
    >>> u = Units(6, 1.0, 2.0, 5.0, 1.5)
    >>> float(energy_bar(u, 4.8924, 0.1791)) < 1e-7
    True
    """
    units, h, _ = _natural(units, h)              # dimensionless: no rescaling back
    _, _, ec, ed = _strains(units, h, phi)
    c, d = units.c, units.d
    return 0.5 * units.n * (ec * ec / (c * c) + ed * ed / (c * d))


def energy(units: Units, h, phi, EA=1.0):
    """Elastic energy ``U`` of (2.2) in energy units: ``EA * c * Ubar``.

    ``EA`` is the axial stiffness of a crease (force units); ``U`` has units
    of force times length.
    """
    return np.asarray(EA, float) * units.c * energy_bar(units, h, phi)


def _tension_terms(units: Units, ct, dt):
    """``(1/c - 1/c~, 1/d - 1/d~)``: crease forces per unit length over ``EA``."""
    with np.errstate(divide="ignore"):
        return 1.0 / units.c - 1.0 / ct, 1.0 / units.d - 1.0 / dt


def bar_balance(units: Units, h, phi):
    """Axial balance of (2.9) divided by ``EA h``: ``g = 1/c - 1/c~ + 1/d - 1/d~``.

    ``dUbar/dh = (n h / c) g``; along any line ``phi = const`` ``g`` increases
    monotonically with ``h``, so (2.9) has at most one root ``h > 0`` there.
    Units: 1/length.
    """
    u, h, e = _natural(units, h)
    if e is not None:
        return np.ldexp(bar_balance(u, h, phi), -e)
    ct, dt = crease_lengths(units, h, phi)
    tc, td = _tension_terms(units, ct, dt)
    return tc + td


def _cone_point(ct):
    """The mountain crease has zero length: ``R = r`` (parallelogram cells), ``h = 0``, ``phi = 0``.

    There ``U`` has a cone point; derivatives are given as their limits along
    the folded-flat edge ``h = 0``, ``phi -> 0+`` (the only way into it from
    the domain that stays on the edge), where ``sin(phi)/c~ -> 1/sqrt(r R)``.
    """
    return ct == 0.0


def energy_gradient(units: Units, h, phi):
    """Gradient ``(dUbar/dh, dUbar/dphi)`` of the dimensionless energy, (2.7)-(2.8).

    ``dUbar/dh = (n h / c) (1/c - 1/c~ + 1/d - 1/d~)`` (per length unit) and
    ``dUbar/dphi = (n r R / c) [ (1/c - 1/c~) sin(phi) + (1/d - 1/d~) sin(phi + 2 pi/n) ]``
    (per radian).  The axial force is ``EA c dUbar/dh`` and the torque
    ``EA c dUbar/dphi``.  At ``h = 0``, ``dUbar/dh = 0`` exactly (``U`` is
    even in ``h``); at the cone point of :func:`_cone_point` the limit along
    ``h = 0`` is returned, so no NaN arises.

    Returns
    -------
    gh, gphi : ndarray
    """
    u, h, e = _natural(units, h)
    if e is not None:
        gh, gphi = energy_gradient(u, h, phi)
        return np.ldexp(gh, -e), gphi
    h = np.asarray(h, float)
    psi_c, psi_d = _angles(units, phi)
    ct, dt = crease_lengths(units, h, phi)
    cone = _cone_point(ct)
    k = units.n / units.c
    with np.errstate(divide="ignore", invalid="ignore"):
        tc, td = _tension_terms(units, ct, dt)
        gh = np.where(h == 0.0, 0.0, k * h * (tc + td))
        c_term = np.where(cone, -1.0 / np.sqrt(units.rR), tc * np.sin(psi_c))
        gphi = k * units.rR * (c_term + td * np.sin(psi_d))
    return gh, gphi


def energy_hessian(units: Units, h, phi):
    """Hessian ``(U_hh, U_hphi, U_phiphi)`` of ``Ubar`` in ``(h, phi)``.

    With ``s = L^2``, ``f' = (1/L0 - 1/L)/c`` and ``f'' = 1/(2 c L^3)`` per
    crease and ``n/2`` in front:

    - ``U_hh = (n/c) [ g + h^2 (1/c~^3 + 1/d~^3) ]``
    - ``U_hphi = (n h r R / c) [ sin(phi)/c~^3 + sin(phi + 2pi/n)/d~^3 ]``
    - ``U_phiphi = (n/c) sum over creases [ (r R sin psi)^2 / L^3 + r R cos(psi) (1/L0 - 1/L) ]``

    At the cone point of :func:`_cone_point` the limits along ``h = 0`` are
    returned: ``U_hh = -inf`` (the energy has a downward kink in ``h``),
    ``U_hphi = 0`` and a finite ``U_phiphi``.

    Returns
    -------
    hh, hp, pp : ndarray
        Units 1/length^2, 1/length, 1.
    """
    u, h, e = _natural(units, h)
    if e is not None:
        hh, hp, pp = energy_hessian(u, h, phi)
        return np.ldexp(hh, -2 * e), np.ldexp(hp, -e), pp
    h = np.asarray(h, float)
    psi_c, psi_d = _angles(units, phi)
    ct, dt = crease_lengths(units, h, phi)
    tc, td = _tension_terms(units, ct, dt)
    k = units.n / units.c
    rR = units.rR
    cone = _cone_point(ct)
    with np.errstate(divide="ignore", invalid="ignore"):
        ic3, id3 = 1.0 / ct ** 3, 1.0 / dt ** 3
        sc, sd = np.sin(psi_c), np.sin(psi_d)
        hh = np.where(cone, -np.inf, k * (tc + td + h * h * (ic3 + id3)))
        hp = np.where(h == 0.0, 0.0, k * h * rR * (sc * ic3 + sd * id3))
        # at the cone point the two singular parts of the c-term cancel: limit r R cos(phi) / c
        pp_c = np.where(cone, rR * np.cos(psi_c) / units.c, rR * rR * sc * sc * ic3 + rR * np.cos(psi_c) * tc)
        pp = k * (pp_c + rR * rR * sd * sd * id3 + rR * np.cos(psi_d) * td)
    return hh, hp, pp
