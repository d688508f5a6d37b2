r"""Masing memory for the subloading law: its skeleton as parallel slip elements.

docs/model.md §7.

The mesoscale is an Iwan system: asperities ``i`` with springs ``k_i`` and sliders
``c_i = τ A_i`` in parallel, each with its own 2-D radial return.  Such a system unloads along
Masing's doubled virgin curve with memory of its reversal points and turns its force with the
distribution of rates ``k_i/c_i``; the subloading law (one surface, one ``R``) does neither.
``memory: iwan`` keeps the subloading law's monotone curve as the *skeleton* and carries it
by ``M`` parallel elastic–perfectly-plastic elements, so that every history follows the
Iwan/Masing rules of the mesoscale:

    ft = Σ_j q_j,    q_j* = q_j + w_j(fn) αt(fn) Δu,    |q_j| ≤ f_j(fn) T(fn)  (radial return)

with ``Σ_j w_j = Σ_j f_j = 1`` (initial stiffness ``αt``, full sliding ``T``).  The fractions
come from the skeleton ``F(u) = T R(u)`` (the closed form ``u(R)`` of
:mod:`meso_macro.friction.closed_forms`) at each level: nodes ``(y_j, F_j)`` at
``R_j`` (:data:`R_NODES`), the piecewise-linear interpolant through them has slopes
``s_j`` on ``(y_{j−1}, y_j)``, ``s_{M+1} = 0``, and element ``j`` yields at ``y_j`` with
stiffness ``k_j = s_j − s_{j+1}``: ``w_j = k_j / Σ k`` (so the initial stiffness is ``αt``;
the yields scale by ``s_1/αt``, the first secant over ``αt``) and ``f_j = k_j y_j / T``.
Between levels ``w_j, f_j`` are linear in ``fn``
(constant beyond the ends), which keeps both sums 1.

State: ``[ft_x, ft_y, R, q_1x, q_1y, …, q_Mx, q_My]`` (3 + 2M), ``R = |ft|/T``.

Tangent (``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)``), summed over the elements with
``k_j = w_j αt``, ``c_j = f_j T``, ``k_j' = w_j' αt + w_j αt'``, ``c_j' = f_j' T + f_j T'``:
stick ``∂q/∂Δu = k_j I``, ``∂q/∂fn = k_j' Δu``; slide (``s = |q*| > c_j``, ``n = q*/s``)
``∂q/∂Δu = (c_j/s) k_j (I − n nᵀ)``, ``∂q/∂fn = c_j' n + (c_j/s)(I − n nᵀ) k_j' Δu``;
``∂/∂p = αn ∂/∂fn``; ``∂fn/∂p = αn``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.interpolate import PchipInterpolator

from .closed_forms import plastic_slip
from .elements import commit, commit_turning, element, release, turning_element
from .params import element_table  # noqa: F401  (the table layout lives with the parameters)

#: Elements of the default discretisation.
N_ELEMENTS = 16
#: Skeleton values ``R_j`` at the element yields: denser toward both ends (j = 1..M−1),
#: the last element closing full sliding at ``R = R_LAST``.
R_LAST = 0.999


def r_nodes(m: int) -> np.ndarray:
    """``R_j``, j = 1..m: ``(1 − cos(π j/m))/2`` for ``j < m`` (Chebyshev-like), then
    ``R_LAST``."""
    j = np.arange(1, m)
    return np.r_[0.5 * (1.0 - np.cos(np.pi * j / m)), R_LAST]


def fractions(T: float, alpha_t: float, r: float, evolution: str = "cot",
              m: int = N_ELEMENTS) -> tuple[np.ndarray, np.ndarray]:
    """``(w, f)`` (m,) of the subloading skeleton at one level (module Notes).

    Parameters
    ----------
    T, alpha_t, r : float
        ``T(fn)`` (MPa), ``αt(fn)`` (MPa/mm), ``r`` (1/mm) at the level.
    evolution : {"cot", "log"}
    m : int

    Returns
    -------
    w, f : ndarray, shape (m,)
        Stiffness and capacity fractions, each summing to 1; ``f_j`` increasing with the
        yield displacement ``y_j``.
    """
    R = r_nodes(int(m))
    return node_fractions(T, R, T * R / alpha_t + plastic_slip(R, evolution) / r)


#: Smallest element stiffness of ``memory: curve``, relative to the largest: no element is
#: exactly absent, so that the fractions interpolated between two knots stay > 0.
K_FLOOR = 1e-9


def node_fractions(T: float, R, y, floor: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(w, f)`` (m,) of the skeleton through the nodes ``(y_j, T R_j)`` closed by ``T``
    at ``y_m`` (module Notes): slopes ``s_j`` of the interpolant,
    ``k_j = max(s_j − s_{j+1}, floor · max k)``, ``w = k/Σk``, ``f = k y/Σ k y``.  ``y`` (m,)
    strictly increasing, mm."""
    F = T * np.r_[np.asarray(R, np.float64)[:-1], 1.0]
    y = np.asarray(y, np.float64)
    s = np.diff(np.r_[0.0, F]) / np.diff(np.r_[0.0, y])
    k = s - np.r_[s[1:], 0.0]
    k = np.maximum(k, float(floor) * max(float(k.max()), 0.0))
    return k / k.sum(), k * y / np.sum(k * y)


def curve_fractions(u, ft, T: float, alpha_t: float, r: float, evolution: str = "cot",
                    m: int = N_ELEMENTS) -> tuple[np.ndarray, np.ndarray]:
    r"""``(w, f)`` (m,) of the skeleton of one level taken from a measured monotone curve
    (``memory: curve``, docs/model.md §7), the law's ``T`` and ``αt`` at the level.

    Parameters
    ----------
    u : (M_u,) mm, from 0, increasing.
    ft : (M_u,) MPa, the mesoscale's mean curve at the level (``ft[0] = 0``).
    T, alpha_t : float
        The law's ``T(fn)`` (MPa) and ``αt(fn)`` (MPa/mm) at the level.
    r : float
        The fitted ``r`` (1/mm): the tail beyond the curve's last value.
    evolution : {"cot", "log"}
    m : int

    Returns
    -------
    w, f : ndarray, shape (m,)
        As :func:`fractions`, each summing to 1.

    Notes
    -----
    The subloading skeleton is ``u(R) = T R/αt + λ(R)/r``; here its plastic part is the
    curve's own, ``p(g) = u − T g/αt`` at the points ``g = ft/T`` (both made non-decreasing
    by their running maxima, ``g ≤ 1``, ``p ≥ 0``):

        y_j = T R_j/αt + p(R_j),    p(R) = p_1 (R/g_1)²                for R < g_1,
                                    p(R) PCHIP through the points      for g_1 ≤ R ≤ g_end,
                                    p_end + (λ(R) − λ(g_end)) r⁻¹       for R > g_end,

    at the nodes ``R_j`` of :func:`r_nodes`: the initial stiffness is ``αt``, the element
    law's monotone curve passes through the measured one wherever the nodes fall (the PCHIP,
    monotone with continuous slopes, keeps the fractions ``f_j`` smooth in ``j``, so that
    their interpolation between the levels does not move one element's capacity by much more
    than its neighbours': linear interpolation of ``p`` puts the slope changes at the points
    and the capacity into the elements whose nodes straddle one), and a
    curve that has not reached ``T`` by ``u_max`` is continued by the fitted law's tail
    (``λ`` of :func:`~meso_macro.friction.closed_forms.plastic_slip`).  Then
    :func:`node_fractions` with the floor :data:`K_FLOOR`.
    """
    u = np.asarray(u, np.float64)
    g = np.minimum(np.maximum.accumulate(np.maximum(np.asarray(ft, np.float64) / T, 0.0)),
                   1.0)
    p = np.maximum.accumulate(np.maximum(u - T * g / alpha_t, 0.0))
    keep = np.r_[True, np.diff(g) > 0.0]
    gk, pk = g[keep], p[keep]
    R = r_nodes(int(m))
    if gk.size < 2:              # no rise on the path: the fitted law's skeleton
        return fractions(T, alpha_t, r, evolution, m)
    g1, p1, ge, pe = gk[1], pk[1], gk[-1], pk[-1]
    tail = pe + (plastic_slip(np.clip(R, ge, R_LAST), evolution)
                 - plastic_slip(min(ge, R_LAST), evolution)) / r
    mid = PchipInterpolator(gk, pk)(np.clip(R, gk[0], ge))
    pR = np.where(R < g1, p1 * (R / g1) ** 2, np.where(R <= ge, mid, tail))
    return node_fractions(T, R, T * R / alpha_t + pR, K_FLOOR)


@njit(cache=True, inline="always")
def _lerp(el, col, fn):
    """``(value, slope)`` of column ``col`` of ``el`` at ``fn``, linear between knots, constant
    beyond the ends."""
    L = el.shape[0]
    if L == 1 or fn <= el[0, 0]:
        return el[0, col], 0.0
    if fn >= el[L - 1, 0]:
        return el[L - 1, col], 0.0
    i = 0
    while el[i + 1, 0] < fn:
        i += 1
    h = el[i + 1, 0] - el[i, 0]
    d = (el[i + 1, col] - el[i, col]) / h
    return el[i, col] + d * (fn - el[i, 0]), d


@njit(cache=True, inline="always")
def _stiffness_capacity(el, j, m, fn, T, Tp, at, atp):
    """``(k, k', c, c')`` of element ``j`` at ``fn``: ``k = w_j αt``, ``c = f_j T`` and their
    ``fn``-slopes from the table ``el`` (module Notes); an element absent at both knots has
    ``c = 0`` (no round-off below 0)."""
    w, wp = _lerp(el, 1 + j, fn)
    f, fp = _lerp(el, 1 + m + j, fn)
    if f <= 0.0:
        f, fp = 0.0, 0.0
    return w * at, wp * at + w * atp, f * T, fp * T + f * Tp


@njit(cache=True)
def point(p, dux, duy, so, sn, an, T, Tp, at, atp, el, Ci, tangent):
    """One point of the element law: state ``so`` (3 + 2M,) read, the new one written to
    ``sn`` (3 + 2M,), which may be ``so`` itself (each value read before it is written).

    ``Ci`` (3, 3) receives the tangent when ``tangent`` (zeros on entry).  Returns ``fn``.
    ``p <= 0`` (open) or ``T = 0``/``αt = 0`` (no strength): every force released.
    """
    m = (el.shape[1] - 1) // 2
    if not (p > 0.0) or not (T > 0.0 and at > 0.0):
        return release(sn, p, an, Ci, tangent)
    if el.shape[1] == 2 + 2 * m:     # a turning column after f: memory curve's rules
        return _turning_point(p, dux, duy, so, sn, an, T, Tp, at, atp, el, Ci, tangent, m)
    fx = 0.0
    fy = 0.0
    acc = (0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(m):
        k, kp, c, cp = _stiffness_capacity(el, j, m, an * p, T, Tp, at, atp)
        qx, qy, acc = element(so, sn, j, k, kp, c, cp, dux, duy, an, acc, tangent)
        fx += qx
        fy += qy
    return commit(sn, fx, fy, T, an, p, Ci, acc, tangent)


@njit(cache=True)
def _turning_point(p, dux, duy, so, sn, an, T, Tp, at, atp, el, Ci, tangent, m):
    """:func:`point` with the turning column ``φ`` (the table's last) of ``memory: curve``:
    every element by :func:`~.elements.turning_element`, with the release
    ``λ = min(T/T_old, 1)``, ``T_old = |ft_old|/R_old`` (the state's own strength: ``R =
    |ft|/T`` and ``|ft| ≤ Σ c_j = T``; no release from ``R_old = 0``)."""
    phi, phip = _lerp(el, 1 + 2 * m, an * p)
    lam = 1.0
    dlam = 0.0
    if so[2] > 0.0:
        t_old = math.hypot(so[0], so[1]) / so[2]
        if T < t_old:
            lam = T / t_old
            dlam = Tp / t_old
    fx = 0.0
    fy = 0.0
    acc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(m):
        k, kp, c, cp = _stiffness_capacity(el, j, m, an * p, T, Tp, at, atp)
        qx, qy, acc = turning_element(so, sn, j, k, kp, c, cp, phi, phip, lam, dlam, dux, duy,
                                      an, acc, tangent)
        fx += qx
        fy += qy
    return commit_turning(sn, fx, fy, T, an, p, Ci, acc, tangent)
