"""Harmonic fill of the missing points of a height map, in O(missing) work.

The definition is SurfaceTopography's ``interpolate_undefined_data`` (method ``harmonic``,
non-periodic map): the missing heights solve the discrete Laplace equation on the missing
points, with the valid 4-neighbours as Dirichlet values and the legs of the stencil that
leave the map dropped (a vanishing normal derivative at the edge).  SurfaceTopography
assembles that system with shifted copies of the whole map (O(ny nx) per stencil leg); here it
is assembled from the missing points and their neighbours only, so the cost is one pass to
find the missing points plus O(m log m) for ``m`` of them.
"""

from __future__ import annotations

import numpy as np

from ..errors import NumericalError

#: The four stencil legs ``(d_iy, d_ix)``.
_LEGS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def harmonic_fill(h, filled):
    """``h`` with the points ``filled`` replaced by the discrete harmonic interpolation.

    Parameters
    ----------
    h : ndarray, shape (ny, nx)
        Heights, mm; the values at ``filled`` are ignored.
    filled : ndarray of bool, shape (ny, nx)
        The points to fill (missing or spikes).

    Returns
    -------
    ndarray, shape (ny, nx)
        A copy of ``h``: the valid points unchanged (the same values), the filled ones solved.

    Raises
    ------
    NumericalError
        Every point is to be filled (the system is singular; not reachable from
        :func:`.topography.level_and_repair`, which refuses maps with more than half of their
        points missing).

    Notes
    -----
    For each filled point ``p = (iy, ix)`` with the legs ``n in N(p)`` that stay inside the
    map (at most 4)::

        sum_{n in N(p)} (h_n - h_p) = 0

    Unknown ``h_n`` go into the sparse matrix ``L`` (m, m) (diagonal ``-|N(p)|``, ``+1`` per
    filled neighbour); valid ``h_n`` go to the right-hand side ``r_p = -sum h_n``.  The
    unknowns are numbered in row-major order of their flat index ``f = iy nx + ix`` (sorted),
    so a neighbour's number is a binary search in the sorted missing indices.  ``L h = r`` is
    solved by SuperLU (``scipy.sparse.linalg.spsolve``); disconnected holes are decoupled
    blocks of the same system.  A connected region of missing points has valid points on
    its 4-neighbour rim unless it is the whole map, so the system is regular iff ``m < ny nx``.  Identical to SurfaceTopography's system (its unknowns are
    numbered in the order of its transposed map), so the two agree to solver round-off.
    """
    import scipy.sparse
    import scipy.sparse.linalg

    h = np.array(h, dtype=float, copy=True)
    ny, nx = h.shape
    flat = np.flatnonzero(filled)
    m = flat.size
    if m == 0:
        return h
    if m == h.size:
        raise NumericalError("harmonic fill: every point is missing, nothing to fill from")
    iy, ix = np.divmod(flat, nx)
    hv = h.reshape(-1)
    diag = np.zeros(m)
    rhs = np.zeros(m)
    rows, cols = [np.arange(m)], []
    for dy, dx in _LEGS:
        jy, jx = iy + dy, ix + dx
        inside = (jy >= 0) & (jy < ny) & (jx >= 0) & (jx < nx)
        p = np.flatnonzero(inside)
        g = jy[p] * nx + jx[p]
        diag[p] -= 1.0
        k = np.searchsorted(flat, g)
        unknown = (k < m) & (flat[np.minimum(k, m - 1)] == g)
        rows.append(p[unknown])
        cols.append(k[unknown])
        np.subtract.at(rhs, p[~unknown], hv[g[~unknown]])
    vals = np.concatenate([diag] + [np.ones(c.size) for c in cols])
    L = scipy.sparse.csr_matrix((vals, (np.concatenate(rows), np.concatenate([rows[0]] + cols))),
                                shape=(m, m))
    x = scipy.sparse.linalg.spsolve(L, rhs)
    hv[flat] = x
    return h
