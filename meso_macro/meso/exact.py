"""The exact friction path of the numerical friction test (no time stepping).

At constant ``fn`` (so constant ``d`` and constant ``k_i, c_i``) and monotone sliding from rest
along one direction, the incremental stick/slip law of every asperity integrates exactly to
``q_i(u) = min(k_i u, c_i)``: stick until the slip onset ``u_i* = c_i / k_i``, then slide at the
limit ``c_i = tau A_i``.  Summing gives a piecewise-linear ``F(u) = sum_i min(k_i u, c_i)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import InputError
from .asperities import AsperityParams, Contacts, contacts, hertz


class ExactPath(NamedTuple):
    """The friction-test curve of one surface at one ``d``."""

    ft: np.ndarray     #: (M,) friction stress F(u)/Aa at the requested u, MPa
    sr: float          #: real contact ratio Sr (constant along the path), -
    kt: float          #: initial tangential stiffness dft/du at u = 0, MPa/mm
    ft_slide: float    #: full-sliding limit tau*Sr, MPa


def _contacts(z, d, p, cs=None):
    """``(k, c, A)`` of the touching asperities, each shape (N_c,) (``cs``: their
    :class:`~.asperities.Contacts` if already built)."""
    cs = contacts(z, d, p) if cs is None else cs
    if cs.beta is not None:                 # per-asperity radii: k, c, A from beta_i delta_i
        bd = cs.beta * cs.delta
        A = math.pi * bd
        return 8.0 * p.G_star * np.sqrt(bd), p.tau * A, A
    h = hertz(cs.delta, p)
    return h.k, h.c, h.A


def exact_path(z, d: float, u, p: AsperityParams, cs: Contacts | None = None) -> ExactPath:
    """``ft(u) = sum_i min(k_i u, tau A_i) / Aa`` at the sliding points ``u``.

    Parameters
    ----------
    z : ndarray, shape (N,)
        Asperity heights, mm.
    d : float
        Flat position (from :func:`meso_macro.meso.normal.solve_d`), mm.
    u : array_like, shape (M,)
        Sliding displacements, mm: finite, >= 0, non-decreasing.
    p : AsperityParams
    cs : Contacts, optional
        :func:`~.asperities.contacts` ``(z, d, p)`` if already built (the same values).

    Returns
    -------
    ExactPath

    Notes
    -----
    With ``k_i = 8 G* a_i`` and ``c_i = tau A_i`` for the ``N_c`` touching asperities, the slip
    onsets are ``u_i* = c_i / k_i``.  Asperity ``i`` slides at ``u_j`` iff ``u_j >= u_i*``, so
    with ``b_i = #{j : u_j < u_i*}`` (a binary search in ``u``, shape (N_c,))::

        C_j = sum_{b_i <= j} c_i          (sliding asperities, cumulative sum of a bincount)
        K_j = sum_{b_i >  j} k_i          (sticking asperities, reverse cumulative sum)
        F(u_j) = C_j + u_j K_j

    This is the sorted slip-onset construction (docs/model.md §1.6) on the grid: it costs
    O(N_c log M + M) and is exact up to summation round-off (no step-size error).  The
    reverse sum for ``K_j`` avoids the cancellation of ``sum k - cumsum k``.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim != 1 or u.size == 0 or not np.all(np.isfinite(u)):
        raise InputError("sliding points must be a non-empty 1-D array of finite numbers (mm)",
                         key="u")
    if u[0] < 0.0 or np.any(np.diff(u) < 0.0):
        raise InputError("sliding points must be >= 0 and non-decreasing (mm)", key="u")
    k, c, A = _contacts(z, d, p, cs)
    m = u.size
    ustar = c / k if k.size else k
    b = np.searchsorted(u, ustar, side="left")
    C = np.cumsum(np.bincount(b, weights=c, minlength=m + 1))[:m]
    Kb = np.bincount(b, weights=k, minlength=m + 1)
    K = np.cumsum(Kb[::-1])[::-1][1:m + 1]
    ft = (C + u * K) / p.area
    sr = float(A.sum() / p.area)
    return ExactPath(ft, sr, float(k.sum() / p.area), float(c.sum() / p.area))


def exact_breakpoints(z, d: float, p: AsperityParams) -> tuple[np.ndarray, np.ndarray]:
    """The whole piecewise-linear curve: sorted slip onsets and ``ft`` there.

    Returns
    -------
    ustar : ndarray, shape (N_c + 1,)
        ``0`` followed by the sorted slip onsets ``u_i* = tau A_i / k_i``, mm.
    ft : ndarray, shape (N_c + 1,)
        ``F(u)/Aa`` at those points, MPa; beyond the last point ``ft = tau Sr``.

    Notes
    -----
    Sort ``u*`` (O(N_c log N_c)); with the order ``s``:
    ``F(u*_(j)) = sum_{i<=j} c_(i) + u*_(j) sum_{i>j} k_(i)``.  Between breakpoints F is
    linear, so these points define ``F`` everywhere.
    """
    k, c, _ = _contacts(z, d, p)
    us = c / k if k.size else k
    s = np.argsort(us, kind="stable")
    us, k, c = us[s], k[s], c[s]
    Cs = np.cumsum(c)
    Ks = np.concatenate([np.cumsum(k[::-1])[::-1][1:], [0.0]])
    u_out = np.concatenate([[0.0], us])
    f_out = np.concatenate([[0.0], Cs + us * Ks]) / p.area
    return u_out, f_out
