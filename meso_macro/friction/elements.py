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
def _inside(qx, qy, c):
    """``(stick, s)``: whether the trial ``(qx, qy)`` lies in the circle of radius ``c``, by
    the cheap ``|q_x| + |q_y| ≤ c`` first (which implies it); ``s = |q*|`` when that fails,
    0 otherwise."""
    if abs(qx) + abs(qy) <= c:
        return True, 0.0
    s = math.hypot(qx, qy)
    return s <= c, s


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
    stick, s = _inside(qx, qy, c)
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


@njit(cache=True, inline="always")
def turning_element(so, sn, j, k, kp, c, cp, phi, phip, lam, dlam, dux, duy, an, acc,
                    tangent):
    r"""Element ``j`` of ``memory: curve``'s element law (docs/model.md §7): the area
    release and the turning rule.

    As :func:`element`, except that the old force ``q_j`` is first scaled by the release
    ``λ`` (``T_new/T_old`` when the strength falls, else 1: the element keeps the share of its
    force its remaining contact carries) to ``q_o = λ q_j``, and that the trial takes off a
    share of the increment across ``q_o``: with ``t = (−q_oy, q_ox)/|q_o|`` and
    ``ρ = min(|q_o|/c, 1)``,

        q* = q_o + k (Δu − φ ρ (Δu·t) t),

    then the same check and radial return.  An element at its capacity (``ρ = 1``) is
    ``(1 − φ)`` as stiff across its force as along it; an unloaded one turns as
    :func:`element`; a collinear increment (``Δu·t = 0``) at ``λ = 1`` is :func:`element`'s.
    ``phi, phip`` are ``φ`` at the new ``fn`` and its ``fn``-slope, ``lam, dlam`` the release
    and its ``fn``-slope.

    ``acc`` holds ``(C_00, C_11, C_01, C_10, C_02, C_12)``: the tangent is not symmetric.
    Returns ``(q_jx, q_jy, acc)``.

    Notes
    -----
    ``A = ∂q*/∂Δu = k (I − φρ t tᵀ)``, ``β = ∂q*/∂fn = λ' q_j + k' (Δu − φρ Δu_t t) −
    k (φ' ρ + φ ρ') Δu_t t`` with ``Δu_t = Δu·t`` and ``ρ' = λ'|q_j|/c − |q_o| c'/c²``
    below the capacity (0 at it).  Stick: ``∂q/∂Δu = A``, ``∂q/∂fn = β``.  Slide
    (``s = |q*|``, ``n = q*/s``, ``P = I − n nᵀ``): ``∂q/∂Δu = (c/s) P A``,
    ``∂q/∂fn = c' n + (c/s) P β``.  ``∂/∂p = αn ∂/∂fn``.
    """
    jx = so[3 + 2 * j]
    jy = so[4 + 2 * j]
    ox = lam * jx
    oy = lam * jy
    a = math.hypot(ox, oy)
    tx = 0.0
    ty = 0.0
    rho = 0.0
    drho = 0.0
    if a > 0.0 and c > 0.0:
        tx = -oy / a
        ty = ox / a
        if a < c:
            rho = a / c
            drho = dlam * math.hypot(jx, jy) / c - a * cp / (c * c)
        else:
            rho = 1.0
    e = phi * rho
    de = phip * rho + phi * drho
    ut = dux * tx + duy * ty
    vx = dux - e * ut * tx
    vy = duy - e * ut * ty
    qx = ox + k * vx
    qy = oy + k * vy
    a00, a11, a01, a10, a02, a12 = acc
    A00 = k * (1.0 - e * tx * tx)
    A11 = k * (1.0 - e * ty * ty)
    A01 = -k * e * tx * ty
    bx = dlam * jx + kp * vx - k * de * ut * tx
    by = dlam * jy + kp * vy - k * de * ut * ty
    stick, s = _inside(qx, qy, c)
    if stick:
        if tangent:
            a00 += A00
            a11 += A11
            a01 += A01
            a10 += A01
            a02 += an * bx
            a12 += an * by
    else:
        nx = qx / s
        ny = qy / s
        g = c / s
        if tangent:
            p00 = 1.0 - nx * nx
            p11 = 1.0 - ny * ny
            p01 = -nx * ny
            a00 += g * (p00 * A00 + p01 * A01)
            a01 += g * (p00 * A01 + p01 * A11)
            a10 += g * (p01 * A00 + p11 * A01)
            a11 += g * (p01 * A01 + p11 * A11)
            a02 += an * (cp * nx + g * (p00 * bx + p01 * by))
            a12 += an * (cp * ny + g * (p01 * bx + p11 * by))
        qx *= g
        qy *= g
    sn[3 + 2 * j] = qx
    sn[4 + 2 * j] = qy
    return qx, qy, (a00, a11, a01, a10, a02, a12)


@njit(cache=True, inline="always")
def commit_turning(sn, fx, fy, T, an, p, Ci, acc, tangent):
    """:func:`commit` for the sums ``(C_00, C_11, C_01, C_10, C_02, C_12)`` of
    :func:`turning_element`."""
    sn[0] = fx
    sn[1] = fy
    sn[2] = min(math.hypot(fx, fy) / T, 1.0)
    if tangent:
        Ci[0, 0] += acc[0]
        Ci[1, 1] += acc[1]
        Ci[0, 1] += acc[2]
        Ci[1, 0] += acc[3]
        Ci[0, 2] += acc[4]
        Ci[1, 2] += acc[5]
        Ci[2, 2] = an
    return an * p
