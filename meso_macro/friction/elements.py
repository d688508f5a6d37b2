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
def element(st, j, k, kp, c, cp, dux, duy, an, Ci, tangent):
    """Element ``j`` of a parallel slip system: trial, check, radial return, in place.

    ``st[3 + 2j : 5 + 2j]`` holds its force ``q_j`` (read, overwritten); ``k, c`` its
    stiffness and capacity at the new ``fn``, ``kp, cp`` their ``fn``-derivatives; ``Ci``
    (3, 3) accumulates its tangent (module docstring) when ``tangent``.  Returns ``q_j``.
    """
    qx = st[3 + 2 * j] + k * dux
    qy = st[4 + 2 * j] + k * duy
    s = math.hypot(qx, qy)
    if s <= c:
        if tangent:
            Ci[0, 0] += k
            Ci[1, 1] += k
            Ci[0, 2] += an * kp * dux
            Ci[1, 2] += an * kp * duy
    else:
        nx = qx / s
        ny = qy / s
        g = c / s
        if tangent:
            Ci[0, 0] += g * k * (1.0 - nx * nx)
            Ci[1, 1] += g * k * (1.0 - ny * ny)
            Ci[0, 1] -= g * k * nx * ny
            Ci[1, 0] -= g * k * nx * ny
            nv = nx * kp * dux + ny * kp * duy
            Ci[0, 2] += an * (cp * nx + g * (kp * dux - nv * nx))
            Ci[1, 2] += an * (cp * ny + g * (kp * duy - nv * ny))
        qx *= g
        qy *= g
    st[3 + 2 * j] = qx
    st[4 + 2 * j] = qy
    return qx, qy
