"""Every stable state of a CKO unit, vectorised over arrays of units.

Section 2(b) of the paper.  The energy ``U(h, phi)`` of (2.2) is even in
``h`` (it depends on ``h^2`` only), so on the domain ``h >= 0``,
``0 <= phi <= phi_s`` (2.6) its critical points are exactly:

- interior, ``h > 0``: by (2.11)-(2.12) either the zero-energy states
  (2.15)-(2.18) or the point ``(h0, phi0)`` on ``phi0 = pi/2 - pi/n``, whose
  height solves (2.9);
- on ``h = 0`` (the folded-flat plane, a natural boundary because ``U`` is
  even in ``h``): the roots of (2.10) at ``h = 0``;
- on the walls ``phi = 0`` and ``phi = phi_s`` (crease lines would cross
  beyond them): the root of (2.9) along the wall, a constrained minimum when
  the torque pushes into the wall.

Each candidate is classified by its gradient and analytic Hessian, so the
list is complete by construction, not by sampling from initial guesses.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import tolerances as tol
from .energy import crease_lengths, crease_lengths_sq, energy_bar, energy_gradient, energy_hessian
from .folded_flat import folded_flat_stationary_points
from .roots import balance_root_sq
from .unit import Units

__all__ = [
    "KINDS",
    "StateSet",
    "zero_energy_states",
    "zero_energy_twists",
    "balance_height",
    "saddle_point",
    "stable_states",
]

#: Kinds of stable states, in order of precedence when two candidates coincide.
KINDS = ("zero-energy", "folded-flat", "prestressed", "contact")
ZERO, FOLDED, PRESTRESSED, CONTACT = range(4)
NONE = -1


def zero_energy_twists(units: Units):
    """The twists ``phi_{1,2}`` solving (2.15), ``sin(phi + pi/n) = lambda``, in well-conditioned forms.

    ``phi_1 = asin(lambda) - pi/n`` and ``phi_2 = pi - asin(lambda) - pi/n``
    as the textbook writes them lose digits at both ends of their range:

    - ``lambda -> 1`` (the states merge, (2.18)): ``asin`` loses half the
      digits (its derivative blows up).  Writing ``phi_{1,2} = phi0 -+ delta``
      with ``delta = atan2(kappa, lambda)``, ``kappa = sqrt((1 - lambda)(1 + lambda))``
      and ``1 - lambda`` formed from the inputs (:attr:`Units.one_minus_lam`)
      keeps full accuracy, the separation ``2 delta`` included;
    - ``lambda -> sin(pi/n)`` (isosceles trapezoid, remark 2.1): the states
      approach the walls, ``phi1 -> 0`` and ``phi2 -> phi_s``, and
      ``asin(lambda) - pi/n`` cancels.  There
      ``phi1 = atan2(sin phi1, cos phi1)`` with
      ``sin phi1 = (lambda - sin(pi/n)) (lambda + sin(pi/n)) / (lambda cos(pi/n) + sin(pi/n) kappa)``,
      ``cos phi1 = kappa cos(pi/n) + lambda sin(pi/n)``, ``lambda - sin(pi/n)``
      formed from the inputs (:attr:`Units.lam_minus_sin_pn`), and
      ``phi2 = phi_s - phi1``.

    Each form is used where its small quantity is the smaller one (``phi1``
    below ``phi0 / 2`` or not).  No snapping: see :func:`zero_energy_states`.

    Returns
    -------
    phi1, phi2, kappa : ndarray
        Radians; ``kappa = cos(asin lambda)``.  Where ``lambda > 1`` (no
        zero-energy state) ``kappa = 0`` and both twists are ``phi0``.
    """
    om = units.one_minus_lam
    lam = units.lam
    with np.errstate(invalid="ignore"):
        kappa = np.sqrt(np.clip(om, 0.0, None) * (1.0 + lam))
    delta = np.arctan2(kappa, lam)
    sn, cn = units.sin_pn, np.cos(np.pi / units.n)
    side = lam > 0.0                      # lambda <= 0: phi1 <= -pi/n, out of the domain anyway
    den = np.where(side, lam * cn + sn * kappa, 1.0)
    phi1_wall = np.arctan2(units.lam_minus_sin_pn * (lam + sn) / den, kappa * cn + lam * sn)
    near_wall = side & (phi1_wall < 0.5 * units.phi0)
    phi1 = np.where(near_wall, phi1_wall, units.phi0 - delta)
    phi2 = np.where(near_wall, units.phi_s - phi1_wall, units.phi0 + delta)
    return phi1, phi2, kappa


def zero_energy_states(units: Units):
    """The zero-energy states (2.15)-(2.18).

    Twists by :func:`zero_energy_twists` (well-conditioned at ``lambda -> 1``
    and ``lambda -> sin(pi/n)``); heights by
    ``h_k^2 = c^2 - (R - r)^2 - 4 r R sin^2(phi_k / 2)`` ((2.16), (2.17) with
    ``r^2 + R^2 - 2 r R cos = (R - r)^2 + 4 r R sin^2(phi/2)``).

    Returns
    -------
    h, phi : (..., 2) ndarray
        Heights (length units) and twists (radians) of states 1 and 2, NaN
        where a state does not exist in the domain.  Within
        ``LAMBDA_ATOL`` of ``lambda = 1`` the two states are one (2.18),
        returned as state 1 at ``phi0``; within ``LAMBDA_ATOL`` of
        ``lambda = sin(pi/n)`` the cell is an isosceles trapezoid and the
        states are exactly at ``phi = 0`` and ``phi_s`` (remark 2.1).
    """
    u = units.normalized                 # natural length unit (exact): h^2 stays in the double range
    if u is not units:
        h, phi = zero_energy_states(u)
        return np.ldexp(h, units.length_exponent[..., None]), phi
    om = units.one_minus_lam
    merged = np.abs(om) <= tol.LAMBDA_ATOL
    real = (om >= 0.0) | merged
    phi1, phi2, kappa = zero_energy_twists(units)
    phi1 = np.where(merged, units.phi0, phi1)
    phi2 = np.where(merged, units.phi0, phi2)
    # Isosceles trapezoid (remark 2.1): phi1 = 0 and phi2 = phi_s exactly.
    trap = units.is_trapezoid
    phi1 = np.where(trap, 0.0, phi1)
    phi2 = np.where(trap, units.phi_s, phi2)
    in_domain = real & (phi1 >= -tol.ANGLE_ATOL)
    phi1 = np.clip(phi1, 0.0, units.phi_s)
    phi2 = np.clip(phi2, 0.0, units.phi_s)
    phi = np.stack([phi1, phi2], axis=-1)
    off = np.sqrt(units.ring_offset_sq)[..., None]
    c = units.c[..., None]
    h_sq = (c - off) * (c + off) - 4.0 * units.rR[..., None] * np.sin(0.5 * phi) ** 2
    # h^2 = 0 to within its own rounding: the cancellation of the squared
    # lengths, plus the error of phi_k propagated through dh^2/dphi = -2 r R sin(phi)
    # (phi_k = phi0 -+ delta carries an error ~ eps / kappa as the states merge).
    # In this form the terms that cancel are both at most c^2 (for a state that
    # exists, (R - r)^2 + 4 r R sin^2(phi/2) = c^2 - h^2), so the scale is c^2,
    # not c^2 + r^2 + R^2: short creases on wide rings (c << R) keep their heights.
    phi_err = 16.0 * np.finfo(float).eps / np.maximum(kappa, np.sqrt(np.finfo(float).eps))
    hsq_tol = tol.GEOMETRY_RTOL * c * c \
        + 2.0 * units.rR[..., None] * np.abs(np.sin(phi)) * phi_err[..., None]
    h_sq = np.where(np.abs(h_sq) <= hsq_tol, 0.0, h_sq)
    ok = in_domain[..., None] & (h_sq >= 0.0)
    ok[..., 1] &= ~merged
    with np.errstate(invalid="ignore"):
        h = np.where(ok, np.sqrt(np.where(ok, h_sq, 0.0)), np.nan)
    return h, np.where(ok, phi, np.nan)


def balance_height(units: Units, phi):
    """Height where the axial balance (2.9) holds on the line ``phi = const``.

    Returns
    -------
    h : ndarray
        The unique root ``h > 0`` of ``1/c - 1/c~ + 1/d - 1/d~ = 0``, or 0 where
        there is none (the energy then increases with ``h`` from ``h = 0``).
    has_root : ndarray of bool
    """
    u = units.normalized                 # natural length unit: 1/L^3 of the Newton steps stays finite
    if u is not units:
        h, has_root = balance_height(u, phi)
        return np.ldexp(h, units.length_exponent), has_root
    phi = np.broadcast_to(np.asarray(phi, float), units.shape)
    ct, dt = crease_lengths(units, 0.0, phi)
    s, has_root = balance_root_sq(ct * ct, dt * dt, 1.0 / units.c + 1.0 / units.d)
    return np.sqrt(s), has_root


def saddle_point(units: Units):
    """The stationary point ``(h0, phi0)``: ``phi0 = pi/2 - pi/n`` and (2.9).

    Returns
    -------
    h0, phi0 : ndarray
        ``h0`` is NaN where (2.9) has no root ``h > 0`` on ``phi = phi0``.
    """
    h0, ok = balance_height(units, units.phi0)
    return np.where(ok, h0, np.nan), np.asarray(units.phi0, float)


@dataclass(frozen=True)
class StateSet:
    """Stable states of an array of units (padded arrays).

    Attributes
    ----------
    h, phi, energy : (..., K) ndarray
        Height (length units), twist (radians) and ``Ubar = U/(EA c)`` of
        each stable state, NaN padded, sorted by ``phi`` (then by ``h``
        descending).
    kind : (..., K) int ndarray
        Index into :data:`KINDS`; -1 for padding.
    saddle_h, saddle_phi, saddle_energy : ndarray
        The saddle ``(h0, phi0)`` where it exists and is a saddle, else NaN.
    h0 : ndarray
        Height of the stationary point ``(h0, phi0)`` whatever its type (NaN
        if (2.9) has no root on ``phi0``).
    pass_energy, pass_phi : (..., K - 1) ndarray
        Energy ``Ubar`` and twist of the lowest pass between neighbouring
        states ``k`` and ``k + 1`` (exact mountain pass, see ``_passes``).
    """

    h: np.ndarray
    phi: np.ndarray
    energy: np.ndarray
    kind: np.ndarray
    saddle_h: np.ndarray
    saddle_phi: np.ndarray
    saddle_energy: np.ndarray
    h0: np.ndarray
    pass_energy: np.ndarray
    pass_phi: np.ndarray

    @property
    def count(self):
        """Number of stable states per unit."""
        return np.sum(self.kind >= 0, axis=-1)

    @property
    def barrier(self):
        """Energy barrier of bistable units: pass energy minus the lower state's ``Ubar``.

        NaN for units that are not bistable.  For two zero-energy states it
        is ``Ubar(h0, phi0)`` (figure 7).
        """
        two = self.count == 2
        with np.errstate(invalid="ignore"):
            b = self.pass_energy[..., 0] - np.nanmin(np.where(self.kind >= 0, self.energy, np.inf), axis=-1) \
                if self.pass_energy.shape[-1] else np.full(two.shape, np.nan)
        return np.where(two, b, np.nan)

    def count_kind(self, kind):
        return np.sum(self.kind == KINDS.index(kind) if isinstance(kind, str) else self.kind == kind, axis=-1)


def _curvature_scales(units: Units, h, phi):
    """Sums of absolute values of the terms of ``U_hh`` and ``U_phiphi``."""
    ct, dt = crease_lengths(units, h, phi)
    psi_d = phi + 2.0 * np.pi / units.n
    k = units.n / units.c
    rR = units.rR
    with np.errstate(divide="ignore", invalid="ignore"):
        tsum = 1.0 / units.c + 1.0 / ct + 1.0 / units.d + 1.0 / dt
        s_hh = k * (tsum + h * h * (1.0 / ct ** 3 + 1.0 / dt ** 3))
        s_pp = k * (rR * rR * (np.sin(phi) ** 2 / ct ** 3 + np.sin(psi_d) ** 2 / dt ** 3)
                    + rR * (np.abs(np.cos(phi)) * (1.0 / units.c + 1.0 / ct)
                            + np.abs(np.cos(psi_d)) * (1.0 / units.d + 1.0 / dt)))
    return s_hh, s_pp


def _torque_scale(units: Units, h, phi):
    ct, dt = crease_lengths(units, h, phi)
    psi_d = phi + 2.0 * np.pi / units.n
    with np.errstate(divide="ignore"):
        return (units.n * units.rR / units.c) * (np.abs(np.sin(phi)) * (1.0 / units.c + 1.0 / ct)
                                                + np.abs(np.sin(psi_d)) * (1.0 / units.d + 1.0 / dt))


def _hessian_type(units: Units, h, phi):
    """+1 strict minimum, -1 saddle (indefinite), 0 degenerate or maximum."""
    hh, hp, pp = energy_hessian(units, h, phi)
    s_hh, s_pp = _curvature_scales(units, h, phi)
    det = hh * pp - hp * hp
    det_scale = s_hh * s_pp
    ctol = tol.CURVATURE_RTOL
    with np.errstate(invalid="ignore"):
        is_min = (hh > ctol * s_hh) & (pp > ctol * s_pp) & (det > ctol * det_scale)
        is_saddle = det < -ctol * det_scale
    return np.where(is_min, 1, np.where(is_saddle, -1, 0))


def _saddle_point_type(units: Units, h0):
    """Type of the stationary point ``(h0, phi0)``: +1 minimum, -1 saddle, 0 degenerate.

    At ``phi0`` the sines of both creases equal ``cos(pi/n)`` and the axial
    balance (2.9) gives ``1/d - 1/d~ = -(1/c - 1/c~)``; the Schur complement
    of the Hessian then collapses to
    ``U_phiphi - U_hphi^2 / U_hh = (2 n r R / c) sin(pi/n) (1/c - 1/c~)``,
    while ``U_hh = (n/c) h0^2 (1/c~^3 + 1/d~^3) > 0``.  So the point is a
    minimum when the mountain crease is stretched (``c~ > c``, e.g.
    ``lambda > 1``) and a saddle when it is compressed: an exact sign test,
    free of the cancellation in ``U_hh U_phiphi - U_hphi^2``.  At
    ``lambda = 1`` (to ``LAMBDA_ATOL``) it is the merged zero-energy state.
    """
    ct_sq, _ = crease_lengths_sq(units, h0, units.phi0)
    stretch = ct_sq - units.c ** 2
    merged = np.abs(units.one_minus_lam) <= tol.LAMBDA_ATOL
    return np.where(merged, 0, np.sign(stretch)).astype(int)


#: Units analysed per vectorised batch: keeps the working set of the scan
#: (units x EDGE_SCAN_POINTS doubles, a few dozen arrays) in cache-friendly
#: sizes; 1e6 units at once are ~2x slower per unit than 1e5.
BATCH = 65_536


def _pad(a, width, fill):
    extra = width - a.shape[-1]
    if extra <= 0:
        return a
    return np.concatenate([a, np.full(a.shape[:-1] + (extra,), fill, dtype=a.dtype)], axis=-1)


def stable_states(units: Units) -> StateSet:
    """Every stable state of every unit, with its kind (see :data:`KINDS`).

    Kinds: ``zero-energy`` (2.15)-(2.18); ``folded-flat``: ``h = 0``,
    non-zero energy, a strict minimum at a root of (2.10); ``prestressed``:
    the point ``(h0, phi0)`` when it is a strict minimum (e.g. ``lambda > 1``);
    ``contact``: a constrained minimum on ``phi = 0`` or ``phi = phi_s``.

    Parameters
    ----------
    units : Units

    Returns
    -------
    StateSet

    Examples
    --------
    >>> s = stable_states(Units(6, 1.0, 2.0, 5.0, 1.5))
    >>> [round(float(x), 4) for x in s.h[s.kind >= 0]]
    [4.8924, 4.3185]

    Lengths: the states are found in each unit's natural length unit
    (:attr:`Units.normalized`, exact), where every tolerance of
    :mod:`cko.tolerances` applies as stated, and heights are returned in the
    caller's unit; results do not depend on the unit (``LENGTH_MIN`` to
    ``LENGTH_MAX``).
    """
    u = units.normalized
    if u is not units:
        s = stable_states(u)
        e = units.length_exponent
        return replace(s, h=np.ldexp(s.h, e[..., None]), saddle_h=np.ldexp(s.saddle_h, e),
                       h0=np.ldexp(s.h0, e))
    if units.size > BATCH:
        flat = units.ravel()
        parts = [_stable_states(flat[i:i + BATCH]) for i in range(0, flat.size, BATCH)]
        width = max(p.h.shape[-1] for p in parts)
        fields = {}
        for name, fill in (("h", np.nan), ("phi", np.nan), ("energy", np.nan), ("kind", NONE),
                           ("pass_energy", np.nan), ("pass_phi", np.nan)):
            w = width if name in ("h", "phi", "energy", "kind") else width - 1
            fields[name] = np.concatenate([_pad(getattr(p, name), w, fill) for p in parts]).reshape(units.shape + (w,))
        for name in ("saddle_h", "saddle_phi", "saddle_energy", "h0"):
            fields[name] = np.concatenate([getattr(p, name) for p in parts]).reshape(units.shape)
        return StateSet(**fields)
    return _stable_states(units)


def _stable_states(units: Units) -> StateSet:
    """:func:`stable_states` of at most :data:`BATCH` units in their natural length unit."""
    hz, pz = zero_energy_states(units)
    cand = [(hz[..., k], pz[..., k], ZERO, ~np.isnan(hz[..., k])) for k in range(2)]   # (h, phi, kind, valid)
    h0, phi0, e0, is_saddle, prestressed = _interior_candidate(units)
    cand.append(prestressed)
    folded, fold_phi, fold_e = _folded_flat_candidates(units)
    cand += folded
    cand += _contact_candidates(units)
    # maxima of the reduced energy (see _passes): the saddle and folded-flat
    # points that are maxima along phi and minima along h
    pass_phi = [np.where(is_saddle, phi0, np.nan)] + fold_phi
    pass_e = [np.where(is_saddle, e0, np.nan)] + fold_e
    H, P, K, OK = _candidate_columns(cand, units.shape)
    _drop_coincident(units, H, P, K, OK)
    Hm, Pm, E, Km = _sorted_states(units, H, P, K, OK)
    pass_energy, pass_phi = _passes(Pm, np.stack(pass_phi, axis=-1), np.stack(pass_e, axis=-1))
    return StateSet(
        h=Hm, phi=Pm, energy=E, kind=Km,
        saddle_h=np.where(is_saddle, h0, np.nan), saddle_phi=np.where(is_saddle, phi0, np.nan),
        saddle_energy=np.where(is_saddle, e0, np.nan), h0=h0,
        pass_energy=pass_energy, pass_phi=pass_phi,
    )


def _interior_candidate(units: Units):
    """The point ``(h0, phi0)``: ``h0, phi0``, its energy, whether it is a saddle, and its candidate
    ``(h, phi, PRESTRESSED, valid)`` (valid where it is a strict minimum)."""
    h0, phi0 = saddle_point(units)
    has0 = ~np.isnan(h0)
    h0f = np.where(has0, h0, 1.0)
    type0 = _saddle_point_type(units, h0f)
    e0 = energy_bar(units, h0f, phi0)
    return h0, phi0, e0, has0 & (type0 == -1), (h0f, phi0, PRESTRESSED, has0 & (type0 == 1))


def _folded_flat_candidates(units: Units):
    """Candidates ``(0, phi, FOLDED, valid)`` at the roots of (2.10) on ``h = 0`` (valid where a strict
    minimum), and the twists and energies of those roots that are maxima along ``phi`` and minima along ``h``
    (NaN elsewhere), one array per root."""
    cand, pass_phi, pass_e = [], [], []
    pe = folded_flat_stationary_points(units)
    for k in range(pe.shape[-1]):
        p = pe[..., k]
        okp = ~np.isnan(p)
        pf = np.where(okp, p, 0.0)
        cand.append((0.0, pf, FOLDED, okp & (_hessian_type(units, 0.0, pf) == 1)))
        hh, _, pp = energy_hessian(units, 0.0, pf)
        top = okp & (hh > 0.0) & (pp < 0.0)
        pass_phi.append(np.where(top, pf, np.nan))
        pass_e.append(np.where(top, energy_bar(units, 0.0, pf), np.nan))
    return cand, pass_phi, pass_e


def _contact_candidates(units: Units):
    """Candidates ``(h, wall, CONTACT, valid)`` on the walls ``phi = 0`` and ``phi = phi_s``: the root of
    (2.9) along the wall, valid where the torque pushes into the wall."""
    cand = []
    for wall, sign in ((np.zeros(units.shape), 1.0), (units.phi_s, -1.0)):
        hw, _ = balance_height(units, wall)
        _, gphi = energy_gradient(units, hw, wall)
        pushes = sign * gphi > tol.GRADIENT_RTOL * _torque_scale(units, hw, wall)
        cand.append((hw, wall, CONTACT, pushes))
    return cand


def _candidate_columns(cand, shape):
    """``H, P, K, OK``: heights, twists, kinds and validity of the candidates, ``shape + (C,)`` arrays."""
    H = np.stack([np.broadcast_to(np.asarray(h, float), shape) for h, _, _, _ in cand], axis=-1)
    P = np.stack([np.broadcast_to(np.asarray(phi, float), shape) for _, phi, _, _ in cand], axis=-1)
    K = np.broadcast_to(np.array([kind for _, _, kind, _ in cand]), H.shape).copy()
    OK = np.stack([np.broadcast_to(ok, shape) for _, _, _, ok in cand], axis=-1).copy()
    return H, P, K, OK


def _drop_coincident(units: Units, H, P, K, OK):
    """Merge coincident candidates (in place in ``OK``): keep the one of highest precedence (lowest kind)."""
    scale = np.sqrt(units.length_scale_sq)[..., None]
    m = H.shape[-1]
    for i in range(m):
        for j in range(m):
            if i == j:
                continue
            same = (np.abs(H[..., i] - H[..., j]) <= tol.STATE_MERGE_RTOL * scale[..., 0]) & \
                   (np.abs(P[..., i] - P[..., j]) <= tol.STATE_MERGE_RTOL)
            worse = (K[..., j] > K[..., i]) | ((K[..., j] == K[..., i]) & (j > i))
            OK[..., j] &= ~(same & OK[..., i] & worse)


def _sorted_states(units: Units, H, P, K, OK):
    """``h, phi, energy, kind`` of the valid candidates, sorted by phi, then by h descending, compacted to
    the largest count (NaN and ``NONE`` padded)."""
    Hm = np.where(OK, H, np.nan)
    Pm = np.where(OK, P, np.nan)
    E = np.where(OK, energy_bar(units.expand(), np.where(OK, H, 0.0), np.where(OK, P, 0.0)), np.nan)
    E = np.where(OK & (K == ZERO), np.abs(E), E)
    Km = np.where(OK, K, NONE)
    order = np.lexsort((-np.nan_to_num(Hm, nan=-np.inf), np.nan_to_num(Pm, nan=np.inf)), axis=-1)

    def take(A):
        return np.take_along_axis(A, order, axis=-1)

    Hm, Pm, E, Km = take(Hm), take(Pm), take(E), take(Km)
    width = max(1, int(np.max(np.sum(Km >= 0, axis=-1), initial=0)))
    return Hm[..., :width], Pm[..., :width], E[..., :width], Km[..., :width]


def _passes(state_phi, top_phi, top_energy):
    """Lowest pass between each pair of neighbouring stable states.

    Along a line ``phi = const`` the energy has a single minimum in ``h``
    (the balance (2.9) is monotone in ``h``), so the *reduced energy*
    ``E(phi) = min_h U(h, phi)`` is well defined, and every path from a state
    at ``phi_i`` to one at ``phi_j`` crosses every twist in between, where
    ``U >= E``.  Following the valley ``h = argmin U`` attains the bound, so
    the mountain pass between neighbouring states is exactly the highest
    maximum of ``E`` between them.  By the envelope theorem those maxima are
    stationary points of ``U`` that are minima along ``h``: the saddle
    ``(h0, phi0)`` and folded-flat points that are maxima along ``phi``.

    Returns
    -------
    energy, phi : (..., K - 1) ndarray
        ``Ubar`` and twist of the pass between states ``k`` and ``k + 1``
        (NaN where either state is missing).
    """
    lo = state_phi[..., :-1, None]
    hi = state_phi[..., 1:, None]
    tp = top_phi[..., None, :]
    inside = (tp > lo) & (tp < hi)
    e = np.where(inside, top_energy[..., None, :], -np.inf)
    k = np.argmax(e, axis=-1)
    energy = np.take_along_axis(e, k[..., None], axis=-1)[..., 0]
    phi = np.take_along_axis(np.broadcast_to(tp, e.shape), k[..., None], axis=-1)[..., 0]
    missing = ~np.isfinite(energy)
    return np.where(missing, np.nan, energy), np.where(missing, np.nan, phi)


