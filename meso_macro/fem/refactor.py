r"""The refactorising solver: Newton on all free DOFs, the tangent factorised every iteration
(docs/model.md §4).

The reference the condensed solver (:mod:`meso_macro.fem.condensed`) is measured against:
Newton on eq. (1) of :mod:`meso_macro.fem.solver` over all free DOFs ``u_f``, assembling and
factorising ``K + Pᵀ k P`` at every iteration: CHOLMOD with a reused symbolic analysis when the
tangent is symmetric, SciPy's SuperLU on a METIS-preordered matrix when it is not (sliding
nodes make ``k`` unsymmetric).

Units: forces N, displacements mm, stiffness N/mm.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from . import contact as _contact
from .linalg import available_backends, cholmod_analysis
from .newton import Linearization
from .solver import ROUNDOFF, SolverStats, dof_map, roundoff_noise
from .state import Committed

__all__ = ["RefactorSolver"]


class _TangentFactorizer:
    """Factorise ``K + Pᵀ k P`` afresh; CHOLMOD (reused analysis) or SuperLU (METIS order)."""

    def __init__(self, K, backend, stats):
        self.stats = stats
        self.K = sp.csc_matrix(K)
        if backend == "auto":
            backend = available_backends()[0]
        self.backend = backend
        self._symbolic = None
        self._perm = None
        if backend == "cholmod":
            t0 = time.perf_counter()
            self._symbolic = cholmod_analysis(self.K)
            self._perm = self._symbolic.P()
            self.stats.time_setup += time.perf_counter() - t0
        stats.backend = backend if backend == "cholmod" else "splu"

    def __call__(self, Kt, symmetric):
        """A solve function for ``Kt``."""
        from scipy.sparse.linalg import splu

        t0 = time.perf_counter()
        if symmetric and self._symbolic is not None:
            self._symbolic.cholesky_inplace(sp.csc_matrix(Kt))
            fac = self._symbolic
            solve = fac.solve_A
            nnz = None
        elif self._perm is not None:
            p = self._perm
            lu = splu(sp.csc_matrix(Kt[p][:, p]), permc_spec="NATURAL", diag_pivot_thresh=0.01,
                      options={"SymmetricMode": True})
            inv = np.empty_like(p)
            inv[p] = np.arange(p.size)

            def solve(b, lu=lu, p=p, inv=inv):
                return lu.solve(np.asarray(b, dtype=float)[p])[inv]

            nnz = int(lu.L.nnz + lu.U.nnz)
        else:
            lu = splu(sp.csc_matrix(Kt), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.01,
                      options={"SymmetricMode": True})
            solve = lu.solve
            nnz = int(lu.L.nnz + lu.U.nnz)
        self.stats.time_factor += time.perf_counter() - t0
        self.stats.factorizations += 1
        if nnz is not None:
            self.stats.nnz_factor = nnz
        return solve


class RefactorSolver:
    """Newton on all free DOFs, factorising the tangent at every iteration (module notes).

    Parameters
    ----------
    K, lift, free, cs, backend
        As for :class:`~meso_macro.fem.condensed.CondensedSolver`.

    Attributes
    ----------
    stats : SolverStats
    """

    mode = "refactor"

    def __init__(self, K, lift, free, cs, backend="auto"):
        self.cs = cs
        self.K = sp.csr_matrix(K)
        self.lift = np.asarray(lift, dtype=float)
        self.nf = self.K.shape[0]
        self.stats = SolverStats()
        self.dofs = dof_map(cs, np.asarray(free))
        self._flat = self.dofs.reshape(-1)
        self._cpos = np.flatnonzero(self._flat >= 0)
        self._factor = _TangentFactorizer(self.K, backend, self.stats)
        self._kabs = float(abs(self.K).sum(axis=1).max()) if self.nf else 0.0

    def memo(self):
        """Nothing carries over between steps: None."""
        return None

    def restore(self, memo):
        """Nothing to restore."""

    def initial(self) -> np.ndarray:
        """Unknowns of the unloaded body: ``u_f = 0``, (nf,)."""
        return np.zeros(self.nf)

    def candidate_displacement(self, x, press):
        """Candidates' displacements ``P u_f``, shape (c, 3)."""
        a = np.zeros(3 * self.cs.n)
        a[self._cpos] = x[self._flat[self._cpos]]
        return a.reshape(self.cs.n, 3)

    def predict(self, law, press, plate_x, committed: Committed):
        """Tangent predictor: ``(K + Pᵀ k P) δ = Δpress l + Pᵀ k_X ΔX − R_n`` (one factorisation).

        The same linearisation as :meth:`~meso_macro.fem.condensed.CondensedSolver.predict`, on all free DOFs.
        """
        lin = self.problem(law, committed.press, committed.plate_x, committed)(committed.x)
        kx = (lin.response.k[:, :, 0] * (plate_x - committed.plate_x)).reshape(-1)
        rhs = (press - committed.press) * self.lift
        np.add.at(rhs, self._flat[self._cpos], kx[self._cpos])
        return committed.x + lin.solve(rhs - lin.residual)

    def problem(self, law, press, plate_x, committed: Committed):
        """``evaluate(u_f) -> Linearization`` of eq. (1) for one step."""
        cs = self.cs

        def evaluate(x):
            a = self.candidate_displacement(x, press)
            resp = _contact.evaluate(law, cs, a, plate_x, committed.u, committed.state)
            load = np.zeros(self.nf)
            np.add.at(load, self._flat[self._cpos], resp.load.reshape(-1)[self._cpos])
            R = self.K @ x - press * self.lift - load

            def solve(r, atol=0.0):              # direct: atol is not needed
                act = resp.active()
                Kc = _contact.tangent_matrix(resp.k, self.dofs, self.nf, act)
                kk = resp.k[act]
                symmetric = bool(np.allclose(kk, kk.transpose(0, 2, 1), rtol=0.0,
                                             atol=1e-12 * max(float(np.abs(kk).max(initial=0.0)),
                                                              1e-300)))
                solve_t = self._factor((self.K + Kc).tocsc(), symmetric)
                t0 = time.perf_counter()
                dx = np.asarray(solve_t(r), dtype=float).reshape(-1)
                self.stats.time_solve += time.perf_counter() - t0
                self.stats.solves += 1
                return dx

            noise = roundoff_noise(resp, a, cs, plate_x, load) + ROUNDOFF * self._kabs * float(
                np.linalg.norm(x))
            return Linearization(R, float(np.linalg.norm(resp.load)), solve, resp, noise)

        return evaluate

    def fields(self, press, xs, block=32):
        """Free-DOF displacements of the steps (the unknowns themselves), in blocks:
        ``(start, rows, u_f)`` with ``rows`` the identity (see
        :meth:`meso_macro.fem.solver.Solver.fields`)."""
        xs = np.asarray(xs, dtype=float)
        rows = np.arange(xs.shape[1])
        for start in range(0, xs.shape[0], block):
            yield start, rows, xs[start:start + block].T
