"""Hertz/Mindlin asperities on a rigid flat: closed forms and totals over the apparent area.

Symbols (docs/model.md §1.2): ``E, nu`` modulus and Poisson's ratio, ``beta`` the tip radius
(shared by every asperity, or ``beta_i`` per asperity for a measured surface), ``tau`` the interfacial shear strength, ``Aa = L*L`` the apparent area, ``z`` (N,)
asperity heights about their mean plane, ``d`` the distance from that plane to the flat and
``delta = z - d`` the compressions.  Units: mm, N, MPa (= N/mm^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numba import njit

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
        Apparent area ``Aa``, mm^2 (``L^2`` for the lattice, ``Lx Ly`` for a height map).
    betas : ndarray, shape (N,), or None
        Per-asperity tip radii ``beta_i``, mm; None: every asperity has ``beta``.  Build with
        :meth:`with_radii`, which keeps None when all radii are equal (then ``beta`` is that
        radius), so a uniform surface runs the scalar code bit for bit.  With ``betas`` set,
        ``beta`` is their mean (for reports only).

    Notes
    -----
    Derived coefficients used by the kernels (all per apparent area), uniform ``beta``:
    ``coef_w = (4/3) E* sqrt(beta) / Aa`` so that ``fn = coef_w * sum(delta^1.5)``, and
    ``d fn / d d = -(3/2) coef_w * sum(delta^0.5) = -kn``.  Per-asperity ``beta_i``:
    ``coef_w = (4/3) E* / Aa`` and the sums carry the weights ``w_i = sqrt(beta_i)``
    (:attr:`root_beta`): ``fn = coef_w * sum(w_i delta_i^1.5)``.
    """

    beta: float
    E_star: float
    G_star: float
    tau: float
    area: float
    betas: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        for name in ("beta", "E_star", "G_star", "area"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise InputError(f"{v!r} must be a finite number > 0", key=f"params.{name}")
        if not (math.isfinite(self.tau) and self.tau >= 0.0):
            raise InputError(f"{self.tau!r} must be a finite number >= 0 (MPa)",
                             key="material.tau")
        if self.betas is not None:
            b = np.ascontiguousarray(self.betas, dtype=np.float64)
            if b.ndim != 1 or b.size == 0 or not np.all(np.isfinite(b) & (b > 0.0)):
                raise InputError("per-asperity tip radii must be a non-empty (N,) array of "
                                 "finite numbers > 0 (mm)", key="surface.beta")
            object.__setattr__(self, "betas", b)
            rb = np.sqrt(b)              # the normal sums' weights, computed once per record
            object.__setattr__(self, "_root_beta", rb)
            object.__setattr__(self, "_root_beta_range", (float(rb.min()), float(rb.max())))

    def with_radii(self, radii) -> "AsperityParams":
        """These parameters with per-asperity tip radii ``radii`` (N,) mm (None: unchanged).

        All radii equal to one value ``b``: the uniform record with ``beta = b`` and
        ``betas = None`` (the scalar kernels, bit for bit).  Otherwise ``betas = radii`` and
        ``beta = mean(radii)``.
        """
        if radii is None:
            return self
        b = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
        if b.size and np.all(b == b[0]):
            return replace(self, beta=float(b[0]), betas=None)
        return replace(self, beta=float(np.mean(b)) if b.size else self.beta, betas=b)

    def radii(self, mask=None):
        """Per-asperity radii (of the asperities selected by ``mask``), or None if uniform."""
        if self.betas is None:
            return None
        return self.betas if mask is None else self.betas[mask]

    @property
    def root_beta(self):
        """The weights of the normal sums: ``sqrt(beta_i)`` (N,), or the float ``sqrt(beta)``
        (uniform: already folded into :attr:`coef_w`).  The array is computed once, when the
        record is built, and shared (read-only use)."""
        return math.sqrt(self.beta) if self.betas is None else self._root_beta

    @property
    def root_beta_range(self) -> tuple[float, float]:
        """``(min, max)`` of :attr:`root_beta` (both ``sqrt(beta)`` if uniform)."""
        if self.betas is None:
            return (math.sqrt(self.beta),) * 2
        return self._root_beta_range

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

    @classmethod
    def for_surface(cls, cfg: dict, surface) -> "AsperityParams":
        """The parameters of one surface realization: the config's material, the surface's
        apparent area and its per-asperity tip radii (:class:`~.surface.Surface`)."""
        p = cls.from_config(cfg)
        if surface.area != p.area:
            p = replace(p, area=float(surface.area))
        return p.with_radii(surface.beta)

    @property
    def coef_w(self) -> float:
        """``(4/3) E* sqrt(beta) / Aa``: ``fn = coef_w * sum(delta_+^1.5)``, MPa/mm^1.5
        (per-asperity radii: ``(4/3) E* / Aa``, the ``sqrt(beta_i)`` go into the sum)."""
        if self.betas is not None:
            return 4.0 / 3.0 * self.E_star / self.area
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


def hertz(delta, p: AsperityParams, beta=None) -> Hertz:
    """Hertz/Mindlin closed forms of each asperity at compression ``delta``.

    Parameters
    ----------
    delta : array_like, shape (N,)
        Compressions ``z_i - d``, mm; ``delta <= 0`` means out of contact.
    p : AsperityParams
    beta : ndarray, shape (N,), optional
        Tip radii of these asperities, mm; None: ``p.beta`` for all.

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
    b = p.beta if beta is None else np.asarray(beta, dtype=float)
    a = np.sqrt(b * dp)
    A = math.pi * b * dp
    if beta is None:
        w = 4.0 / 3.0 * p.E_star * math.sqrt(b) * dp * np.sqrt(dp)
    else:                                   # sqrt(beta_i) delta^1.5 = a_i delta: one sqrt less
        w = 4.0 / 3.0 * p.E_star * a * dp
    k = 8.0 * p.G_star * a
    return Hertz(a, A, w, k, p.tau * A)


def slip_onset(delta, p: AsperityParams, beta=None) -> np.ndarray:
    """Tangential displacement at which an asperity starts to slide, mm.

    ``beta``: tip radii (shape of ``delta``) of these asperities, mm; None: ``p.beta``.

    Notes
    -----
    ``u* = tau A / k = tau pi beta delta / (8 G* sqrt(beta delta)) = pi tau a / (8 G*)``,
    monotone in ``delta``; zero out of contact.
    """
    dp = np.maximum(np.asarray(delta, dtype=float), 0.0)
    b = p.beta if beta is None else np.asarray(beta, dtype=float)
    return math.pi * p.tau * np.sqrt(b * dp) / (8.0 * p.G_star)


class Contacts(NamedTuple):
    """The touching asperities of a surface at one flat position ``d``."""

    delta: np.ndarray         #: (N_c,) compressions ``z_i - d > 0`` of the touching ones, mm
    beta: np.ndarray | None   #: (N_c,) their tip radii ``beta_i``, mm; None: uniform ``beta``


def contacts(z, d: float, p: AsperityParams) -> Contacts:
    """The compressions (and per-asperity radii) of the asperities with ``z_i - d > 0``.

    ``delta = z - d`` (N,), the mask ``delta > 0`` and the compaction of ``delta`` (and of
    ``p.betas``) by it, in index order.  Per-asperity radii: one fused compiled pass over
    ``z, betas`` (:func:`_compact`, the same values as the numpy masks).  :func:`totals`,
    :func:`.exact.exact_path` and the NFT share one such set per level instead of each
    building its own.
    """
    if p.betas is not None:
        dl, b = _compact(np.asarray(z, dtype=float), float(d), p.betas)
        return Contacts(dl, b)
    delta = np.asarray(z, dtype=float) - float(d)
    return Contacts(delta[delta > 0.0], None)


@njit(cache=True)
def _compact(z, d, betas):
    """``(delta[on], betas[on])`` with ``delta = z - d``, ``on = delta > 0`` (z, betas (N,)):
    one pass, no (N,) temporaries but the two outputs' buffers."""
    dl = np.empty(z.shape[0])
    b = np.empty(z.shape[0])
    k = 0
    for i in range(z.shape[0]):
        x = z[i] - d
        if x > 0.0:
            dl[k] = x
            b[k] = betas[i]
            k += 1
    return dl[:k], b[:k]


class Totals(NamedTuple):
    """Totals over the apparent area at one flat position ``d``."""

    fn: float        #: normal stress, MPa
    sr: float        #: real contact ratio Sr = sum A / Aa, -
    kn: float        #: normal contact stiffness -dfn/dd, MPa/mm
    kt: float        #: tangential contact stiffness sum k / Aa, MPa/mm
    n_contact: int   #: asperities with delta > 0


def totals(z, d: float, p: AsperityParams, c: Contacts | None = None) -> Totals:
    """Normal stress, real contact ratio and contact stiffnesses of a surface at ``d``.

    Parameters
    ----------
    z : array_like, shape (N,)
        Asperity heights, mm.
    d : float
        Flat position above the mean plane, mm.
    p : AsperityParams
    c : Contacts, optional
        :func:`contacts` ``(z, d, p)`` if already built (the same values either way).

    Returns
    -------
    Totals

    Notes
    -----
    Sums over the touching asperities ``delta_i = z_i - d > 0``::

        fn = sum w_i / Aa       Sr = sum A_i / Aa
        kn = sum 2 E* a_i / Aa  kt = sum k_i / Aa = sum 8 G* a_i / Aa
    """
    c = contacts(z, d, p) if c is None else c
    dl = c.delta
    if c.beta is not None:                  # per-asperity radii: only the sums (no BLAS dot:
        bd = c.beta * dl                    # its threads cost more than the sum here)
        a = np.sqrt(bd)
        sa = float(a.sum())
        return Totals(float(4.0 / 3.0 * p.E_star * np.sum(a * dl) / p.area),
                      float(math.pi * bd.sum() / p.area), float(2.0 * p.E_star * sa / p.area),
                      float(8.0 * p.G_star * sa / p.area), int(dl.size))
    h = hertz(dl, p)
    return Totals(float(h.w.sum() / p.area), float(h.A.sum() / p.area),
                  float(2.0 * p.E_star * h.a.sum() / p.area), float(h.k.sum() / p.area),
                  int(dl.size))
