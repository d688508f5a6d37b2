r"""Subloading-friction law, rate dependence off: return mapping and tangent (docs/model.md §2.2).

The law, for one contact point with normal penetration ``p`` of the rubber into the flat and
tangential displacement ``u`` of the flat relative to the rubber (2-vector)::

    fn   = αn p                    p > 0;  otherwise open: fn = 0, ft = 0, R = 0
    dft  = αt(fn) (du − dup)       elastic tangential part
    dup  = dλ t, t = ft/|ft|, dλ ≥ 0
    |ft| = R T(fn)                 normal-sliding (subloading) surface
    dR   = U(R) dλ,  U(R) = r cot(π R/2)   ("cot", default)  or  U(R) = −r ln R  ("log")

with a choice of pressure-dependence forms (:data:`SLIDING`, :data:`STIFFNESS`):

* sliding ``"exp"`` (the paper's): ``T = τ Sr(fn)``, ``Sr = 1 − exp(−b fn)``;
  ``"table"``: ``T`` the monotone C¹ PCHIP interpolant of values ``T_l`` at levels ``fn_l``
  (:mod:`meso_macro.friction.tables`), extrapolated below ``fn_1`` and above ``fn_L`` by the
  power law tangent in log–log coordinates at the end level (C¹, → 0 as fn → 0);
* stiffness ``"constant"``: ``αt``; ``"table"``: ``αt(fn)`` the PCHIP interpolant of values
  ``αt_l`` at the same levels (same extrapolation).  ``αt`` is hypoelastic: an increment
  uses the stiffness at the end of the step, ``ft* = ft_n + αt(fn) Δu`` (as the mesoscale
  asperity law, ``q* = q + k_i(δ) Δu``).

Units: p, u, λ in mm; fn, ft, T, τ in MPa; αn, αt in MPa/mm; b in 1/MPa; r in 1/mm.

Everything here is vectorised over ``n`` points and compiled with numba.  The public entry
points are :func:`update` (Python, checks shapes) and the jitted kernels :func:`kernel`
``(tangent)`` (one kernel, the tangent a compile-time flag; callable from other numba code).
The state layout is :mod:`meso_macro.friction.state`: ``(n, 3) = [ft_x, ft_y, R]``.

Notes
-----
**Trial.**  ``fn = αn max(p, 0)``; ``T, T' = T(fn), dT/dfn`` (exp: ``T = −τ expm1(−b fn)``,
exact for tiny ``b fn``); ``a, a' = αt(fn), dαt/dfn``; ``ft* = ft_n + a Δu``, ``s = |ft*|``,
``R* = s / T``.

**Check.**  ``s ≤ R_n T`` (i.e. ``R* ≤ R_n``): elastic, ``ft = ft*``, ``R = R*``.  The check
uses the stored ``R_n``, so a drop of ``fn`` at fixed ``ft`` (``R* > R_n``) is plastic, a rise
is elastic.  ``p ≤ 0``: open, everything zero (next contact starts from the virgin state).

**Correct.**  Backward Euler on ``dR = U dλ`` with radial return ``ft = R T ft*/s``:
``|ft| = s − a Δλ = R T`` gives ``Δλ = (s − R T)/a`` and the scalar equation

    h(R) = R − R_n − U(R) (s − R T) / a = 0,     R ∈ [R_n, min(1, R*)].

``h(R_n) < 0`` (as ``R* > R_n``), ``h(min(1, R*)) > 0`` (``U(1) = 0``; ``g = s − RT = 0`` at
``R*``): bracketed.  With ``g = s − R T ≥ 0``, ``U > 0``, ``U' < 0``, ``U'' > 0`` one finds
``h' = 1 − U' g/a + U T/a > 0`` and ``h'' = −(U'' g − 2 T U')/a < 0``: ``h`` is increasing
and concave, so Newton's iterates are monotone once left of the root (the tangent lies above
``h``).  We start at the upper end, and any step leaving the current bracket is replaced by
bisection.  ``U(0) = ∞`` is handled analytically: Newton's ratio ``h/h'`` is evaluated with
numerator and denominator multiplied by ``w(R) = sin²(πR/2)`` (cot) or ``w(R) = R`` (log),
which makes both finite on the closed interval ``[0, 1]``:

    cot:  w h  = S²(R − R_n) − κ S C g,        w h' = S² + κ (π/2) g + κ S C T
    log:  w h  = R(R − R_n) − κ R L g,         w h' = R + κ g + κ R L T

with ``S = sin(πR/2)``, ``C = cos(πR/2)`` (evaluated through ``1 − R`` for ``R > 1/2``),
``L = −ln R``, ``κ = r/a``.  So ``R_n = 0`` (first contact, re-contact) needs no special
case, and ``R_n = 1`` gives ``R = 1`` (steady sliding, ``U(1) = 0``).

**Tangent.**  The 3×3 consistent tangent ``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)``.  With
``n = ft*/s``, ``∂s/∂Δu = a nᵀ``, ``∂n/∂Δu = (a/s)(I − n nᵀ)``, implicit differentiation of
``h(R; s, T, a) = 0`` gives

    ∂R/∂s = U/(a h'),    ∂R/∂T = −U R/(a h'),    ∂R/∂a = −U g/(a² h'),

and with ``q = T U/(a h')`` (dimensionless, in [0, 1]: 1 as R → 0, 0 at R = 1; evaluated
with the weights ``w``), ``m = R T`` and ``v = a' Δu = ∂ft*/∂fn``:

    ∂ft/∂Δu = a [ q n nᵀ + (m/s)(I − n nᵀ) ]
    ∂ft/∂p  = αn [ (q n·v + R T' (1 − q) − q g a'/a) n + (m/s)(I − n nᵀ) v ]
    ∂fn/∂Δu = 0,    ∂fn/∂p = αn.

Elastic: ``∂ft/∂Δu = a I``, ``∂ft/∂p = αn a' Δu``.  Open: ``C = 0``.  Zero strength
(``T = 0`` or ``a = 0``): ``ft = 0``, only ``∂fn/∂p``.  ``C`` is not symmetric.  The ``a'``
terms vanish for the constant stiffness, which gives back the paper-form tangent.  In the
limit ``r → ∞``, ``b → 0``, ``τ b = μ`` (exp, constant) the law and its tangent become
Coulomb's (:mod:`meso_macro.friction.coulomb`).

**Limitation of the one-step check.**  The check compares the end of the step with ``R_n``
only.  An increment against ``ft_n`` with ``a |Δu| > 2 R_n T`` (the trial stress passes
through ``ft = 0`` and comes out beyond the surface on the other side) is therefore corrected
as one plastic step from ``R_n``, while the continuous law would first unload elastically to
``R = 0`` and then reload.  The discrepancy is confined to such reversal steps (longer than
``2 R_n T/a``, at most two elastic slip lengths) and vanishes as the step is refined; FE steps
that reverse the sliding should be cut back accordingly.

**Closed forms** (constant fn, monotone u from the virgin state, continuous time; any form,
with ``T = T(fn)``, ``a = αt(fn)``): ``u(R) = T R/a − (2/(π r)) ln cos(πR/2)`` (cot) and
``u(R) = T R/a − Ei(ln R)/r`` (log); for ``a → ∞`` the cot form is
``cos(πR/2) = exp(−π r u/2)``.  See :func:`closed_form_u`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import state as _st
from . import asperity as _asp
from . import iwan as _iw
from . import tables as _tab
from .closed_forms import closed_form_R_rigid, closed_form_u, plastic_slip
from .params import (EVOLUTION, SLIDING, STIFFNESS, TAB_AT, TAB_T,  # noqa: F401
                     SubloadingParams, _as_params)

_HALF_PI = 0.5 * math.pi
_MAX_ITER = 200


# ----------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _weighted(x, Rn, s, T, kappa, evo):
    """``(w h, w h', w U T/a, |a| + |b|)`` at ``R = x`` with ``w h = a − b`` (Notes)."""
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
    """Root ``R`` of ``h`` on ``[R_n, min(1, s/T)]`` and ``q = T U/(a h')`` there.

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
def _forms(fn, prm, codes, tab):
    """``(T, T', a, a')`` at ``fn > 0``: sliding stress, stiffness and their fn-slopes."""
    if codes[1] == 0:
        T = -prm[2] * math.expm1(-prm[3] * fn)
        Tp = prm[2] * prm[3] * math.exp(-prm[3] * fn)
    else:
        T, Tp = _tab.hermite(tab, TAB_T, fn)
    if codes[2] == 0:
        return T, Tp, prm[1], 0.0
    a, ap = _tab.hermite(tab, TAB_AT, fn)
    return T, Tp, a, ap


@njit(cache=True, inline="always")
def _point(p, dux, duy, ftx, fty, Rn, prm, codes, tab):
    """One point: ``(fn, ft_x, ft_y, R, kind, nx, ny, q, T, T', a, a', s)``.

    kind: 0 open, 1 elastic, 2 plastic, 3 zero strength (``T = 0`` or ``a = 0``).
    """
    if not (p > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    fn = prm[0] * p
    T, Tp, at, atp = _forms(fn, prm, codes, tab)
    if Rn < 0.0:
        Rn = 0.0
    elif Rn > 1.0:
        Rn = 1.0
    sx = ftx + at * dux
    sy = fty + at * duy
    s = math.hypot(sx, sy)
    if not (T > 0.0 and at > 0.0):
        Rz = 1.0 if s > 0.0 else 0.0
        return fn, 0.0, 0.0, Rz, 3, 0.0, 0.0, 0.0, T, Tp, at, atp, s
    if s <= Rn * T:
        return fn, sx, sy, s / T, 1, 0.0, 0.0, 0.0, T, Tp, at, atp, s
    nx = sx / s
    ny = sy / s
    R, q = _solve_R(Rn, s, T, prm[4] / at, codes[0])
    m = R * T
    return fn, m * nx, m * ny, R, 2, nx, ny, q, T, Tp, at, atp, s


@njit(cache=True, inline="always")
def _tangent(Ci, kind, an, dux, duy, R, nx, ny, q, T, Tp, at, atp, s):
    """Write the 3×3 consistent tangent of one point into ``Ci`` (zeros on entry; Notes)."""
    Ci[2, 2] = an
    if kind == 1:
        Ci[0, 0] = at
        Ci[1, 1] = at
        Ci[0, 2] = an * atp * dux
        Ci[1, 2] = an * atp * duy
    elif kind == 2:
        a = at * q
        cm = R * T / s
        c = at * cm
        Ci[0, 0] = a * nx * nx + c * (1.0 - nx * nx)
        Ci[1, 1] = a * ny * ny + c * (1.0 - ny * ny)
        off = (a - c) * nx * ny
        Ci[0, 1] = off
        Ci[1, 0] = off
        vx = atp * dux
        vy = atp * duy
        nv = nx * vx + ny * vy
        dm = q * nv + R * Tp * (1.0 - q) - q * (s - R * T) * atp / at
        Ci[0, 2] = an * (dm * nx + cm * (vx - nv * nx))
        Ci[1, 2] = an * (dm * ny + cm * (vy - nv * ny))


@njit(cache=True, inline="always")
def kernel_outputs(n, tangent):
    """The arrays a friction kernel returns for ``n`` points: ``fn`` (n,), ``ft`` (n, 2), the
    tangents ``C`` (n, 3, 3), or (0, 3, 3) without ``tangent``, zeros, and ``ns`` (n, 3)."""
    return (np.empty(n), np.empty((n, 2)), np.zeros((n if tangent else 0, 3, 3)),
            np.empty((n, 3)))


@njit(cache=True, inline="always")
def store_point(i, f, fx, fy, R, fn, ft, ns):
    """Point ``i``'s result into a kernel's outputs: ``fn[i] = f``, ``ft[i] = ns[i, :2] =
    (fx, fy)``, ``ns[i, 2] = R`` (the new state: friction stress and ratio)."""
    fn[i] = f
    ft[i, 0] = fx
    ft[i, 1] = fy
    ns[i, 0] = fx
    ns[i, 1] = fy
    ns[i, 2] = R


@njit(cache=True)
def _iwan_points(p, du, state, prm, codes, tab, el, fn, ft, C, ns, tangent):
    """``memory="iwan"`` / ``"asperity"``: every point through
    :func:`meso_macro.friction.iwan.point` / :func:`meso_macro.friction.asperity.point`."""
    Cd = np.zeros((3, 3))
    for i in range(p.shape[0]):
        T = Tp = at = atp = 0.0
        if p[i] > 0.0:
            T, Tp, at, atp = _forms(prm[0] * p[i], prm, codes, tab)
        if codes[3] == 2:
            fn[i] = _asp.point(p[i], du[i, 0], du[i, 1], state[i], ns[i], prm[0], T, Tp, el,
                               C[i] if tangent else Cd, tangent)
        else:
            fn[i] = _iw.point(p[i], du[i, 0], du[i, 1], state[i], ns[i], prm[0], T, Tp, at,
                              atp, el, C[i] if tangent else Cd, tangent)
        ft[i, 0] = ns[i, 0]
        ft[i, 1] = ns[i, 1]


@njit(cache=True, inline="always")
def _update(p, du, state, prm, codes, tab, el, tangent):
    """The vectorised return mapping over ``n`` points (see :func:`kernel`)."""
    n = p.shape[0]
    fn, ft, C, ns = kernel_outputs(n, tangent)
    if codes[3] != 0:
        ns = np.empty((n, state.shape[1]))
        _iwan_points(p, du, state, prm, codes, tab, el, fn, ft, C, ns, tangent)
        return fn, ft, C, ns
    for i in range(n):
        f, fx, fy, R, kind, nx, ny, q, T, Tp, at, atp, s = _point(
            p[i], du[i, 0], du[i, 1], state[i, 0], state[i, 1], state[i, 2],
            prm, codes, tab)
        store_point(i, f, fx, fy, R, fn, ft, ns)
        if tangent and kind != 0:
            _tangent(C[i], kind, prm[0], du[i, 0], du[i, 1], R, nx, ny, q, T, Tp, at,
                     atp, s)
    return fn, ft, C, ns


# Two module-level kernels, not two closures of one function: numba keeps one cache index
# per function, so closures would share one index, and two processes compiling them at the
# same time (``make paper -j2`` on a cold cache) could leave the index pointing at the
# other variant's machine code.
@njit(cache=True)
def _update_with_tangent(p, du, state, prm, codes, tab, el):
    """The return mapping with the consistent tangent ``C`` (n, 3, 3)."""
    return _update(p, du, state, prm, codes, tab, el, True)


@njit(cache=True)
def _update_without_tangent(p, du, state, prm, codes, tab, el):
    """The return mapping without the tangent (``C`` is (0, 3, 3))."""
    return _update(p, du, state, prm, codes, tab, el, False)


_KERNELS = {True: _update_with_tangent, False: _update_without_tangent}


def kernel(tangent: bool = True):
    """The jitted return mapping ``k(p, du, state, prm, codes, tab) -> (fn, ft, C, state)``.

    Parameters
    ----------
    tangent : bool
        Compile the consistent tangent in (``C`` is ``(n, 3, 3)``) or out (``C`` is
        ``(0, 3, 3)``): one kernel, the flag a compile-time constant.

    Returns
    -------
    numba dispatcher
        Arguments: ``p (n,)`` penetration (mm), ``du (n, 2)`` increment of ``u`` (mm),
        ``state (n, 3)`` ``[ft_x, ft_y, R]`` (not modified), then
        :meth:`SubloadingParams.kernel_args`: ``prm (5,) = [αn, αt, τ, b, r]``,
        ``codes (3,) = [evolution, sliding, stiffness]``, ``tab (K, 5)``.  Returns ``fn (n,)``,
        ``ft (n, 2)``, ``C`` = ``∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)`` and the new state
        ``(n, 3)``; all float64 C-contiguous.
    """
    return _KERNELS[bool(tangent)]


#: The kernel with the tangent (kept name).
update_kernel = _KERNELS[True]


# ----------------------------------------------------------------------------- Python API
def _prepare(p, du, state, n_state=3):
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
    state = _st.as_state(state, n, n_state)
    return p, du, state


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
    p, du, state = _prepare(p, du, state, prm.n_state)
    fn, ft, C, ns = kernel(tangent)(p, du, state, *prm.kernel_args())
    return fn, ft, (C if tangent else None), ns


__all__ = ["SubloadingParams", "EVOLUTION", "SLIDING", "STIFFNESS", "update", "kernel",
           "update_kernel", "closed_form_u", "closed_form_R_rigid", "plastic_slip"]
