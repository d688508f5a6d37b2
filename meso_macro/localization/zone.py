"""Drive asperities at their own positions with the interpolated FE fields, one ``d`` per cell.

Symbols (docs/model.md §1.5, §5.4-§5.6): asperity ``i`` of a
:class:`~meso_macro.localization.cells.Placement` has height ``z_i``, tip radius ``beta_i`` and
FE weights ``N_ia`` on the nodes ``a`` of its contact face.  At FE step ``t`` it reads

    fn_i(t) = sum_a N_ia fn_a(t)
    Δu_i(t) = Δu_{b_i}(t)                          if fn_{b_i}(t) > 0
            = sum_{a: fn_a > 0} N_ia Δu_a(t) / sum_{a: fn_a > 0} N_ia   otherwise

(``Δu_a(t) = u_a(t) - u_a(t-1)``, ``u_y`` mirrored: ``sy_i``), where ``b_i`` is the
*tributary node* of the asperity: the face corner with the largest ``N_ia``, whose quadrant of
the face (area ``A/4 = int N_a dA`` on a parallelogram face) is the node's share of the FE's
nodal contact quadrature.  The stress is interpolated because the FE's nodal stresses are
bilinear-consistent (``int sum_a N_a fn_a dA = sum_a A_a fn_a``, the FE force) and its
gradient is what ``patch`` and ``zone`` resolve.  The slip is not: the FE's contact law is
evaluated at the nodes only, and across a face whose nodes straddle the stick/slip boundary
``u`` jumps from the law's pre-slip (microns) to the plate's travel, so a bilinear ``Δu``
would push almost every asperity of that face past its slip distance
``c_i / k_i = τ π sqrt(beta δ) / (8 G*)`` and move the stick boundary by up to a face toward
the stick node (on the quick scene's 0.5 mm faces: +7 % of the friction force in the
stick/slip transient, −1.5 % while pressing, where symmetry gives 0).  Taking the tributary
node's increment puts the boundary where the FE's quadrature puts it.  An asperity in the
quadrant of a node that is open at ``t`` but in contact through the interpolated stress takes
the shape-function mean of the face's touching nodes (not the open node's free-surface motion).

Cell ``c`` (asperities ``I_c``) takes the mean stress of its active sites,
``fn_c(t) = mean_{i in I_c, fn_i > 0} fn_i(t)``, and its local separation is the tile's
inverse normal relation at that stress, ``d_c(t) = D(fn_c(t))``
(:mod:`meso_macro.localization.separation`: the flat position at which the whole surface
realization carries ``fn_c``; table lookup, polished to the exact root when ``exact``).
Asperities with ``fn_i = 0`` are outside the FE contact zone: open.  Then each asperity takes
the stick/slip step of :func:`meso_macro.meso.kernel.update` with its own ``Δu_i`` and tip
radius: ``δ_i = z_i - d_c``, ``k_i = 8 G* sqrt(beta_i δ_i)``,
``c_i = τ π beta_i δ_i``, trial ``q* = q + k Δu``, radial return to ``|q| <= c``.

A uniform FE field gives every cell the point localization's ``d`` (exactly, with ``exact``):
``patch`` then equals ``point``.  Asperities all at the nodes (weight 1) reproduce the point
localizations of those nodes; the zone on the quick scene follows the per-node sum
``2 sum_a A_a ft_a(t)`` to 2 % of its maximum over the whole history (the resolved fn
gradient within the tributary areas).  In a gradient, ``d`` is piecewise constant on the
cells; as the cell side ``h -> 0`` the drive tends to the gradient-resolved limit
``d_i = D(fn_i)``, with an error of order ``h²`` where the field is smooth.  The zone's
normal force ``sum_i (4/3) E* sqrt(beta_i) δ_i^1.5`` equals the FE force up to that cell error
and the finite-population scatter of the asperities (each full tile carries exactly its mean
stress).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .separation import build, lookup, tile_solve

#: Columns of the per-step and per-cell sums: Σq_x, Σq_y (N), Σw (N), ΣA (mm²), contacts.
SUMS = ("qx", "qy", "w", "area", "n_contact")


@njit(cache=True, error_model="numpy")
def _slip_increment(i, t, W, nid, tri, fn, ux, uy):
    """``Δu_i`` at step ``t``: the increment of the tributary node ``tri[i]`` if it touches
    (``fn > 0``), else the shape-function mean over the face's touching nodes; (0, 0) if none
    touches."""
    a0 = tri[i]
    n0 = nid[i, a0]
    if fn[t, n0] > 0.0:
        return ux[t, n0], uy[t, n0]
    wx = 0.0
    wy = 0.0
    ws = 0.0
    for a in range(4):
        n = nid[i, a]
        if fn[t, n] > 0.0:
            wx += W[i, a] * ux[t, n]
            wy += W[i, a] * uy[t, n]
            ws += W[i, a]
    if ws > 0.0:
        return wx / ws, wy / ws
    return 0.0, 0.0


@njit(cache=True, error_model="numpy")
def _cell_step(c, t, m, z, sb, bt, cstart, W, nid, tri, sy, fn, ux, uy, tile, tab, mat, q, dc,
               fnb, csum, dmap, smap):
    """Step ``t`` of cell ``c``: interpolate, ``d_c = D(fn_c)``, stick/slip; sums in csum[c].

    ``ux, uy`` (T, c) are the nodal increments ``Δu``, applied per asperity by
    :func:`_slip_increment`; ``dc[c]`` is NaN once the cell is released (every asperity open,
    ``q = 0``), so later steps without load cost nothing.
    """
    c4, g8, tpi, area, exact = mat[0], mat[1], mat[2], mat[3], mat[4]
    i0, i1 = cstart[c], cstart[c + 1]
    load = 0.0
    n_act = 0
    for i in range(i0, i1):
        f = 0.0
        for a in range(4):
            f += W[i, a] * fn[t, nid[i, a]]
        fnb[i] = f
        if f > 0.0:
            load += f
            n_act += 1
    target = load / n_act if n_act > 0 else 0.0          # fn_c: mean over active sites
    d = 0.0
    if target > 0.0:
        d = lookup(tab, target)
        if exact > 0.0:
            d = tile_solve(tile[0], tile[1], target * area, c4, d)
        dc[c] = d
    sx = 0.0
    sy_ = 0.0
    sw = 0.0
    sa = 0.0
    nc = 0.0
    if target <= 0.0 and dc[c] != dc[c]:      # released at an earlier step (d = NaN): no-op
        for j in range(5):
            csum[c, j] = 0.0
        if m >= 0:
            for i in range(i0, i1):
                dmap[m, i] = 0.0
                smap[m, i] = 0
        return
    if target <= 0.0:
        dc[c] = np.nan
    for i in range(i0, i1):
        dl = z[i] - d
        st = 0
        if target > 0.0 and fnb[i] > 0.0 and dl > 0.0:
            dux, duy = _slip_increment(i, t, W, nid, tri, fn, ux, uy)
            duy *= sy[i]
            k = g8 * math.sqrt(bt[i] * dl)
            cc = tpi * bt[i] * dl
            ax = q[i, 0] + k * dux
            ay = q[i, 1] + k * duy
            n2 = ax * ax + ay * ay
            st = 1
            if n2 > cc * cc:
                s = cc / math.sqrt(n2)
                ax *= s
                ay *= s
                st = 2
            q[i, 0] = ax
            q[i, 1] = ay
            sx += ax
            sy_ += ay
            sw += c4 * sb[i] * dl * math.sqrt(dl)
            sa += math.pi * bt[i] * dl
            nc += 1.0
        else:
            q[i, 0] = 0.0
            q[i, 1] = 0.0
            dl = 0.0
        if m >= 0:
            dmap[m, i] = dl / bt[i]
            smap[m, i] = st
    csum[c, 0] = sx
    csum[c, 1] = sy_
    csum[c, 2] = sw
    csum[c, 3] = sa
    csum[c, 4] = nc


@njit(cache=True, error_model="numpy")
def _reduce(csum, t, m, tot, cmap):
    for j in range(5):
        s = 0.0
        for c in range(csum.shape[0]):
            s += csum[c, j]
        tot[t, j] = s
    if m >= 0:
        for c in range(csum.shape[0]):
            for j in range(5):
                cmap[m, c, j] = csum[c, j]


# Deliberate twin of _path_parallel (range vs prange): cache=True would merge one function's.
@njit(cache=True, error_model="numpy")
def _path_serial(z, sb, bt, cstart, W, nid, tri, sy, fn, ux, uy, tile, tab, mat, mpos, q, dc,
                 tot, cmap, dmap, smap):
    C = cstart.shape[0] - 1
    fnb = np.empty(z.shape[0])
    csum = np.zeros((C, 5))
    for t in range(fn.shape[0]):
        m = mpos[t]
        for c in range(C):
            _cell_step(c, t, m, z, sb, bt, cstart, W, nid, tri, sy, fn, ux, uy, tile, tab, mat,
                       q, dc, fnb, csum, dmap, smap)
        _reduce(csum, t, m, tot, cmap)


@njit(cache=True, error_model="numpy", parallel=True)
def _path_parallel(z, sb, bt, cstart, W, nid, tri, sy, fn, ux, uy, tile, tab, mat, mpos, q,
                   dc, tot, cmap, dmap, smap):
    C = cstart.shape[0] - 1
    fnb = np.empty(z.shape[0])
    csum = np.zeros((C, 5))
    for t in range(fn.shape[0]):
        m = mpos[t]
        for c in prange(C):
            _cell_step(c, t, m, z, sb, bt, cstart, W, nid, tri, sy, fn, ux, uy, tile, tab, mat,
                       q, dc, fnb, csum, dmap, smap)
        _reduce(csum, t, m, tot, cmap)


@dataclass(frozen=True)
class CellRun:
    """Result of :func:`drive_cells` (T driving steps, M map steps, C cells, N asperities).

    Attributes
    ----------
    totals : ndarray, shape (T, 5)
        Per step, over all asperities: ``Σq_x, Σq_y`` (friction force on the rubber, N),
        ``Σw`` (normal force, N), ``ΣA`` (real contact area, mm²), contacts (count).
    cells : ndarray, shape (M, C, 5)
        The same sums per cell at the map steps.
    delta_beta : ndarray, shape (M, N), float32
        ``A_i / (π beta_i²) = δ_i / beta_i`` of each asperity at the map steps.
    state : ndarray, shape (M, N), int8
        0 open, 1 stick, 2 slip.
    """

    totals: np.ndarray
    cells: np.ndarray
    delta_beta: np.ndarray
    state: np.ndarray


def drive_cells(pl, tile, fn, u, params, map_steps=(), exact=False, parallel=False):
    """Drive a :class:`~meso_macro.localization.cells.Placement` by FE nodal histories.

    Parameters
    ----------
    pl : Placement
    tile : meso_macro.localization.separation.TileRelation
        The surface realization's normal relation (``D(fn)``).
    fn : ndarray, shape (T, c)
        Nodal normal stress at the driving steps, MPa.
    u : ndarray, shape (T, c, 2)
        Nodal tangential displacement (plate relative to the node), mm.
    params : meso_macro.meso.asperities.AsperityParams
        ``E*, G*, τ`` (the tip radii are the placement's own).
    map_steps : sequence of int
        Steps (indices into T) at which the per-asperity state and the cell sums are kept.
    exact : bool
        Polish every cell's ``d`` to the exact root of the tile relation (cost O(N_tile) per
        cell and step; the table alone is within ~1e-5 of ``fn`` at low stress).
    parallel : bool
        ``prange`` over cells.  Off by default; bit-identical either way.

    Returns
    -------
    CellRun

    Notes
    -----
    The algorithm is the module docstring's; one compiled loop over steps and cells
    (no Python loop over asperities).  ``u`` starts from 0 (the state at rest), as
    :func:`meso_macro.meso.kernel.drive`; the nodal increments ``Δu`` (T, c, 2) are formed once
    and each asperity takes its tributary node's (:func:`_slip_increment`).  Memory: O(N)
    state plus O(M N) maps; no (T, N) array is formed.
    """
    fn = np.ascontiguousarray(fn, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    T, N, C = fn.shape[0], pl.n, pl.n_cells
    mpos = np.full(T, -1, dtype=np.int64)
    for k, s in enumerate(map_steps):
        mpos[int(s)] = k
    M = len(map_steps)
    mat = np.array([4.0 / 3.0 * params.E_star, 8.0 * params.G_star, params.tau * math.pi,
                    tile.area, 1.0 if exact else 0.0])
    tot = np.zeros((T, 5))
    cmap = np.zeros((M, C, 5))
    dmap = np.zeros((M, N), dtype=np.float32)
    smap = np.zeros((M, N), dtype=np.int8)
    run = _path_parallel if parallel else _path_serial
    ip = pl.interp
    du = np.diff(u, axis=0, prepend=0.0)                    # nodal increments, u_{-1} = 0
    run(np.ascontiguousarray(pl.z), np.sqrt(pl.beta), np.ascontiguousarray(pl.beta),
        pl.cstart, np.ascontiguousarray(ip.weights), np.ascontiguousarray(ip.nodes),
        ip.tributary(), np.ascontiguousarray(ip.sy, dtype=np.float64), fn,
        np.ascontiguousarray(du[..., 0]), np.ascontiguousarray(du[..., 1]),
        (tile.zs, tile.sbs), tile.table, mat, mpos, np.zeros((N, 2)), np.zeros(C), tot, cmap,
        dmap, smap)
    return CellRun(tot, cmap, dmap, smap)


def tile_relation(surface, beta0, params, fn_max):
    """The :class:`~meso_macro.localization.separation.TileRelation` of a surface realization
    up to the stress ``fn_max`` (MPa)."""
    return build(surface.z, surface.tip_radii(beta0), surface.area, params.E_star,
                 1.01 * float(fn_max))
