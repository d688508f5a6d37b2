r"""Subloading-friction law (spec §2, rate dependence off): return mapping and consistent tangent.

The law, for one contact point with normal penetration ``p`` of the rubber into the flat and
tangential displacement ``u`` of the flat relative to the rubber (2-vector)::

    fn   = αn p                    p > 0;  otherwise open: fn = 0, ft = 0, R = 0
    dft  = αt (du − dup)           elastic tangential part
    dup  = dλ t, t = ft/|ft|, dλ ≥ 0
    |ft| = R T(fn)                 normal-sliding (subloading) surface
    T    = τ Sr(fn), Sr = 1 − exp(−b fn)
    dR   = U(R) dλ,  U(R) = r cot(π R/2)   ("cot", default)  or  U(R) = −r ln R  ("log")

Units: p, u, λ in mm; fn, ft, T, τ in MPa; αn, αt in MPa/mm; b in 1/MPa; r in 1/mm.

Everything here is vectorised over ``n`` points and compiled with numba.  The public entry
points are :func:`update` (Python, checks shapes) and the jitted kernels
:func:`update_kernel` / :func:`update_kernel_notangent` (callable from other numba code).
The state layout is :mod:`meso_macro.friction.state`: ``(n, 3) = [ft_x, ft_y, R]``.

Notes
-----
**Trial.**  ``fn = αn max(p, 0)``, ``T = τ (1 − exp(−b fn))`` (computed as ``−τ expm1(−b fn)``,
exact for tiny ``b fn``), ``ft* = ft_n + αt Δu``, ``s = |ft*|``, ``R* = s / T``.

**Check.**  ``s ≤ R_n T`` (i.e. ``R* ≤ R_n``): elastic, ``ft = ft*``, ``R = R*``.  The check
uses the stored ``R_n``, so a drop of ``fn`` at fixed ``ft`` (``R* > R_n``) is plastic, a rise
is elastic.  ``p ≤ 0``: open, everything zero (next contact starts from the virgin state).

**Correct.**  Backward Euler on ``dR = U dλ`` with radial return ``ft = R T ft*/s``:
``|ft| = s − αt Δλ = R T`` gives ``Δλ = (s − R T)/αt`` and the scalar equation

    h(R) = R − R_n − U(R) (s − R T) / αt = 0,     R ∈ [R_n, min(1, R*)].

``h(R_n) < 0`` (as ``R* > R_n``), ``h(min(1, R*)) > 0`` (``U(1) = 0``; ``g = s − RT = 0`` at
``R*``): bracketed.  With ``g = s − R T ≥ 0``, ``U > 0``, ``U' < 0``, ``U'' > 0`` one finds
``h' = 1 − U' g/αt + U T/αt > 0`` and ``h'' = −(U'' g − 2 T U')/αt < 0``: ``h`` is increasing
and concave, so Newton's iterates are monotone once left of the root (the tangent lies above
``h``).  We start at the upper end, and any step leaving the current bracket is replaced by
bisection.  ``U(0) = ∞`` is handled analytically: Newton's ratio ``h/h'`` is evaluated with
numerator and denominator multiplied by ``w(R) = sin²(πR/2)`` (cot) or ``w(R) = R`` (log),
which makes both finite on the closed interval ``[0, 1]``:

    cot:  w h  = S²(R − R_n) − κ S C g,        w h' = S² + κ (π/2) g + κ S C T
    log:  w h  = R(R − R_n) − κ R L g,         w h' = R + κ g + κ R L T

with ``S = sin(πR/2)``, ``C = cos(πR/2)`` (evaluated through ``1 − R`` for ``R > 1/2``),
``L = −ln R``, ``κ = r/αt``.  So ``R_n = 0`` (first contact, re-contact) needs no special
case, and ``R_n = 1`` gives ``R = 1`` (steady sliding, ``U(1) = 0``).

**Tangent.**  The 3×3 consistent tangent ``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)``.  With
``n = ft*/s``, ``∂s/∂Δu = αt nᵀ``, ``∂n/∂Δu = (αt/s)(I − n nᵀ)``, ``T' = dT/dfn =
τ b exp(−b fn)``, implicit differentiation of ``h(R; s, T) = 0`` gives

    ∂R/∂s = U/(αt h'),    ∂R/∂T = −U R/(αt h'),

and with ``q = T U/(αt h')`` (dimensionless, in [0, 1]: 1 as R → 0, 0 at R = 1; evaluated
with the weights ``w``)

    ∂ft/∂Δu = αt [ q n nᵀ + (R T/s)(I − n nᵀ) ]
    ∂ft/∂p  = αn T' R (1 − q) n
    ∂fn/∂Δu = 0,    ∂fn/∂p = αn.

Elastic: ``∂ft/∂Δu = αt I``, ``∂ft/∂p = 0``.  Open: ``C = 0``.  ``C`` is not symmetric
(``∂ft/∂p ≠ 0`` while ``∂fn/∂Δu = 0``).  In the limit ``r → ∞``, ``b → 0``, ``τ b = μ`` the law
and its tangent become Coulomb's (:mod:`meso_macro.friction.coulomb`).

**Limitation of the one-step check.**  The check compares the end of the step with ``R_n``
only.  An increment against ``ft_n`` with ``αt |Δu| > 2 R_n T`` (the trial stress passes
through ``ft = 0`` and comes out beyond the surface on the other side) is therefore corrected
as one plastic step from ``R_n``, while the continuous law would first unload elastically to
``R = 0`` and then reload.  The discrepancy is confined to such reversal steps (longer than
``2 R_n T/αt``, at most two elastic slip lengths) and vanishes as the step is refined; FE steps
that reverse the sliding should be cut back accordingly.

**Closed forms** (constant fn, monotone u from the virgin state, continuous time):
``u(R) = T R/αt − (2/(π r)) ln cos(πR/2)`` (cot) and ``u(R) = T R/αt − Ei(ln R)/r`` (log);
for ``αt → ∞`` the cot form is ``cos(πR/2) = exp(−π r u/2)``.  See :func:`closed_form_u`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from . import state as _st

#: Evolution-law codes used by the kernels.
EVOLUTION = {"cot": 0, "log": 1}

_HALF_PI = 0.5 * math.pi
_MAX_ITER = 200


@dataclass(frozen=True)
class SubloadingParams:
    """Parameters of the subloading-friction law (spec §2).

    Parameters
    ----------
    alpha_n : float
        Normal elastic contact stiffness modulus αn (MPa/mm), > 0.
    alpha_t : float
        Tangential elastic contact stiffness modulus αt (MPa/mm), > 0.
    tau : float
        Shear strength τ (MPa), >= 0: the sliding-yield stress is ``T = τ (1 − exp(−b fn))``.
    b : float
        Pressure-dependence parameter b (1/MPa), >= 0.
    r : float
        Microscopic-sliding parameter r (1/mm), > 0.
    evolution : {"cot", "log"}
        ``U(R) = r cot(π R/2)`` or ``U(R) = −r ln R``.
    """

    alpha_n: float
    alpha_t: float
    tau: float
    b: float
    r: float
    evolution: str = "cot"

    def __post_init__(self):
        for name in ("alpha_n", "alpha_t", "tau", "b", "r"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"subloading parameter {name}={v!r} is not finite")
            object.__setattr__(self, name, v)
        for name in ("alpha_n", "alpha_t", "r"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"subloading parameter {name} must be > 0, got "
                                 f"{getattr(self, name)!r}")
        for name in ("tau", "b"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"subloading parameter {name} must be >= 0, got "
                                 f"{getattr(self, name)!r}")
        if self.evolution not in EVOLUTION:
            raise ValueError(f"evolution must be one of {', '.join(EVOLUTION)}, got "
                             f"{self.evolution!r}")

    def array(self) -> np.ndarray:
        """``[αn, αt, τ, b, r]`` as float64, the kernels' ``prm`` argument."""
        return np.array([self.alpha_n, self.alpha_t, self.tau, self.b, self.r], np.float64)

    @property
    def code(self) -> int:
        """Integer code of the evolution law (0: cot, 1: log)."""
        return EVOLUTION[self.evolution]

    def strength(self, fn):
        """Sliding-yield stress ``T(fn) = τ (1 − exp(−b fn))`` (MPa), vectorised."""
        fn = np.maximum(np.asarray(fn, dtype=np.float64), 0.0)
        return -self.tau * np.expm1(-self.b * fn)

    def as_dict(self) -> dict:
        """The parameters as a plain dict."""
        return asdict(self)


# ----------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _weighted(x, Rn, s, T, kappa, evo):
    """``(w h, w h', w U T/αt, |a| + |b|)`` at ``R = x`` with ``w h = a − b`` (Notes)."""
    g = s - x * T
    if g < 0.0:
        g = 0.0
    if evo == 0:
        if x > 0.5:
            d = _HALF_PI * (1.0 - x)
            S = math.cos(d)
            C = math.sin(d)
        else:
            S = math.sin(_HALF_PI * x)
            C = math.cos(_HALF_PI * x)
        SC = S * C
        a = S * S * (x - Rn)
        wb = kappa * SC
        whp = S * S + kappa * _HALF_PI * g + wb * T
    else:
        xL = -x * math.log(x) if x > 0.0 else 0.0
        a = x * (x - Rn)
        wb = kappa * xL
        whp = x + kappa * g + wb * T
    b = wb * g
    return a - b, whp, wb * T, abs(a) + abs(b)


@njit(cache=True, inline="always")
def _solve_R(Rn, s, T, kappa, evo):
    """Root ``R`` of ``h`` on ``[R_n, min(1, s/T)]`` and ``q = T U/(αt h')`` there.

    Safeguarded Newton from the upper end; stops when the Newton step is at the round-off
    floor of ``h`` (``4 eps (|a| + |b|)/h'``, ``4 eps R``) or the bracket collapses.
    """
    hi = s / T
    if hi > 1.0:
        hi = 1.0
    lo = Rn
    if hi <= lo:
        x = hi if hi > 0.0 else 0.0
    else:
        x = hi
        for _ in range(_MAX_ITER):
            wh, whp, _wUT, mag = _weighted(x, Rn, s, T, kappa, evo)
            if wh == 0.0:
                break
            dx = -wh / whp
            if abs(dx) <= 4.0e-16 * (mag / whp + x):
                x = x + dx
                break
            if wh < 0.0:
                lo = x
            else:
                hi = x
            xn = x + dx
            if not (xn > lo and xn < hi):
                xn = 0.5 * (lo + hi)
            if hi - lo <= 4.0e-16 * hi:
                x = xn
                break
            x = xn
    if x < Rn:
        x = Rn
    if x >= 1.0:
        return 1.0, 0.0
    if x <= 0.0:
        return 0.0, 1.0
    wh, whp, wUT, mag = _weighted(x, Rn, s, T, kappa, evo)
    return x, wUT / whp


@njit(cache=True, inline="always")
def _point(p, dux, duy, ftx, fty, Rn, an, at, tau, b, r, evo):
    """One point: ``(fn, ft_x, ft_y, R, kind, nx, ny, q, T', T, s)``.

    kind: 0 open, 1 elastic, 2 plastic, 3 zero strength (``T = 0``: ``τ = 0`` or ``b = 0``).
    """
    if not (p > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    fn = an * p
    T = -tau * math.expm1(-b * fn)
    Tp = tau * b * math.exp(-b * fn)
    if Rn < 0.0:
        Rn = 0.0
    elif Rn > 1.0:
        Rn = 1.0
    sx = ftx + at * dux
    sy = fty + at * duy
    s = math.hypot(sx, sy)
    if not (T > 0.0):
        Rz = 1.0 if s > 0.0 else 0.0
        return fn, 0.0, 0.0, Rz, 3, 0.0, 0.0, 0.0, Tp, 0.0, s
    if s <= Rn * T:
        return fn, sx, sy, s / T, 1, 0.0, 0.0, 0.0, Tp, T, s
    nx = sx / s
    ny = sy / s
    R, q = _solve_R(Rn, s, T, r / at, evo)
    m = R * T
    return fn, m * nx, m * ny, R, 2, nx, ny, q, Tp, T, s


@njit(cache=True)
def update_kernel(p, du, state, prm, evo):
    """Jitted return mapping with the consistent tangent over ``n`` points.

    Parameters
    ----------
    p : (n,) float64
        Normal penetration (mm) at the end of the step; ``p ≤ 0`` is open contact.
    du : (n, 2) float64
        Increment Δu of the tangential displacement of the flat relative to the rubber (mm).
    state : (n, 3) float64
        State at the start of the step ``[ft_x, ft_y, R]`` (not modified).
    prm : (5,) float64
        ``[αn, αt, τ, b, r]``.
    evo : int
        0 for ``U = r cot(πR/2)``, 1 for ``U = −r ln R``.

    Returns
    -------
    fn : (n,) float64
    ft : (n, 2) float64
    C : (n, 3, 3) float64
        ``∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)``.
    new_state : (n, 3) float64
    """
    n = p.shape[0]
    an, at, tau, b, r = prm[0], prm[1], prm[2], prm[3], prm[4]
    fn = np.empty(n)
    ft = np.empty((n, 2))
    C = np.zeros((n, 3, 3))
    ns = np.empty((n, 3))
    for i in range(n):
        f, fx, fy, R, kind, nx, ny, q, Tp, T, s = _point(
            p[i], du[i, 0], du[i, 1], state[i, 0], state[i, 1], state[i, 2],
            an, at, tau, b, r, evo)
        fn[i] = f
        ft[i, 0] = fx
        ft[i, 1] = fy
        ns[i, 0] = fx
        ns[i, 1] = fy
        ns[i, 2] = R
        if kind == 0:
            continue
        C[i, 2, 2] = an
        if kind == 1:
            C[i, 0, 0] = at
            C[i, 1, 1] = at
        elif kind == 2:
            a = at * q
            c = at * R * T / s
            C[i, 0, 0] = a * nx * nx + c * (1.0 - nx * nx)
            C[i, 1, 1] = a * ny * ny + c * (1.0 - ny * ny)
            off = (a - c) * nx * ny
            C[i, 0, 1] = off
            C[i, 1, 0] = off
            gp = an * Tp * R * (1.0 - q)
            C[i, 0, 2] = gp * nx
            C[i, 1, 2] = gp * ny
    return fn, ft, C, ns


@njit(cache=True)
def update_kernel_notangent(p, du, state, prm, evo):
    """Jitted return mapping without the tangent: ``(fn, ft, new_state)``.

    Same arguments as :func:`update_kernel`.
    """
    n = p.shape[0]
    an, at, tau, b, r = prm[0], prm[1], prm[2], prm[3], prm[4]
    fn = np.empty(n)
    ft = np.empty((n, 2))
    ns = np.empty((n, 3))
    for i in range(n):
        f, fx, fy, R, kind, nx, ny, q, Tp, T, s = _point(
            p[i], du[i, 0], du[i, 1], state[i, 0], state[i, 1], state[i, 2],
            an, at, tau, b, r, evo)
        fn[i] = f
        ft[i, 0] = fx
        ft[i, 1] = fy
        ns[i, 0] = fx
        ns[i, 1] = fy
        ns[i, 2] = R
    return fn, ft, ns


# ----------------------------------------------------------------------------- Python API
def _prepare(p, du, state):
    p = np.ascontiguousarray(p, dtype=np.float64)
    if p.ndim == 0:
        p = p.reshape(1)
    if p.ndim != 1:
        raise ValueError(f"p must have shape (n,), got {p.shape}")
    n = p.shape[0]
    du = np.ascontiguousarray(du, dtype=np.float64)
    if du.ndim == 1 and du.shape[0] == 2 and n == 1:
        du = du.reshape(1, 2)
    if du.shape != (n, 2):
        raise ValueError(f"du must have shape ({n}, 2), got {du.shape}")
    state = _st.as_state(state, n)
    return p, du, state


def _as_params(params) -> SubloadingParams:
    if isinstance(params, SubloadingParams):
        return params
    if isinstance(params, dict):
        return SubloadingParams(**params)
    raise TypeError("params must be a SubloadingParams or a dict of its fields")


def update(p, du, state, params, tangent=True):
    """Subloading-friction return mapping over ``n`` contact points (pure).

    Parameters
    ----------
    p : (n,) array_like
        Normal penetration of the rubber into the flat at the end of the step (mm).
    du : (n, 2) array_like
        Increment of the tangential displacement of the flat relative to the rubber (mm).
    state : (n, 3) array_like
        State at the start of the step, ``[ft_x, ft_y, R]``; never modified.
    params : SubloadingParams or dict
    tangent : bool
        Whether to compute the consistent tangent.

    Returns
    -------
    fn : (n,) ndarray
        Normal contact stress (MPa, compressive ≥ 0).
    ft : (n, 2) ndarray
        Friction stress on the rubber (MPa).
    C : (n, 3, 3) ndarray or None
        ``∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)`` (MPa/mm); None when ``tangent=False``.
    new_state : (n, 3) ndarray

    Notes
    -----
    See the module docstring for the return mapping and the tangent derivation.
    """
    prm = _as_params(params)
    p, du, state = _prepare(p, du, state)
    if tangent:
        return update_kernel(p, du, state, prm.array(), prm.code)
    fn, ft, ns = update_kernel_notangent(p, du, state, prm.array(), prm.code)
    return fn, ft, None, ns


def closed_form_u(R, fn, params):
    """Sliding displacement ``u`` at which the continuous-time law reaches ``R`` (closed form).

    Constant ``fn > 0``, monotone sliding in one direction from the virgin state.  From
    ``T dR = d|ft| = αt (du − dλ)`` and ``dλ = dR/U(R)``:

    * cot: ``u(R) = T R/αt − (2/(π r)) ln cos(π R/2)``; for ``αt → ∞``,
      ``cos(π R/2) = exp(−π r u/2)``.
    * log: ``u(R) = T R/αt − Ei(ln R)/r`` (``Ei`` the exponential integral;
      ``−Ei(ln R) = ∫₀ᴿ dx/(−ln x)``).

    Parameters
    ----------
    R : array_like
        Normal-sliding ratio(s) in [0, 1).
    fn : float
        Normal stress (MPa).
    params : SubloadingParams or dict

    Returns
    -------
    numpy.ndarray
        ``u`` (mm), same shape as ``R``.
    """
    prm = _as_params(params)
    R = np.asarray(R, dtype=np.float64)
    T = float(prm.strength(fn))
    return T * R / prm.alpha_t + plastic_slip(R, prm.evolution) / prm.r


def plastic_slip(R, evolution="cot"):
    """``r λ(R)``: the plastic sliding needed to reach ``R`` from 0, times ``r``.

    ``λ(R) = ∫₀ᴿ dR'/U(R')``; ``r λ = −(2/π) ln cos(π R/2)`` (cot) or ``−Ei(ln R)`` (log).

    Parameters
    ----------
    R : array_like
        In [0, 1).
    evolution : {"cot", "log"}

    Returns
    -------
    numpy.ndarray
        Dimensionless, same shape as ``R``.
    """
    from scipy.special import expi

    R = np.asarray(R, dtype=np.float64)
    if evolution == "cot":
        return -(2.0 / math.pi) * np.log(np.cos(_HALF_PI * R))
    if evolution == "log":
        pos = R > 0.0
        return np.where(pos, -expi(np.log(np.where(pos, R, 0.5))), 0.0)
    raise ValueError(f"evolution must be one of {', '.join(EVOLUTION)}, got {evolution!r}")


def closed_form_R_rigid(u, r):
    """``R(u)`` of the cot law for ``αt → ∞``, constant fn, monotone u: spec §2's closed form.

    ``cos(π R/2) = exp(−π r u/2)``, i.e. ``R = (2/π) arccos(exp(−π r u/2))``.

    Parameters
    ----------
    u : array_like
        Sliding displacement from the virgin state (mm), ≥ 0.
    r : float
        Microscopic-sliding parameter (1/mm).

    Returns
    -------
    numpy.ndarray
    """
    u = np.asarray(u, dtype=np.float64)
    return (2.0 / math.pi) * np.arccos(np.exp(-_HALF_PI * r * u))


__all__ = ["SubloadingParams", "EVOLUTION", "update", "update_kernel",
           "update_kernel_notangent", "closed_form_u", "closed_form_R_rigid", "plastic_slip"]
