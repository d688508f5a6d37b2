r"""Node-to-rigid-plane contact of the hemisphere's curved surface (docs/model.md §4.4).

The rigid plate is the plane ``z = 0`` below the body (pole at the origin, centre
``(0, 0, R)``; the top face is pressed down by ``press``).  A *candidate* node ``i`` of the
curved surface with undeformed height ``z_i``, displacement ``a_i = (a_x, a_y, a_z)`` and the
plate at ``X(t) e_x`` has

    p_i = −(z_i + a_z)                    penetration of the rubber into the plate (mm)
    u_i = X e_x − (a_x, a_y)              tangential displacement of the plate relative to the
                                          node (mm), the spec's ``u``

and feeds the friction law (:mod:`meso_macro.friction.laws`) with ``p_i`` and the increment
``Δu_i = u_i − u_i^n`` over the step from the last converged state.  The law returns the normal
stress ``fn ≥ 0``, the friction stress ``ft`` on the rubber (along the elastic part of ``u``:
the plate drags the rubber) and the consistent tangent ``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y,
p)``.  The force of the plate on node ``i`` is the traction times the node's tributary area
``A_i`` projected on the plate (normal ``e_z``):

    F_i = A_i (ft_x, ft_y, fn)            (N), pushes the node out of the plate (+z)

and, with ``∂Δu/∂(a_x, a_y) = −I`` and ``∂p/∂a_z = −1``, its derivative with respect to the
node's displacement is ``∂F_i/∂a_i = −A_i C_i``.  The contact adds ``k_i = A_i C_i`` (3×3, not
symmetric once a node slips) to the diagonal node block of the tangent stiffness ``K + Pᵀ k P``.

Components that are not degrees of freedom of the body (``u_y`` of the nodes on the symmetry
plane of the half model) carry no load: their rows of ``F`` and of ``k`` are zeroed
(``ContactSet.free``); the law still sees their (zero) displacement, and by symmetry their
``ft_y`` vanishes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .hex8 import surface_tributary_areas

__all__ = ["ContactSet", "ContactResponse", "auto_contact_radius", "candidate_set",
           "kinematics", "evaluate", "tangent_matrix"]


@dataclass(frozen=True)
class ContactSet:
    """The contact candidates.

    Attributes
    ----------
    nodes : ndarray, shape (c,), int64
        Mesh node numbers of the candidates, sorted by distance from the pole.
    xyz : ndarray, shape (c, 3)
        Their undeformed coordinates (mm).
    area : ndarray, shape (c,)
        Tributary areas projected on the plate (mm²); in the half model the nodes on the
        symmetry plane carry half of their full-body area.
    free : ndarray, shape (c, 3), bool
        Whether each displacement component is a free DOF of the body (False for ``u_y`` on
        the symmetry plane).
    radius : float
        Candidate radius: candidates have ``sqrt(x² + y²) <= radius`` (mm).
    half : bool
        Half model (forces on the whole body: x and z doubled, y zero).
    """

    nodes: np.ndarray
    xyz: np.ndarray
    area: np.ndarray
    free: np.ndarray
    radius: float
    half: bool

    @property
    def n(self) -> int:
        """Number of candidates ``c``."""
        return int(self.nodes.shape[0])

    @property
    def r(self) -> np.ndarray:
        """Distance of each candidate from the pole's axis, ``sqrt(x² + y²)`` (mm), (c,)."""
        return np.hypot(self.xyz[:, 0], self.xyz[:, 1])

    def dofs(self) -> np.ndarray:
        """Global DOFs ``3 node + component`` of the candidates, shape (c, 3)."""
        return 3 * self.nodes[:, None] + np.arange(3)[None, :]

    def body_force(self, F):
        """Whole-body force ``(F_x, F_y, F_z)`` (N) from nodal forces ``F`` (c, 3).

        A half model reports the full body's value: x and z doubled, y zero.
        """
        tot = np.asarray(F).sum(axis=0)
        if self.half:
            return np.array([2.0 * tot[0], 0.0, 2.0 * tot[2]])
        return tot


def auto_contact_radius(radius, press, h_contact):
    """Default candidate radius (mm) for a hemisphere pressed by ``press``.

    Parameters
    ----------
    radius, press, h_contact : float
        Hemisphere radius ``R``, pressing displacement ``Δ`` and element edge at the pole (mm).

    Returns
    -------
    float
        ``min(0.9 R, 1.3 sqrt(R Δ) + 3 h_contact)``.

    Notes
    -----
    ``sqrt(R Δ)`` is the Hertz contact radius for the approach ``Δ``; the clamped hemisphere's
    contact radius is smaller (its approach is less than ``Δ``).  The factor 1.3 and the three
    element rings hold the contact zone while it moves under friction; the analysis checks at
    every step that the outermost ring of candidates stays open.
    """
    return float(min(0.9 * radius, 1.3 * np.sqrt(radius * max(press, 0.0)) + 3.0 * h_contact))


def candidate_set(mesh, radius) -> ContactSet:
    """Candidate nodes: the curved-surface nodes within ``radius`` of the pole's axis.

    Parameters
    ----------
    mesh : meso_macro.fem.mesh.Mesh
        Hemisphere (or box) mesh with ``surface``, ``surface_quads``, ``symmetry``, ``half``.
    radius : float
        Candidate radius (mm), measured in the plane of the plate.

    Returns
    -------
    ContactSet

    Raises
    ------
    ValueError
        If no surface node lies within ``radius``.
    """
    surf = np.asarray(mesh.surface, dtype=np.int64)
    xyz = mesh.nodes[surf]
    r = np.hypot(xyz[:, 0], xyz[:, 1])
    keep = (r <= radius) & (xyz[:, 2] < 0.5 * (mesh.radius or np.inf))
    if not np.any(keep):
        raise ValueError(f"no curved-surface node within {radius:g} mm of the pole")
    order = np.lexsort((xyz[keep, 1], xyz[keep, 0], r[keep]))
    nodes = surf[keep][order]
    area = surface_tributary_areas(mesh.nodes, mesh.surface_quads, nodes, projected=True)
    free = np.ones((nodes.size, 3), dtype=bool)
    if mesh.half and len(mesh.symmetry):
        free[np.isin(nodes, mesh.symmetry), 1] = False
    return ContactSet(nodes=nodes, xyz=mesh.nodes[nodes].copy(), area=area, free=free,
                      radius=float(radius), half=bool(mesh.half))


def kinematics(cs: ContactSet, a, plate_x):
    """Penetration and tangential displacement of the candidates.

    Parameters
    ----------
    cs : ContactSet
    a : ndarray, shape (c, 3)
        Displacements of the candidate nodes (mm).
    plate_x : float
        Plate position ``X`` (mm) along +x.

    Returns
    -------
    p : ndarray, shape (c,)
        ``−(z + a_z)`` (mm), > 0 in contact.
    u : ndarray, shape (c, 2)
        ``X e_x − (a_x, a_y)`` (mm).
    """
    a = np.asarray(a, dtype=float).reshape(cs.n, 3)
    p = -(cs.xyz[:, 2] + a[:, 2])
    u = -a[:, :2].copy()
    u[:, 0] += plate_x
    return p, u


@dataclass(frozen=True)
class ContactResponse:
    """Contact state of the candidates at one trial displacement.

    Attributes
    ----------
    p : ndarray, shape (c,)
        Penetration (mm).
    u : ndarray, shape (c, 2)
        Tangential displacement of the plate relative to the node (mm).
    fn : ndarray, shape (c,)
        Normal stress (MPa).
    ft : ndarray, shape (c, 2)
        Friction stress on the rubber (MPa).
    state : ndarray, shape (c, 3)
        The law's trial state ``[ft_x, ft_y, R]`` (commit only after convergence).
    force : ndarray, shape (c, 3)
        Force of the plate on each node, ``A (ft_x, ft_y, fn)`` (N), all components.
    load : ndarray, shape (c, 3)
        ``force`` with the non-DOF components zeroed: the load on the body.
    k : ndarray, shape (c, 3, 3) or None
        ``A C`` with the non-DOF rows and columns zeroed (N/mm): ``∂load/∂a = −k``.
    """

    p: np.ndarray
    u: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    state: np.ndarray
    force: np.ndarray
    load: np.ndarray
    k: np.ndarray | None

    def active(self) -> np.ndarray:
        """Candidates whose tangent block is not zero (in contact), shape (k,), int."""
        if self.k is None:
            return np.flatnonzero(self.fn > 0.0)
        return np.flatnonzero(np.any(self.k != 0.0, axis=(1, 2)))


def evaluate(law, cs: ContactSet, a, plate_x, u_n, state_n, tangent=True) -> ContactResponse:
    """Contact forces (and tangent) at trial candidate displacements.

    Parameters
    ----------
    law : meso_macro.friction.laws.Law
        Friction law (``update(p, du, state, tangent)``).
    cs : ContactSet
    a : ndarray, shape (c, 3)
        Trial displacements of the candidates (mm).
    plate_x : float
        Trial plate position (mm).
    u_n : ndarray, shape (c, 2)
        Tangential displacement ``u`` at the last converged step (mm).
    state_n : ndarray, shape (c, 3)
        Law state at the last converged step (not modified).
    tangent : bool, optional
        Compute ``k`` (default).

    Returns
    -------
    ContactResponse

    Notes
    -----
    ``p, u = kinematics(a)``, ``Δu = u − u_n``; ``fn, ft, C = law(p, Δu, state_n)``;
    ``force = A (ft_x, ft_y, fn)``; ``k = A C`` (``C`` rows ``(ft_x, ft_y, fn)``, columns
    ``(Δu_x, Δu_y, p)`` -- the same order as the node's ``(a_x, a_y, a_z)``, whose derivatives
    are ``−I``).
    """
    p, u = kinematics(cs, a, plate_x)
    res = law.update(p, u - u_n, state_n, tangent=tangent)
    fn = np.asarray(res.fn)
    ft = np.asarray(res.ft)
    force = cs.area[:, None] * np.column_stack([ft, fn])
    load = np.where(cs.free, force, 0.0)
    k = None
    if tangent:
        k = cs.area[:, None, None] * np.asarray(res.C)
        k = k * cs.free[:, :, None] * cs.free[:, None, :]
    return ContactResponse(p=p, u=u, fn=fn, ft=ft, state=np.asarray(res.state), force=force,
                           load=load, k=k)


def tangent_matrix(k, dofs, ndof, active=None):
    """Sparse ``Pᵀ k P``: the contact blocks scattered into a ``ndof × ndof`` matrix.

    Parameters
    ----------
    k : ndarray, shape (c, 3, 3)
        Contact stiffness blocks (N/mm).
    dofs : ndarray, shape (c, 3), int
        Row/column of each block's components in the target matrix; negative entries (non-DOF
        components) are skipped.
    ndof : int
        Size of the target matrix.
    active : ndarray of int, optional
        Only these candidates (default: all).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (ndof, ndof)
    """
    if active is not None:
        k, dofs = k[active], dofs[active]
    rows = np.repeat(dofs[:, :, None], 3, axis=2)
    cols = np.repeat(dofs[:, None, :], 3, axis=1)
    ok = (rows >= 0) & (cols >= 0) & (k != 0.0)
    return sp.csr_matrix((k[ok], (rows[ok], cols[ok])), shape=(ndof, ndof))
