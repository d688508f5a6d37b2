"""The surface's normal relation ``fn(d)`` and its inverse ``D(fn)``: tabulated, exact on demand.

For one surface realization (the *tile*: N asperities, heights ``z_i``, tip radii ``beta_i``,
apparent area ``Aa``) the normal stress carried at the flat position ``d`` is

    fn(d) = (4/3) E* / Aa * sum_i sqrt(beta_i) (z_i - d)_+^(3/2)

(docs/model.md §1.4; :func:`meso_macro.meso.normal.solve_d` for a shared ``beta``).  The local
separation of a cell under the local stress ``fn_c`` is ``d_c = D(fn_c)``, the inverse of the
tile's relation: the cell's asperities sit where the whole tile's population would sit under
that stress, so a uniform field gives every cell the point localization's ``d``.

``D`` is tabulated once in ``g = fn^(2/3)`` (nearly linear in ``d``; exactly while one
asperity touches) on ``K + 1`` equally spaced nodes with exact values and slopes
``dd/dg = -(3/2) fn^(1/3) / kn``, ``kn = -dfn/dd``, and read by cubic Hermite interpolation.
:func:`tile_solve` polishes a value to the exact root (bracketed Newton on ``g`` over the
height-sorted tile, visiting only the touching prefix).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

#: Relative residual of the exact solve.
RTOL = 1e-13
MAX_ITER = 100
#: Table intervals.
TABLE_SIZE = 4096


@njit(cache=True, error_model="numpy")
def _prefix_sums(zs, sbs, d):
    """``(sum sb (z - d)^1.5, sum sb (z - d)^0.5)`` over the prefix ``zs > d`` (zs decreasing)."""
    s15 = 0.0
    s05 = 0.0
    for i in range(zs.shape[0]):
        dl = zs[i] - d
        if dl <= 0.0:
            break
        r = math.sqrt(dl)
        s15 += sbs[i] * dl * r
        s05 += sbs[i] * r
    return s15, s05


@njit(cache=True, error_model="numpy")
def tile_solve(zs, sbs, target, c4, d0):
    """Exact ``d`` with ``c4 sum sb (z - d)_+^1.5 = target > 0`` (a force, N).

    ``zs`` (N,) heights sorted decreasing, ``sbs`` (N,) their ``sqrt(beta)``; ``d0`` a start
    (NaN: none).  Bracket: one asperity at ``zs[0]`` carrying everything (``lo``) and every
    asperity at ``zs[0]`` (``hi``); Newton on ``g = f^(2/3)`` with bisection as safeguard.
    """
    zmax = zs[0]
    lo = zmax - (target / (c4 * sbs[0])) ** (2.0 / 3.0)
    hi = zmax - (target / (c4 * np.sum(sbs))) ** (2.0 / 3.0)
    t23 = target ** (2.0 / 3.0)
    d = d0 if lo < d0 < hi else lo
    for _ in range(MAX_ITER):
        s15, s05 = _prefix_sums(zs, sbs, d)
        f = c4 * s15
        res = f - target
        if abs(res) <= RTOL * target:
            break
        if res > 0.0:
            lo = d
        else:
            hi = d
        kn = 1.5 * c4 * s05
        dn = d + 1.5 * f ** (1.0 / 3.0) * (f ** (2.0 / 3.0) - t23) / kn \
            if (kn > 0.0 and f > 0.0) else 0.5 * (lo + hi)
        if not (lo < dn < hi):
            dn = 0.5 * (lo + hi)
        if dn == d or not (hi - lo > 4.0 * 2.220446049250313e-16 * max(abs(lo), abs(hi))):
            break
        d = dn
    return d


@njit(cache=True, error_model="numpy")
def lookup(tab, fn):
    """``D(fn)`` (mm) by cubic Hermite interpolation in ``g = fn^(2/3)`` of the table ``tab``
    (K + 2, 2): rows ``k = 0 .. K`` hold ``(d_k, dd/dg_k)`` at ``g_k = k dg``, row ``K + 1``
    holds ``(dg, K)`` (:func:`build`)."""
    K = tab.shape[0] - 2
    dg = tab[K + 1, 0]
    g = fn ** (2.0 / 3.0) / dg
    j = min(int(g), K - 1)
    t = g - j
    t2 = t * t
    t3 = t2 * t
    return ((2.0 * t3 - 3.0 * t2 + 1.0) * tab[j, 0] + (t3 - 2.0 * t2 + t) * dg * tab[j, 1]
            + (-2.0 * t3 + 3.0 * t2) * tab[j + 1, 0] + (t3 - t2) * dg * tab[j + 1, 1])


@njit(cache=True, error_model="numpy")
def _build(zs, sbs, c4, area, fmax, K, tab):
    gmax = fmax ** (2.0 / 3.0)
    dg = gmax / K
    tab[0, 0] = zs[0]
    tab[0, 1] = -(area / (c4 * sbs[0])) ** (2.0 / 3.0)
    d = np.nan
    for k in range(1, K + 1):
        f = (k * dg) ** 1.5
        d = tile_solve(zs, sbs, f * area, c4, d)
        _, s05 = _prefix_sums(zs, sbs, d)
        kn = 1.5 * c4 * s05 / area
        tab[k, 0] = d
        tab[k, 1] = -1.5 * f ** (1.0 / 3.0) / kn
    tab[K + 1, 0] = dg
    tab[K + 1, 1] = K


@dataclass(frozen=True)
class TileRelation:
    """The tile's ``fn(d)`` relation, sorted for exact solves and tabulated for lookups.

    Attributes
    ----------
    zs, sbs : ndarray, shape (N,)
        Heights sorted decreasing (mm) and their ``sqrt(beta)`` (mm^0.5).
    area : float
        ``Aa``, mm².
    c4 : float
        ``(4/3) E*``, MPa.
    table : ndarray, shape (K + 2, 2)
        ``(d_k, dd/dg_k)`` at ``g_k = k dg`` for ``k = 0 .. K``; last row ``(dg, K)``.
    fmax : float
        Largest tabulated stress, MPa.
    """

    zs: np.ndarray
    sbs: np.ndarray
    area: float
    c4: float
    table: np.ndarray
    fmax: float

    def exact(self, fn, d0=float("nan")):
        """Exact ``D(fn)`` (mm) for ``fn > 0`` MPa."""
        return tile_solve(self.zs, self.sbs, float(fn) * self.area, self.c4, float(d0))

    def fn(self, d):
        """``fn(d)`` of the tile, MPa."""
        return self.c4 * _prefix_sums(self.zs, self.sbs, float(d))[0] / self.area


def build(z, beta, area, E_star, fmax, K=TABLE_SIZE) -> TileRelation:
    """Tabulate the tile's inverse relation ``D(fn)`` on ``0 <= fn <= fmax``.

    Parameters
    ----------
    z, beta : ndarray, shape (N,)
        Heights and tip radii of the tile's asperities, mm.
    area : float
        Apparent area of the tile ``Aa``, mm².
    E_star : float
        MPa.
    fmax : float
        Largest stress to tabulate, MPa (> 0).
    K : int
        Table intervals.

    Notes
    -----
    Nodes ``g_k = k g_max / K``, ``f_k = g_k^1.5``: ``d_k`` by :func:`tile_solve` (warm
    started from ``d_{k-1}``), slopes ``dd/dg = -(3/2) f^(1/3) / kn``; at ``k = 0`` the one-
    asperity limit ``-(Aa / (c4 sqrt(beta_max)))^(2/3)``.  Cost O(K N_touching).  The
    interpolation error is largest at low stress, where the relation has a kink at every
    height (tests/test_localization.py asserts below 1e-4 relative in ``fn`` from 1e-3 to
    0.3 MPa at K = :data:`TABLE_SIZE`).
    """
    order = np.argsort(-np.asarray(z, float), kind="stable")
    zs = np.ascontiguousarray(np.asarray(z, float)[order])
    sbs = np.ascontiguousarray(np.sqrt(np.asarray(beta, float)[order]))
    c4 = 4.0 / 3.0 * float(E_star)
    fmax = max(float(fmax), 1e-12)
    tab = np.empty((K + 2, 2))
    _build(zs, sbs, c4, float(area), fmax, int(K), tab)
    return TileRelation(zs, sbs, float(area), c4, tab, fmax)
