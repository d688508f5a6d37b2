r"""The condensed solver: factorise the stiffness once, Newton on the contact loads.

The condensed Newton problem of docs/model.md §4: ``K`` is factorised **once** and eq. (1)
of :mod:`meso_macro.fem.solver` is condensed onto the candidates' DOFs.  With the compliance ``S = P K⁻¹ Pᵀ`` (3c × 3c) and the unit-press
displacement ``g = P K⁻¹ l`` the unknowns are the contact loads ``f`` felt by the body,
``a = press g + S f``, and (1) is

    R(f) = f − F(press g + S f) = 0,       ∂R/∂f = I + k S.                     (2)

``R`` is exactly the force residual of (1) (the other equations hold identically).  ``k``
vanishes off the active (touching) candidates ``A``, so the Newton correction ``J δ = R``
needs only a dense solve of the size of the active set:

    δ_I = R_I,      (I + k_AA S_AA) δ_A = R_A − k_AA S_AI R_I.

:class:`CondensedSolver` is this Newton problem; its pieces are

* :class:`~meso_macro.fem.columns.ColumnStore`: the stored leading columns of ``S``, grown
  on demand (everything reads ``S`` from it);
* :class:`~meso_macro.fem.inner.InnerSolve`: the inner solve of a correction (dense LU or
  preconditioned GMRES with a kept, row-updated LU);
* :func:`~meso_macro.fem.backsolve.fields`: the displacement fields of converged steps,
  ``u_f = K⁻¹ (press l + Pᵀ f)``, back-solved in blocks at the end;
* :class:`~meso_macro.fem.options.CondensedOptions`: every tuning number.

``S`` comes out of one Cholesky factorisation (:mod:`meso_macro.fem.compliance`): the
candidates' DOFs are ordered *last* (after a METIS ordering of the others), the far ones
(without stored columns) before the near ones, so the trailing block of ``K = L Lᵀ`` is the
Cholesky factor of the Schur complement ``K_c = K_cc − K_ci K_ii⁻¹ K_ic`` and the stored
columns follow from it alone, read in place from CHOLMOD's supernodal factor and computed in
the memory of ``S``: the set-up's peak is the factor plus ``S``.  Without CHOLMOD, ``S`` is
computed by block back-solves of the factorisation (:func:`meso_macro.fem.linalg.factorize`).

Units: forces N, displacements mm, compliance mm/N.
"""
from __future__ import annotations

import time

import numpy as np

from . import contact as _contact
from .backsolve import fields as _fields
from .columns import ColumnStore, initial_lead
from .inner import MODES, InnerSolve
from .linalg import available_backends
from .newton import Linearization
from .options import CondensedOptions
from .solver import SolverStats, dof_map, roundoff_noise
from .state import Committed

__all__ = ["CondensedSolver", "MODES"]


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
    block : int
        Right-hand sides per block back-solve of ``S`` (without CHOLMOD).
    inner : {"krylov", "lu"}
        The inner solve of the corrections (:mod:`meso_macro.fem.inner`).
    options : CondensedOptions, optional
        Tuning (default: the dataclass's defaults).

    Attributes
    ----------
    store : meso_macro.fem.columns.ColumnStore
        The stored leading columns of ``S`` (``S``, ``columns``).
    factor : meso_macro.fem.linalg.Factor
        The one factorisation of ``K``.
    g : ndarray, shape (3c,)
        Candidates' displacement for a unit pressing displacement without contact (mm/mm).
    stats : SolverStats
    """

    mode = "condensed"

    def __init__(self, K, lift, free, cs, backend="auto", block=256, inner="krylov",
                 options=None):
        if inner not in MODES:
            raise ValueError(f"inner solve must be one of {MODES}, got {inner!r}")
        self.options = CondensedOptions() if options is None else options
        self.mode = "condensed" if inner == "krylov" else "condensed-lu"
        self.cs = cs
        self.nf = K.shape[0]
        self.stats = SolverStats()
        flat = dof_map(cs, np.asarray(free)).reshape(-1)
        self._cpos = np.flatnonzero(flat >= 0)          # positions in the 3c vector
        self._cidx = flat[self._cpos]                   # free-DOF numbers
        if backend == "auto":
            backend = available_backends()[0]
        self.stats.backend = backend
        o = self.options
        b = self.stats.s_columns = initial_lead(cs, o.lead_fraction, o.lead_chunk)
        self.factor, self.store = ColumnStore.build(K, self._cidx, self._cpos,
                                                    (3 * cs.n, 3 * b), backend, o.lead_chunk,
                                                    self.stats, block)
        self.inner = InnerSolve(self.store, self.stats, inner, self.options)
        self.w = self.solve(np.asarray(lift, dtype=float))   # unit-press field, (nf,)
        self.g = np.zeros(3 * cs.n)
        self.g[self._cpos] = self.w[self._cidx]

    @property
    def S(self):
        """The stored leading columns of the compliance, (3c, 3b) (mm/N): all rows, the
        columns of the first ``b`` candidates (:mod:`meso_macro.fem.columns`)."""
        return self.store.S

    @property
    def columns(self):
        """Number of candidates whose columns of ``S`` are stored, ``b``."""
        return self.store.columns

    def solve(self, b):
        """``K⁻¹ b`` for b of shape (nf,) or (nf, k), counted in ``stats``."""
        t0 = time.perf_counter()
        x = self.factor.solve(b)
        self.stats.time_solve += time.perf_counter() - t0
        self.stats.solves += 1 if np.ndim(b) == 1 else int(np.shape(b)[1])
        return x

    def initial(self) -> np.ndarray:
        """Unknowns of the unloaded body: zero contact loads, (3c,)."""
        return np.zeros(3 * self.cs.n)

    def candidate_displacement(self, x, press):
        """Candidates' displacements ``press g + S f``, shape (c, 3)."""
        return (press * self.g + self.store.times(slice(None), x, 0)).reshape(self.cs.n, 3)

    def predict(self, law, press, plate_x, committed: Committed):
        """Tangent predictor of a step: one linear solve from the committed state.

        Notes
        -----
        Linearising eq. (2) at the committed state (where the law, at zero increment, gives
        its elastic tangent) in the load increments ``Δpress``, ``ΔX``:
        ``(I + k S) δ = k_X ΔX − k g Δpress − R_n`` with ``k_X = k[:, :, 0]`` (the
        sensitivity to ``Δu_x``), solved to ``predictor_tol`` relative; the starting iterate
        is ``f_n + δ``.
        """
        lin = self.problem(law, committed.press, committed.plate_x, committed)(committed.x)
        k = lin.response.k
        rhs = (k[:, :, 0] * (plate_x - committed.plate_x)
               - (press - committed.press) * np.einsum("cij,cj->ci", k, self.g.reshape(-1, 3)))
        b = rhs.reshape(-1) - lin.residual
        return committed.x + lin.solve(b, self.options.predictor_tol * float(np.linalg.norm(b)))

    def problem(self, law, press, plate_x, committed: Committed):
        """``evaluate(f) -> Linearization`` of eq. (2) for one step.

        Notes
        -----
        ``a = press g + S f`` (only the leading columns of ``S`` that ``f`` reaches); contact
        response at ``a``; ``R = f − load``; the solve is
        :meth:`~meso_macro.fem.inner.InnerSolve.correction`.
        """
        cs = self.cs

        def evaluate(f):
            a = (press * self.g + self.store.times(slice(None), f, 0)).reshape(cs.n, 3)
            resp = _contact.evaluate(law, cs, a, plate_x, committed.u, committed.state)
            load = resp.load.reshape(-1)
            return Linearization(f - load, float(np.linalg.norm(load)),
                                 lambda r, atol=0.0: self.inner.correction(resp, r, atol), resp,
                                 roundoff_noise(resp, a, cs, plate_x, f))

        return evaluate

    def memo(self):
        """What a resumed run needs to rebuild the kept preconditioner bit for bit
        (:meth:`~meso_macro.fem.inner.InnerSolve.memo`; None: none kept)."""
        return self.inner.memo()

    def restore(self, memo):
        """Start from the preconditioner of ``memo`` (:meth:`memo`; None: none)."""
        self.inner.restore(memo)

    def fields(self, press, xs, block=32):
        """Free-DOF displacements of many converged steps, yielded in blocks
        (:func:`meso_macro.fem.backsolve.fields`): ``(start, rows, u_f)``, row ``i`` of
        ``u_f`` (nf, k) for free DOF ``rows[i]``, the factor's order."""
        return _fields(self.factor, self.w, self._cidx, self._cpos, press, xs, self.stats,
                       block)
