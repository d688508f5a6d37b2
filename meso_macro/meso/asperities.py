"""Hertz/Mindlin asperities on a rigid flat: closed forms and totals over the apparent area.

Symbols (model.md §1): ``E, nu`` rubber modulus and Poisson's ratio, ``beta`` the shared tip
radius, ``tau`` the interfacial shear strength, ``Aa = L*L`` the apparent area, ``z`` (N,)
asperity heights about their mean plane, ``d`` the distance from that plane to the flat and
``delta = z - d`` the compressions.  Units: mm, N, MPa (= N/mm^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import InputError


def effective_moduli(E: float, nu: float) -> tuple[float, float, float]:
    """Contact moduli of an elastic asperity against a rigid flat.

    Parameters
    ----------
    E : float
        Young's modulus, MPa (> 0).
    nu : float
        Poisson's ratio, 0 <= nu < 0.5.

    Returns
    -------
    E_star, G, G_star : float
        MPa.

    Notes
    -----
    ``E* = E / (1 - nu^2)``, ``G = E / (2 (1 + nu))``, ``G* = G / (2 - nu)`` (Hertz; Mindlin
    1949 for the tangential compliance of a circular contact on a rigid flat).
    """
    if not (math.isfinite(E) and E > 0.0):
        raise InputError(f"{E!r} must be a finite number > 0 (MPa)", key="material.E")
    if not (math.isfinite(nu) and 0.0 <= nu < 0.5):
        raise InputError(f"{nu!r} must satisfy 0 <= nu < 0.5", key="material.nu")
    E_star = E / (1.0 - nu * nu)
    G = E / (2.0 * (1.0 + nu))
    return E_star, G, G / (2.0 - nu)


@dataclass(frozen=True)
class AsperityParams:
    """Everything the per-asperity laws need, in one immutable record.

    Attributes
    ----------
    beta : float
        Tip radius, mm.
    E_star, G_star : float
        Contact moduli ``E/(1-nu^2)`` and ``G/(2-nu)``, MPa.
    tau : float
        Shear strength of the real contact, MPa.
    area : float
        Apparent area ``Aa = L^2``, mm^2.

    Notes
    -----
    Derived coefficients used by the kernels (all per apparent area):
    ``coef_w = (4/3) E* sqrt(beta) / Aa`` so that ``fn = coef_w * sum(delta^1.5)``, and
    ``d fn / d d = -(3/2) coef_w * sum(delta^0.5) = -kn``.
    """

    beta: float
    E_star: float
    G_star: float
    tau: float
    area: float

    def __post_init__(self):
        for name in ("beta", "E_star", "G_star", "area"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise InputError(f"{v!r} must be a finite number > 0", key=f"params.{name}")
        if not (math.isfinite(self.tau) and self.tau >= 0.0):
            raise InputError(f"{self.tau!r} must be a finite number >= 0 (MPa)",
                             key="material.tau")

    @classmethod
    def from_material(cls, E: float, nu: float, beta: float, tau: float,
                      side: float) -> "AsperityParams":
        """Build from the config quantities ``E, nu`` (MPa, -), ``beta`` (mm), ``tau`` (MPa),
        ``side = L`` (mm)."""
        E_star, _, G_star = effective_moduli(float(E), float(nu))
        return cls(float(beta), E_star, G_star, float(tau), float(side) ** 2)

    @classmethod
    def from_config(cls, cfg: dict) -> "AsperityParams":
        """Build from a resolved config (sections ``surface`` and ``material``)."""
        s, m = cfg["surface"], cfg["material"]
        return cls.from_material(m["E"], m["nu"], s["beta"], m["tau"], s["side"])

    @property
    def coef_w(self) -> float:
        """``(4/3) E* sqrt(beta) / Aa``: ``fn = coef_w * sum(delta_+^1.5)``, MPa/mm^1.5."""
        return 4.0 / 3.0 * self.E_star * math.sqrt(self.beta) / self.area

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        """``(beta, E_star, G_star, tau, area)`` as plain floats (for numba kernels)."""
        return (self.beta, self.E_star, self.G_star, self.tau, self.area)


class Hertz(NamedTuple):
    """Per-asperity closed forms (arrays of the shape of ``delta``; zero out of contact)."""

    a: np.ndarray   #: contact radius, mm
    A: np.ndarray   #: contact area, mm^2
    w: np.ndarray   #: normal load, N
    k: np.ndarray   #: Mindlin tangential stiffness, N/mm
    c: np.ndarray   #: sliding limit tau*A, N


def hertz(delta, p: AsperityParams) -> Hertz:
    """Hertz/Mindlin closed forms of each asperity at compression ``delta``.

    Parameters
    ----------
    delta : array_like, shape (N,)
        Compressions ``z_i - d``, mm; ``delta <= 0`` means out of contact.
    p : AsperityParams

    Returns
    -------
    Hertz
        ``a, A, w, k, c``, each shape (N,).

    Notes
    -----
    With ``delta_+ = max(delta, 0)``::

        a = sqrt(beta delta_+)         A = pi beta delta_+
        w = (4/3) E* sqrt(beta) delta_+^(3/2)
        k = 8 G* a                     c = tau A
    """
    dp = np.maximum(np.asarray(delta, dtype=float), 0.0)
    a = np.sqrt(p.beta * dp)
    A = math.pi * p.beta * dp
    w = 4.0 / 3.0 * p.E_star * math.sqrt(p.beta) * dp * np.sqrt(dp)
    k = 8.0 * p.G_star * a
    return Hertz(a, A, w, k, p.tau * A)


def slip_onset(delta, p: AsperityParams) -> np.ndarray:
    """Tangential displacement at which an asperity starts to slide, mm.

    Notes
    -----
    ``u* = tau A / k = tau pi beta delta / (8 G* sqrt(beta delta)) = pi tau a / (8 G*)``,
    monotone in ``delta``; zero out of contact.
    """
    dp = np.maximum(np.asarray(delta, dtype=float), 0.0)
    return math.pi * p.tau * np.sqrt(p.beta * dp) / (8.0 * p.G_star)


class Totals(NamedTuple):
    """Totals over the apparent area at one flat position ``d``."""

    fn: float        #: normal stress, MPa
    sr: float        #: real contact ratio Sr = sum A / Aa, -
    kn: float        #: normal contact stiffness -dfn/dd, MPa/mm
    kt: float        #: tangential contact stiffness sum k / Aa, MPa/mm
    n_contact: int   #: asperities with delta > 0


def totals(z, d: float, p: AsperityParams) -> Totals:
    """Normal stress, real contact ratio and contact stiffnesses of a surface at ``d``.

    Parameters
    ----------
    z : array_like, shape (N,)
        Asperity heights, mm.
    d : float
        Flat position above the mean plane, mm.
    p : AsperityParams

    Returns
    -------
    Totals

    Notes
    -----
    Sums over the touching asperities ``delta_i = z_i - d > 0``::

        fn = sum w_i / Aa       Sr = sum A_i / Aa
        kn = sum 2 E* a_i / Aa  kt = sum k_i / Aa = sum 8 G* a_i / Aa
    """
    delta = np.asarray(z, dtype=float) - float(d)
    on = delta > 0.0
    dl = delta[on]
    h = hertz(dl, p)
    return Totals(float(h.w.sum() / p.area), float(h.A.sum() / p.area),
                  float(2.0 * p.E_star * h.a.sum() / p.area), float(h.k.sum() / p.area),
                  int(on.sum()))
