r"""Asperity memory of the macro law: height groups that follow the asperities' laws.

docs/model.md §7.

The mesoscale's asperity ``i`` at the flat's position ``d`` has the capacity
``c_i = τπβ (z_i − d)₊`` and the stiffness ``k_i = 8G* sqrt(β (z_i − d)₊)`` (§1.2): when
``fn`` and with it ``d`` change, every capacity moves by the same ``τπβ Δd``, an asperity
leaving contact drops its force and one entering starts unloaded.  ``memory: asperity``
carries the law by ``M`` *height groups* ``j`` (a quadrature of the height distribution,
identified from the NFT's monotone curves by :mod:`meso_macro.fit.asperity_fit`) that obey
those very laws:

    e(fn) = z_top − d(fn)            compression of the highest group (PCHIP of e_l at fn_l)
    δ_j = e(fn) − h_j                h_j = z_top − z_j ≥ 0
    c_j = s(fn) C_j δ_j₊,   k_j = s_k(fn) C_j sqrt(δ_j₊)/γ,   γ = πτ sqrt(β)/(8G*)
    s(fn) = T(fn) / Σ_j C_j δ_j₊              (full sliding carries the fitted T(fn) exactly)
    s_k(fn) = kt(fn) / Σ_j C_j sqrt(δ_j₊)/γ   (the initial stiffness is the NFT's kt(fn))
    q_j* = q_j + k_j Δu,  |q_j| ≤ c_j (radial return),  q_j = 0 for δ_j ≤ 0,   ft = Σ_j q_j

``kt(fn)`` is the PCHIP of the NFT's ``kt_l`` (power-law tangent beyond).  With
``s = s_k = 1`` and the groups the asperities themselves (``C_j = τπβ/Aa``) this is the
incremental kernel of §1.5 at the flat position ``d(fn)``.  ``e`` is extrapolated beyond the
levels by the power law tangent in log–log coordinates (:mod:`meso_macro.friction.tables`),
so that ``e → 0`` as ``fn → 0``.

Kernel table ``el`` (1 + L + M, 5): row 0 ``[L, M, γ, 0, 0]``; rows ``1..L``
``[fn_l, e_l, e_l', kt_l, kt_l']`` (the PCHIP slopes); rows ``L+1..L+M``
``[h_j, C_j, 0, 0, 0]``.  State ``[ft_x, ft_y, R, q_1x, q_1y, …, q_Mx, q_My]`` (3 + 2M),
``R = |ft|/T``.

Tangent: with ``e'``, ``S = Σ_on C_j δ_j``, ``S' = e' Σ_on C_j``, ``s' = (T' − s S')/S``,
``S_k = Σ_on C_j sqrt(δ_j)/γ``, ``S_k' = e' Σ_on C_j/(2γ sqrt(δ_j))``,
``s_k' = (kt' − s_k S_k')/S_k``, ``c_j' = s' C_j δ_j + s C_j e'``,
``k_j' = s_k' C_j sqrt(δ_j)/γ + s_k C_j e'/(2γ sqrt(δ_j))``,
each element adds the terms of :func:`meso_macro.friction.elements.element`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import tables as _tab
from .elements import commit, element, release


def asperity_table(fn_levels, e_levels, kt_levels, h, C, gamma) -> np.ndarray:
    """The kernels' ``el`` of ``memory="asperity"`` (module Notes).

    Parameters
    ----------
    fn_levels : (L,) MPa, strictly increasing.
    e_levels : (L,) mm, > 0: compression of the highest group at the levels.
    kt_levels : (L,) MPa/mm, > 0: the NFT's tangential stiffness at the levels.
    h : (M,) mm, ≥ 0: depth of each group below the highest (``min h = 0``).
    C : (M,) MPa/mm, ≥ 0: capacity per unit compression of each group.
    gamma : float, mm^½: slip onset per square root of compression.

    Returns
    -------
    ndarray, shape (1 + L + M, 5)

    Notes
    -----
    The ``e`` and ``kt`` rows are one :func:`meso_macro.friction.tables.build_table` (shared
    knots ``fn_l``, Fritsch–Butland slopes), read by :func:`meso_macro.friction.tables.hermite`.
    """
    fn = np.asarray(fn_levels, np.float64)
    e = np.asarray(e_levels, np.float64)
    h = np.asarray(h, np.float64)
    C = np.asarray(C, np.float64)
    L, M = fn.size, h.size
    el = np.zeros((1 + L + M, 5))
    el[0, :3] = (L, M, float(gamma))
    el[1:1 + L] = _tab.build_table(fn, e, np.asarray(kt_levels, np.float64))
    el[1 + L:, 0] = h
    el[1 + L:, 1] = C
    return np.ascontiguousarray(el)


@njit(cache=True)
def point(p, dux, duy, so, sn, an, T, Tp, el, Ci, tangent):
    """One point of the asperity-memory law: state ``so`` (3 + 2M,) read, the new one written
    to ``sn`` (3 + 2M,), which may be ``so`` itself (each value read before it is written).

    ``T, Tp`` the fitted ``T(fn)`` and its slope at ``fn = αn p``; ``Ci`` (3, 3) receives the
    tangent when ``tangent`` (zeros on entry).  Returns ``fn``.  ``p <= 0`` (open) or
    ``T = 0``: every force released.

    Notes
    -----
    ``e, e'`` and ``kt, kt'`` from the table at ``fn``; the sums ``S, S_k`` over the groups in
    contact give ``s, s_k`` and their slopes; each group in contact then takes the trial /
    check / radial return of :func:`meso_macro.friction.elements.element` with its ``k_j, c_j`` and
    their ``fn``-slopes (module Notes), a group out of contact is released.
    """
    L = int(el[0, 0])
    M = int(el[0, 1])
    g = el[0, 2]
    if not (p > 0.0) or not (T > 0.0):
        return release(sn, p, an, Ci, tangent)
    tab = el[1:1 + L]
    e, ep = _tab.hermite(tab, 1, an * p)
    kt, ktp = _tab.hermite(tab, 3, an * p)
    S = 0.0
    Sc = 0.0
    Sk = 0.0
    Skp = 0.0
    rds = np.empty(M)
    for j in range(M):
        dl = e - el[1 + L + j, 0]
        if dl > 0.0:
            Cj = el[1 + L + j, 1]
            rd = math.sqrt(dl)
            rds[j] = rd
            S += Cj * dl
            Sc += Cj
            Sk += Cj * rd / g
            Skp += 0.5 * Cj * ep / (g * rd)
    if not (S > 0.0 and Sk > 0.0):
        return release(sn, p, an, Ci, tangent)
    s = T / S
    sp = (Tp - s * ep * Sc) / S
    sk = kt / Sk
    skp = (ktp - sk * Skp) / Sk
    fx = 0.0
    fy = 0.0
    acc = (0.0, 0.0, 0.0, 0.0, 0.0)
    for j in range(M):
        dl = e - el[1 + L + j, 0]
        if not (dl > 0.0):
            sn[3 + 2 * j] = 0.0
            sn[4 + 2 * j] = 0.0
            continue
        Cj = el[1 + L + j, 1]
        rd = rds[j]
        k = sk * Cj * rd / g
        kp = (skp * Cj * rd + 0.5 * sk * Cj * ep / rd) / g
        c = s * Cj * dl
        cp = sp * Cj * dl + s * Cj * ep
        qx, qy, acc = element(so, sn, j, k, kp, c, cp, dux, duy, an, acc, tangent)
        fx += qx
        fy += qy
    return commit(sn, fx, fy, T, an, p, Ci, acc, tangent)
