r"""The condensed solver: factorise the stiffness once, Newton on the contact loads.

``K`` is factorised **once** and eq. (1) of :mod:`meso_macro.fem.solver` is condensed onto the
candidates' DOFs.  With the compliance ``S = P K⁻¹ Pᵀ`` (3c × 3c) and the unit-press
displacement ``g = P K⁻¹ l`` the unknowns are the contact loads ``f`` felt by the body,
``a = press g + S f``, and (1) is

    R(f) = f − F(press g + S f) = 0,       ∂R/∂f = I + k S.                     (2)

``R`` is exactly the force residual of (1) (the other equations hold identically).  ``k``
vanishes off the active (touching) candidates ``A``, so the Newton correction ``J δ = R``
needs only a dense solve of the size of the active set:

    δ_I = R_I,      (I + k_AA S_AA) δ_A = R_A − k_AA S_AI R_I.

``S`` comes out of one Cholesky factorisation: the candidates' DOFs are ordered *last* (after a
METIS ordering of the others), so the trailing block ``L_cc`` of ``K = L Lᵀ`` is the Cholesky
factor of the Schur complement ``K_c = K_cc − K_ci K_ii⁻¹ K_ic`` and
``S = K_c⁻¹ = (L_cc L_ccᵀ)⁻¹`` (LAPACK ``potri``).  Without CHOLMOD, ``S`` is computed by block
back-solves of the factorisation (:func:`meso_macro.fem.linalg.factorize`).  The displacement
field of a step is ``u_f = K⁻¹ (press l + Pᵀ f)``, back-solved in blocks of steps at the end.

Units: forces N, displacements mm, compliance mm/N.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from ..errors import NumericalError
from . import contact as _contact
from .linalg import available_backends, cholmod_analysis, factorize
from .newton import Linearization
from .solver import SolverStats, dof_map, roundoff_noise
from .state import Committed

__all__ = ["CondensedSolver"]


def _schur_cholmod(K, cidx, stats):
    """Factor ``K`` with the DOFs ``cidx`` ordered last; return (solve, S_cc).

    ``S_cc = (K⁻¹)[cidx][:, cidx]`` (dense, len(cidx)²) is obtained from the trailing block
    of the Cholesky factor (see the module notes).
    """
    from sksparse.cholmod import cholesky

    n = K.shape[0]
    nc = cidx.size
    mask = np.ones(n, dtype=bool)
    mask[cidx] = False
    inner = np.flatnonzero(mask)
    K = sp.csr_matrix(K)
    t0 = time.perf_counter()
    K_ii = K[inner][:, inner].tocsc()
    p_ii = cholmod_analysis(K_ii).P()
    perm = np.concatenate([inner[p_ii], cidx])
    Kp = K[perm][:, perm].tocsc()
    factor = cholesky(Kp, mode="supernodal", ordering_method="natural")
    stats.time_factor += time.perf_counter() - t0
    stats.factorizations += 1
    if not np.array_equal(factor.P(), np.arange(n)):
        raise NumericalError("cholmod permuted a matrix factorised with the natural ordering")
    t0 = time.perf_counter()
    L = factor.L().tocsc()
    stats.nnz_factor = int(L.nnz)
    # trailing columns of a lower-triangular L hold only trailing rows
    tail = L[:, n - nc:]
    del L
    L_cc = sp.csc_matrix((tail.data, tail.indices - (n - nc), tail.indptr),
                         shape=(nc, nc)).toarray()
    del tail
    S_cc = _spd_inverse_from_cholesky(L_cc)
    stats.time_setup += time.perf_counter() - t0
    inv = np.empty(n, dtype=np.int64)
    inv[perm] = np.arange(n)

    def solve(b):
        b = np.asarray(b, dtype=float)
        return np.asarray(factor(b[perm]), dtype=float).reshape(b.shape)[inv]

    return solve, S_cc


def _spd_inverse_from_cholesky(L):
    """``(L Lᵀ)⁻¹`` from a dense lower Cholesky factor (LAPACK potri), symmetric."""
    if L.shape[0] == 0:
        return np.zeros((0, 0))
    with threadpool_limits(1, user_api="blas"):
        inv, info = sla.lapack.dpotri(L, lower=1)
    if info != 0:
        raise NumericalError(f"potri failed on the Schur complement (info {info})")
    inv = np.tril(inv)
    return inv + np.tril(inv, -1).T


class CondensedSolver:
    """Factorise the stiffness once; Newton on the contact loads (module notes, eq. 2).

    Parameters
    ----------
    K : scipy.sparse matrix, shape (nf, nf)
        Free-DOF stiffness, SPD (N/mm).
    lift : ndarray, shape (nf,)
        Load of a unit pressing displacement (N/mm).
    free : ndarray, shape (nf,)
        Global DOF of each free DOF.
    cs : meso_macro.fem.contact.ContactSet
    backend : {"auto", "cholmod", "pardiso", "splu"}
        Sparse factorisation; with CHOLMOD ``S`` comes from the trailing factor block, with the
        others from block back-solves.

    Attributes
    ----------
    S : ndarray, shape (3c, 3c)
        Compliance of the candidates' components (mm/N); zero rows/columns for non-DOF
        components.
    g : ndarray, shape (3c,)
        Candidates' displacement for a unit pressing displacement without contact (mm/mm).
    stats : SolverStats
    """

    mode = "condensed"

    def __init__(self, K, lift, free, cs, backend="auto", block=256):
        self.cs = cs
        self.nf = K.shape[0]
        self.stats = SolverStats()
        dofs = dof_map(cs, np.asarray(free))
        flat = dofs.reshape(-1)
        self._cpos = np.flatnonzero(flat >= 0)          # positions in the 3c vector
        self._cidx = flat[self._cpos]                   # free-DOF numbers
        if backend == "auto":
            backend = available_backends()[0]
        self.stats.backend = backend
        if backend == "cholmod":
            self._solve, S_cc = _schur_cholmod(K, self._cidx, self.stats)
        else:
            self._solve, S_cc = self._schur_by_solves(K, backend, block)
        c3 = 3 * cs.n
        self.S = np.zeros((c3, c3))
        self.S[np.ix_(self._cpos, self._cpos)] = S_cc
        self.w = self.solve(np.asarray(lift, dtype=float))   # unit-press field, (nf,)
        self.g = np.zeros(c3)
        self.g[self._cpos] = self.w[self._cidx]

    def _schur_by_solves(self, K, backend, block):
        t0 = time.perf_counter()
        fac = factorize(sp.csc_matrix(K), backend=backend)
        self.stats.time_factor += time.perf_counter() - t0
        self.stats.factorizations += 1
        self.stats.nnz_factor = int(fac.nnz_factor or 0)
        nc = self._cidx.size
        S_cc = np.empty((nc, nc))
        for j in range(0, nc, block):
            cols = self._cidx[j:j + block]
            B = np.zeros((self.nf, cols.size))
            B[cols, np.arange(cols.size)] = 1.0
            t0 = time.perf_counter()
            S_cc[:, j:j + block] = fac.solve(B)[self._cidx]
            self.stats.time_solve += time.perf_counter() - t0
            self.stats.solves += cols.size
        S_cc = 0.5 * (S_cc + S_cc.T)
        return fac.solve, S_cc

    def solve(self, b):
        """``K⁻¹ b`` for b of shape (nf,) or (nf, k), counted in ``stats``."""
        t0 = time.perf_counter()
        x = self._solve(b)
        self.stats.time_solve += time.perf_counter() - t0
        self.stats.solves += 1 if np.ndim(b) == 1 else int(np.shape(b)[1])
        return x

    def initial(self) -> np.ndarray:
        """Unknowns of the unloaded body: zero contact loads, (3c,)."""
        return np.zeros(3 * self.cs.n)

    def candidate_displacement(self, x, press):
        """Candidates' displacements ``press g + S f``, shape (c, 3)."""
        return (press * self.g + self.S @ x).reshape(self.cs.n, 3)

    def predict(self, law, press, plate_x, committed: Committed):
        """Tangent predictor of a step: one linear solve from the committed state.

        Notes
        -----
        Linearising eq. (2) at the committed state (where the law, at zero increment, gives
        its elastic tangent) in the load increments ``Δpress``, ``ΔX``:
        ``(I + k S) δ = k_X ΔX − k g Δpress − R_n`` with ``k_X = k[:, :, 0]`` (the
        sensitivity to ``Δu_x``); the starting iterate is ``f_n + δ``.
        """
        lin = self.problem(law, committed.press, committed.plate_x, committed)(committed.x)
        k = lin.response.k
        rhs = (k[:, :, 0] * (plate_x - committed.plate_x)
               - (press - committed.press) * np.einsum("cij,cj->ci", k, self.g.reshape(-1, 3)))
        return committed.x + lin.solve(rhs.reshape(-1) - lin.residual)

    def problem(self, law, press, plate_x, committed: Committed):
        """``evaluate(f) -> Linearization`` of eq. (2) for one step.

        Notes
        -----
        ``a = press g + S f``; contact response at ``a``; ``R = f − load``;
        the solve uses the active-set reduction of the module notes (dense LU of size
        ``3 |A|``).
        """
        cs, S = self.cs, self.S

        def evaluate(f):
            a = (press * self.g + S @ f).reshape(cs.n, 3)
            resp = _contact.evaluate(law, cs, a, plate_x, committed.u, committed.state)
            load = resp.load.reshape(-1)
            R = f - load

            def solve(r):
                act = resp.active()
                dx = np.array(r, dtype=float, copy=True)
                if act.size == 0:
                    return dx
                A = (3 * act[:, None] + np.arange(3)).reshape(-1)
                k = resp.k[act]
                r_inact = dx.copy()
                r_inact[A] = 0.0
                s_ai = (S @ r_inact)[A].reshape(act.size, 3)          # S_AI r_I
                S_aa = S[np.ix_(A, A)].reshape(act.size, 3, -1)
                M = (k[:, :, 0, None] * S_aa[:, None, 0] + k[:, :, 1, None] * S_aa[:, None, 1]
                     + k[:, :, 2, None] * S_aa[:, None, 2]).reshape(A.size, -1)    # k_AA S_AA
                M[np.diag_indices_from(M)] += 1.0
                rhs = r[A] - np.einsum("aij,aj->ai", k, s_ai).reshape(-1)
                dx[A] = sla.solve(M, rhs, overwrite_a=True, overwrite_b=True,
                                  check_finite=False)
                return dx

            return Linearization(R, float(np.linalg.norm(load)), solve, resp,
                                 roundoff_noise(resp, a, cs, plate_x, f))

        return evaluate

    def fields(self, press, xs, block=32):
        """Free-DOF displacements of many converged steps, yielded in blocks.

        Parameters
        ----------
        press : ndarray, shape (T,)
        xs : ndarray, shape (T, 3c)
            Converged contact loads of the steps.
        block : int
            Steps per block back-solve.

        Yields
        ------
        start : int
            First step of the block.
        u_f : ndarray, shape (nf, k)
            ``press w + K⁻¹ Pᵀ f`` of the block's ``k`` steps.
        """
        press = np.asarray(press, dtype=float)
        xs = np.asarray(xs, dtype=float)
        for start in range(0, press.size, block):
            fb = xs[start:start + block]
            B = np.zeros((self.nf, fb.shape[0]))
            B[self._cidx] = fb[:, self._cpos].T
            yield start, self.solve(B) + self.w[:, None] * press[None, start:start + block]
