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
(``m`` = last active candidate + 1, or the kept preconditioner's size; the few open candidates
inside have ``k = 0``, identity rows), with the strided view ``S[:n, :n]`` (no copy), and
``S f`` reads only the columns up to ``f``'s last non-zero (or only its non-zero columns when
they are few).  The tangent ``k`` is block-diagonal, its normal row (``∂fn/∂p``) is constant
and its tangential rows change for the nodes whose stick/slip state moves, fewer and fewer as
Newton converges.  So the correction is GMRES (:func:`meso_macro.fem.krylov.gmres`) on
``J = I + k S_pp``, preconditioned with the float32 LU of an earlier ``I + k₀ S_pp`` kept
across iterations and steps, whose rows of the candidates whose block moved by more than
``ROWS_THRESHOLD`` follow the current tangent by a Woodbury update
(:class:`~meso_macro.fem.preconditioner.RowUpdatedLU`; candidates that close beyond the
LU's block join that update as well).  A new LU is factorised when none is kept, when more
than ``ROWS_MAX`` of its candidates' rows are updated, after a correction that needed more
than ``max(KRYLOV_REFRESH, n / KRYLOV_REFRESH_PER)`` iterations (an LU costs about ``n / 70``
GMRES iterations: the threshold is about half of that, as the next corrections gain from the
new LU too), and when GMRES gives up (no convergence, or a mean rate too slow after
``KRYLOV_PATIENCE`` iterations), after which it reruns; a float64 LU is the last resort.
Systems smaller than ``KRYLOV_MIN_SIZE`` are solved by a float64 LU.

Inexact corrections.  GMRES stops at ``|J δ − r| <= max(atol, KRYLOV_TOL |r|)`` with the
``atol = FORCING tol |F|`` that :func:`~meso_macro.fem.newton.newton` passes (a tenth of the
residual its convergence test accepts; relative accuracy at most ``KRYLOV_ETA_MAX``): the
convergence and the converged loads are those of exact corrections to the Newton tolerance.
The tangent predictor's solve stops at ``PREDICTOR_TOL`` relative.

The kept preconditioner is the solver's memo (:meth:`CondensedSolver.memo`: ``k₀`` and the
groups of updated candidates): checkpoints store it so that a resumed run rebuilds the same
preconditioner and repeats the uninterrupted run bit for bit.  The ``lu`` inner mode
(``fem.solver_mode = condensed-lu``) factorises the eliminated ``I + k S_pA`` in float64 at
every correction instead (exact to round-off; the reference).

Memory.  Only the leading columns of ``S`` are stored, ``S[:, :3b]`` (3c × 3b, all rows): the
columns of the first ``b`` candidates by radius, those within ``LEAD_FRACTION`` of the
candidate radius rounded up to ``LEAD_CHUNK`` candidates.  That is all the solver reads while
the contact loads ``f`` and the active set stay within them: ``S f`` needs the columns up to
``f``'s last non-zero (all rows: the gaps of every candidate are exact), the correction the
block ``S[:3m, :3m]``.  When either reaches beyond ``3b`` (:meth:`CondensedSolver._ensure`),
the next ``LEAD_CHUNK`` candidates' columns are solved, ``S[:, J] = P K⁻¹ Pᵀ E_J`` (with
the factor's trailing block alone, :mod:`meso_macro.fem.compliance`), on a fixed grid of
chunks, so that a column's value does not depend on when it was computed (a resumed run
repeats the uninterrupted one).

``S`` comes out of one Cholesky factorisation (:mod:`meso_macro.fem.compliance`): the
candidates' DOFs are ordered *last* (after a METIS ordering of the others), the far ones
(without stored columns) before the near ones, so the trailing block of ``K = L Lᵀ`` is the
Cholesky factor of the Schur complement ``K_c = K_cc − K_ci K_ii⁻¹ K_ic`` and the stored
columns follow from it alone (potri of its near block, a product and a triangular solve for
the far rows), read in place from CHOLMOD's supernodal factor and computed in the memory of
``S``: the set-up's peak is the factor plus ``S``.  Without CHOLMOD, ``S`` is computed by block
back-solves of the factorisation (:func:`meso_macro.fem.linalg.factorize`).  The displacement
field of a step is ``u_f = K⁻¹ (press l + Pᵀ f)``, back-solved in blocks of steps at the end.

Units: forces N, displacements mm, compliance mm/N.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from . import contact as _contact
from .compliance import (PermutedFactor, cholmod_compliance, columns_by_solves,
                         compliance_by_solves)
from .krylov import gmres
from .linalg import available_backends, factorize
from .preconditioner import BlockLU, RowUpdatedLU, active_components, apply_blocks
from .newton import Linearization
from .solver import SolverStats, dof_map, roundoff_noise
from .state import Committed

__all__ = ["CondensedSolver"]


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
KRYLOV_REFRESH_PER = 130
KRYLOV_ETA_MAX = 0.1
KRYLOV_PATIENCE = 4
#: Relative accuracy of the tangent predictor's solve (a starting iterate: Newton corrects it).
PREDICTOR_TOL = 1e-6
#: Row updates of the kept LU: a candidate's rows follow the current tangent once its block
#: moved by more than ``ROWS_THRESHOLD`` (relative); more than ``ROWS_MAX`` of the LU's
#: candidates updated, and the LU is refactorised.
ROWS_THRESHOLD = 0.1
ROWS_MAX = 0.3
#: Below this many unknowns the corrections are dense LUs in every mode (GMRES's per-iteration
#: overhead exceeds a small LU).
KRYLOV_MIN_SIZE = 450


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
        shape = (3 * cs.n, 3 * self._b)
        self._grow = None                               # columns from the factor's tail
        if backend == "cholmod":
            self._solve, self._S, self._grow = cholmod_compliance(K, self._cidx, self._cpos,
                                                                  shape, self.stats)
        else:
            self._solve, self._S = self._schur_by_solves(K, backend, block, shape)
        c3 = 3 * cs.n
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
        """Grow ``S`` so that it holds the first ``n`` component columns: dense solves with the
        factor's trailing block (:mod:`meso_macro.fem.compliance`; back-solves of the
        factorisation without it), ``LEAD_CHUNK`` candidates at a time on a fixed grid (so
        that a column's value never depends on when it was computed)."""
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
            if self._grow is not None:                   # from the factor's trailing block
                X = self._grow(j0, j1)
            else:
                X = columns_by_solves(self.solve, self.nf, self._cidx, j0, j1)
            self._put_columns(X, j0)
            self.stats.grown_columns += int(j1 - j0)
        self._b = self.stats.s_columns = stop
        if self._pc is not None:                 # the kept preconditioner reads S's rows
            self._pc.rebind(self._S)

    def _schur_by_solves(self, K, backend, block, shape):
        t0 = time.perf_counter()
        fac = factorize(sp.csc_matrix(K), backend=backend)
        self.stats.time_factor += time.perf_counter() - t0
        self.stats.factorizations += 1
        self.stats.nnz_factor = int(fac.nnz_factor or 0)
        return fac.solve, compliance_by_solves(fac, self._cidx, self._cpos, shape, self.stats,
                                               block)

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
        b = rhs.reshape(-1) - lin.residual
        return committed.x + lin.solve_to(b, PREDICTOR_TOL * float(np.linalg.norm(b)))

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
                                 roundoff_noise(resp, a, cs, plate_x, f),
                                 solve_to=lambda r, atol: self._correction(resp, r, atol))

        return evaluate

    def _s_times(self, rows, v, start):
        """``S[rows, start:] @ v[start:]``, reading only the columns up to ``v``'s last
        non-zero, or only ``v``'s non-zero columns when they are fewer than a quarter of
        those."""
        nz = np.flatnonzero(v[start:])
        if nz.size == 0:
            return np.zeros(self._S[rows, 0].shape)
        end = start + int(nz[-1]) + 1
        self._ensure(end)
        if 4 * nz.size < end - start:
            cols = start + nz
            return self._S[rows][:, cols] @ v[cols]
        return self._S[rows, start:end] @ v[start:end]

    def _correction(self, resp, r, atol=0.0):
        """``δ = J⁻¹ r`` with ``J = I + k S`` (module notes, "Solving over the contact").

        The system is solved over the leading ``n = 3 m`` components, ``m`` the last active
        candidate + 1, or the candidates the kept preconditioner spans if more (candidates
        that close beyond its LU join its row update).  The candidates after them are open
        (``k = 0``, ``δ = r``) and their columns are eliminated into the right-hand side.
        For a dense LU (``condensed-lu``, small systems) the open candidates inside the block
        are eliminated too, ``rhs = r_p − k S_{p,open} r_open``, leaving identity rows; GMRES
        solves the block of ``J`` itself, whose rows differ from the kept LU's only where
        ``k`` moved (:mod:`~meso_macro.fem.preconditioner`).
        """
        act = resp.active()
        dx = np.array(r, dtype=float, copy=True)
        if act.size == 0:
            return dx
        last = int(act[-1]) + 1
        n_lu = 3 * last
        t0 = time.perf_counter()
        if self.inner == "lu" or n_lu < KRYLOV_MIN_SIZE:
            self._ensure(n_lu)
            k = resp.k[:last]
            mask = active_components(k)
            r_open = dx.copy()
            r_open[:n_lu][mask] = 0.0
            rhs = dx[:n_lu] - apply_blocks(k, self._s_times(slice(0, n_lu), r_open, 0))
            self.stats.dense_factorizations += 1
            dx[:n_lu] = BlockLU(self.S, k).solve(rhs)
        else:
            pc = self._pc
            m = last if pc is None else max(last, pc.cover)
            n = 3 * m
            self._ensure(n)
            k = resp.k[:m]
            rhs = dx[:n] - apply_blocks(k, self._s_times(slice(0, n), dx, n))
            dx[:n] = self._krylov(k, rhs, pc, atol)
        self.stats.time_contact_solve += time.perf_counter() - t0
        return dx

    def _krylov(self, k, rhs, pc, atol=0.0):
        """GMRES on ``(I + k S_pp) y = rhs`` to ``|rhs − M y| <= max(atol, KRYLOV_TOL |rhs|)``,
        preconditioned with the kept LU ``pc`` row-updated to ``k``
        (:class:`~meso_macro.fem.preconditioner.RowUpdatedLU`), or with a fresh one from
        ``k`` when none is kept or the update grew past ``ROWS_MAX`` of its size; when GMRES
        fails, once more with a fresh one, and a float64 LU if even that fails.  A solve that
        needed more than ``max(KRYLOV_REFRESH, n / KRYLOV_REFRESH_PER)`` iterations (about
        half of what an LU costs, ``n / 70`` GMRES iterations) drops the kept LU: the next
        correction factorises its own tangent."""
        n = rhs.size
        S_pp = self.S[:n, :n]
        tol = KRYLOV_TOL
        if atol > 0.0:
            tol = min(KRYLOV_ETA_MAX, max(KRYLOV_TOL, atol / max(float(np.linalg.norm(rhs)),
                                                                 1e-300)))

        def apply_m(v):
            return v + apply_blocks(k, S_pp @ v)

        total = 0
        for attempt in range(2):
            if pc is not None:
                self.stats.row_updates += pc.update(k)
                if pc.q > ROWS_MAX * pc.m:
                    pc = None
            if pc is None:
                pc = self._refresh(k)
            y, its, ok = gmres(apply_m, pc.apply, rhs, tol, KRYLOV_MAXITER, KRYLOV_PATIENCE)
            total += its
            if ok:
                break
            pc = None
        else:
            y = BlockLU(self.S, k, eliminate=False).solve(rhs)
        self.stats.krylov_iterations += total
        if total > max(KRYLOV_REFRESH, n // KRYLOV_REFRESH_PER):
            self._pc = None
        return y

    def _refresh(self, k):
        """The kept float32 preconditioner: LU of ``I + k S`` over the leading ``3 len(k)``
        components, no rows updated yet."""
        self.stats.dense_factorizations += 1
        self._pc = RowUpdatedLU(BlockLU(self.S, k, np.float32, eliminate=False), self.S,
                                ROWS_THRESHOLD)
        self._pc.update(k)
        return self._pc

    def memo(self):
        """What a resumed run needs to rebuild the preconditioner bit for bit: the tangent
        blocks ``k₀`` it was factorised from and the candidates whose rows are updated,
        :meth:`~meso_macro.fem.preconditioner.RowUpdatedLU.memo` (cover, 11): ``k₀``, the
        groups, the base's rows (None: none yet)."""
        return None if self._pc is None else self._pc.memo()

    def restore(self, memo):
        """Start from the preconditioner of ``memo`` (:meth:`memo`; None: none)."""
        if memo is not None:
            self._ensure(3 * np.shape(memo)[0])
        self._pc = None if memo is None else RowUpdatedLU.from_memo(memo, self.S,
                                                                    ROWS_THRESHOLD)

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
        (:meth:`~meso_macro.fem.compliance.PermutedFactor.solve_on`: the backward half of a
        solve), so a block costs that and the ``press w`` update only.  Otherwise ``rows`` is
        the identity.
        """
        press = np.asarray(press, dtype=float)
        xs = np.asarray(xs, dtype=float)
        fac = self._solve if isinstance(self._solve, PermutedFactor) else None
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
