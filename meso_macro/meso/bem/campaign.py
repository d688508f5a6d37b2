"""A BEM friction test: press and slide at each level, arrays in, arrays out (docs/model.md §6)."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ...errors import InputError
from .normal import solve_normal
from .surface import BemSurface
from .tangential import initial_state, prime, step, stick_response

#: Relative pressure perturbation of the kn estimate.
KN_EPS = 0.02


def normal_stiffness(surface: BemSurface, fn: float, pressure, tol: float) -> float:
    """``kn = -d fn / d gap_mean`` at ``fn``, MPa/mm, by the central difference of two
    warm-started normal solves at ``fn (1 +- KN_EPS)``; ``inf`` on full contact (no gap
    left: the mean gap does not change)."""
    lo = solve_normal(surface, fn * (1 - KN_EPS), tol, pressure)
    hi = solve_normal(surface, fn * (1 + KN_EPS), tol, lo.pressure)
    closing = lo.gap_mean - hi.gap_mean
    if bool(np.all(lo.pressure > 0.0)) or not closing > 0.0:
        return float("inf")
    return 2.0 * KN_EPS * fn / closing


def run_campaign(surface: BemSurface, fn_levels, u, tol: float = 1e-8,
                 progress: Callable[[int, int], None] | None = None,
                 coupled: bool = False, first: dict | None = None) -> dict:
    """Press to each level and slide monotonically along +x.

    Parameters
    ----------
    surface : BemSurface
    fn_levels : array_like (L,)
        Mean pressures, MPa (> 0).
    u : array_like (n_u,)
        The sliding path ``s_x``, mm, non-decreasing from ``u[0] >= 0``.
    tol : float
        Solver tolerance.
    progress : callable(level, step), optional
        Called after every increment.
    coupled : bool
        Normal-tangential coupling (see :func:`~.tangential.step`).
    first : dict, optional
        This function's output on the same surface, path and options for levels starting
        with ``fn_levels[0]`` (the first level starts cold either way): its first row is
        taken instead of solved again.

    Returns
    -------
    dict of arrays
        ``fn`` (L,), ``u`` (n_u,), ``ft`` (L, n_u) mean tangential traction MPa, ``sr``
        (L, n_u), ``kn`` (L,) MPa/mm, ``kt`` (L,) MPa/mm, ``d`` (L,) mean gap mm,
        ``mu_ss`` (L,) ``ft[:, -1] / fn``, ``pressure`` (L, ny, nx) MPa and ``stick``
        (L, ny, nx) bool at the end of each path, ``iterations`` (L, n_u) tangential
        iterations, ``applies`` (L, n_u) tangential applications of the influence (4 real
        FFTs each, as one normal iteration), ``normal_iterations`` (L,) of the pressing
        solve, ``full_contact`` (L,) bool (every pixel touches), ``time`` (L,) s.

    Raises
    ------
    InputError
        A decreasing path ``nft.u``.

    Notes
    -----
    Per level: the pressing increment at ``s = 0`` (normal solve warm-started from the
    previous level's pressure), ``kn`` and ``kt`` (:func:`normal_stiffness`,
    :func:`~.tangential.stick_stiffness`), then one :func:`~.tangential.step` per point of
    ``u``, each warm-started from the last, the first from ``u`` times ``kt``'s full-stick
    traction field (:func:`~.tangential.prime`; uncoupled only).

    Full contact (every pixel touches, ``Sr = 1``) leaves no gap to close and no mean-free
    displacement to follow the flat: ``kn = kt = inf``, and since a uniform traction costs no
    elastic energy (``K_t q = 0``) the Tresca problem's unique solution for any ``s_x > 0``
    is ``q = tau`` everywhere along the slip, ``ft(u) = tau`` (docs/model.md §6.5).
    """
    fns = np.asarray(fn_levels, dtype=np.float64).reshape(-1)
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    if u.size == 0 or np.any(np.diff(u) < 0) or u[0] < 0:
        raise InputError("the sliding path must be non-decreasing from u[0] >= 0", key="nft.u")
    L, M = fns.size, u.size
    ny, nx = surface.shape
    out = {"fn": fns, "u": u, "ft": np.zeros((L, M)), "sr": np.zeros((L, M)),
           "kn": np.zeros(L), "kt": np.zeros(L), "d": np.zeros(L), "mu_ss": np.zeros(L),
           "pressure": np.zeros((L, ny, nx)), "stick": np.zeros((L, ny, nx), bool),
           "iterations": np.zeros((L, M), int), "applies": np.zeros((L, M), int),
           "normal_iterations": np.zeros(L, int), "full_contact": np.zeros(L, bool),
           "time": np.zeros(L)}
    warm = None
    for i, fn in enumerate(fns):
        if i == 0 and first is not None and _same_first(first, fn, u):
            for k, v in out.items():
                if k not in ("fn", "u"):
                    v[0] = first[k][0]
            warm = out["pressure"][0]
            if progress is not None:
                for j in range(M):
                    progress(0, j)
            continue
        t0 = time.perf_counter()
        res, st = step(surface, initial_state(surface, warm), fn, 0.0, 0.0, tol,
                       coupled=coupled)
        p = res.pressure
        out["full_contact"][i] = bool(np.all(p > 0.0))
        warm = p
        out["normal_iterations"][i] = res.normal_iterations
        out["d"][i] = res.gap_mean
        out["kn"][i] = normal_stiffness(surface, fn, p, tol)
        out["kt"][i], unit = stick_response(surface, p, tol)
        if not coupled:
            st = prime(st, unit)
        for j, uj in enumerate(u):
            res, st = step(surface, st, fn, uj, 0.0, tol, coupled=coupled)
            out["ft"][i, j], out["sr"][i, j] = res.ftx, res.sr
            out["iterations"][i, j] = res.iterations
            out["applies"][i, j] = res.applies
            if progress is not None:
                progress(i, j)
        out["pressure"][i] = res.pressure
        out["stick"][i] = res.stick
        out["mu_ss"][i] = out["ft"][i, -1] / fn
        out["time"][i] = time.perf_counter() - t0
    return out


def _same_first(first: dict, fn: float, u) -> bool:
    """Whether ``first`` (a :func:`run_campaign` output) starts with the level ``fn`` along
    the path ``u``."""
    return (float(np.asarray(first["fn"])[0]) == float(fn)
            and np.array_equal(np.asarray(first["u"]), u))
