"""Drive asperities at their own positions with the interpolated FE fields, one ``d`` per cell.

Symbols (model.md §1, §5): asperity ``i`` of a :class:`~meso_macro.localization.cells.Placement`
has height ``z_i``, tip radius ``beta_i`` and FE weights ``N_ia`` on the nodes ``a`` of its
contact face.  At FE step ``t`` it reads

    fn_i(t) = sum_a N_ia fn_a(t)          u_i(t) = sum_a N_ia u_a(t)   (u_y mirrored: sy_i)

Cell ``c`` (asperities ``I_c``, apparent area per asperity ``a``) carries the FE load sampled at
its asperities, ``P_c(t) = a sum_{i in I_c} fn_i(t)``; its separation ``d_c(t)`` solves

    (4/3) E* sum_{i in I_c, fn_i > 0} sqrt(beta_i) (z_i - d_c)_+^(3/2) = P_c(t)

(bracketed Newton on ``P(d)^(2/3)`` as :func:`meso_macro.meso.normal.solve_d`, warm started
from ``d_c(t-1)``).  Asperities with ``fn_i = 0`` are outside the FE contact zone: open.
Then each asperity takes the stick/slip step of :func:`meso_macro.meso.kernel.update` with its
own ``Δu_i = u_i(t) - u_i(t-1)`` and tip radius: ``k_i = 8 G* sqrt(beta_i δ_i)``,
``c_i = τ π beta_i δ_i``.

By construction the zone's normal force ``sum_c P_c`` is the quadrature of the FE stress on
the asperity sites, whatever the cell size; the cell size decides how the load is shared
between the asperities of a cell.  Uniform fields with one cell reproduce the point
localization (one ``d`` for the surface) to round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

#: Relative residual of the per-cell normal solve.
RTOL = 1e-13
MAX_ITER = 100
#: Below this many asperities the serial sweep over cells is used.
PARALLEL_MIN_N = 20_000
#: Columns of the per-step and per-cell sums: Σq_x, Σq_y (N), Σw (N), ΣA (mm²), contacts.
SUMS = ("qx", "qy", "w", "area", "n_contact")


@njit(cache=True, error_model="numpy")
def _cell_d(z, sb, fnb, i0, i1, target, c4, d0):
    """Separation of one cell carrying ``target`` (N) on its active asperities (fnb > 0)."""
    zmax = -np.inf
    sbmax = 0.0
    ssb = 0.0
    for i in range(i0, i1):
        if fnb[i] > 0.0:
            ssb += sb[i]
            if z[i] > zmax:
                zmax = z[i]
                sbmax = sb[i]
    lo = zmax - (target / (c4 * sbmax)) ** (2.0 / 3.0)
    hi = zmax - (target / (c4 * ssb)) ** (2.0 / 3.0)
    t23 = target ** (2.0 / 3.0)
    d = d0 if lo < d0 < hi else lo
    for _ in range(MAX_ITER):
        s15 = 0.0
        s05 = 0.0
        for i in range(i0, i1):
            if fnb[i] > 0.0:
                dl = max(z[i] - d, 0.0)
                r = math.sqrt(dl)
                s15 += sb[i] * dl * r
                s05 += sb[i] * r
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
def _cell_step(c, t, m, z, sb, bt, cstart, W, nid, sy, fn, ux, uy, aper, mat, q, up, dc, fnb,
               csum, dmap, smap):
    """Step ``t`` of cell ``c``: interpolate, solve ``d_c``, stick/slip; sums into csum[c]."""
    c4, g8, tpi = mat[0], mat[1], mat[2]
    i0, i1 = cstart[c], cstart[c + 1]
    load = 0.0
    for i in range(i0, i1):
        f = 0.0
        for a in range(4):
            f += W[i, a] * fn[t, nid[i, a]]
        fnb[i] = f
        load += f
    target = aper * load
    d = dc[c]
    if target > 0.0:
        d = _cell_d(z, sb, fnb, i0, i1, target, c4, dc[c])
        dc[c] = d
    sx = 0.0
    sy_ = 0.0
    sw = 0.0
    sa = 0.0
    nc = 0.0
    for i in range(i0, i1):
        vx = 0.0
        vy = 0.0
        for a in range(4):
            vx += W[i, a] * ux[t, nid[i, a]]
            vy += W[i, a] * uy[t, nid[i, a]]
        vy *= sy[i]
        dux = vx - up[i, 0]
        duy = vy - up[i, 1]
        up[i, 0] = vx
        up[i, 1] = vy
        dl = z[i] - d
        st = 0
        if target > 0.0 and fnb[i] > 0.0 and dl > 0.0:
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


@njit(cache=True, error_model="numpy")
def _path_serial(z, sb, bt, cstart, W, nid, sy, fn, ux, uy, aper, mat, mpos, q, up, dc, tot,
                 cmap, dmap, smap):
    C = cstart.shape[0] - 1
    fnb = np.empty(z.shape[0])
    csum = np.zeros((C, 5))
    for t in range(fn.shape[0]):
        m = mpos[t]
        for c in range(C):
            _cell_step(c, t, m, z, sb, bt, cstart, W, nid, sy, fn, ux, uy, aper, mat, q, up,
                       dc, fnb, csum, dmap, smap)
        _reduce(csum, t, m, tot, cmap)


@njit(cache=True, error_model="numpy", parallel=True)
def _path_parallel(z, sb, bt, cstart, W, nid, sy, fn, ux, uy, aper, mat, mpos, q, up, dc, tot,
                   cmap, dmap, smap):
    C = cstart.shape[0] - 1
    fnb = np.empty(z.shape[0])
    csum = np.zeros((C, 5))
    for t in range(fn.shape[0]):
        m = mpos[t]
        for c in prange(C):
            _cell_step(c, t, m, z, sb, bt, cstart, W, nid, sy, fn, ux, uy, aper, mat, q, up,
                       dc, fnb, csum, dmap, smap)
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


def drive_cells(pl, fn, u, params, map_steps=(), parallel=None):
    """Drive a :class:`~meso_macro.localization.cells.Placement` by FE nodal histories.

    Parameters
    ----------
    pl : Placement
    fn : ndarray, shape (T, c)
        Nodal normal stress at the driving steps, MPa.
    u : ndarray, shape (T, c, 2)
        Nodal tangential displacement (plate relative to the node), mm.
    params : meso_macro.meso.asperities.AsperityParams
        ``E*, G*, τ`` (the tip radii are the placement's own).
    map_steps : sequence of int
        Steps (indices into T) at which the per-asperity state and the cell sums are kept.
    parallel : bool or None
        ``prange`` over cells; None: from N and the thread count.

    Returns
    -------
    CellRun

    Notes
    -----
    The algorithm is the module docstring's; one compiled loop over steps and cells
    (no Python loop over asperities).  ``u`` starts from 0 (the state at rest), as
    :func:`meso_macro.meso.kernel.drive`.  Memory: O(N) state plus O(M N) maps; no (T, N)
    array is formed.
    """
    fn = np.ascontiguousarray(fn, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    T, N, C = fn.shape[0], pl.n, pl.n_cells
    mpos = np.full(T, -1, dtype=np.int64)
    for k, s in enumerate(map_steps):
        mpos[int(s)] = k
    M = len(map_steps)
    mat = np.array([4.0 / 3.0 * params.E_star, 8.0 * params.G_star, params.tau * math.pi])
    tot = np.zeros((T, 5))
    cmap = np.zeros((M, C, 5))
    dmap = np.zeros((M, N), dtype=np.float32)
    smap = np.zeros((M, N), dtype=np.int8)
    par = (N >= PARALLEL_MIN_N and numba.get_num_threads() > 1) if parallel is None \
        else bool(parallel)
    run = _path_parallel if par else _path_serial
    ip = pl.interp
    run(np.ascontiguousarray(pl.z), np.sqrt(pl.beta), np.ascontiguousarray(pl.beta),
        pl.cstart, np.ascontiguousarray(ip.weights), np.ascontiguousarray(ip.nodes),
        np.ascontiguousarray(ip.sy, dtype=np.float64), fn, np.ascontiguousarray(u[..., 0]),
        np.ascontiguousarray(u[..., 1]), float(pl.aper), mat, mpos, np.zeros((N, 2)),
        np.zeros((N, 2)), np.zeros(C), tot, cmap, dmap, smap)
    return CellRun(tot, cmap, dmap, smap)
