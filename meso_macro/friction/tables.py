r"""Monotone C¹ tables of a function of the normal stress: PCHIP knots and their evaluation.

A pressure-dependent quantity of the macro law (the sliding stress ``T(fn)``, the tangential
stiffness ``αt(fn)``) given at the NFT's levels ``x_1 < … < x_L`` (values ``y_k > 0``) is
represented by its values and slopes ``d_k`` at the knots.  Between knots the function is the
cubic Hermite interpolant; the slopes are the Fritsch–Butland PCHIP slopes (the ones of
:class:`scipy.interpolate.PchipInterpolator`), so monotone data give a monotone C¹ function
without overshoot.

Extrapolation (documented in the law and counted by the FE's range check): beyond either end
knot the function continues as the power law tangent to it in log–log coordinates,

    y(x) = y_e (x/x_e)^γ_e,   γ_e = x_e d_e / y_e     (e = 1 below x_1, e = L above x_L),

C¹ at the knot, → 0 as ``x → 0`` (for ``γ_1 > 0``), and exact for a power law: the
Greenwood–Williamson ``Sr(fn)`` and ``kt(fn)`` are close to power laws of ``fn`` outside the
levels (on the paper's Rz 20 µm surface T is within 1.5 % of the NFT at 0.3× the first level
and 0.5 % at 1.7× the last: docs/accuracy.md, "Extrapolation", ``python -m bench.studies
law_forms``).  A single knot extrapolates proportionally (``γ = 1``).

Layout: a C-contiguous float64 array ``tab`` of shape ``(L, 1 + 2 m)`` for ``m`` functions
sharing the knots: column 0 the knots, then ``(y, d)`` pairs (columns ``1 + 2 j`` and
``2 + 2 j`` for function ``j``).  :func:`hermite` evaluates one pair inside numba kernels.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def pchip_slopes(x, y) -> np.ndarray:
    """Fritsch–Butland PCHIP slopes at the knots (as SciPy's ``PchipInterpolator``).

    Parameters
    ----------
    x : (K,) array_like
        Knots, strictly increasing (K = 1: the slope ``y/x`` of the proportional line).
    y : (K,) array_like
        Values.

    Returns
    -------
    numpy.ndarray
        (K,) slopes ``d_k``.

    Notes
    -----
    With ``h_k = x_{k+1} − x_k`` and ``δ_k = (y_{k+1} − y_k)/h_k``: interior
    ``d_k = 0`` if ``δ_{k−1} δ_k ≤ 0`` else the weighted harmonic mean
    ``(w1 + w2)/(w1/δ_{k−1} + w2/δ_k)``, ``w1 = 2h_k + h_{k−1}``, ``w2 = h_k + 2h_{k−1}``;
    ends: the one-sided three-point estimate ``((2h_0 + h_1)δ_0 − h_0 δ_1)/(h_0 + h_1)``, set
    to 0 if its sign differs from ``δ_0`` and limited to ``3 δ_0`` if ``δ_0, δ_1`` differ in
    sign.  Two knots: the chord slope.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.size == 1:
        return y / x
    h = np.diff(x)
    delta = np.diff(y) / h
    d = np.empty_like(y)
    if x.size == 2:
        d[:] = delta[0]
        return d
    same = delta[:-1] * delta[1:] > 0.0
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        hm = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    d[1:-1] = np.where(same, hm, 0.0)
    d[0] = _end_slope(h[0], h[1], delta[0], delta[1])
    d[-1] = _end_slope(h[-1], h[-2], delta[-1], delta[-2])
    return d


def _end_slope(h0, h1, d0, d1):
    s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
    if np.sign(s) != np.sign(d0):
        return 0.0
    if np.sign(d0) != np.sign(d1) and abs(s) > abs(3.0 * d0):
        return 3.0 * d0
    return float(s)


def build_table(levels, *values) -> np.ndarray:
    """The kernel table of functions given at the levels.

    Parameters
    ----------
    levels : (L,) array_like
        Normal-stress levels (MPa), > 0, strictly increasing.
    *values : (L,) array_like
        One array per function (its values at the levels, > 0).

    Returns
    -------
    numpy.ndarray
        ``(L, 1 + 2 m)``: the knots, then ``(y, d)`` per function with the PCHIP slopes.
    """
    x = np.asarray(levels, dtype=np.float64)
    cols = [x]
    for v in values:
        y = np.asarray(v, dtype=np.float64)
        cols += [y, pchip_slopes(x, y)]
    return np.ascontiguousarray(np.column_stack(cols))


@njit(cache=True, inline="always")
def _power(xe, ye, de, x):
    """The log–log tangent at ``(xe, ye)`` with slope ``de``, at ``x > 0``: ``(y, dy/dx)``."""
    g = xe * de / ye
    if not (x > 0.0):
        return 0.0 if g > 0.0 else ye, 0.0
    y = ye * (x / xe) ** g
    return y, g * y / x


@njit(cache=True, inline="always")
def hermite(tab, col, x):
    """Value and slope at ``x`` of the function in columns ``col, col + 1`` of ``tab``.

    Cubic Hermite between the bracketing knots (binary search), the log–log tangent power law
    beyond either end knot (module docstring).  Returns ``(y, dy/dx)``.
    """
    K = tab.shape[0]
    if x >= tab[K - 1, 0]:
        return _power(tab[K - 1, 0], tab[K - 1, col], tab[K - 1, col + 1], x)
    if x <= tab[0, 0]:
        return _power(tab[0, 0], tab[0, col], tab[0, col + 1], x)
    lo = 0
    hi = K - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tab[mid, 0] <= x:
            lo = mid
        else:
            hi = mid
    h = tab[hi, 0] - tab[lo, 0]
    t = (x - tab[lo, 0]) / h
    y0 = tab[lo, col]
    y1 = tab[hi, col]
    m0 = h * tab[lo, col + 1]
    m1 = h * tab[hi, col + 1]
    t2 = t * t
    omt = 1.0 - t
    y = (1.0 + 2.0 * t) * omt * omt * y0 + t * omt * omt * m0 + t2 * (3.0 - 2.0 * t) * y1 \
        + t2 * (t - 1.0) * m1
    dy = (6.0 * t2 - 6.0 * t) * (y0 - y1) + (3.0 * t2 - 4.0 * t + 1.0) * m0 \
        + (3.0 * t2 - 2.0 * t) * m1
    return y, dy / h


@njit(cache=True)
def _evaluate(tab, col, x):
    y = np.empty(x.size)
    d = np.empty(x.size)
    for i in range(x.size):
        y[i], d[i] = hermite(tab, col, x[i])
    return y, d


def evaluate(tab, col, x):
    """Vectorised :func:`hermite`: ``(y, dy/dx)`` arrays of the shape of ``x``."""
    x = np.asarray(x, dtype=np.float64)
    y, d = _evaluate(np.ascontiguousarray(tab, dtype=np.float64), int(col),
                     np.ascontiguousarray(x.reshape(-1)))
    return y.reshape(x.shape), d.reshape(x.shape)


__all__ = ["pchip_slopes", "build_table", "hermite", "evaluate"]
