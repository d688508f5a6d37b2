"""The FE contact faces and the interpolation of nodal contact fields at asperity positions.

The FE's contact surface is the set of bilinear quadrilateral faces of the hex8 mesh whose four
nodes are contact candidates.  A field known at the candidates (``fn`` (T, c), ``u`` (T, c, 2))
is interpolated at a point ``(x, y)`` of the plate plane with the face's own shape functions,
``f(x, y) = sum_a N_a(xi, eta) f_a``, where ``(xi, eta)`` invert the face's projection onto
the plate, ``(x, y) = sum_a N_a(xi, eta) (X_a, Y_a)``.  This is the FE's discretisation: the
integral of the interpolated normal stress over the projected faces,
``int sum_a N_a fn_a dA = sum_a A_a fn_a`` with ``A_a = int N_a |n . e_z| dA`` the projected
tributary areas of ``mesh/contact_area``, is exactly the FE's contact force.

A half model (``y >= 0``) is mirrored across ``y = 0``: a point with ``y < 0`` reads the fields
at ``(x, -y)`` and the y component of ``u`` changes sign (``sy = -1``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

#: The six faces of a hex8 in VTK / gmsh ordering.
HEX_FACES = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6],
                      [3, 0, 4, 7]])
#: Corner coordinates (xi_a, eta_a) of the bilinear quadrilateral.
_QC = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
#: Tolerance on |xi|, |eta| <= 1 when locating a point in a face.
INSIDE_TOL = 1e-9


def contact_faces(cells, contact_nodes):
    """Boundary quadrilaterals of a hex8 mesh whose four nodes are contact candidates.

    Parameters
    ----------
    cells : ndarray, shape (m, 8), int
        Hexahedra (VTK ordering), ``mesh/cells`` of fem.h5.
    contact_nodes : ndarray, shape (c,), int
        Mesh node numbers of the candidates, ``mesh/contact_nodes``.

    Returns
    -------
    faces : ndarray, shape (f, 4), int64
        Candidate indices (columns of ``contact/fn``), not mesh node numbers.

    Notes
    -----
    The 6 m faces are keyed by their sorted node numbers; a face met once is on the boundary.
    Of those, the faces with all four nodes among the candidates form the contact surface.
    """
    cells = np.asarray(cells, dtype=np.int64)
    cn = np.asarray(contact_nodes, dtype=np.int64)
    if cells.size == 0 or cn.size == 0:
        return np.zeros((0, 4), dtype=np.int64)
    allf = cells[:, HEX_FACES].reshape(-1, 4)
    key = np.sort(allf, axis=1)
    _, first, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    bnd = allf[first[count == 1]]
    order = np.argsort(cn)
    pos = np.searchsorted(cn[order], bnd)
    pos = np.minimum(pos, cn.size - 1)
    hit = cn[order][pos] == bnd
    keep = hit.all(axis=1)
    return order[pos[keep]]


@njit(cache=True, error_model="numpy")
def _locate_kernel(X, p, cand, face, xi, eta, tol):
    """For each point ``p[i]`` try the faces ``cand[i]`` in turn: Newton inversion of the
    bilinear map ``x(xi, eta) = a + b xi + c eta + e xi eta`` (corners ``X[f]`` (4, 2)) and the
    first face with ``|xi|, |eta| <= 1 + tol`` holds it (``face[i] = -1``: none)."""
    for i in range(p.shape[0]):
        if face[i] >= 0:
            continue
        for j in range(cand.shape[1]):
            f = cand[i, j]
            ax = 0.25 * (X[f, 0, 0] + X[f, 1, 0] + X[f, 2, 0] + X[f, 3, 0])
            ay = 0.25 * (X[f, 0, 1] + X[f, 1, 1] + X[f, 2, 1] + X[f, 3, 1])
            bx = 0.25 * (-X[f, 0, 0] + X[f, 1, 0] + X[f, 2, 0] - X[f, 3, 0])
            by = 0.25 * (-X[f, 0, 1] + X[f, 1, 1] + X[f, 2, 1] - X[f, 3, 1])
            cx = 0.25 * (-X[f, 0, 0] - X[f, 1, 0] + X[f, 2, 0] + X[f, 3, 0])
            cy = 0.25 * (-X[f, 0, 1] - X[f, 1, 1] + X[f, 2, 1] + X[f, 3, 1])
            ex = 0.25 * (X[f, 0, 0] - X[f, 1, 0] + X[f, 2, 0] - X[f, 3, 0])
            ey = 0.25 * (X[f, 0, 1] - X[f, 1, 1] + X[f, 2, 1] - X[f, 3, 1])
            rx0 = p[i, 0] - ax
            ry0 = p[i, 1] - ay
            s = 0.0
            t = 0.0
            for _ in range(30):
                jxx = bx + ex * t
                jxy = by + ey * t
                jex = cx + ex * s
                jey = cy + ey * s
                rx = bx * s + cx * t + ex * s * t - rx0
                ry = by * s + cy * t + ey * s * t - ry0
                det = jxx * jey - jxy * jex
                if det == 0.0:
                    break
                ds = (jey * rx - jex * ry) / det
                dt = (jxx * ry - jxy * rx) / det
                s = min(max(s - ds, -3.0), 3.0)
                t = min(max(t - dt, -3.0), 3.0)
                if abs(ds) + abs(dt) < 1e-15:
                    break
            if abs(s) <= 1.0 + tol and abs(t) <= 1.0 + tol:
                face[i] = f
                xi[i] = s
                eta[i] = t
                break


@dataclass(frozen=True)
class Interpolant:
    """Shape-function weights of N points on the contact faces.

    Attributes
    ----------
    weights : ndarray, shape (N, 4)
        ``N_a(xi, eta)`` of the face holding each point (rows sum to 1).
    nodes : ndarray, shape (N, 4), int64
        Candidate indices of that face's nodes.
    sy : ndarray, shape (N,)
        ``+1``, or ``-1`` for a point mirrored across ``y = 0`` (half model).
    """

    weights: np.ndarray
    nodes: np.ndarray
    sy: np.ndarray

    def tributary(self) -> np.ndarray:
        """Corner ``a`` (0..3) whose tributary quadrant of the face holds each point, (N,) int64:
        the largest ``N_a`` (the nearest corner in ``(xi, eta)``)."""
        return np.ascontiguousarray(np.argmax(self.weights, axis=1).astype(np.int64))

    def scalar(self, f):
        """A nodal scalar field ``f`` (T, c) at the points: (T, N)."""
        return np.einsum("na,tna->tn", self.weights, np.asarray(f)[:, self.nodes])

    def vector(self, v):
        """A nodal tangential field ``v`` (T, c, 2) at the points, mirrored: (T, N, 2)."""
        out = np.einsum("na,tnai->tni", self.weights, np.asarray(v)[:, self.nodes])
        out[..., 1] *= self.sy
        return out

    def nodal_weights(self, c, scale=1.0):
        """``w_b = scale sum_{i, a: nodes[i, a] = b} N_a``, shape (c,), and the same with the
        mirror sign ``sy``: then ``sum_i scale f(x_i) = f @ w`` for any nodal field ``f``."""
        w = np.bincount(self.nodes.ravel(), weights=self.weights.ravel(), minlength=c)
        ws = np.bincount(self.nodes.ravel(), weights=(self.weights * self.sy[:, None]).ravel(),
                         minlength=c)
        return scale * w, scale * ws


def locate(xy_faces, faces, x, y, half, k=3):
    """Interpolation weights of the points ``(x, y)`` on the contact faces.

    Parameters
    ----------
    xy_faces : ndarray, shape (c, 2)
        Undeformed ``(x, y)`` of the candidates, mm.
    faces : ndarray, shape (f, 4)
        Candidate indices of each face (:func:`contact_faces`).
    x, y : ndarray, shape (N,)
        The points, mm.
    half : bool
        Mirror points with ``y < 0`` across ``y = 0`` (half model).
    k : int
        Faces tried per point (nearest centroids).

    Returns
    -------
    inside : ndarray of bool, shape (N,)
        Whether the point lies on a contact face (else: outside the FE contact surface).
    interp : Interpolant
        For the points ``inside`` only (rows in their order).

    Notes
    -----
    For each point the ``k`` faces with the nearest centroids (a k-d tree) are tried in turn
    (then ``4 k`` for the few left): Newton inverts ``(x, y) = sum_a N_a(xi, eta) X_a`` and the
    first face with ``|xi|, |eta| <= 1`` holds the point (one compiled loop over the points).
    Points on no face are outside the FE contact surface.
    """
    from scipy.spatial import cKDTree

    y = np.asarray(y, float)
    sy = np.where(half & (y < 0.0), -1.0, 1.0)
    p = np.c_[np.asarray(x, float), y * sy]
    N = p.shape[0]
    if faces.shape[0] == 0 or N == 0:
        empty = Interpolant(np.zeros((0, 4)), np.zeros((0, 4), np.int64), np.zeros(0))
        return np.zeros(N, bool), empty
    X = xy_faces[faces]                                        # (f, 4, 2)
    tree = cKDTree(X.mean(axis=1))
    face = np.full(N, -1, dtype=np.int64)
    xi = np.zeros(N)
    eta = np.zeros(N)
    todo = np.arange(N)
    for kk in (min(k, faces.shape[0]), min(4 * k, faces.shape[0])):
        _, cand = tree.query(p[todo], k=kk)
        f, a, b = face[todo], xi[todo], eta[todo]
        _locate_kernel(X, p[todo], cand.reshape(todo.size, kk).astype(np.int64), f, a, b,
                       INSIDE_TOL)
        face[todo], xi[todo], eta[todo] = f, a, b
        todo = todo[f < 0]
        if todo.size == 0:
            break
    inside = face >= 0
    rows = np.flatnonzero(inside)
    s, t = np.clip(xi[rows], -1, 1), np.clip(eta[rows], -1, 1)
    w = 0.25 * (1 + np.multiply.outer(s, _QC[:, 0])) * (1 + np.multiply.outer(t, _QC[:, 1]))
    nodes = faces[face[rows]]
    return inside, Interpolant(w, nodes, sy[rows])
