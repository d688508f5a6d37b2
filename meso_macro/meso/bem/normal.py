"""Pressure-controlled normal contact: Polonsky-Keer constrained CG (docs/model.md §6)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...errors import InputError, NumericalError
from .surface import BemSurface

#: Iteration limit of one normal solve.
MAX_ITER = 5000
#: Iterations without a new lowest error after which the conjugate directions restart.
RESTART_AFTER = 20
#: Tolerances at or above this are reached with single-precision transforms (relative
#: rounding ~1e-7), verified by one double-precision evaluation (docs/model.md §6.2).
SINGLE_TOL = 1e-6
#: Polonsky & Keer's original rule, a restart whenever a point enters the contact (kept for
#: the side-by-side comparison of ``bench/bem_solvers.py``).
RESET_ON_ENTRY = False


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
                 max_iter: int = MAX_ITER, w_extra=None) -> NormalSolution:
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
    max_iter : int
    w_extra : ndarray (ny, nx), optional
        A displacement added to ``w`` (the coupling term of a shear traction), mm.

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
    point enters at almost every iteration, and the reset makes the method steepest descent
    (11x more iterations on the measured scan plu-1 near full contact, 2.5-3.8x on the paper
    lattice; ``python -m bench.bem_solvers``).  The directions restart (``delta = 0``) only
    after :data:`RESTART_AFTER` iterations without a new lowest ``eps``.  Error ``eps = sum p |g| / (sum p * (max h - min h))
    + max(0, -min g) / (max h - min h)``.  Two FFT pairs per iteration.
    """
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
    single = tol >= SINGLE_TOL
    for it in range(1, max_iter + 1):
        raw = ops.normal(p, single) - h
        on = p > 0.0
        g = raw - raw[on].mean()
        err = (float(np.sum(p * np.abs(g))) / (float(p.sum()) * scale)
               + max(0.0, -float(g.min())) / scale)
        if not np.isfinite(err):
            raise NumericalError(f"normal BEM solve: non-finite values at iteration {it} "
                                 f"(fn = {fn:g} MPa)")
        if err < tol:
            if not single:
                break
            single = False                          # verify in double precision
            continue
        best, since = (err, 0) if err < best else (best, since + 1)
        if since >= RESTART_AFTER:
            delta, best, since = 0.0, err, 0
        G = float(np.sum(g[on] ** 2))
        t = np.where(on, g + (delta * G / g_old) * t, 0.0)
        g_old, delta = G, 1.0
        r = ops.normal(t, single)
        r -= r[on].mean()
        a = float(np.sum(g[on] * t[on])) / float(np.sum(r[on] * t[on]))
        p = np.maximum(p - a * t, 0.0)
        ol = (p == 0.0) & (g < 0.0)
        if ol.any():
            p[ol] -= a * g[ol]
            delta = 0.0 if RESET_ON_ENTRY else delta
        p *= fn / p.mean()
    else:
        raise NumericalError(f"normal BEM solve: error {err:.3g} > tol {tol:g} after "
                             f"{max_iter} iterations (fn = {fn:g} MPa)")
    w = raw + h                                      # K_n p
    d = -float(raw[on].mean())
    if w_extra is not None:
        w = w + w_extra
    return NormalSolution(p, d - float(surface.heights.mean()), float(on.mean()), it, w, err, d)
