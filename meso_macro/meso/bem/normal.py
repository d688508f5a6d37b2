"""Pressure-controlled normal contact: Polonsky-Keer constrained CG (docs/model.md §6)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ...errors import InputError, NumericalError
from .options import NormalOptions
from .surface import BemSurface


class NormalSolution(NamedTuple):
    """One converged normal solve on an ``ny x nx`` grid.

    pressure : (ny, nx) MPa; displacement : (ny, nx) mm, ``w`` (into the solid, mean 0);
    gap_mean : mm, mean separation of the flat from the mean plane of the heights
    (``d - mean h``); sr : contact fraction (pixels with ``p > 0``); iterations; error
    (the complementarity measure below); d : the flat's height above ``h = 0``, mm.
    """

    pressure: np.ndarray
    gap_mean: float
    sr: float
    iterations: int
    displacement: np.ndarray
    error: float
    d: float


def solve_normal(surface: BemSurface, fn: float, tol: float = 1e-8, p0=None,
                 max_iter: int | None = None, w_extra=None,
                 options: NormalOptions | None = None) -> NormalSolution:
    """The pressure field carrying the mean pressure ``fn`` under the rigid flat.

    Parameters
    ----------
    surface : BemSurface
    fn : float
        Mean (nominal) pressure, MPa (> 0).
    tol : float
        Convergence tolerance on the error ``eps`` (Notes).
    p0 : ndarray (ny, nx), optional
        Warm start (a previous pressure field); rescaled to mean ``fn``.  None: uniform ``fn``.
    max_iter : int, optional
        Iteration limit (None: ``options.max_iter``).
    w_extra : ndarray (ny, nx), optional
        A displacement added to ``w`` (the coupling term of a shear traction), mm.
    options : NormalOptions, optional
        The solver's tuning (None: the defaults).

    Returns
    -------
    NormalSolution

    Raises
    ------
    NumericalError
        Non-finite values, or ``eps > tol`` after ``max_iter`` iterations.

    Notes
    -----
    Gap ``g = d - h + w(p) [+ w_extra] >= 0``, ``p >= 0``, ``p g = 0``, ``mean p = fn``,
    ``w = K_n p``.  Polonsky & Keer (1999): on the contact set ``I = {p > 0}`` the gap is
    centred, ``g <- (w - h) - mean_I (w - h)``; conjugate directions
    ``t = g + delta (G / G_old) t`` on ``I`` (``G = sum_I g^2``), ``r = K_n t`` centred on
    ``I``, step ``a = sum_I g t / sum_I r t``, ``p <- max(p - a t, 0)``; points out of contact
    with ``g < 0`` enter with ``p = -a g``; ``p`` is rescaled to mean ``fn``.  Unlike
    Polonsky & Keer, points entering do not reset the conjugacy: on fragmented contact some
    point enters at almost every iteration, and the reset makes the method steepest descent.
    The directions restart (``delta = 0``) only after ``options.restart_after`` iterations
    without a new lowest ``eps`` (docs/model.md §6.2).  Error
    ``eps = sum p |g| / (sum p * (max h - min h)) + max(0, -min g) / (max h - min h)``.  Two
    FFT pairs per iteration; at ``tol >= options.single_tol`` the transforms run in single
    precision until ``eps < tol``, then one double-precision evaluation verifies it.
    """
    opt = NormalOptions() if options is None else options
    max_iter = opt.max_iter if max_iter is None else max_iter
    fn = float(fn)
    if not (np.isfinite(fn) and fn > 0.0):
        raise InputError(f"{fn!r} must be a finite mean pressure > 0 (MPa)", key="nft.fn")
    ops = surface.ops
    h = surface.heights if w_extra is None else surface.heights - w_extra
    scale = max(float(h.max() - h.min()), 1e-300)
    if p0 is None:
        p = np.full(surface.shape, fn)
    else:
        p = np.maximum(np.asarray(p0, dtype=np.float64), 0.0)
        m = p.mean()
        p = p * (fn / m) if m > 0 else np.full(surface.shape, fn)
    t = np.zeros_like(p)
    g_old, delta, err = 1.0, 0.0, np.inf
    best, since = np.inf, 0
    single = tol >= opt.single_tol
    for it in range(1, max_iter + 1):
        raw, g, m, s_pg, s_p, g_min, G = _gap(ops.normal_raw(p, single), h, p)
        err = s_pg / (s_p * scale) + max(0.0, -g_min) / scale
        if not np.isfinite(err):
            raise NumericalError(f"normal BEM solve: non-finite values at iteration {it} "
                                 f"(fn = {fn:g} MPa)")
        if err < tol:
            if not single:
                break
            single = False                          # verify in double precision
            continue
        best, since = (err, 0) if err < best else (best, since + 1)
        if since >= opt.restart_after:
            delta, best, since = 0.0, err, 0
        _direction(t, g, p, delta * G / g_old)
        g_old, delta = G, 1.0
        a = _step(ops.normal_raw(t, single), g, t, p)
        s_p = _update(p, t, g, a)
        p *= fn * p.size / s_p
    else:
        raise NumericalError(f"normal BEM solve: error {err:.3g} > tol {tol:g} after "
                             f"{max_iter} iterations (fn = {fn:g} MPa)")
    on = p > 0.0
    w = raw + h                                      # K_n p
    d = -m
    if w_extra is not None:
        w = w + w_extra
    return NormalSolution(p, d - float(surface.heights.mean()), float(on.mean()), it, w, err, d)


@njit(cache=True, nogil=True, parallel=True)
def _gap(w, h, p):
    """``raw = w - h`` and the gap ``g = raw - mean_I raw`` (``I = {p > 0}``), both new
    (ny, nx) float64 (``w`` may be float32); returns ``(raw, g, mean_I raw, sum p |g|,
    sum p, min g, sum_I g^2)``."""
    ny, nx = p.shape
    raw = np.empty(p.shape)
    s = 0.0
    n = 0
    for i in prange(ny):
        for j in range(nx):
            v = np.float64(w[i, j]) - h[i, j]
            raw[i, j] = v
            if p[i, j] > 0.0:
                s += v
                n += 1
    m = s / n if n > 0 else np.nan
    g = np.empty(p.shape)
    s_pg, s_p, g_min, gg = 0.0, 0.0, np.inf, 0.0
    for i in prange(ny):
        for j in range(nx):
            v = raw[i, j] - m
            g[i, j] = v
            s_pg += p[i, j] * abs(v)
            s_p += p[i, j]
            g_min = min(g_min, v)
            if p[i, j] > 0.0:
                gg += v * v
    return raw, g, m, s_pg, s_p, g_min, gg


@njit(cache=True, nogil=True, parallel=True)
def _direction(t, g, p, c):
    """``t <- g + c t`` on ``I = {p > 0}``, zero elsewhere (in place)."""
    ny, nx = p.shape
    for i in prange(ny):
        for j in range(nx):
            t[i, j] = g[i, j] + c * t[i, j] if p[i, j] > 0.0 else 0.0


@njit(cache=True, nogil=True, parallel=True)
def _step(r, g, t, p):
    """The step ``a = sum_I g t / sum_I (r - mean_I r) t`` (``r = K_n t``, maybe float32)."""
    ny, nx = p.shape
    s = 0.0
    n = 0
    for i in prange(ny):
        for j in range(nx):
            if p[i, j] > 0.0:
                s += np.float64(r[i, j])
                n += 1
    m = s / n if n > 0 else np.nan
    gt, rt = 0.0, 0.0
    for i in prange(ny):
        for j in range(nx):
            if p[i, j] > 0.0:
                gt += g[i, j] * t[i, j]
                rt += (np.float64(r[i, j]) - m) * t[i, j]
    return gt / rt


@njit(cache=True, nogil=True, parallel=True)
def _update(p, t, g, a):
    """``p <- max(p - a t, 0)``, then the points at zero with ``g < 0`` enter with
    ``p = -a g`` (in place); returns ``sum p``."""
    ny, nx = p.shape
    s = 0.0
    for i in prange(ny):
        for j in range(nx):
            v = max(p[i, j] - a * t[i, j], 0.0)
            if v == 0.0 and g[i, j] < 0.0:
                v -= a * g[i, j]
            p[i, j] = v
            s += v
    return s
