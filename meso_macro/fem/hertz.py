r"""The Hertz measure of a frictionless pressing of the hemisphere (docs/model.md §4).

One function, :func:`hertz_measure`, compares the FE's contact tractions at one load step with
Hertz's closed forms for the FE's own normal force; :data:`PEER_FORCE` holds the pressing
forces of two peer codes on the same scene.  tests/test_fem_hertz.py and the FE study of
docs/accuracy.md (bench/studies/_fe.py) both measure with it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Pressing force P (N, whole sphere, frictionless) of the clamped hemisphere R = 11 mm,
#: E = 1.5 MPa, ν = 0.49 at top-face displacement Δ (mm), computed by FElupe and CalculiX
#: (hex edge ≈ 0.2 mm near the pole): ``{Δ: P}``.
PEER_FORCE = {0.10: 0.297, 0.25: 1.231}

#: The profile is compared for ``r < PROFILE_INNER a``; ring means over ``PROFILE_RING a``.
PROFILE_INNER, PROFILE_RING = 0.8, 0.1


@dataclass(frozen=True)
class HertzMeasure:
    """The FE's contact at one step against Hertz (lengths mm, stresses MPa).

    Attributes
    ----------
    a_moment : float
        Contact radius of the second moment of the FE pressure.
    a_hertz : float
        Hertz's contact radius for the FE's force.
    p0 : float
        Hertz's peak pressure for the FE's force.
    a_err : float
        ``a_moment / a_hertz − 1``.
    profile_err : float
        Largest nodal ``|fn − p_H(r)| / p0`` for ``r < PROFILE_INNER a_hertz`` (NaN if no node).
    profile_ring_err : float
        Largest ``|mean(fn − p_H)| / p0`` over the rings of width ``PROFILE_RING a_hertz``
        inside ``PROFILE_INNER a_hertz`` (NaN if no ring holds a node).
    profile_rms_err : float
        Root mean square of ``(fn − p_H) / p0`` over the nodes inside ``PROFILE_INNER a_hertz``.
    """

    a_moment: float
    a_hertz: float
    p0: float
    a_err: float
    profile_err: float
    profile_ring_err: float
    profile_rms_err: float


def hertz_measure(fn, area, r, force, radius, youngs, poisson) -> HertzMeasure:
    """Compare nodal normal stresses with Hertz's solution for the same force.

    Parameters
    ----------
    fn : (c,) array
        Normal stress at the contact candidates (MPa).
    area : (c,) array
        Their tributary areas (mm²).
    r : (c,) array
        Their distances from the pole's axis (mm).
    force : float
        The FE's normal force P (N) of the same model (half or whole: fn, area and P alike).
    radius, youngs, poisson : float
        Sphere radius R (mm), Young's modulus E (MPa), Poisson's ratio ν.

    Returns
    -------
    HertzMeasure

    Notes
    -----
    With ``E* = E / (1 − ν²)`` Hertz's radius and peak pressure for the force P are
    ``a_H = (3 P R / (4 E*))^(1/3)`` and ``p0 = 3 P / (2 π a_H²)``, the profile
    ``p_H(r) = p0 sqrt(1 − r²/a_H²)``.  The FE's radius is that of the pressure's second
    moment: for the Hertz profile ``∫ p r² dA / ∫ p dA = (2/5) a²``, so
    ``a = sqrt(2.5 Σ fn A r² / Σ fn A)``.  The nodal penalty tractions scatter from node to
    node on the subdivided-tetrahedra hex mesh; the ring means (width ``0.1 a_H``) are the
    smooth part of the profile error.
    """
    fn, area, r = np.asarray(fn), np.asarray(area), np.asarray(r)
    P = float(force)
    F = fn * area
    a_mom = math.sqrt(2.5 * np.sum(r ** 2 * F) / np.sum(F))
    e_star = youngs / (1 - poisson ** 2)
    a_h = (3 * P * radius / (4 * e_star)) ** (1 / 3)
    p0 = 3 * P / (2 * math.pi * a_h ** 2)
    inner = r < PROFILE_INNER * a_h
    dev = fn[inner] - np.sqrt(np.clip(1 - (r[inner] / a_h) ** 2, 0, None)) * p0
    prof_err = float(np.max(np.abs(dev)) / p0) if inner.any() else float("nan")
    rms = float(np.sqrt(np.mean((dev / p0) ** 2))) if inner.any() else float("nan")
    ring = []
    for lo in np.arange(0.0, PROFILE_INNER, PROFILE_RING):
        m = (r >= lo * a_h) & (r < (lo + PROFILE_RING) * a_h)
        if m.any():
            ring.append(abs(float(np.mean(fn[m] - np.sqrt(np.clip(
                1 - (r[m] / a_h) ** 2, 0, None)) * p0))) / p0)
    ring_err = max(ring) if ring else float("nan")
    return HertzMeasure(a_moment=a_mom, a_hertz=a_h, p0=p0, a_err=a_mom / a_h - 1,
                        profile_err=prof_err, profile_ring_err=ring_err, profile_rms_err=rms)
