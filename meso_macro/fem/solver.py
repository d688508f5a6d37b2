r"""The protocol of the FE's linear solvers, their cost counters and the shared bookkeeping.

The body is linear elastic; only the contact candidates are nonlinear.  With the free DOFs
``u_f`` (Dirichlet conditions eliminated: top face ``u = (0, 0, −press)``, ``u_y = 0`` on the
symmetry plane), the stiffness ``K`` (= ``K_ff``, SPD), the load of a unit pressing
displacement ``l`` (the lift of the Dirichlet values) and ``P`` the selection of the candidates'
DOFs, equilibrium at a step is

    K u_f − press l − Pᵀ F(P u_f) = 0                                          (1)

with ``F`` the contact load (:func:`meso_macro.fem.contact.evaluate`), ``∂F/∂a = −k``.  A
:class:`Solver` turns (1) at one step into a problem for :func:`meso_macro.fem.newton.newton`:

:class:`~meso_macro.fem.condensed.CondensedSolver` (``"condensed"``, the default)
    factorises ``K`` once and solves (1) condensed onto the contact loads;
:class:`~meso_macro.fem.refactor.RefactorSolver` (``"refactor"``, the reference)
    Newton over all free DOFs, factorising ``K + Pᵀ k P`` at every iteration.

Both take the same first iterate and, (1) being the same equations in affinely related
unknowns, give the same Newton iterates up to round-off; the tests check that they give the
same history.  :func:`meso_macro.fem.analysis.make_solver` builds one by name.
Eq. (1) and the condensation are those of docs/model.md §4.  Units: forces N, displacements mm,
stiffness N/mm, compliance mm/N.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Protocol

import numpy as np

__all__ = ["Solver", "SolverStats", "dof_map", "roundoff_noise", "ROUNDOFF"]


class Solver(Protocol):
    """What the load stepping needs of a linear solver (``N`` unknowns, ``c`` candidates).

    Attributes
    ----------
    mode : str
        ``"condensed"`` or ``"refactor"``.
    stats : SolverStats
    """

    mode: str
    stats: "SolverStats"

    def initial(self) -> np.ndarray:
        """Unknowns of the unloaded body, (N,)."""

    def candidate_displacement(self, x, press) -> np.ndarray:
        """Candidates' displacements at the unknowns ``x``, (c, 3) (mm)."""

    def predict(self, law, press, plate_x, committed) -> np.ndarray:
        """Tangent predictor of the step to ``(press, plate_x)`` from ``committed``, (N,)."""

    def problem(self, law, press, plate_x, committed):
        """``evaluate(x) -> Linearization`` of eq. (1) at one step."""

    def fields(self, press, xs, block=32) -> Iterator:
        """``(start, rows (nf,), u_f (nf, k))``: free-DOF displacements of converged steps, in
        blocks; row ``i`` of ``u_f`` is free DOF ``rows[i]`` (the solver's own order: no
        permutation is paid to return the free-DOF order)."""

    def memo(self):
        """The solver's reusable state after a committed step (stored in checkpoints so that
        a resumed run computes bit for bit what the uninterrupted one did), or None."""

    def restore(self, memo) -> None:
        """Start a run from ``memo`` (None: a fresh run)."""


@dataclass
class SolverStats:
    """Cost counters of a solver (the benchmark reads them).

    Attributes
    ----------
    factorizations : int
        Sparse factorisations (the condensed solver: 1).
    solves : int
        Sparse back-solves, counted per right-hand side.
    time_factor, time_solve, time_setup : float
        Wall time in sparse factorisations, sparse back-solves and the rest of the set-up
        (the Schur complement and ``S``) (s).
    nnz_factor : int
        Non-zeros of the (last) sparse factor.
    backend : str
    dense_factorizations : int
        Dense LU factorisations of the condensed Newton systems ``I + k S``.
    krylov_iterations : int
        GMRES iterations of the condensed Newton corrections.
    row_updates : int
        Candidates whose rows of the kept preconditioner were updated to the current tangent
        (:class:`~meso_macro.fem.preconditioner.RowUpdatedLU`).
    time_contact_solve : float
        Wall time in the condensed Newton corrections (s).
    grown_columns : int
        Columns of the compliance back-solved after the set-up because the contact reached
        beyond the ones computed at set-up (condensed solver).
    s_columns : int
        Candidates whose columns of the compliance are stored (condensed solver; of ``c``).
    """

    factorizations: int = 0
    solves: int = 0
    time_factor: float = 0.0
    time_solve: float = 0.0
    time_setup: float = 0.0
    nnz_factor: int = 0
    backend: str = ""
    dense_factorizations: int = 0
    krylov_iterations: int = 0
    row_updates: int = 0
    time_contact_solve: float = 0.0
    grown_columns: int = 0
    s_columns: int = 0

    def as_dict(self) -> dict:
        """Plain dict."""
        return dict(self.__dict__)


def dof_map(cs, free):
    """Position of each candidate component among the free DOFs, (c, 3), −1 if not free.

    Raises
    ------
    ValueError
        If the candidates' ``free`` flags disagree with the free DOFs.
    """
    free = np.asarray(free, dtype=np.int64)
    size = max(int(free.max(initial=-1)), 3 * int(cs.nodes.max(initial=0)) + 2) + 1
    pos = np.full(size, -1, dtype=np.int64)
    pos[free] = np.arange(free.size)
    dofs = pos[cs.dofs()]
    if not np.array_equal(dofs >= 0, cs.free):
        raise ValueError("contact candidates' free components disagree with the free DOFs "
                         "(a candidate on the top face?)")
    return dofs


#: Safety factor times machine epsilon of the residual's round-off estimate.
ROUNDOFF = 1e3 * np.finfo(float).eps


def roundoff_noise(resp, a, cs, plate_x, f):
    """Round-off level of a contact residual (N).

    ``1e3 eps (|f| + |(|k_i|_max (|z_i| + |a_i| + |X|))_i|)``: the load's sensitivity to a
    displacement error of the order of the round-off of the candidates' positions.
    """
    if resp.k is None:
        return 0.0
    kmax = np.abs(resp.k).max(axis=(1, 2))
    scale = np.abs(cs.xyz[:, 2]) + np.abs(a).max(axis=1) + abs(plate_x)
    return ROUNDOFF * (float(np.linalg.norm(f)) + float(np.linalg.norm(kmax * scale)))
