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

Solving over the contact.  The candidates are numbered by distance from the pole, so the
contact zone is a leading block: the system is solved over the leading ``n = 3 m`` components
(``m`` = last active candidate + 1; the few open candidates inside have ``k = 0``, identity
rows), with the strided view ``S[:n, :n]`` (no copy), and ``S f`` reads only the columns up to
``f``'s last non-zero.  The tangent ``k`` is block-diagonal, its normal row (``∂fn/∂p``) is
constant and its tangential rows change for the nodes whose stick/slip state moves, fewer
and fewer as Newton converges.  So the correction is GMRES (:func:`meso_macro.fem.krylov.gmres`,
relative residual ``KRYLOV_TOL``) on ``I + k S_pp`` preconditioned with the LU of an earlier
``I + k₀ S_pp`` (float32: half the time and memory; GMRES restores float64 accuracy), kept
across iterations and steps; after a correction that needed more than ``KRYLOV_REFRESH``
iterations it is dropped and the next correction factorises its own tangent (when GMRES fails,
it is rerun with a fresh LU, and a float64 LU is the last resort).  Systems smaller than
``KRYLOV_MIN_SIZE`` are solved by a float64 LU.  The kept ``k₀`` is the solver's memo
(:meth:`CondensedSolver.memo`): checkpoints store it so that a resumed run refactorises the
same matrix and repeats the uninterrupted run bit for bit.  The ``lu`` inner mode
(``fem.solver_mode = condensed-lu``) factorises ``I + k S_pp`` in float64 at every correction
instead.

Memory.  Only the leading columns of ``S`` are stored, ``S[:, :3b]`` (3c × 3b, all rows): the
columns of the first ``b`` candidates by radius, those within ``LEAD_FRACTION`` of the
candidate radius rounded up to ``LEAD_CHUNK`` candidates.  That is all the solver reads while
the contact loads ``f`` and the active set stay within them: ``S f`` needs the columns up to
``f``'s last non-zero (all rows: the gaps of every candidate are exact), the correction the
block ``S[:3m, :3m]``.  When either reaches beyond ``3b`` (:meth:`CondensedSolver._ensure`),
the next ``LEAD_CHUNK`` candidates' columns are back-solved with the factorisation,
``S[:, J] = P K⁻¹ Pᵀ E_J``, on a fixed grid of chunks, so that a column's value does not
depend on when it was computed (a resumed run repeats the uninterrupted one).  At set-up the
leading columns are copied out of the triangle that ``potri`` leaves in the trailing factor
block (below; the full ``S`` to round-off).  The set-up still holds
the dense ``L_cc`` (nc², nc = number of candidate DOFs) for a moment; what is kept for the
stepping is 3c × 3b.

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

from ..errors import NumericalError
from . import contact as _contact
from .krylov import gmres
from .linalg import available_backends, cholmod_analysis, factorize
from .newton import Linearization
from .solver import SolverStats, dof_map, roundoff_noise
from .state import Committed

__all__ = ["CondensedSolver"]


def _schur_cholmod(K, cidx, stats, lead):
    """Factor ``K`` with the DOFs ``cidx`` ordered last; return (solve, S_cl), ``solve`` a
    :class:`_PermutedFactor`.

    ``S_cl = (K⁻¹)[cidx][:, cidx[:lead]]`` (dense, len(cidx) × lead) is obtained from the
    trailing block of the Cholesky factor (see the module notes, "Memory").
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
    S_cc = _leading_inverse_columns(L_cc, lead)
    del L_cc
    stats.time_setup += time.perf_counter() - t0
    return _PermutedFactor(factor, perm), S_cc


class _PermutedFactor:
    """``K⁻¹`` through the CHOLMOD factor of ``K[perm][:, perm]`` (the candidates' DOFs
    last, :func:`_schur_cholmod`).

    Calling it solves ``K x = b`` for ``b`` (n,) or (n, k) in the free-DOF order;
    :meth:`solve_on` takes a right-hand side that lives on a few DOFs (the candidates') and
    answers in the factor's order, without permuting the (n, k) arrays either way.
    """

    def __init__(self, factor, perm):
        self.factor = factor
        self.perm = np.asarray(perm, dtype=np.int64)
        self.inv = np.empty_like(self.perm)
        self.inv[self.perm] = np.arange(self.perm.size)

    def __call__(self, b):
        b = np.asarray(b, dtype=float)
        return np.asarray(self.factor(b[self.perm]), dtype=float).reshape(b.shape)[self.inv]

    def solve_on(self, dofs, y):
        """``K⁻¹ b`` for ``b`` (n, k) zero but on the free DOFs ``dofs`` (m,), where it is
        ``y`` (m, k); the answer (n, k) in the factor's order (row ``i`` is free DOF
        ``perm[i]``)."""
        b = np.zeros((self.perm.size, y.shape[1]), order="F")
        b[self.inv[dofs]] = y
        return np.asarray(self.factor(b), dtype=float)


def _leading_inverse_columns(L, lead):
    """The first ``lead`` columns of ``(L Lᵀ)⁻¹`` (n × lead) from a dense lower Cholesky
    factor ``L`` (n × n); all of it, in place, when ``lead == n``.

    Notes
    -----
    LAPACK ``potri`` on ``L``'s own memory (a C-order ``L`` is passed as the upper factor
    ``U = Lᵀ`` in Fortran order: no copy either way) gives the lower triangle of
    ``S = (L Lᵀ)⁻¹``; the lower triangle holds
    every entry of the leading columns (``S[i, j]`` for ``i ≥ j``, and ``S[i, j] = S[j, i]``
    for ``i < j < lead``), so they are copied out (``n lead``).  Memory: ``n² + n lead``;
    flops those of ``potri``, ``2 n³ / 3``.
    """
    n = L.shape[0]
    if lead >= n:
        return _spd_inverse_from_cholesky(L)
    if L.flags.f_contiguous:                       # scipy's toarray of a CSC matrix
        low = _potri_lower(L)
    else:
        inv, info = sla.lapack.dpotri(L.T, lower=0, overwrite_c=1)
        if info != 0:
            raise NumericalError(f"potri failed on the Schur complement (info {info})")
        low = inv.T                                # C-order lower triangle
    X = np.array(low[:, :lead], order="F")
    del low, L
    _symmetrize_leading_block(X, lead)
    return X


def _symmetrize_leading_block(X, lead, block=512):
    """Copy the lower triangle of ``X[:lead, :lead]`` onto its upper one, block by block (no
    temporary of the block's size)."""
    for j in range(0, lead, block):
        e = min(j + block, lead)
        d = X[j:e, j:e]
        d[...] = np.tril(d) + np.tril(d, -1).T
        X[j:e, e:lead] = X[e:lead, j:e].T


def _potri_lower(L):
    """Lower triangle of ``(L Lᵀ)⁻¹`` in ``L``'s memory (Fortran order), LAPACK ``potri``."""
    L = np.asfortranarray(L)
    inv, info = sla.lapack.dpotri(L, lower=1, overwrite_c=1)
    if info != 0:
        raise NumericalError(f"potri failed on the Schur complement (info {info})")
    return inv


def _spd_inverse_from_cholesky(L, block=512):
    """``(L Lᵀ)⁻¹`` from a dense lower Cholesky factor, in place (LAPACK potri on ``L``'s own
    memory, then the upper triangle copied from the lower one block by block: no temporary
    of the matrix's size)."""
    if L.shape[0] == 0:
        return np.zeros((0, 0))
    inv = _potri_lower(L)
    n = inv.shape[0]
    for j in range(0, n, block):                 # column block j: rows below it are valid
        e = min(j + block, n)
        d = inv[j:e, j:e]
        d[...] = np.tril(d) + np.tril(d, -1).T
        inv[j:e, e:] = inv[e:, j:e].T
    return inv


#: Memory: the columns of ``S`` computed at set-up are those of the candidates within
#: ``LEAD_FRACTION`` of the candidate radius (rounded up to ``LEAD_CHUNK`` candidates); more
#: are back-solved, ``LEAD_CHUNK`` candidates at a time on a fixed grid, when the contact loads
#: or the active set reach beyond them.  ``LEAD_FRACTION >= 1`` computes all of ``S``.
LEAD_FRACTION = 0.8
LEAD_CHUNK = 64
#: Inner solves of the Newton correction: preconditioned GMRES, or a dense LU every time.
INNER = ("krylov", "lu")
#: GMRES: relative residual, iterations before the direct fallback, iterations above which
#: the preconditioner is refreshed from the current tangent.
KRYLOV_TOL = 1e-12
KRYLOV_MAXITER = 40
KRYLOV_REFRESH = 10
#: Below this many unknowns the corrections are dense LUs in every mode (GMRES's per-iteration
#: overhead exceeds a small LU).
KRYLOV_MIN_SIZE = 450


def _apply_k(k, v):
    """``blockdiag(k) v`` for blocks ``k`` (m, 3, 3) and ``v`` (3m,)."""
    return np.einsum("aij,aj->ai", k, v.reshape(-1, 3)).reshape(-1)


def _active_components(k):
    """Components (3m,) of the candidates whose block of ``k`` (m, 3, 3) is not zero."""
    return np.repeat(np.any(k != 0.0, axis=(1, 2)), 3)


class _Preconditioner:
    """LU of ``I + blockdiag(k₀) S_pA`` over the leading ``3 m`` components (m = len(k₀);
    ``S_pA``: ``S_pp`` with the columns of the open candidates zeroed, eliminated exactly).

    ``precision`` float64 for an exact solve (``solve``), float32 for a preconditioner (half
    the time and memory; GMRES restores float64 accuracy).  ``apply`` extends it by the
    identity to longer vectors (candidates after the first ``m``).
    """

    def __init__(self, S, k0, precision=np.float64):
        self.k0 = np.array(k0, dtype=float, copy=True)
        self.m = self.k0.shape[0]
        self.dtype = np.dtype(precision)
        n = 3 * self.m
        M = np.matmul(self.k0, S[:n, :n].reshape(self.m, 3, n)).reshape(n, n)
        M[:, ~_active_components(self.k0)] = 0.0      # open candidates: eliminated
        M.flat[::n + 1] += 1.0
        self.lu = sla.lu_factor(M.astype(self.dtype, copy=False), overwrite_a=True,
                                check_finite=False)

    def solve(self, v):
        x = sla.lu_solve(self.lu, np.asarray(v, dtype=self.dtype), check_finite=False)
        return x.astype(float, copy=False)

    def apply(self, v):
        out = np.array(v, dtype=float, copy=True)
        n = 3 * self.m
        out[:n] = self.solve(v[:n])
        return out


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
    S : ndarray, shape (3c, 3b)
        Leading columns of the compliance of the candidates' components (mm/N), those of the
        first ``b`` candidates (``columns``, grown on demand, module notes "Memory"); zero
        rows/columns for non-DOF components.
    g : ndarray, shape (3c,)
        Candidates' displacement for a unit pressing displacement without contact (mm/mm).
    stats : SolverStats
    """

    mode = "condensed"

    def __init__(self, K, lift, free, cs, backend="auto", block=256, inner="krylov"):
        if inner not in INNER:
            raise ValueError(f"inner solve must be one of {INNER}, got {inner!r}")
        self.inner = inner
        self.mode = "condensed" if inner == "krylov" else "condensed-lu"
        self._pc = None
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
        self._b = self.stats.s_columns = self._initial_lead(cs)   # candidates with columns
        lead = int(np.searchsorted(self._cpos, 3 * self._b))   # their DOF columns
        if backend == "cholmod":
            self._solve, S_cl = _schur_cholmod(K, self._cidx, self.stats, lead)
        else:
            self._solve, S_cl = self._schur_by_solves(K, backend, block, lead)
        c3 = 3 * cs.n
        if self._cpos.size == c3 and lead == c3:  # every component is a DOF, all of S
            self._S = S_cl.T if S_cl.flags.f_contiguous else S_cl  # symmetric: C order
        else:
            self._S = np.zeros((c3, 3 * self._b))
            self._put_columns(S_cl, 0)
        del S_cl
        self.w = self.solve(np.asarray(lift, dtype=float))   # unit-press field, (nf,)
        self.g = np.zeros(c3)
        self.g[self._cpos] = self.w[self._cidx]

    @staticmethod
    def _initial_lead(cs):
        """Candidates whose columns of ``S`` are computed at set-up: those within
        ``LEAD_FRACTION`` of the candidate radius, rounded up to ``LEAD_CHUNK`` (module notes,
        "Memory")."""
        if LEAD_FRACTION >= 1.0 or cs.n == 0:
            return cs.n
        b = int(np.count_nonzero(cs.r <= LEAD_FRACTION * cs.radius))
        return min(cs.n, max(LEAD_CHUNK, -(-b // LEAD_CHUNK) * LEAD_CHUNK))

    def _put_columns(self, X, j0):
        """Store the DOF columns ``X`` (nc × k) of ``S``, starting at DOF column ``j0``, into
        ``self._S`` (3c × 3b) by component."""
        cols = self._cpos[j0:j0 + X.shape[1]]
        for i in range(0, X.shape[0], 512):
            self._S[self._cpos[i:i + 512, None], cols[None, :]] = X[i:i + 512]

    @property
    def S(self):
        """The computed leading columns of the compliance, (3c, 3b) (mm/N): all rows, the
        columns of the first ``b`` candidates (module notes, "Memory")."""
        return self._S

    @property
    def columns(self):
        """Number of candidates whose columns of ``S`` are stored, ``b``."""
        return self._b

    def _ensure(self, n):
        """Grow ``S`` so that it holds the first ``n`` component columns: back-solves of the
        factorisation, ``LEAD_CHUNK`` candidates at a time on a fixed grid (so that a column's
        value never depends on when it was computed)."""
        need = -(-int(n) // 3)
        if need <= self._b:
            return
        stop = min(self.cs.n, -(-need // LEAD_CHUNK) * LEAD_CHUNK)
        old = self._S
        self._S = np.zeros((old.shape[0], 3 * stop))
        self._S[:, :old.shape[1]] = old
        del old
        for start in range(self._b, stop, LEAD_CHUNK):
            j0, j1 = np.searchsorted(self._cpos, [3 * start, 3 * min(start + LEAD_CHUNK, stop)])
            rhs = np.zeros((self.nf, j1 - j0))
            rhs[self._cidx[j0:j1], np.arange(j1 - j0)] = 1.0
            self._put_columns(self.solve(rhs)[self._cidx], j0)
            self.stats.grown_columns += int(j1 - j0)
        self._b = self.stats.s_columns = stop

    def _schur_by_solves(self, K, backend, block, lead):
        t0 = time.perf_counter()
        fac = factorize(sp.csc_matrix(K), backend=backend)
        self.stats.time_factor += time.perf_counter() - t0
        self.stats.factorizations += 1
        self.stats.nnz_factor = int(fac.nnz_factor or 0)
        nc = self._cidx.size
        S_cc = np.empty((nc, lead))
        for j in range(0, lead, block):
            cols = self._cidx[j:min(j + block, lead)]
            B = np.zeros((self.nf, cols.size))
            B[cols, np.arange(cols.size)] = 1.0
            t0 = time.perf_counter()
            S_cc[:, j:j + block] = fac.solve(B)[self._cidx]
            self.stats.time_solve += time.perf_counter() - t0
            self.stats.solves += cols.size
        S_cc[:lead] = 0.5 * (S_cc[:lead] + S_cc[:lead].T)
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
        return (press * self.g + self._s_times(slice(None), x, 0)).reshape(self.cs.n, 3)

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
        ``a = press g + S f`` (only the leading columns of ``S`` that ``f`` reaches); contact
        response at ``a``; ``R = f − load``; the solve is :meth:`_correction`.
        """
        cs = self.cs

        def evaluate(f):
            a = (press * self.g + self._s_times(slice(None), f, 0)).reshape(cs.n, 3)
            resp = _contact.evaluate(law, cs, a, plate_x, committed.u, committed.state)
            load = resp.load.reshape(-1)
            return Linearization(f - load, float(np.linalg.norm(load)),
                                 lambda r: self._correction(resp, r), resp,
                                 roundoff_noise(resp, a, cs, plate_x, f))

        return evaluate

    def _s_times(self, rows, v, start):
        """``S[rows, start:] @ v[start:]``, reading only the columns up to ``v``'s last
        non-zero."""
        nz = np.flatnonzero(v[start:])
        if nz.size == 0:
            return np.zeros(self._S[rows, 0].shape)
        end = start + int(nz[-1]) + 1
        self._ensure(end)
        return self._S[rows, start:end] @ v[start:end]

    def _correction(self, resp, r):
        """``δ = J⁻¹ r`` with ``J = I + k S`` (module notes, "Solving over the contact").

        The system is solved over the leading ``n = 3 m`` components, ``m`` the last active
        candidate + 1 (or the preconditioner's size if larger).  Open candidates (``k = 0``)
        have ``δ = r``: inside the block their columns are eliminated into the right-hand
        side, ``rhs = r_p − k S_{p,open} r_open``, and their rows are identity rows.
        """
        act = resp.active()
        dx = np.array(r, dtype=float, copy=True)
        if act.size == 0:
            return dx
        pc = self._pc if self.inner == "krylov" else None
        m = max(int(act[-1]) + 1, 0 if pc is None else pc.m)
        n = 3 * m
        self._ensure(n)
        k = resp.k[:m]
        mask = _active_components(k)
        r_open = dx.copy()
        r_open[:n][mask] = 0.0
        rhs = dx[:n] - _apply_k(k, self._s_times(slice(0, n), r_open, 0))
        t0 = time.perf_counter()
        if self.inner == "lu" or n < KRYLOV_MIN_SIZE:
            self.stats.dense_factorizations += 1
            dx[:n] = _Preconditioner(self.S, k).solve(rhs)
        else:
            dx[:n] = self._krylov(k, mask, rhs, pc)
        self.stats.time_contact_solve += time.perf_counter() - t0
        return dx

    def _krylov(self, k, mask, rhs, pc):
        """GMRES on ``(I + k S_pA) y = rhs`` (``mask``: the active components) preconditioned with the kept LU ``pc``, or with a
        fresh one from ``k`` when none is kept; when GMRES fails, once more with a fresh one,
        and a float64 LU if even that fails.  A solve that needed more than
        ``KRYLOV_REFRESH`` iterations drops the kept LU: the next correction factorises its
        own tangent."""
        n = rhs.size
        S_pp = self.S[:n, :n]

        def apply_m(v):
            return v + _apply_k(k, S_pp @ np.where(mask, v, 0.0))

        total = 0
        for attempt in range(2):
            if pc is None:
                pc = self._refresh(k)
            y, its, ok = gmres(apply_m, pc.apply, rhs, KRYLOV_TOL, KRYLOV_MAXITER)
            total += its
            if ok:
                break
            pc = None
        else:
            y = _Preconditioner(self.S, k).solve(rhs)
        self.stats.krylov_iterations += total
        if total > KRYLOV_REFRESH:
            self._pc = None
        return y

    def _refresh(self, k):
        """The kept float32 preconditioner: LU of ``I + k S`` over the leading ``3 len(k)``
        components."""
        self.stats.dense_factorizations += 1
        self._pc = _Preconditioner(self.S, k, np.float32)
        return self._pc

    def memo(self):
        """What a resumed run needs to rebuild the preconditioner bit for bit: the tangent
        blocks ``k₀`` (m, 3, 3) it was factorised from (None: none yet)."""
        return None if self._pc is None else self._pc.k0

    def restore(self, memo):
        """Start from the preconditioner of ``memo`` (:meth:`memo`; None: none)."""
        if memo is not None:
            self._ensure(3 * np.shape(memo)[0])
        self._pc = None if memo is None else _Preconditioner(self.S, np.asarray(memo),
                                                              np.float32)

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
        rows : ndarray of int, shape (nf,)
            The free DOF (index into the free DOFs) of each row of ``u_f``.
        u_f : ndarray, shape (nf, k)
            ``press w + K⁻¹ Pᵀ f`` of the block's ``k`` steps, row ``i`` for free DOF
            ``rows[i]``.

        Notes
        -----
        With CHOLMOD the rows are in the factor's order (``rows = perm``): the right-hand
        side ``Pᵀ f`` is put straight into that order and the solution is not permuted back
        (:meth:`_PermutedFactor.solve_on`), so a block costs the back-solve and the
        ``press w`` update only.  Otherwise ``rows`` is the identity.
        """
        press = np.asarray(press, dtype=float)
        xs = np.asarray(xs, dtype=float)
        fac = self._solve if isinstance(self._solve, _PermutedFactor) else None
        rows = np.arange(self.nf) if fac is None else fac.perm
        w = self.w[rows]
        for start in range(0, press.size, block):
            fb = xs[start:start + block, self._cpos].T          # (nc, k)
            if fac is None:
                B = np.zeros((self.nf, fb.shape[1]))
                B[self._cidx] = fb
                u_f = self.solve(B)
            else:
                t0 = time.perf_counter()
                u_f = fac.solve_on(self._cidx, fb)
                self.stats.time_solve += time.perf_counter() - t0
                self.stats.solves += fb.shape[1]
            for j, p in enumerate(press[start:start + block]):
                u_f[:, j] += p * w
            yield start, rows, u_f
