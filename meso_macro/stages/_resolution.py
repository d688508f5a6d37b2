"""``nft.bem.pixels: auto``: the BEM grid chosen for the user (docs/bem.md, docs/model.md §6.6).

The contact fraction of the lowest level is the grid's hardest number: its spots are the
smallest.  Starting from pixels of ``beta / 2.5`` (the lattice) or the map's own (a height
map), the grid is refined by two per side until the estimated relative error of that level's
Sr, the value the fit uses (extrapolated when ``nft.bem.extrapolate``), is at most
``nft.bem.sr_tol``.  Each candidate costs two cold normal solves of realization 0 at the lowest
level, on the candidate and on its companion grid (:func:`meso_macro.stages._bem.companion_map`);
the next candidate's companion is the last candidate.  A candidate that would not fit in memory
ends the search: the campaign then runs on the finest grid that fits, and the line says what
it reaches.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..meso.bem.convergence import MIN_SPOTS, estimate
from ._bem import Grid, companion_surface, realization, solve_surface

#: First lattice pixel, as a fraction of the tip radius ``beta``.
FIRST_PIXEL_OVER_BETA = 0.4
#: Largest map refinement tried (pixels per side times this).
MAX_REFINE = 8
#: A BEM level (press, kn, kt and the sliding path of ``nft.n_u`` increments) and its
#: companion cost about ``COMPANION (LEVEL_COST_BASE + LEVEL_COST_PER_POINT n_u)`` cold normal
#: solves of the lowest level on the campaign grid: 66 for the 8 levels of 41 points of
#: ``mmc nft configs/paper-rz20-bem.yaml`` (1000^2 pixels), whose campaign's wall time this
#: predicts within a factor 2 (the cold solve it is scaled from is one timing).
LEVEL_COST_BASE = 4.0
LEVEL_COST_PER_POINT = 1.2
COMPANION = 1.25


@dataclass(frozen=True)
class Choice:
    """The chosen grid and what it reaches.

    grid : Grid; shape : (ny, nx); dx : mm; error : estimated relative error of the lowest
    level's Sr; met : whether ``error <= sr_tol``; bytes : the campaign grid's estimated peak
    memory; seconds : the expected campaign time; line : the one line ``mmc nft`` prints.
    """

    grid: Grid
    shape: tuple
    dx: float
    error: float
    met: bool
    bytes: int
    seconds: float
    line: str


def _lowest_sr(cfg, surf, grid: Grid):
    """``(sr_grid, sr_companion, ratio, shape, dx, seconds of the grid's solve, spots)`` at
    the lowest level of realization 0 on ``grid``."""
    from ..meso import bem

    c = cfg["nft"]
    fn0 = float(min(c["fn"]))
    tol = float(c["bem"]["tol"])
    bs = solve_surface(cfg, surf, grid)
    t0 = time.perf_counter()
    sol = bem.solve_normal(bs, fn0, tol)
    seconds = time.perf_counter() - t0
    cs, ratio = companion_surface(cfg, surf, bs, grid)
    solc = bem.solve_normal(cs, fn0, tol)
    from ._bem import radius_px
    from ._grid_error import spots

    n = spots(np.count_nonzero(sol.pressure > 0), radius_px(sol.pressure))
    return sol.sr, solc.sr, ratio, bs.shape, bs.dx, seconds, n


def _candidates(cfg, surf):
    """The grids tried, coarsest first."""
    s = cfg["surface"]
    if surf.heightmap is None:
        side, beta = float(s["side"]), float(s["beta"])
        p = max(64, 2 * math.ceil(side / (FIRST_PIXEL_OVER_BETA * beta) / 2))
        while p <= 16384:
            yield Grid(p, 1)
            p *= 2
        return
    f = 1
    while f <= MAX_REFINE:
        yield Grid(None, f)
        f *= 2


def choose_grid(cfg: dict) -> Choice:
    """Resolve ``nft.bem.pixels: auto`` for ``cfg`` (module docstring).

    Returns
    -------
    Choice

    Raises
    ------
    ConfigError
        Not even the first candidate fits in memory (naming ``nft.bem.pixels``).
    """
    from ..errors import ConfigError
    from ..meso import bem
    from ..resources import available_memory

    c = cfg["nft"]
    tol = float(c["bem"]["sr_tol"])
    extrapolate = bool(c["bem"]["extrapolate"])
    surf = realization(cfg, 0)
    best = None
    for grid in _candidates(cfg, surf):
        shape = _shape(cfg, surf, grid)
        avail = available_memory()
        if avail is not None and bem.grid_bytes(*shape) > avail:
            break
        try:
            sr, src, ratio, shape, dx, sec, n = _lowest_sr(cfg, surf, grid)
        except ConfigError:
            break
        e = estimate("sr", [sr], [src], ratio, extrapolate, [n])
        err = float(e.error[0])
        best = (grid, shape, dx, err, sec, bool(e.extrapolated[0]))
        if np.isfinite(err) and err <= tol:
            break
    if best is None:
        raise ConfigError("nft.bem.pixels auto: not even the first grid fits in the memory "
                          "available; give nft.bem.pixels a number", key="nft.bem.pixels")
    grid, shape, dx, err, sec, ext = best
    met = bool(np.isfinite(err) and err <= tol)
    L, K, M = len(c["fn"]), int(c["realizations"]), int(c["n_u"])
    seconds = COMPANION * sec * L * K * (LEVEL_COST_BASE + LEVEL_COST_PER_POINT * M)
    nbytes = bem.grid_bytes(*shape)
    what = "extrapolated Sr" if ext else "Sr" + (
        f" (fewer than {MIN_SPOTS} spots: not extrapolated)" if extrapolate else "")
    verdict = (f"<= nft.bem.sr_tol {tol:.3g}" if met else
               f"> nft.bem.sr_tol {tol:.3g}: the finest grid that fits in memory")
    line = (f"nft.bem.pixels auto: {grid.text(shape, dx)}; estimated error of the {what} at "
            f"fn = {min(c['fn']):g} MPa {100 * err:.2g} % ({verdict}); memory "
            f"{nbytes / 1e9:.2g} GB; expected campaign time ~{_duration(seconds)} (with its "
            "companion grid)")
    return Choice(grid, tuple(shape), float(dx), err, met, int(nbytes), float(seconds), line)


def _shape(cfg, surf, grid: Grid) -> tuple:
    if surf.heightmap is None:
        return (int(grid.pixels), int(grid.pixels))
    ny, nx = surf.heightmap.h.shape
    return (grid.refine * ny, grid.refine * nx)


def _duration(seconds: float) -> str:
    if seconds < 1:
        return "1 s"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
