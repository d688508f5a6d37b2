"""Hexahedral meshes for the macroscale FE stage.

The hemisphere (:func:`hemisphere_mesh`) follows one fixed convention that the contact code
relies on: radius ``R``, pole (lowest point) at the origin, centre at ``(0, 0, R)``, flat top
face on ``z = R``, curved surface below; the rigid plate is the plane ``z = 0``.  The half model
keeps ``y >= 0`` and has its symmetry plane on ``y = 0``.

The mesh is made with gmsh's Python API: a tetrahedral mesh graded from ``2 h_contact`` near
the pole to ``2 h_far`` (HXT, ``Mesh.Algorithm3D = 10``), split into all hexahedra by
``Mesh.SubdivisionAlgorithm = 2`` (each tetrahedron into four hexahedra with about half its
edge), so the hex edge is ``h_contact`` near the pole and ``h_far`` far from it.

:func:`box_mesh` gives structured (optionally distorted) boxes for tests.

Units: mm.
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from meso_macro.errors import NumericalError

__all__ = ["Mesh", "MeshQuality", "hemisphere_mesh", "box_mesh", "scaled_jacobians",
           "orient_cells"]

#: For each hex8 corner (VTK / gmsh ordering), its three edge neighbours in right-handed order.
_CORNER_NEIGHBOURS = np.array([[1, 3, 4], [2, 0, 5], [3, 1, 6], [0, 2, 7],
                               [7, 5, 0], [4, 6, 1], [5, 7, 2], [6, 4, 3]])

#: Mirror permutation of a hex8 (swaps nodes 1<->3 and 5<->7): turns a left-handed cell
#: right-handed.
_MIRROR = np.array([0, 3, 2, 1, 4, 7, 6, 5])

_GMSH_HEX8 = 5
_GMSH_QUAD4 = 3


@dataclass(frozen=True)
class MeshQuality:
    """Size and shape statistics of a hexahedral mesh.

    Attributes
    ----------
    n_nodes, n_cells : int
        Node and hexahedron counts.
    min_scaled_jacobian, mean_scaled_jacobian : float
        Worst and mean over cells of the cell's worst corner scaled Jacobian (1 for a cube,
        <= 0 for an inverted or degenerate corner).
    mesh_time : float
        Wall time of the mesh generation in s (0 when not measured).
    """

    n_nodes: int
    n_cells: int
    min_scaled_jacobian: float
    mean_scaled_jacobian: float
    mesh_time: float = 0.0

    def as_dict(self) -> dict:
        """Return the statistics as a plain ``dict`` (e.g. for HDF5 attributes)."""
        return {"n_nodes": self.n_nodes, "n_cells": self.n_cells,
                "min_scaled_jacobian": self.min_scaled_jacobian,
                "mean_scaled_jacobian": self.mean_scaled_jacobian,
                "mesh_time": self.mesh_time}


@dataclass(frozen=True)
class Mesh:
    """An 8-node hexahedral mesh with the node sets the FE stage needs.

    Attributes
    ----------
    nodes : ndarray, shape (n, 3), float64
        Node coordinates in mm.
    cells : ndarray, shape (m, 8), int64
        Hexahedra, VTK / gmsh hex8 ordering: nodes 0-3 one face, counter-clockwise seen from
        the opposite face 4-7 (node 4 above node 0), so the Jacobian is positive everywhere.
    top : ndarray, shape (k,), int64
        Nodes on the flat top face ``z = R`` (box: ``z = lz``), sorted.
    symmetry : ndarray, shape (k,), int64
        Nodes on the symmetry plane ``y = 0`` (half hemisphere; box: ``y = 0``); empty for the
        full hemisphere.  Sorted.
    surface : ndarray, shape (k,), int64
        Nodes on the curved surface (box: the bottom face ``z = 0``), sorted.
    surface_quads : ndarray, shape (f, 4), int64
        Quadrilateral faces of the curved surface (box: bottom face), numbered so that their
        normal ``(x1 - x0) x (x3 - x0)`` points out of the body.
    quality : MeshQuality
        Counts, scaled-Jacobian statistics and mesh time.
    radius : float or None
        Hemisphere radius (``None`` for a box).
    half : bool
        Whether this is the half model (``y >= 0``).
    info : dict
        Generation parameters and, for the hemisphere, ``"projection"``: the largest relative
        radial correction applied to put the surface nodes exactly on the sphere.

    Notes
    -----
    In the half model the nodes on ``y = 0`` carry only the ``y >= 0`` half of their
    tributary area (:func:`meso_macro.fem.hex8.surface_tributary_areas`), consistently with
    the half body: full-body forces are twice the half model's.
    """

    nodes: np.ndarray
    cells: np.ndarray
    top: np.ndarray
    symmetry: np.ndarray
    surface: np.ndarray
    surface_quads: np.ndarray
    quality: MeshQuality
    radius: float | None = None
    half: bool = False
    info: dict = field(default_factory=dict)

    @property
    def n_nodes(self) -> int:
        """Number of nodes ``n``."""
        return int(self.nodes.shape[0])

    @property
    def n_cells(self) -> int:
        """Number of hexahedra ``m``."""
        return int(self.cells.shape[0])


# ---------------------------------------------------------------- quality
def scaled_jacobians(nodes, cells):
    """Corner scaled Jacobians of hexahedra.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
    cells : ndarray, shape (m, 8)
        VTK / gmsh hex8 ordering.

    Returns
    -------
    ndarray, shape (m, 8)
        At each corner, ``det[e1, e2, e3] / (|e1| |e2| |e3|)`` of its three edges taken in
        right-handed order.

    Notes
    -----
    This is the Verdict / Cubit definition: 1 at every corner of a cube, 0 for a degenerate
    corner, negative for an inverted one.  The cell's quality is its minimum over corners.
    """
    x = np.asarray(nodes, dtype=float)[np.asarray(cells)]            # (m, 8, 3)
    e = x[:, _CORNER_NEIGHBOURS, :] - x[:, :, None, :]               # (m, 8, 3, 3)
    det = np.linalg.det(e)
    norms = np.prod(np.linalg.norm(e, axis=-1), axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        sj = np.where(norms > 0.0, det / np.where(norms > 0.0, norms, 1.0), 0.0)
    return sj


def orient_cells(nodes, cells):
    """Return the cells renumbered so that every one is right-handed.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
    cells : ndarray, shape (m, 8)

    Returns
    -------
    cells : ndarray, shape (m, 8), int64
        Cells whose corner scaled Jacobians are negative at every corner are mirrored
        (nodes 1 <-> 3, 5 <-> 7); the others are unchanged.
    sj : ndarray, shape (m,)
        Each cell's minimum corner scaled Jacobian after the renumbering.

    Raises
    ------
    NumericalError
        If a cell has corners of both signs or a degenerate corner (an inverted element that
        renumbering cannot fix).
    """
    cells = np.array(cells, dtype=np.int64)
    sj = scaled_jacobians(nodes, cells)
    flip = np.all(sj < 0.0, axis=1)
    if np.any(flip):
        cells[flip] = cells[flip][:, _MIRROR]
        sj[flip] = scaled_jacobians(nodes, cells[flip])
    sj_min = sj.min(axis=1)
    bad = np.flatnonzero(sj_min <= 0.0)
    if bad.size:
        raise NumericalError(
            f"mesh: {bad.size} of {cells.shape[0]} hexahedra are inverted or degenerate "
            f"(worst scaled Jacobian {sj_min.min():.3g} in cell {int(bad[np.argmin(sj_min[bad])])})")
    return cells, sj_min


def _quality(nodes, cells, sj_min, mesh_time=0.0) -> MeshQuality:
    return MeshQuality(n_nodes=int(nodes.shape[0]), n_cells=int(cells.shape[0]),
                       min_scaled_jacobian=float(sj_min.min()),
                       mean_scaled_jacobian=float(sj_min.mean()), mesh_time=float(mesh_time))


def _orient_quads_outward(nodes, quads, inside_point):
    """Renumber quads so their normal ``(x1 - x0) x (x3 - x0)`` points away from
    ``inside_point``."""
    x = nodes[quads]
    normal = np.cross(x[:, 1] - x[:, 0], x[:, 3] - x[:, 0])
    outward = np.einsum("fk,fk->f", normal, x.mean(axis=1) - inside_point) > 0.0
    quads = quads.copy()
    quads[~outward] = quads[~outward][:, ::-1]
    return quads


# ---------------------------------------------------------------- gmsh
@contextlib.contextmanager
def _gmsh_session(options, quiet=True):
    """Give a gmsh module with a fresh current model and the given options for a ``with``
    block.

    gmsh is initialised here and finalised on exit.  If the caller already has a gmsh session
    open it is reused and left open: only the model made here is removed, and the caller's
    current model and option values are restored.  gmsh's Ctrl-C handler is not installed
    (``interruptible=False``), so this works off the main thread too.
    """
    import gmsh  # lazy: the wheel links GL libraries; only the FE stage needs it

    options = {"General.Terminal": 0 if quiet else 1, **options}
    owner = not gmsh.isInitialized()
    if owner:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    else:
        previous = gmsh.model.getCurrent()
        saved = {key: gmsh.option.getNumber(key) for key in options}
    try:
        for key, val in options.items():
            gmsh.option.setNumber(key, val)
        gmsh.model.add("meso_macro_hemisphere")
        yield gmsh
    finally:
        if owner:
            gmsh.finalize()
        else:
            gmsh.model.remove()
            gmsh.model.setCurrent(previous)
            for key, val in saved.items():
                gmsh.option.setNumber(key, val)


#: gmsh options of the hemisphere mesh: sizes from the background field only, HXT,
#: subdivision of every tetrahedron into four hexahedra.
_HEMISPHERE_OPTIONS = {"Mesh.MeshSizeExtendFromBoundary": 0, "Mesh.MeshSizeFromPoints": 0,
                       "Mesh.MeshSizeFromCurvature": 0, "Mesh.Algorithm3D": 10,
                       "Mesh.SubdivisionAlgorithm": 2}


def _size_formula(h_contact, r_refine, h_far, growth):
    """gmsh MathEval formula of the *tetrahedron* size: twice the wanted hex edge.

    Hex edge ``h(d) = min(h_far, max(h_contact, h_contact + growth (d - r_refine)))`` with ``d``
    the distance from the pole (the origin).
    """
    d = "sqrt(x*x + y*y + z*z)"
    return (f"2*min({h_far!r}, max({h_contact!r}, "
            f"{h_contact!r} + {growth!r}*({d} - {r_refine!r})))")


def _classify_surfaces(gmsh, radius):
    """Split the model's surfaces into curved (sphere), top (z = R) and symmetry (y = 0)."""
    curved, top, sym = [], [], []
    tol = 1e-6 * radius
    for _, tag in gmsh.model.getEntities(2):
        _, ymin, zmin, _, ymax, zmax = gmsh.model.getBoundingBox(2, tag)
        kind = gmsh.model.getType(2, tag)
        if kind == "Plane" and abs(zmin - radius) < 10 * tol and abs(zmax - radius) < 10 * tol:
            top.append(tag)
        elif kind == "Plane" and abs(ymin) < 10 * tol and abs(ymax) < 10 * tol:
            sym.append(tag)
        else:
            curved.append(tag)
    return curved, top, sym


def _surface_quads(gmsh, tags):
    """Quad4 node tags of the given gmsh surfaces, shape (f, 4)."""
    out = []
    for tag in tags:
        types, _, conn = gmsh.model.mesh.getElements(2, tag)
        for t, c in zip(types, conn):
            if t != _GMSH_QUAD4:
                raise NumericalError(f"mesh: surface {tag} has gmsh elements of type {t}, "
                                     "expected only quadrilaterals after subdivision")
            out.append(np.asarray(c, dtype=np.int64).reshape(-1, 4))
    return np.concatenate(out) if out else np.zeros((0, 4), dtype=np.int64)


def _read_gmsh_mesh(gmsh, radius):
    """Nodes, hexahedra and the face sets of the current gmsh model, compactly renumbered."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    tags = np.asarray(tags, dtype=np.int64)
    coords = np.asarray(coords, dtype=float).reshape(-1, 3)
    types, _, conn = gmsh.model.mesh.getElements(3)
    if list(types) != [_GMSH_HEX8]:
        raise NumericalError(f"mesh: gmsh produced 3-D element types {list(types)}, "
                             "expected only 8-node hexahedra")
    cells = np.asarray(conn[0], dtype=np.int64).reshape(-1, 8)
    curved, top, sym = _classify_surfaces(gmsh, radius)
    quads = {name: _surface_quads(gmsh, t)
             for name, t in (("curved", curved), ("top", top), ("symmetry", sym))}

    # compact renumbering over the nodes the hexahedra use
    used = np.unique(cells)
    lookup = np.full(tags.max() + 1, -1, dtype=np.int64)
    lookup[tags] = np.arange(tags.size)
    nodes = coords[lookup[used]]
    new = np.full(tags.max() + 1, -1, dtype=np.int64)
    new[used] = np.arange(used.size)
    cells = new[cells]
    quads = {k: new[q] for k, q in quads.items()}
    for k, q in quads.items():
        if np.any(q < 0):
            raise NumericalError(f"mesh: {k} surface nodes are not used by any hexahedron")
    return nodes, cells, quads


def _project_to_sphere(nodes, node_ids, centre, radius):
    """Move ``node_ids`` radially onto the sphere; return the largest relative move."""
    d = nodes[node_ids] - centre
    r = np.linalg.norm(d, axis=1)
    nodes[node_ids] = centre + d * (radius / r)[:, None]
    return float(np.max(np.abs(r - radius)) / radius) if r.size else 0.0


def hemisphere_mesh(radius, h_contact, r_refine, h_far, half=True, quiet=True, growth=0.3):
    """Graded all-hexahedral mesh of the hemisphere, refined at the pole.

    Parameters
    ----------
    radius : float
        Hemisphere radius ``R`` in mm.  Pole at the origin, centre at ``(0, 0, R)``, flat
        top face on ``z = R``.
    h_contact : float
        Hex edge (mm) within ``r_refine`` of the pole.
    r_refine : float
        Radius (mm) of the refined region around the pole (distance from the origin).
    h_far : float
        Largest hex edge (mm), far from the pole.
    half : bool, optional
        Half model ``y >= 0`` with symmetry plane ``y = 0`` (default), else the full body.
    quiet : bool, optional
        Silence gmsh's terminal output (default).
    growth : float, optional
        Rate (mm per mm) at which the hex edge grows beyond ``r_refine``: the edge at distance
        ``d`` from the pole is ``min(h_far, max(h_contact, h_contact + growth (d - r_refine)))``.

    Returns
    -------
    Mesh
        ``top`` the nodes on ``z = R``; ``symmetry`` those on ``y = 0`` (empty when
        ``half=False``); ``surface`` those of the curved surface, with its quads in
        ``surface_quads`` (outward normal); ``quality`` the counts, scaled Jacobians and the
        gmsh wall time.

    Raises
    ------
    ValueError
        If a size is not positive or ``h_contact > h_far``.
    NumericalError
        If gmsh's mesh has an inverted hexahedron, or element types other than hex8 / quad4.

    Notes
    -----
    gmsh builds a tetrahedral mesh of size ``2 h(d)`` (MathEval background field, HXT
    algorithm) and subdivides every tetrahedron into four hexahedra
    (``Mesh.SubdivisionAlgorithm = 2``), halving the edges.  gmsh places the new nodes of the
    curved surface on the sphere; they are projected onto it again (to round-off) regardless,
    and the largest correction is recorded in ``info["projection"]``.

    With ``R = 11``, ``h_contact = 0.2``, ``r_refine = 3``, ``h_far = 1.5`` (half model) this
    gives about 13,000 nodes and 11,000 hexahedra.
    """
    for name, v in (("radius", radius), ("h_contact", h_contact), ("h_far", h_far)):
        if not v > 0.0:
            raise ValueError(f"{name} must be > 0, got {v!r}")
    if h_contact > h_far:
        raise ValueError(f"h_contact ({h_contact}) must be <= h_far ({h_far})")
    if r_refine < 0.0 or growth <= 0.0:
        raise ValueError("r_refine must be >= 0 and growth > 0")
    radius = float(radius)
    t0 = time.perf_counter()
    with _gmsh_session(_HEMISPHERE_OPTIONS, quiet) as gmsh:
        gmsh.model.occ.addSphere(0.0, 0.0, radius, radius, angle1=-math.pi / 2, angle2=0.0,
                                 angle3=math.pi if half else 2 * math.pi)
        gmsh.model.occ.synchronize()
        fld = gmsh.model.mesh.field.add("MathEval")
        gmsh.model.mesh.field.setString(fld, "F", _size_formula(
            float(h_contact), float(r_refine), float(h_far), float(growth)))
        gmsh.model.mesh.field.setAsBackgroundMesh(fld)
        try:
            gmsh.model.mesh.generate(3)
        except Exception as err:   # gmsh raises a bare Exception with its last error
            raise NumericalError(f"mesh: gmsh failed to mesh the hemisphere: {err}") from err
        nodes, cells, quads = _read_gmsh_mesh(gmsh, radius)
    mesh_time = time.perf_counter() - t0

    centre = np.array([0.0, 0.0, radius])
    surface = np.unique(quads["curved"])
    moved = _project_to_sphere(nodes, surface, centre, radius)
    top = np.unique(quads["top"])
    nodes[top, 2] = radius
    symmetry = np.unique(quads["symmetry"]) if half else np.zeros(0, dtype=np.int64)
    nodes[symmetry, 1] = 0.0
    cells, sj = orient_cells(nodes, cells)
    return Mesh(nodes=nodes, cells=cells, top=top, symmetry=symmetry, surface=surface,
                surface_quads=_orient_quads_outward(nodes, quads["curved"], centre),
                quality=_quality(nodes, cells, sj, mesh_time), radius=radius, half=bool(half),
                info={"projection": moved, "growth": float(growth),
                      "h_contact": float(h_contact), "r_refine": float(r_refine),
                      "h_far": float(h_far)})


# ---------------------------------------------------------------- box
def box_mesh(nx, ny, nz, lx, ly, lz, distort=0.0, seed=0):
    """Structured hexahedral mesh of the box ``[0, lx] x [0, ly] x [0, lz]``.

    Parameters
    ----------
    nx, ny, nz : int
        Cells along x, y and z (each >= 1).
    lx, ly, lz : float
        Box edges in mm.
    distort : float, optional
        Interior nodes are moved by independent uniform random offsets of up to
        ``distort`` times the local cell edge in each direction (boundary nodes stay on the
        box, so the box is still exactly represented).  ``distort < 0.5`` keeps the cells
        valid; about 0.3 gives strongly distorted but valid cells.
    seed : int, optional
        Seed of the random perturbation.

    Returns
    -------
    Mesh
        ``top`` nodes on ``z = lz``, ``symmetry`` on ``y = 0``, ``surface`` the bottom face
        ``z = 0`` with its quads (outward normal, -z) in ``surface_quads``.

    Raises
    ------
    NumericalError
        If the distortion inverts a cell.
    """
    nx, ny, nz = int(nx), int(ny), int(nz)
    if min(nx, ny, nz) < 1:
        raise ValueError("nx, ny and nz must be >= 1")
    xs, ys, zs = (np.linspace(0.0, float(ll), k + 1) for ll, k in ((lx, nx), (ly, ny), (lz, nz)))
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    nodes = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    idx = np.arange(nodes.shape[0]).reshape(nx + 1, ny + 1, nz + 1)
    if distort > 0.0:
        rng = np.random.default_rng(seed)
        interior = idx[1:-1, 1:-1, 1:-1].ravel()
        h = np.array([lx / nx, ly / ny, lz / nz])
        nodes[interior] += rng.uniform(-1.0, 1.0, (interior.size, 3)) * distort * h
    c = idx[:-1, :-1, :-1].ravel()
    dx, dy, dz = (nz + 1) * (ny + 1), nz + 1, 1
    cells = np.column_stack([c, c + dx, c + dx + dy, c + dy,
                             c + dz, c + dx + dz, c + dx + dy + dz, c + dy + dz])
    cells, sj = orient_cells(nodes, cells)
    b = idx[:-1, :-1, 0].ravel()
    quads = np.column_stack([b, b + dy, b + dx + dy, b + dx])      # normal -z
    return Mesh(nodes=nodes, cells=cells, top=np.sort(idx[:, :, -1].ravel()),
                symmetry=np.sort(idx[:, 0, :].ravel()), surface=np.sort(idx[:, :, 0].ravel()),
                surface_quads=quads.astype(np.int64), quality=_quality(nodes, cells, sj),
                radius=None, half=False)
