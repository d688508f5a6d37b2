"""A BEM campaign's grid error: each level on its grid and its companion grid, the
zero-pixel values the campaign reports and their estimated errors (docs/model.md §6.6).

The numerics are :mod:`meso_macro.meso.bem.convergence`; this module applies them to a
campaign's (level, realization) arrays (:func:`meso_macro.stages._bem.campaign`).
"""

from __future__ import annotations

import numpy as np

from ..meso.bem.convergence import (MIN_SPOTS, QUANTITIES, estimate, fine_and_coarse,
                                    richardson, scale_rise)


def level_index(cfg: dict, fn: float):
    """The index of the level ``fn`` (MPa) in ``nft.fn``, or None (a pressure that is not
    one of them, e.g. ``fit.fn_ref`` judged by ``nft.model: auto``)."""
    levels = np.asarray(cfg["nft"]["fn"], dtype=float).reshape(-1)
    hit = np.flatnonzero(np.isclose(levels, float(fn), rtol=1e-12, atol=0.0))
    return int(hit[0]) if hit.size else None


def extrapolated(res: dict, comp: dict, u, ratio: float, extrapolate: bool,
                 n_spots=None) -> dict:
    """Each level's grid estimate, and the campaign's arrays carried to its values.

    Parameters
    ----------
    res : dict
        The campaign grid's ``ft, sr`` (L, K, M), ``kn, kt`` (L, K); changed in place when
        ``extrapolate``.
    comp : dict
        The companion's ``sr, ft_ss, kn, kt`` (L, K).
    u : (M,) mm.   ratio : companion pixel over campaign pixel.   extrapolate : bool.
    n_spots : (L, K), optional
        Contact spots on the campaign grid (:func:`spots`): a level and realization with
        fewer than :data:`~meso_macro.meso.bem.convergence.MIN_SPOTS` keeps its grid values.

    Returns
    -------
    dict
        ``grid`` and ``companion``: ``{q: (L, K)}`` raw values; ``estimates``:
        ``{q: GridEstimate}`` of the realization means (L,); ``ratio``; ``extrapolate``.

    Notes
    -----
    Per realization and level (docs/model.md §6.6): ``Sr_0``, ``ft_0`` the first-order limits
    (:func:`meso_macro.meso.bem.convergence.richardson`); ``kn``, ``kt`` the finer grid's.
    The path's ``sr(u)`` is scaled by ``Sr_0 / Sr_h`` and the rise ``ft(u)`` carried to the
    slope ``kt`` and the plateau ``ft_0`` (:func:`~meso_macro.meso.bem.convergence.scale_rise`):
    its shape in units of the slip onset ``ft_ss / kt`` is the grid's.  With a finer companion
    (``ratio < 1``) the companion is the fine grid of the pair.
    """
    grid = {"sr": res["sr"][:, :, -1].copy(), "ft_ss": res["ft"][:, :, -1].copy(),
            "kn": res["kn"].copy(), "kt": res["kt"].copy()}
    comp = {q: np.asarray(comp[q], dtype=np.float64) for q in QUANTITIES}
    est = level_estimates(grid, comp, ratio, extrapolate, n_spots)
    if extrapolate:
        pairs = {q: fine_and_coarse(grid[q], comp[q], ratio) for q in QUANTITIES}
        many = np.ones(grid["sr"].shape, bool) if n_spots is None else \
            np.asarray(n_spots, float) >= MIN_SPOTS
        sr0, ft0 = (np.where(many, richardson(*pairs[q]), grid[q]) for q in ("sr", "ft_ss"))
        kn0, kt0 = pairs["kn"][0], pairs["kt"][0]
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(grid["sr"] > 0, sr0 / grid["sr"], 1.0)
        res["sr"] *= f[:, :, None]
        L, K, _ = res["ft"].shape
        for i in range(L):
            for j in range(K):
                res["ft"][i, j] = scale_rise(u, res["ft"][i, j], grid["kt"][i, j], kt0[i, j],
                                             grid["ft_ss"][i, j], ft0[i, j])
        res["kt"][...] = kt0
        res["kn"][...] = kn0
    return {"grid": grid, "companion": comp, "estimates": est, "ratio": float(ratio),
            "extrapolate": bool(extrapolate)}


def level_estimates(grid: dict, comp: dict, ratio: float, extrapolate: bool,
                    spots=None) -> dict:
    """``{q: GridEstimate}`` (L,) of the realization means of the raw campaign-grid values
    ``grid`` and the companion's ``comp`` (``{q: (L, K)}``; ``spots`` (L, K) the contact
    spots: a level counts as extrapolated when every realization is,
    :func:`meso_macro.meso.bem.convergence.estimate`)."""
    sp = None if spots is None else np.asarray(spots, float).min(axis=1)
    return {q: estimate(q, _mean(grid[q]), _mean(comp[q]), ratio, extrapolate, sp)
            for q in QUANTITIES}


def spots(n_contact, radius) -> np.ndarray:
    """Contact spots ``n_contact / (pi radius_px^2)`` (elementwise; 0 without contact)."""
    n = np.asarray(n_contact, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = n / (np.pi * r * r)
    return np.where(np.isfinite(s), np.round(s), 0.0)


def _mean(a) -> np.ndarray:
    """Realization mean (L,) of (L, K)."""
    return np.asarray(a, dtype=np.float64).mean(axis=1)


def companion_levels(cfg: dict, cs, fn, grid_run: dict, progress=None,
                     realization: int = 0) -> dict:
    """The companion grid's ``sr, ft_ss, kn, kt`` (L,) of each level.

    Parameters
    ----------
    cfg : dict
    cs : BemSurface
        The companion grid (:func:`companion_surface`).
    fn : (L,) MPa, increasing.
    grid_run : dict
        The campaign grid's :func:`run_levels` output at the same levels.
    progress : callable, optional
        Called with 1 after each level.
    realization : int
        The surface's realization ``k``, named when a solve fails.

    Raises
    ------
    meso_macro.meso.bem.campaign.SolveError
        A solve failed: one line naming the level (its index in ``nft.fn``), ``fn``, the
        realization, the companion grid and the solve (pressing, kn or kt).

    Notes
    -----
    Per level the pressed contact only: the normal solve (warm-started from the previous
    level), ``kn`` and the full-stick ``kt`` (:func:`meso_macro.meso.bem.campaign.
    normal_stiffness`, :func:`meso_macro.meso.bem.tangential.stick_response`), a few normal
    solves' cost.  The sliding path is not run: at ``u_max`` the contact slides fully
    (``ft = tau Sr``, docs/model.md §6.3), so the companion's steady ft is the campaign's
    times ``Sr_companion / Sr_grid``, and ft's grid error is Sr's.
    """
    from ..errors import NumericalError
    from ..meso.bem import solve_normal
    from ..meso.bem.campaign import SolveError, normal_stiffness
    from ..meso.bem.tangential import stick_response

    tol = float(cfg["nft"]["bem"]["tol"])
    L = len(fn)
    out = {q: np.empty(L) for q in QUANTITIES}
    p = None
    for i, f in enumerate(np.asarray(fn, float)):
        where = "pressing"
        try:
            sol = solve_normal(cs, f, tol, p)
            p = sol.pressure
            out["sr"][i] = sol.sr
            where = "kn"
            out["kn"][i] = normal_stiffness(cs, f, p, tol)
            where = "kt"
            out["kt"][i] = stick_response(cs, p, tol)[0]
        except NumericalError as e:
            raise SolveError(level_index(cfg, f), f, where, str(e),
                             (f"realization {int(realization)}", "companion grid")) from e
        if progress is not None:
            progress(1)
    sr_g, ft_g = grid_run["sr"][:, -1], grid_run["ft"][:, -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        out["ft_ss"] = np.where(sr_g > 0, ft_g * out["sr"] / sr_g, ft_g)
    return out
