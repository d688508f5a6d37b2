"""The normal solve: the flat position ``d`` at which the surface carries a target ``fn``.

``fn(d) = coef_w * sum_i w_i (z_i - d)_+^(3/2)`` with ``coef_w = (4/3) E* sqrt(beta) / Aa`` and
``w_i = 1`` (uniform tip radius), or ``coef_w = (4/3) E* / Aa`` and ``w_i = sqrt(beta_i)``
(per-asperity radii; :mod:`.broadcast` compiles both from one source), is continuous, monotone decreasing and convex in ``d`` (strictly so while anything touches), so a
bracketed Newton iteration started on the loaded side converges monotonically and
quadratically; bisection is the safeguard against round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import InputError, NumericalError
from .asperities import AsperityParams
from .broadcast import kernel_arg, weighted

#: Relative residual |fn(d) - target| / target the iteration aims for.
RTOL = 1e-13
#: Relative residual above which the solve is reported as failed (never seen in practice).
RTOL_FAIL = 1e-9
MAX_ITER = 200


@njit(cache=True, error_model="numpy", fastmath={"reassoc", "contract"})
def _sums(z, d, rb):
    """``(sum w_i delta_+^1.5, sum w_i delta_+^0.5)`` over ``z`` (N,) at ``d``: one
    branch-free pass (the reductions may be reassociated: vectorised, round-off only).
    ``rb``: the weights ``w_i = sqrt(beta_i)`` (N,), or a float for ``w_i = 1``."""
    s15 = 0.0
    s05 = 0.0
    for i in range(z.shape[0]):
        dl = max(z[i] - d, 0.0)
        r = math.sqrt(dl)
        s15 += weighted(rb, i, dl * r)
        s05 += weighted(rb, i, r)
    return s15, s05


@njit(cache=True)
def _zmax(z):
    m = z[0]
    for i in range(z.shape[0]):
        if z[i] > m:
            m = z[i]
    return m


@njit(cache=True, error_model="numpy")
def _solve_d(z, rb, target, coef, cw, zmax, d0, rtol, max_iter):
    """Bracketed safeguarded Newton for ``coef * sum w_i (z_i - d)_+^1.5 = target > 0``.

    ``rb``: weights (see :func:`_sums`); ``cw = (coef min w, coef max w)`` (both ``coef`` if
    uniform); ``d0``: warm start (NaN: none).  Returns ``(d, relative residual, iterations)``.
    """
    n = z.shape[0]
    # One asperity at zmax carrying everything: fn(lo) >= target.  All N at zmax: fn(hi) <= target.
    d1 = (target / cw[0]) ** (2.0 / 3.0)
    lo = zmax - d1
    hi = zmax - (target / cw[1]) ** (2.0 / 3.0) * float(n) ** (-2.0 / 3.0)
    t23 = target ** (2.0 / 3.0)
    d = lo
    if lo < d0 < hi:
        d = d0
    best_d = lo
    best_r = np.inf
    it = 0
    for it in range(1, max_iter + 1):
        s15, s05 = _sums(z, d, rb)
        r = coef * s15 - target
        rel = abs(r) / target
        if rel < best_r:
            best_r = rel
            best_d = d
        if rel <= rtol:
            break
        if r > 0.0:
            lo = d
        else:
            hi = d
        # Newton on the convex, nearly linear g(d) = fn(d)^(2/3) (exactly linear while one
        # asperity touches):  -g' = (2/3) fn^(-1/3) kn,  kn = (3/2) coef s05.
        f = coef * s15
        kn = 1.5 * coef * s05
        if kn > 0.0 and f > 0.0:
            dn = d + 1.5 * f ** (1.0 / 3.0) * (f ** (2.0 / 3.0) - t23) / kn
        else:
            dn = 0.5 * (lo + hi)
        if not (lo < dn < hi):
            dn = 0.5 * (lo + hi)
        if dn == d or not (hi - lo > 4.0 * 2.220446049250313e-16 * max(abs(lo), abs(hi))):
            break
        d = dn
    return best_d, best_r, it


@njit(cache=True, error_model="numpy")
def _solve_path(z, rb, fn, coef, cw, rtol, max_iter, d_out, rel_out):
    zmax = _zmax(z)
    d0 = np.nan
    for t in range(fn.shape[0]):
        if fn[t] <= 0.0:
            d_out[t] = zmax
            rel_out[t] = 0.0
            continue
        d, rel, _ = _solve_d(z, rb, fn[t], coef, cw, zmax, d0, rtol, max_iter)
        d_out[t] = d
        rel_out[t] = rel
        d0 = d


def _check_z(z):
    z = np.ascontiguousarray(z, dtype=np.float64)
    if z.ndim != 1 or z.size == 0:
        raise InputError(f"heights must be a non-empty 1-D array, got shape {z.shape}", key="z")
    if not np.all(np.isfinite(z)):
        raise InputError("heights must be finite numbers (mm)", key="z")
    return z


def weights(p: AsperityParams, n: int):
    """``(rb, (coef min w, coef max w))``: the normal sums' weights of ``p`` for ``n``
    asperities (a float when the tip radius is uniform) and the bracket coefficients."""
    rb = kernel_arg(p.root_beta)
    if isinstance(rb, float):
        return rb, (p.coef_w, p.coef_w)
    if rb.size != n:
        raise InputError(f"{rb.size} tip radii for {n} asperities", key="surface.beta")
    lo, hi = p.root_beta_range
    return rb, (p.coef_w * lo, p.coef_w * hi)


def solve_d(z, fn: float, p: AsperityParams, rtol: float = RTOL,
            d0: float | None = None) -> float:
    """Flat position ``d`` (mm) at which the surface ``z`` carries the normal stress ``fn``.

    Parameters
    ----------
    z : ndarray, shape (N,)
        Asperity heights, mm (any order).
    fn : float
        Target normal stress, MPa.  ``fn <= 0`` means no contact.
    p : AsperityParams
    rtol : float
        Target relative residual ``|fn(d) - fn| / fn``.
    d0 : float, optional
        Warm start (e.g. the previous step's ``d``); used if inside the bracket.

    Returns
    -------
    d : float
        ``fn(d) = fn`` to ``rtol`` (round-off permitting).  For ``fn <= 0``: ``d = max(z)``,
        the flat just touching the highest asperity, so every ``delta_i = z_i - d <= 0`` and
        nothing is in contact (a finite value, so it can be stored and plotted).

    Raises
    ------
    InputError
        ``fn`` or ``z`` not finite, or ``z`` empty.
    NumericalError
        The residual stayed above ``RTOL_FAIL`` (not expected: the iteration is bracketed).

    Notes
    -----
    With ``C = (4/3) E* sqrt(beta) / Aa`` and ``S_p(d) = sum_i w_i (z_i - d)_+^p`` (``w_i = 1``;
    per-asperity radii: ``C = (4/3) E* / Aa``, ``w_i = sqrt(beta_i)``):
    ``f(d) = C S_1.5(d)`` and ``f'(d) = -(3/2) C S_0.5(d) = -kn``.

    1. Bracket: ``d1 = (fn / (C min w))^(2/3)`` bounds the compression of a single asperity
       carrying everything, so ``lo = max z - d1`` has ``f(lo) >= fn`` and
       ``hi = max z - (fn / (C max w))^(2/3) N^(-2/3)`` (all N asperities at ``max z``) has
       ``f(hi) <= fn``.
    2. Newton on ``g(d) = f(d)^(2/3)`` (``= C^(2/3) ||(z - d)_+||_1.5``: convex, decreasing
       and exactly linear while one asperity touches), from ``lo`` or the warm start:
       ``d <- d + (g(d) - fn^(2/3)) / (-g'(d))`` with ``-g' = (2/3) f^(-1/3) kn``.  Started
       where ``f >= fn`` the iterates increase monotonically to the root; a start beyond the
       root lands on the loaded side in one step.
    3. Safeguard: each residual's sign shrinks ``[lo, hi]``; a step leaving the bracket is
       replaced by bisection; stop at ``|f - fn| <= rtol fn`` or a bracket of a few ulp.

    Each iteration is one O(N) pass (numba); a few iterations suffice from any load up to
    one where every asperity touches.
    """
    fn = float(fn)
    if not math.isfinite(fn):
        raise InputError(f"{fn!r} is not a finite normal stress (MPa)", key="fn")
    z = _check_z(z)
    zmax = float(z.max())
    if fn <= 0.0:
        return zmax
    d0 = np.nan if d0 is None else float(d0)
    rb, cw = weights(p, z.size)
    d, rel, it = _solve_d(z, rb, fn, p.coef_w, cw, zmax, d0, float(rtol), MAX_ITER)
    if not math.isfinite(rel) or rel > RTOL_FAIL:
        raise NumericalError(f"normal solve: fn = {fn:g} MPa reached only a relative residual "
                             f"{rel:.3g} after {it} iterations")
    return float(d)


def normal_stress(z, d: float, p: AsperityParams) -> float:
    """``fn(d) = (4/3) E* sum sqrt(beta_i) (z_i - d)_+^1.5 / Aa``, MPa (the solve's function)."""
    z = np.ascontiguousarray(z, dtype=np.float64)
    s15, _ = _sums(z, float(d), weights(p, z.size)[0])
    return p.coef_w * s15


def solve_d_path(z, fn, p: AsperityParams, rtol: float = RTOL) -> np.ndarray:
    """``d_t`` for a normal-stress history ``fn`` (T,), MPa: :func:`solve_d` per step, warm
    started from ``d_{t-1}``, in one compiled loop.  Returns ``d`` (T,), mm.

    Raises
    ------
    InputError
        Non-finite ``fn`` or ``z``.
    NumericalError
        A step whose residual stayed above ``RTOL_FAIL`` (the message names the step).
    """
    z = _check_z(z)
    fn = np.ascontiguousarray(fn, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(fn)):
        raise InputError("normal stress history must be finite (MPa)", key="fn")
    d = np.empty(fn.size)
    rel = np.empty(fn.size)
    rb, cw = weights(p, z.size)
    _solve_path(z, rb, fn, p.coef_w, cw, float(rtol), MAX_ITER, d, rel)
    bad = np.flatnonzero(~(rel <= RTOL_FAIL))
    if bad.size:
        t = int(bad[0])
        raise NumericalError(f"normal solve: step {t}, fn = {fn[t]:g} MPa reached only a "
                             f"relative residual {rel[t]:.3g}")
    return d
