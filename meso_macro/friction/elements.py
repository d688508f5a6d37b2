r"""One slip element of a parallel (Iwan) system: trial, check, radial return and tangent.

docs/model.md §7.  Shared by the element laws of :mod:`meso_macro.friction.iwan` and
:mod:`meso_macro.friction.asperity`, which differ only in how an element's stiffness ``k``
and capacity ``c`` depend on ``fn``.

Element ``j`` with force ``q_j`` (2,): ``q* = q_j + k Δu``; stick ``|q*| ≤ c``; slide
``q_j = c q*/|q*|``.  Tangent contributions to ``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)``
(``k', c'`` the ``fn``-slopes, ``∂/∂p = αn ∂/∂fn``): stick ``∂q/∂Δu = k I``,
``∂q/∂fn = k' Δu``; slide (``s = |q*|``, ``n = q*/s``) ``∂q/∂Δu = (c/s) k (I − n nᵀ)``,
``∂q/∂fn = c' n + (c/s)(I − n nᵀ) k' Δu``.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def element(so, sn, j, k, kp, c, cp, dux, duy, an, acc, tangent):
    """Element ``j`` of a parallel slip system: trial, check, radial return, in place.

    ``so[3 + 2j : 5 + 2j]`` holds its force ``q_j`` (read), ``sn[3 + 2j : 5 + 2j]`` receives
    the new one (``sn`` may be ``so``: read before written); ``k, c`` its
    stiffness and capacity at the new ``fn``, ``kp, cp`` their ``fn``-derivatives; ``acc``
    the running sums ``(C_00, C_11, C_01, C_02, C_12)`` of the elements' tangents (module
    docstring; ``C_10 = C_01``), returned with this element's terms added when ``tangent``
    (unchanged otherwise).  Returns ``(q_jx, q_jy, acc)``.

    Notes
    -----
    The check ``|q*| ≤ c`` first tries ``|q*_x| + |q*_y| ≤ c`` (which implies it) and needs
    ``|q*|`` only when that fails.  The sums travel as scalars, not through the caller's
    ``(3, 3)`` array, so that they stay in registers across the loop over elements.
    """
    qx = so[3 + 2 * j] + k * dux
    qy = so[4 + 2 * j] + k * duy
    a00, a11, a01, a02, a12 = acc
    stick = abs(qx) + abs(qy) <= c
    s = 0.0
    if not stick:
        s = math.hypot(qx, qy)
        stick = s <= c
    if stick:
        if tangent:
            a00 += k
            a11 += k
            a02 += an * kp * dux
            a12 += an * kp * duy
    else:
        nx = qx / s
        ny = qy / s
        g = c / s
        if tangent:
            a00 += g * k * (1.0 - nx * nx)
            a11 += g * k * (1.0 - ny * ny)
            a01 -= g * k * nx * ny
            nv = nx * kp * dux + ny * kp * duy
            a02 += an * (cp * nx + g * (kp * dux - nv * nx))
            a12 += an * (cp * ny + g * (kp * duy - nv * ny))
        qx *= g
        qy *= g
    sn[3 + 2 * j] = qx
    sn[4 + 2 * j] = qy
    return qx, qy, (a00, a11, a01, a02, a12)


@njit(cache=True, inline="always")
def add_tangent(Ci, acc):
    """Add the elements' tangent sums ``acc = (C_00, C_11, C_01, C_02, C_12)`` of
    :func:`element` to ``Ci`` (3, 3) (``C_10 = C_01``)."""
    Ci[0, 0] += acc[0]
    Ci[1, 1] += acc[1]
    Ci[0, 1] += acc[2]
    Ci[1, 0] += acc[2]
    Ci[0, 2] += acc[3]
    Ci[1, 2] += acc[4]


@njit(cache=True, inline="always")
def release(sn, p, an, Ci, tangent):
    """Every force of a point released (open, or without strength): ``sn`` zeroed, ``Ci[2, 2]
    = αn`` when in contact and ``tangent``; returns ``fn`` (``αn p``, or 0 when open)."""
    for c in range(sn.shape[0]):
        sn[c] = 0.0
    if p > 0.0 and tangent:
        Ci[2, 2] = an
    return an * p if p > 0.0 else 0.0


@njit(cache=True, inline="always")
def commit(sn, fx, fy, T, an, p, Ci, acc, tangent):
    """A point's friction stress ``(fx, fy)`` (the sum of its elements' forces) and ``R =
    min(|ft|/T, 1)`` into ``sn[:3]``; with ``tangent`` the elements' sums ``acc``
    (:func:`add_tangent`) and ``Ci[2, 2] = αn`` into ``Ci``; returns ``fn = αn p``."""
    sn[0] = fx
    sn[1] = fy
    sn[2] = min(math.hypot(fx, fy) / T, 1.0)
    if tangent:
        add_tangent(Ci, acc)
        Ci[2, 2] = an
    return an * p
