"""Asperities at their own positions: a patch around a point or the whole contact zone, in cells.

A *placement* puts the asperities of a surface realization (heights ``z``, tip radii ``beta``,
positions ``(x, y)`` in ``[0, L)^2``: lattice sites or measured summits) on the plate plane:

- ``patch``: the L x L surface centred on an evaluation point ``(x_p, y_p)``;
- ``zone``: the surface repeated with period L over the whole apparent contact zone (for a
  half model both sides of ``y = 0``; the field is mirrored, the asperities are not).

Each asperity gets the FE interpolation weights at its position
(:func:`meso_macro.localization.faces.locate`); the ones off the FE contact surface, or on
faces none of whose nodes ever touches, are open for the whole history and dropped.  The rest
are grouped into square *cells* of side ``h``: the local separation ``d`` is one unknown per
cell (:mod:`meso_macro.localization.zone`).

Cell size.  ``h = sqrt(K Aa / N)`` holds ``K`` asperities on average (``K = CELL_ASPERITIES``
when ``localize.cell`` is null: 0.1 mm at the paper's density, half its FE contact element).
A cell's separation is the whole tile's ``D(fn_c)`` (:mod:`.separation`), so a cell needs no
population of its own; the cell side only sets how finely ``d`` follows the FE stress: the
cell error falls as ``h^2`` where the field is smooth and as ``h`` where cells cut the contact
edge (docs/accuracy.md and tests/test_localization.py measure both).  The cost is per
asperity, not per cell, so smaller cells are affordable; they resolve nothing finer than the
FE's own bilinear field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .faces import Interpolant, contact_faces, locate

#: Asperities per cell when ``localize.cell`` is null.
CELL_ASPERITIES = 100


def auto_cell(area, n_asperities, k=CELL_ASPERITIES):
    """Cell side ``h = sqrt(k Aa / N)`` (mm) holding ``k`` asperities on average."""
    return math.sqrt(k * float(area) / max(int(n_asperities), 1))


@dataclass(frozen=True)
class Placement:
    """Asperities on the plate plane, sorted by cell.

    Attributes
    ----------
    x, y, z, beta : ndarray, shape (N,)
        Position (mm), height (mm) and tip radius (mm) of each asperity.
    cstart : ndarray, shape (C + 1,), int64
        Asperities ``cstart[c] : cstart[c + 1]`` belong to cell ``c``.
    cell_ij : ndarray, shape (C, 2), int64
        Column and row of each cell in the grid of side ``h`` anchored at ``origin``.
    origin : ndarray, shape (2,)
        Lower-left corner of cell ``(0, 0)``, mm.
    h : float
        Cell side, mm.
    aper : float
        Apparent area per asperity ``Aa / N_surface``, mm^2.
    interp : Interpolant
        FE interpolation weights of each asperity.
    """

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    beta: np.ndarray
    cstart: np.ndarray
    cell_ij: np.ndarray
    origin: np.ndarray
    h: float
    aper: float
    interp: Interpolant

    @property
    def n(self) -> int:
        """Number of asperities N."""
        return int(self.z.size)

    @property
    def n_cells(self) -> int:
        """Number of cells C."""
        return int(self.cstart.size - 1)

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)`` of the cell grid spanned by ``cell_ij``."""
        return (int(self.cell_ij[:, 1].max()) + 1, int(self.cell_ij[:, 0].max()) + 1)

    def cell_centres(self) -> np.ndarray:
        """``(x, y)`` of each cell's centre, shape (C, 2), mm."""
        return self.origin[None, :] + (self.cell_ij + 0.5) * self.h


def _group(pts, origin, h, aper, inside, interp, keep):
    """Sort the kept located asperities ``pts = (x, y, z, beta)`` by cell: the Placement."""
    x, y, z, beta = (np.asarray(v)[inside][keep] for v in pts)
    w, nodes, sy = interp.weights[keep], interp.nodes[keep], interp.sy[keep]
    ij = np.floor((np.c_[x, y] - origin[None, :]) / h).astype(np.int64).reshape(-1, 2)
    shift = ij.min(axis=0) if ij.size else np.zeros(2, np.int64)
    ij -= shift[None, :]
    origin = np.asarray(origin, float) + h * shift
    key = ij[:, 1] * (int(ij[:, 0].max(initial=0)) + 1) + ij[:, 0]
    order = np.argsort(key, kind="stable")
    _, first = np.unique(key[order], return_index=True)
    cstart = np.r_[first, key.size].astype(np.int64)
    cell_ij = ij[order][first]
    return Placement(x[order], y[order], z[order], beta[order], cstart, cell_ij, origin,
                     float(h), float(aper),
                     Interpolant(w[order], nodes[order], sy[order]))


def _fe_geometry(hist):
    """Candidates' ``(x, y)`` (c, 2), contact faces (f, 4) and whether each node ever touches."""
    xy = hist["nodes"][hist["contact_nodes"], :2]
    faces = contact_faces(hist["cells"], hist["contact_nodes"])
    touches = np.any(hist["fn"] > 0.0, axis=0)
    return xy, faces, touches


def _check_faces(faces):
    if faces.shape[0] == 0:
        raise InputError("the fem artifact has no contact faces (hex faces on the contact "
                         "candidates): patch and zone need mesh/cells", key="localize.mode")


def _place(geo, pts, origin, h, aper, half):
    """Locate ``pts = (x, y, z, beta)`` on the contact faces, drop the never-touching ones."""
    xy, faces, touches = geo
    _check_faces(faces)
    inside, interp = locate(xy, faces, pts[0], pts[1], half)
    keep = touches[interp.nodes].any(axis=1)
    return _group(pts, origin, h, aper, inside, interp, keep)


def place_patch(hist, surface, beta0, centre, cell, half):
    """The surface's L x L patch centred on ``centre`` (mm), in cells of side ~``cell``.

    Parameters
    ----------
    hist : dict
        FE arrays ``nodes (n, 3), cells (m, 8), contact_nodes (c,), fn (T, c)``.
    surface : meso_macro.meso.surface.Surface
    beta0 : float
        Tip radius of asperities without a stored one, mm.
    centre : (float, float)
    cell : float or None
        Cell side, mm; None: :func:`auto_cell`.  Rounded so that ``m = round(L / cell) >= 1``
        equal cells tile the patch.
    half : bool

    Returns
    -------
    Placement
    """
    L = surface.side
    h0 = auto_cell(surface.area, surface.z.size) if cell is None else float(cell)
    m = max(1, int(round(L / h0)))
    sx, sy = surface.xy()
    origin = np.array([centre[0] - 0.5 * L, centre[1] - 0.5 * L])
    x, y = sx + origin[0], sy + origin[1]
    return _place(_fe_geometry(hist), (x, y, surface.z, surface.tip_radii(beta0)), origin,
                  L / m, surface.area / surface.z.size, half)


def place_zone(hist, surface, beta0, cell, half):
    """The surface repeated with period L over the FE contact zone, in cells of side ``h``.

    Notes
    -----
    Tiles ``(k_x, k_y)`` covering ``|x|, |y| <= r`` where ``r`` is the largest distance from
    the axis of a node of a face with a node that touches at some step; asperity ``i`` of tile
    ``k`` is at ``(x_i + k_x L, y_i + k_y L)``; those with ``sqrt(x² + y²) <= r`` are located
    on the faces.  The cell grid is anchored at the origin, so ``y = 0``
    is a cell edge.
    """
    geo = _fe_geometry(hist)
    xy, faces, touches = geo
    _check_faces(faces)
    live = faces[touches[faces].any(axis=1)]
    if live.size == 0:
        raise InputError("no contact node ever touches: the zone is empty", key="localize.mode")
    r = float(np.hypot(xy[live, 0], xy[live, 1]).max())      # reach of the touching faces
    L = surface.side
    k = np.arange(math.floor(-r / L), math.ceil(r / L))
    sx, sy = surface.xy()
    kx, ky = np.meshgrid(k, k, indexing="ij")
    x = (sx[None, :] + L * kx.ravel()[:, None]).ravel()
    y = (sy[None, :] + L * ky.ravel()[:, None]).ravel()
    near = np.hypot(x, y) <= r
    nt = kx.size
    z = np.tile(surface.z, nt)[near]
    beta = np.tile(surface.tip_radii(beta0), nt)[near]
    h = auto_cell(surface.area, surface.z.size) if cell is None else float(cell)
    return _place(geo, (x[near], y[near], z, beta), np.zeros(2), h,
                  surface.area / surface.z.size, half)
