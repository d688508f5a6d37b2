r"""Elimination of prescribed (Dirichlet) DOFs from a sparse system (docs/model.md §4).

:func:`reduce_dirichlet` splits ``K u = f`` with prescribed ``u[fixed] = values`` into the
free-free block and the lift of the prescribed values; :func:`expand_dirichlet` puts the free
solution and the prescribed values back into a full DOF vector; :func:`node_dofs` numbers the
DOFs ``3 * node + component``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["node_dofs", "Reduced", "reduce_dirichlet", "expand_dirichlet"]


def node_dofs(node_ids, components=(0, 1, 2)):
    """Global DOF numbers ``3 * node + component``.

    Parameters
    ----------
    node_ids : array_like of int, shape (k,)
    components : sequence of int, optional
        Subset of ``(0, 1, 2)`` (x, y, z).

    Returns
    -------
    ndarray, shape (k * len(components),), int64
        Node-major: all components of the first node, then the next.
    """
    node_ids = np.asarray(node_ids, dtype=np.int64).reshape(-1)
    comp = np.asarray(components, dtype=np.int64).reshape(-1)
    return (3 * node_ids[:, None] + comp[None, :]).reshape(-1)


@dataclass(frozen=True)
class Reduced:
    """A system with its prescribed DOFs eliminated (see :func:`reduce_dirichlet`).

    Attributes
    ----------
    K_ff : scipy.sparse.csr_matrix, shape (nf, nf)
        Free-free block (symmetric positive definite once rigid motions are suppressed).
    K_fc : scipy.sparse.csr_matrix, shape (nf, nc)
        Free-constrained block; the lift of other prescribed values ``g`` is ``-K_fc @ g``.
    lift : ndarray, shape (nf,) or (nf, k)
        ``-K_fc @ values``: add it to the free-DOF load.
    free : ndarray, shape (nf,), int64
        Free DOFs, ascending.
    fixed : ndarray, shape (nc,), int64
        Prescribed DOFs, ascending (duplicates removed).
    values : ndarray, shape (nc,) or (nc, k)
        Prescribed values, in the order of ``fixed``.
    ndof : int
        Size of the full system.
    """

    K_ff: sp.csr_matrix
    K_fc: sp.csr_matrix
    lift: np.ndarray
    free: np.ndarray
    fixed: np.ndarray
    values: np.ndarray
    ndof: int

    def expand(self, u_free, values=None):
        """Full DOF vector from the free part; see :func:`expand_dirichlet`."""
        return expand_dirichlet(u_free, self.free, self.fixed,
                                self.values if values is None else values, self.ndof)


def _unique_prescribed(fixed_dofs, values, ndof):
    """Sort prescribed DOFs and drop duplicates, refusing conflicting duplicate values."""
    fixed_dofs = np.asarray(fixed_dofs, dtype=np.int64).reshape(-1)
    values = np.asarray(values, dtype=float)
    if values.ndim == 0:
        values = np.full(fixed_dofs.shape, float(values))
    if values.shape[0] != fixed_dofs.shape[0]:
        raise ValueError(f"{fixed_dofs.shape[0]} prescribed DOFs but values of shape "
                         f"{values.shape}")
    if fixed_dofs.size and (fixed_dofs.min() < 0 or fixed_dofs.max() >= ndof):
        raise ValueError(f"prescribed DOFs outside 0..{ndof - 1}")
    order = np.argsort(fixed_dofs, kind="stable")
    fixed_dofs, values = fixed_dofs[order], values[order]
    first = np.ones(fixed_dofs.shape, dtype=bool)
    first[1:] = fixed_dofs[1:] != fixed_dofs[:-1]
    group = np.cumsum(first) - 1
    if not np.array_equal(values, values[first][group]):
        raise ValueError("a DOF is prescribed twice with different values")
    return fixed_dofs[first], values[first]


def reduce_dirichlet(K, fixed_dofs, values=0.0):
    """Eliminate prescribed DOFs from ``K u = f``.

    Parameters
    ----------
    K : scipy.sparse matrix, shape (ndof, ndof)
    fixed_dofs : array_like of int, shape (nc,)
        Prescribed DOFs (any order; repeats allowed when their values agree, e.g. a node both
        on the symmetry plane and on the top face).
    values : float or array_like, shape (nc,) or (nc, k)
        Prescribed values (a scalar for all), in the order of ``fixed_dofs``.

    Returns
    -------
    Reduced
        With ``u[free]`` solving ``K_ff u_f = f[free] + lift`` and ``u[fixed] = values``.

    Notes
    -----
    The reaction at the prescribed DOFs is ``(K @ u - f)[fixed]``.  Prescribed values that
    vary from step to step (load stepping) need only ``K_fc``: the lift is ``-K_fc @ g``.
    """
    K = sp.csr_matrix(K)
    ndof = K.shape[0]
    fixed, vals = _unique_prescribed(fixed_dofs, values, ndof)
    mask = np.ones(ndof, dtype=bool)
    mask[fixed] = False
    free = np.flatnonzero(mask)
    rows = K[free]
    K_ff = rows[:, free].tocsr()
    K_fc = rows[:, fixed].tocsr()
    return Reduced(K_ff=K_ff, K_fc=K_fc, lift=-(K_fc @ vals), free=free, fixed=fixed,
                   values=vals, ndof=ndof)


def expand_dirichlet(u_free, free, fixed, values, ndof):
    """Assemble the full DOF vector.

    Parameters
    ----------
    u_free : ndarray, shape (nf,) or (nf, k)
    free : ndarray, shape (nf,)
    fixed : ndarray, shape (nc,)
    values : float or ndarray, shape (nc,) or (nc, k)
    ndof : int

    Returns
    -------
    ndarray, shape (ndof,) or (ndof, k)
        ``u[free] = u_free`` and ``u[fixed] = values``.
    """
    u_free = np.asarray(u_free, dtype=float)
    u = np.zeros((ndof,) + u_free.shape[1:])
    u[free] = u_free
    u[fixed] = values
    return u
