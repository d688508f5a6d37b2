"""8-node trilinear hexahedron, small-strain isotropic linear elasticity.

Two formulations:

``"bbar"``
    B-bar / mean dilatation (Hughes 1980; Simo, Taylor & Pister 1985): the volumetric part of
    the strain-displacement matrix is replaced by its element average, so the element is free
    of volumetric locking as ``nu -> 1/2``.  2x2x2 Gauss points for the deviatoric part; the
    volumetric part is exactly one constraint per element.
``"full"``
    The standard displacement element, 2x2x2 full integration (locks for ``nu -> 1/2``).

The global stiffness (:func:`stiffness`) is a symmetric scipy CSR matrix of size ``3 n x 3 n``
with the DOF ordering ``3 * node + component``; its element matrices come from a numba kernel
(parallel over elements, in chunks to bound memory) and are summed into a 3x3-block pattern.
:func:`element_stiffness` is the same matrix written with numpy einsum: the readable
reference the kernel is tested against.

Strain and stress components are returned in the order ``(xx, yy, zz, xy, yz, xz)`` (VTK /
ParaView's order) as *tensor* components (``eps_xy = (du_x/dy + du_y/dx) / 2``, not the
engineering shear).

Units: mm, N, MPa.
"""
from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp

from meso_macro.errors import NumericalError

__all__ = ["FORMULATIONS", "GAUSS_POINTS", "lame", "shape_gradients", "stiffness",
           "element_stiffness", "strains", "stresses", "surface_tributary_areas"]

FORMULATIONS = ("bbar", "full")

_G = 1.0 / np.sqrt(3.0)
#: Reference coordinates of the hex8 corners (VTK / gmsh ordering), shape (8, 3).
_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
#: 2x2x2 Gauss points (weights 1), shape (8, 3); point q lies in the octant of corner q.
GAUSS_POINTS = _G * _CORNERS
#: Voigt index pairs of (xx, yy, zz, xy, yz, xz).
_VOIGT = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))
#: Elements per compiled chunk of :func:`stiffness` (its default ``chunk``).
_CHUNK = 16384


def lame(E, nu):
    """Lamé parameters and bulk modulus.

    Parameters
    ----------
    E : float
        Young's modulus (MPa), > 0.
    nu : float
        Poisson's ratio, ``-1 < nu < 1/2``.

    Returns
    -------
    lam, mu, kappa : float
        ``lam = E nu / ((1 + nu)(1 - 2 nu))``, ``mu = E / (2 (1 + nu))``,
        ``kappa = E / (3 (1 - 2 nu))`` (MPa).
    """
    E, nu = float(E), float(nu)
    if not E > 0.0 or not -1.0 < nu < 0.5:
        raise ValueError(f"need E > 0 and -1 < nu < 0.5, got E={E!r}, nu={nu!r}")
    return (E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu)),
            E / (3.0 * (1.0 - 2.0 * nu)))


def _reference_gradients():
    """dN_a/dxi_k of the trilinear shape functions at the Gauss points, shape (8q, 8a, 3)."""
    xi = GAUSS_POINTS[:, None, :]                       # (q, 1, 3)
    c = _CORNERS[None, :, :]                            # (1, a, 3)
    f = 1.0 + c * xi                                    # (q, a, 3) factors (1 + c_k xi_k)
    d = np.empty((8, 8, 3))
    d[..., 0] = c[..., 0] * f[..., 1] * f[..., 2]
    d[..., 1] = f[..., 0] * c[..., 1] * f[..., 2]
    d[..., 2] = f[..., 0] * f[..., 1] * c[..., 2]
    return d / 8.0


_DN_REF = _reference_gradients()


def shape_gradients(nodes, cells):
    """Physical shape-function gradients and integration weights at the 2x2x2 Gauss points.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
    cells : ndarray, shape (m, 8)

    Returns
    -------
    grad : ndarray, shape (m, 8, 8, 3)
        ``grad[e, q, a, i] = dN_a/dx_i`` at Gauss point ``q`` of element ``e``.
    wdet : ndarray, shape (m, 8)
        Gauss weight times Jacobian determinant (the weights are 1), so
        ``sum_q wdet[e, q]`` is the element volume.

    Raises
    ------
    NumericalError
        If a Jacobian determinant is not positive (inverted or degenerate element).
    """
    x = np.asarray(nodes, dtype=float)[np.asarray(cells)]          # (m, a, 3)
    jac = np.einsum("qak,eai->eqik", _DN_REF, x)                   # J_ik = dx_i/dxi_k
    det = np.linalg.det(jac)
    if np.any(~(det > 0.0)):
        bad = np.flatnonzero(~(det > 0.0).all(axis=1))
        raise NumericalError(f"hex8: {bad.size} element(s) with a non-positive Jacobian "
                             f"determinant (first: element {int(bad[0])})")
    inv = np.linalg.inv(jac)                                       # dxi_k/dx_i: inv[.., k, i]
    grad = np.einsum("qak,eqki->eqai", _DN_REF, inv)
    return grad, det


def _check_formulation(formulation):
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")


def element_stiffness(nodes, cells, E, nu, formulation="bbar"):
    """Element stiffness matrices (numpy reference of the kernel :func:`stiffness` uses).

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
    cells : ndarray, shape (m, 8)
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.
    formulation : {"bbar", "full"}

    Returns
    -------
    ndarray, shape (m, 24, 24)
        Symmetric; local DOF ``3 a + i`` is component ``i`` of node ``a``.

    Notes
    -----
    With ``g_a = grad N_a`` and integrals over the element,

    * full:  ``K_{ai,bj} = int[ mu (delta_ij g_a.g_b + g_aj g_bi) + lam g_ai g_bj ]``,
    * B-bar: ``K_{ai,bj} = int[ mu (delta_ij g_a.g_b + g_aj g_bi) - (2 mu / 3) g_ai g_bj ]
      + (kappa / V) int(g_ai) int(g_bj)``,

    the second being ``B-bar^T D B-bar`` with the volumetric rows of ``B`` replaced by their
    element average: the deviatoric part at the Gauss points, the volumetric one a single
    mean-dilatation constraint.
    """
    _check_formulation(formulation)
    lam, mu, kappa = lame(E, nu)
    grad, wdet = shape_gradients(nodes, cells)
    m = grad.shape[0]
    g = grad.reshape(m, 8, 24)                                       # [e, q, 3 a + i]
    gg = np.matmul((g * wdet[:, :, None]).transpose(0, 2, 1), g)     # int g_ai g_bj
    gg = gg.reshape(m, 8, 3, 8, 3)
    lap = np.einsum("eaibi->eab", gg)                                # int g_a . g_b
    ke = mu * gg.transpose(0, 1, 4, 3, 2)                            # [e,a,i,b,j] = g_aj g_bi
    ke += mu * lap[:, :, None, :, None] * np.eye(3)[None, None, :, None, :]
    if formulation == "full":
        ke += lam * gg
    else:
        gbar = np.einsum("eq,eqai->eai", wdet, grad).reshape(m, 24)  # int g_ai
        vol = wdet.sum(axis=1)
        ke += -(2.0 * mu / 3.0) * gg
        ke += ((kappa / vol)[:, None, None] * gbar[:, :, None] * gbar[:, None, :]).reshape(
            m, 8, 3, 8, 3)
    ke = ke.reshape(m, 24, 24)
    return 0.5 * (ke + ke.transpose(0, 2, 1))


@numba.njit(parallel=True, cache=True)
def _ke_kernel(x, dn_ref, lam, mu, kappa, bbar, ke, bad):  # pragma: no cover - compiled
    """Element stiffness matrices into ``ke`` (m, 24, 24); ``bad[e] = 1`` if a Jacobian
    determinant of element e is not positive.  Same matrix as :func:`element_stiffness`."""
    m = x.shape[0]
    c1 = -2.0 * mu / 3.0 if bbar else lam
    for e in numba.prange(m):
        g = np.empty((8, 8, 3))
        w = np.empty(8)
        gbar = np.zeros((8, 3))
        vol = 0.0
        for q in range(8):
            jac = np.zeros((3, 3))
            for a in range(8):
                for i in range(3):
                    for k in range(3):
                        jac[i, k] += x[e, a, i] * dn_ref[q, a, k]
            c00 = jac[1, 1] * jac[2, 2] - jac[1, 2] * jac[2, 1]
            c01 = jac[1, 2] * jac[2, 0] - jac[1, 0] * jac[2, 2]
            c02 = jac[1, 0] * jac[2, 1] - jac[1, 1] * jac[2, 0]
            det = jac[0, 0] * c00 + jac[0, 1] * c01 + jac[0, 2] * c02
            if not det > 0.0:
                bad[e] = 1
                det = 1.0
            inv = np.empty((3, 3))                  # inv[k, i] = dxi_k / dx_i
            inv[0, 0] = c00 / det
            inv[1, 0] = c01 / det
            inv[2, 0] = c02 / det
            inv[0, 1] = (jac[0, 2] * jac[2, 1] - jac[0, 1] * jac[2, 2]) / det
            inv[1, 1] = (jac[0, 0] * jac[2, 2] - jac[0, 2] * jac[2, 0]) / det
            inv[2, 1] = (jac[0, 1] * jac[2, 0] - jac[0, 0] * jac[2, 1]) / det
            inv[0, 2] = (jac[0, 1] * jac[1, 2] - jac[0, 2] * jac[1, 1]) / det
            inv[1, 2] = (jac[0, 2] * jac[1, 0] - jac[0, 0] * jac[1, 2]) / det
            inv[2, 2] = (jac[0, 0] * jac[1, 1] - jac[0, 1] * jac[1, 0]) / det
            w[q] = det
            vol += det
            for a in range(8):
                for i in range(3):
                    s = 0.0
                    for k in range(3):
                        s += dn_ref[q, a, k] * inv[k, i]
                    g[q, a, i] = s
                    gbar[a, i] += det * s
        for a in range(8):
            for b in range(a, 8):
                blk = np.zeros((3, 3))
                for q in range(8):
                    dot = 0.0
                    for k in range(3):
                        dot += g[q, a, k] * g[q, b, k]
                    for i in range(3):
                        blk[i, i] += w[q] * mu * dot
                        for j in range(3):
                            blk[i, j] += w[q] * (mu * g[q, a, j] * g[q, b, i]
                                                 + c1 * g[q, a, i] * g[q, b, j])
                if bbar:
                    for i in range(3):
                        for j in range(3):
                            blk[i, j] += kappa / vol * gbar[a, i] * gbar[b, j]
                for i in range(3):
                    for j in range(3):
                        ke[e, 3 * a + i, 3 * b + j] = blk[i, j]
                        ke[e, 3 * b + j, 3 * a + i] = blk[i, j]


@numba.njit(cache=True)
def _scatter_blocks(ke, slot, data):  # pragma: no cover - compiled
    """``data[slot[e, 8 a + b]] += ke[e, 3a:3a+3, 3b:3b+3]``, sequentially in element order
    (deterministic, so symmetric pairs of blocks get bitwise-transposed sums)."""
    for e in range(ke.shape[0]):
        for a in range(8):
            for b in range(8):
                t = slot[e, 8 * a + b]
                for i in range(3):
                    for j in range(3):
                        data[t, i, j] += ke[e, 3 * a + i, 3 * b + j]


def _element_matrices(nodes, cells, E, nu, formulation):
    """Element stiffness matrices from the compiled kernel, shape (m, 24, 24)."""
    _check_formulation(formulation)
    lam, mu, kappa = lame(E, nu)
    x = np.ascontiguousarray(np.asarray(nodes, dtype=float)[cells])
    ke = np.empty((cells.shape[0], 24, 24))
    bad = np.zeros(cells.shape[0], dtype=np.int8)
    _ke_kernel(x, _DN_REF, lam, mu, kappa, formulation == "bbar", ke, bad)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise NumericalError(f"hex8: {int(bad.sum())} element(s) with a non-positive Jacobian "
                             f"determinant (first: element {first})")
    return ke


def _block_pattern(cells, n):
    """Node-level sparsity of the stiffness.

    Returns ``indptr`` (n + 1,), ``indices`` (nb,) of the 3x3 blocks (CSR over nodes, sorted)
    and ``slot`` (m, 64): the block number of each element's node pair ``(a, b)`` at
    ``8 a + b``.
    """
    keys = (cells[:, :, None] * n + cells[:, None, :]).reshape(-1)
    uniq, slot = np.unique(keys, return_inverse=True)
    rows = uniq // n
    indptr = np.searchsorted(rows, np.arange(n + 1))
    return indptr, uniq - rows * n, slot.reshape(cells.shape[0], 64)


def stiffness(nodes, cells, E, nu, formulation="bbar", chunk: int = _CHUNK):
    """Global stiffness matrix.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
        Node coordinates (mm).
    cells : ndarray, shape (m, 8)
        Hexahedra, VTK / gmsh hex8 ordering, positive Jacobian.
    E : float
        Young's modulus (MPa).
    nu : float
        Poisson's ratio (< 1/2; B-bar stays accurate as ``nu -> 1/2``).
    formulation : {"bbar", "full"}, optional
        B-bar / mean dilatation (default, locking-free) or full 2x2x2 integration.
    chunk : int, optional
        Elements per compiled chunk (the matrix is the same for any chunk).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (3 n, 3 n)
        Symmetric (exactly, entry by entry), positive semi-definite with six rigid-body zero
        modes before boundary conditions; DOF ``3 * node + component``; units N/mm; sorted
        indices.

    Raises
    ------
    NumericalError
        If an element has a non-positive Jacobian determinant at a Gauss point.

    Notes
    -----
    Element matrices (the closed forms of :func:`element_stiffness`) are computed by a
    compiled kernel in chunks of elements and summed block by block, in element order, into
    the node-pair pattern; because ``K_e[a, b] = K_e[b, a]^T`` exactly, the sum is exactly
    symmetric.  Nodes used by no element give empty rows.
    """
    nodes = np.asarray(nodes, dtype=float)
    cells = np.asarray(cells, dtype=np.int64)
    n = nodes.shape[0]
    indptr, indices, slot = _block_pattern(cells, n)
    nb = indices.shape[0]
    data = np.zeros((nb, 3, 3))
    for start in range(0, cells.shape[0], chunk):
        ke = _element_matrices(nodes, cells[start:start + chunk], E, nu, formulation)
        _scatter_blocks(ke, slot[start:start + chunk], data)
    K = sp.bsr_matrix((data, indices, indptr), shape=(3 * n, 3 * n)).tocsr()
    K.sort_indices()
    return K


def _displacement_gradients(nodes, cells, u):
    """Displacement gradients at the Gauss points and the integration weights.

    Returns ``H`` of shape (m, 8, 3, 3) with ``H[e, q, i, j] = du_i/dx_j`` and ``wdet`` (m, 8).
    """
    u = np.asarray(u, dtype=float).reshape(-1, 3)
    grad, wdet = shape_gradients(nodes, cells)
    ue = u[np.asarray(cells)]                                       # (m, a, 3)
    return np.einsum("eqaj,eai->eqij", grad, ue), wdet


def strains(nodes, cells, u, formulation="bbar"):
    """Small strains at the 2x2x2 Gauss points.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
    cells : ndarray, shape (m, 8)
    u : ndarray, shape (n, 3) or (3 n,)
        Nodal displacements (mm), DOF ``3 * node + component`` when flat.
    formulation : {"bbar", "full"}, optional

    Returns
    -------
    ndarray, shape (m, 8, 6)
        Tensor components ``(xx, yy, zz, xy, yz, xz)``.

    Notes
    -----
    B-bar: ``eps = dev(eps_q) + (theta_bar / 3) I`` with ``theta_bar = (1/V) int div u dV``,
    the strain consistent with the B-bar stiffness.  Full: ``eps_q = sym(grad u)`` at the point.
    """
    _check_formulation(formulation)
    h, wdet = _displacement_gradients(nodes, cells, u)
    eps = 0.5 * (h + h.transpose(0, 1, 3, 2))
    if formulation == "bbar":
        tr = np.trace(eps, axis1=2, axis2=3)                            # (m, q)
        tbar = np.einsum("eq,eq->e", wdet, tr) / wdet.sum(axis=1)
        eps = eps + ((tbar[:, None] - tr) / 3.0)[:, :, None, None] * np.eye(3)
    return np.stack([eps[..., i, j] for i, j in _VOIGT], axis=-1)


def stresses(nodes, cells, u, E, nu, formulation="bbar"):
    """Cauchy stresses at the 2x2x2 Gauss points.

    Parameters
    ----------
    nodes, cells, u, formulation
        As for :func:`strains`.
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.

    Returns
    -------
    ndarray, shape (m, 8, 6)
        ``sigma = lam tr(eps) I + 2 mu eps`` (MPa), components ``(xx, yy, zz, xy, yz, xz)``,
        with ``eps`` from :func:`strains` (for B-bar the pressure is the element's mean).
    """
    lam, mu, _ = lame(E, nu)
    eps = strains(nodes, cells, u, formulation)
    sig = 2.0 * mu * eps
    sig[..., :3] += lam * eps[..., :3].sum(axis=-1, keepdims=True)
    return sig


# ---------------------------------------------------------------- surface
_QG = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])   # 2x2 Gauss points, weights 1
_QC = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)


def _quad_shape():
    """Bilinear N_a, dN_a/dxi, dN_a/deta at the 2x2 Gauss points, each shape (4q, 4a)."""
    xi, eta = _QG[:, None, 0], _QG[:, None, 1]
    cx, cy = _QC[None, :, 0], _QC[None, :, 1]
    n = (1 + cx * xi) * (1 + cy * eta) / 4.0
    dxi = cx * (1 + cy * eta) / 4.0
    deta = (1 + cx * xi) * cy / 4.0
    return n, dxi, deta


def surface_tributary_areas(nodes, quads, node_ids, projected=False):
    """Each node's share of the area of a quadrilateral surface.

    Parameters
    ----------
    nodes : ndarray, shape (n, 3)
    quads : ndarray, shape (f, 4)
        Bilinear quadrilaterals (any consistent or inconsistent orientation).
    node_ids : ndarray, shape (c,)
        The nodes whose areas are wanted (e.g. the contact candidates).
    projected : bool, optional
        False (default): the true area, ``A_a = int N_a dA``.  True: the area projected onto
        the horizontal plane (normal ``e_z``), ``A_a = int N_a |n . e_z| dA`` -- the area
        normal to the rigid plate ``z = 0``, which is what a plate traction times area should
        use.

    Returns
    -------
    ndarray, shape (c,)
        Areas in mm²; 0 for a node on no quad.

    Notes
    -----
    2x2 Gauss integration of the bilinear shape functions on each quad, ``dA =
    |x_xi x x_eta| dxi deta``.  Summed over all the surface's nodes, the true areas give the
    area of the faceted surface and the projected ones the area of its shadow on the plate,
    both exact for the bilinear facets and converging as ``O(h^2)`` to the smooth surface's
    (for the half hemisphere: ``pi R^2`` and ``pi R^2 / 2``).
    """
    nodes = np.asarray(nodes, dtype=float)
    quads = np.asarray(quads, dtype=np.int64)
    x = nodes[quads]                                                # (f, a, 3)
    n, dxi, deta = _quad_shape()
    t1 = np.einsum("qa,fai->fqi", dxi, x)
    t2 = np.einsum("qa,fai->fqi", deta, x)
    normal = np.cross(t1, t2)                                       # (f, q, 3)
    da = np.abs(normal[..., 2]) if projected else np.linalg.norm(normal, axis=-1)
    share = np.einsum("qa,fq->fa", n, da)                           # (f, a)
    total = np.bincount(quads.ravel(), weights=share.ravel(), minlength=nodes.shape[0])
    return total[np.asarray(node_ids, dtype=np.int64)]
