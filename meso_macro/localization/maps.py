"""Cell maps and radial profiles of a patch or zone from the per-cell sums of a drive.

The per-cell sums ``S[m, c] = (Σq_x, Σq_y, Σw, ΣA, contacts)`` at map time ``m``
(:class:`meso_macro.localization.zone.CellRun`) become stresses per apparent area ``h²`` of
the cell: ``Sr_c = ΣA / h²``, ``ft_c = Σq / h²``, ``fn_c = Σw / h²``.
"""

from __future__ import annotations

import numpy as np


def cell_grids(pl, sums):
    """Sr, ft, fn of every cell on the (ny, nx) cell grid.

    Parameters
    ----------
    pl : meso_macro.localization.cells.Placement
    sums : ndarray, shape (M, C, 5)

    Returns
    -------
    dict
        ``x`` (nx,), ``y`` (ny,) cell centres (mm); ``sr`` (M, ny, nx), ``ft``
        (M, ny, nx, 2) MPa, ``fn`` (M, ny, nx) MPa; NaN where the grid has no cell.
    """
    ny, nx = pl.shape
    M = sums.shape[0]
    a = pl.h * pl.h
    grid = np.full((M, ny, nx, 5), np.nan)
    grid[:, pl.cell_ij[:, 1], pl.cell_ij[:, 0], :] = sums
    return {"x": pl.origin[0] + (np.arange(nx) + 0.5) * pl.h,
            "y": pl.origin[1] + (np.arange(ny) + 0.5) * pl.h,
            "sr": grid[..., 3] / a, "ft": grid[..., :2] / a, "fn": grid[..., 2] / a}


def radial_profiles(pl, sums, width=None):
    """Sr, ft, fn averaged over rings ``r in [k w, (k + 1) w)`` of the cell centres.

    Parameters
    ----------
    pl : Placement
    sums : ndarray, shape (M, C, 5)
    width : float, optional
        Ring width, mm (default: the cell side ``h``).

    Returns
    -------
    dict
        ``r`` (R,) ring centres; ``sr`` (M, R), ``ft`` (M, R, 2), ``fn`` (M, R); NaN for an
        empty ring.

    Notes
    -----
    ``X_k = sum_{c in ring k} S_c / (n_k h²)`` with ``n_k`` cells in ring ``k``: the mean over
    the ring's apparent area.
    """
    w = pl.h if width is None else float(width)
    rc = np.hypot(*pl.cell_centres().T)
    k = np.floor(rc / w).astype(np.int64)
    R = int(k.max()) + 1 if k.size else 0
    count = np.bincount(k, minlength=R).astype(float)
    M = sums.shape[0]
    tot = np.zeros((M, R, 5))
    for j in range(5):
        for m in range(M):
            tot[m, :, j] = np.bincount(k, weights=sums[m, :, j], minlength=R)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = tot / (count[None, :, None] * pl.h * pl.h)
    return {"r": (np.arange(R) + 0.5) * w, "sr": mean[..., 3], "ft": mean[..., :2],
            "fn": mean[..., 2]}
