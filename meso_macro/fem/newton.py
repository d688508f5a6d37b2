r"""Newton's method for the contact problem, and the two ways of solving its linear systems.

The body is linear elastic; only the contact candidates are nonlinear.  With the free DOFs
``u_f`` (Dirichlet conditions eliminated: top face ``u = (0, 0, −press)``, ``u_y = 0`` on the
symmetry plane), the stiffness ``K`` (= ``K_ff``, SPD), the load of a unit pressing
displacement ``l`` (the lift of the Dirichlet values) and ``P`` the selection of the candidates'
DOFs, equilibrium at a step is

    K u_f − press l − Pᵀ F(P u_f) = 0                                          (1)

with ``F`` the contact load (:func:`meso_macro.fem.contact.evaluate`), ``∂F/∂a = −k``.

:func:`newton`
    The iteration: explicit limit, NaN guard, convergence when the force residual relative to
    the contact reaction ``|R| / |F|`` is below ``tol``; returns a :class:`NewtonResult`,
    raises :class:`NewtonError`.

:class:`CondensedSolver` (default, "factorise once")
    ``K`` is factorised **once** and (1) is condensed onto the candidates' DOFs.  With the
    compliance ``S = P K⁻¹ Pᵀ`` (3c × 3c) and the unit-press displacement ``g = P K⁻¹ l`` the
    unknowns are the contact loads ``f`` felt by the body, ``a = press g + S f``, and (1) is

        R(f) = f − F(press g + S f) = 0,       ∂R/∂f = I + k S.                 (2)

    ``R`` is exactly the force residual of (1) (the other equations hold identically).  ``k``
    vanishes off the active (touching) candidates ``A``, so the Newton correction ``J δ = R``
    needs only a dense solve of the size of the active set:

        δ_I = R_I,      (I + k_AA S_AA) δ_A = R_A − k_AA S_AI R_I.

    ``S`` comes out of one Cholesky factorisation: the candidates' DOFs are ordered *last*
    (after a METIS ordering of the others), so the trailing block ``L_cc`` of ``K = L Lᵀ`` is
    the Cholesky factor of the Schur complement ``K_c = K_cc − K_ci K_ii⁻¹ K_ic`` and
    ``S = K_c⁻¹ = (L_cc L_ccᵀ)⁻¹`` (LAPACK ``potri``).  Without CHOLMOD, ``S`` is computed by
    block back-solves of the factorisation (:func:`meso_macro.fem.linalg.factorize`).  The
    displacement field of a step is ``u_f = K⁻¹ (press l + Pᵀ f)``, back-solved in blocks of
    steps at the end.

:class:`RefactorSolver` ("refactorise every iteration", the reference to measure against)
    Newton on (1) over all free DOFs, assembling and factorising ``K + Pᵀ k P`` at every
    iteration: CHOLMOD with a reused symbolic analysis when the tangent is symmetric, SciPy's
    SuperLU on a METIS-preordered matrix when it is not (sliding nodes make ``k`` unsymmetric).

Both solvers take the same first iterate (the tangent predictor, or the extrapolation of two
converged sliding steps, see :mod:`meso_macro.fem.analysis`) and, (1) and (2) being the same
equations in affinely related unknowns, the same Newton iterates up to round-off; the tests
check that they give the same history.  The line search of :func:`newton` breaks the
two-cycles that open/closed and stick/slip switches of edge nodes cause.

Units: forces N, displacements mm, stiffness N/mm, compliance mm/N.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import NumericalError
from . import contact as _contact
from .linalg import available_backends, factorize

__all__ = ["Linearization", "NewtonResult", "NewtonError", "newton", "SolverStats",
           "CondensedSolver", "RefactorSolver", "make_solver", "SOLVER_MODES"]

SOLVER_MODES = ("condensed", "refactor")


# ---------------------------------------------------------------- BLAS threads
#: (package, library glob, symbol suffix) of the OpenBLAS builds bundled with NumPy and SciPy.
_BUNDLED_OPENBLAS = (("numpy", "numpy.libs", "libscipy_openblas64_*.so*", "64_"),
                     ("scipy", "scipy.libs", "libscipy_openblas-*.so*", ""))


@functools.lru_cache(maxsize=1)
def _openblas_controls():
    """``[(get, set), ...]`` thread-count functions of NumPy's and SciPy's bundled OpenBLAS."""
    import importlib

    out = []
    for pkg, folder, pattern, suffix in _BUNDLED_OPENBLAS:
        try:
            root = Path(importlib.import_module(pkg).__file__).parent.parent / folder
            for path in sorted(root.glob(pattern))[:1]:
                lib = ctypes.CDLL(str(path))
                out.append((getattr(lib, f"scipy_openblas_get_num_threads{suffix}"),
                            getattr(lib, f"scipy_openblas_set_num_threads{suffix}")))
        except (OSError, AttributeError, ImportError):
            continue
    return out


@contextlib.contextmanager
def single_threaded_blas():
    """Run the enclosed NumPy/SciPy dense linear algebra on one BLAS thread.

    Notes
    -----
    The dense work of the condensed Newton (matrix-vector products with ``S``, LU of systems
    of a few hundred to a few thousand unknowns) gains little from a second thread, but on an
    oversubscribed machine OpenBLAS's threads wait for each other at every panel and it
    becomes 10-30× slower (measured: the Cattaneo-Mindlin test 54 s instead of 5 s at a load
    of 5 on 2 cores).  Only the OpenBLAS builds bundled with NumPy and SciPy are touched;
    CHOLMOD links the system's and keeps its threads.  Where they cannot be found this does
    nothing.
    """
    ctl = _openblas_controls()
    old = [get() for get, _ in ctl]
    for _, set_ in ctl:
        set_(1)
    try:
        yield
    finally:
        for (_, set_), n in zip(ctl, old):
            set_(n)


# ---------------------------------------------------------------- Newton
@dataclass(frozen=True)
class Linearization:
    """Residual and linear solver at one Newton iterate.

    Attributes
    ----------
    residual : ndarray, shape (N,)
        Force residual (N).
    reference : float
        Force the residual is measured against (N): the norm of the contact reaction.
    solve : callable
        ``solve(r) -> dx`` with ``J dx = r`` (``J`` the consistent tangent); the next iterate
        is ``x − dx``.
    response : object
        The model's state at this iterate (here a :class:`~.contact.ContactResponse`).
    noise : float
        Round-off level of the residual (N): an iterate with ``|R| <= noise`` cannot be
        improved in floating point and counts as converged (a barely touching contact or a
        very stiff penalty makes ``tol |F|`` unattainable).
    """

    residual: np.ndarray
    reference: float
    solve: Callable[[np.ndarray], np.ndarray]
    response: object = None
    noise: float = 0.0


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`newton`.

    Attributes
    ----------
    x : ndarray
        Converged unknowns.
    iterations : int
        Newton corrections taken (linear solves).
    history : tuple of float
        Relative residual ``|R| / max(|F|, floor)`` at every iterate, the first one before any
        correction; the last one is the converged value.
    converged : bool
        Always True for a returned result (failures raise).
    final : Linearization
        The linearization at the converged iterate (its ``response`` is the converged state).
    evaluations : int
        Residual evaluations (iterates plus line-search trials).
    """

    x: np.ndarray
    iterations: int
    history: tuple
    converged: bool
    final: Linearization
    evaluations: int = 0

    @property
    def residual(self) -> float:
        """Final relative residual."""
        return float(self.history[-1])


class NewtonError(NumericalError):
    """Newton failed (no convergence within the limit, divergence, NaN, singular tangent).

    Attributes
    ----------
    reason : str
    history : tuple of float
        Relative residuals reached.
    """

    def __init__(self, reason, history=()):
        self.reason = reason
        self.history = tuple(history)
        tail = ", ".join(f"{h:.2e}" for h in self.history[-4:])
        super().__init__(f"Newton: {reason}" + (f" (last residuals {tail})" if tail else ""))


def newton(evaluate, x0, *, tol, max_iter, floor=1e-300, diverge=1e8,
           min_step=1.0 / 64.0) -> NewtonResult:
    """Newton's method with a consistent tangent and a backtracking line search.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(x) -> Linearization`` at the iterate ``x``.
    x0 : ndarray, shape (N,)
        Starting iterate (not modified).
    tol : float
        Convergence when ``|R|₂ <= tol max(reference, floor)`` or ``|R|₂ <= noise`` (the
        linearization's round-off level).
    max_iter : int
        Largest number of corrections.
    floor : float, optional
        Absolute force (N) below which the reference is not allowed to fall (no contact: the
        residual is then measured against ``floor``).
    diverge : float, optional
        Give up when the relative residual exceeds ``diverge`` times the first one.
    min_step : float, optional
        Smallest line-search step length.

    Returns
    -------
    NewtonResult

    Raises
    ------
    NewtonError
        Non-finite residual or correction, singular tangent, divergence, or no convergence in
        ``max_iter`` corrections.

    Notes
    -----
    Correction ``dx = J(x_k)⁻¹ R(x_k)``, update ``x_{k+1} = x_k − α dx`` with the first
    ``α = 1, 1/2, 1/4, ... >= min_step`` that decreases the residual,
    ``|R(x_{k+1})| <= (1 − 10⁻⁴ α) |R(x_k)|`` (Armijo on ``|R|``), else ``α = min_step``.
    Near the solution ``α = 1`` is accepted and the convergence is quadratic; far from it the
    line search breaks the two-cycles that stick/slip and open/closed switches of the contact
    nodes otherwise cause.  The residual is checked before each correction, so
    ``iterations`` counts the linear solves and ``history`` has ``iterations + 1`` entries.
    """
    x = np.array(x0, dtype=float, copy=True)
    history = []
    floor = max(float(floor), 1e-300)
    evaluations = 1
    lin = evaluate(x)
    for k in range(max_iter + 1):
        norm = float(np.linalg.norm(lin.residual))
        rel = norm / max(float(lin.reference), floor)
        if not np.isfinite(rel):
            raise NewtonError(f"non-finite residual at iteration {k}", history)
        history.append(rel)
        if rel <= tol or norm <= lin.noise:
            return NewtonResult(x=x, iterations=k, history=tuple(history), converged=True,
                                final=lin, evaluations=evaluations)
        if k == max_iter:
            break
        if k > 0 and rel > diverge * max(history[0], tol):
            raise NewtonError(f"diverging at iteration {k}", history)
        try:
            dx = lin.solve(lin.residual)
        except (np.linalg.LinAlgError, RuntimeError, ValueError) as err:
            raise NewtonError(f"singular tangent at iteration {k}: {err}", history) from None
        if not np.all(np.isfinite(dx)):
            raise NewtonError(f"non-finite correction at iteration {k}", history)
        alpha = 1.0
        while True:
            trial_x = x - alpha * dx
            trial = evaluate(trial_x)
            evaluations += 1
            trial_norm = float(np.linalg.norm(trial.residual))
            if trial_norm <= (1.0 - 1e-4 * alpha) * norm or alpha <= min_step:
                break
            alpha *= 0.5
        x, lin = trial_x, trial
    raise NewtonError(f"no convergence in {max_iter} iterations", history)


# ---------------------------------------------------------------- bookkeeping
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
    """

    factorizations: int = 0
    solves: int = 0
    time_factor: float = 0.0
    time_solve: float = 0.0
    time_setup: float = 0.0
    nnz_factor: int = 0
    backend: str = ""

    def as_dict(self) -> dict:
        """Plain dict."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class Committed:
    """Converged state a step starts from.

    Attributes
    ----------
    x : ndarray
        The solver's unknowns (condensed: contact loads ``f`` (3c,); refactor: ``u_f``).
    state : ndarray, shape (c, 3)
        Friction-law state.
    u : ndarray, shape (c, 2)
        Tangential displacement ``u`` of the candidates (mm).
    press, plate_x : float
        Pressing displacement and plate position of that state (mm).
    """

    x: np.ndarray
    state: np.ndarray
    u: np.ndarray
    press: float = 0.0
    plate_x: float = 0.0


def _dof_map(cs, free):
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
_ROUNDOFF = 1e3 * np.finfo(float).eps


def _noise(resp, a, cs, plate_x, f):
    """Round-off level of a contact residual (N).

    ``1e3 eps (|f| + |(|k_i|_max (|z_i| + |a_i| + |X|))_i|)``: the load's sensitivity to a
    displacement error of the order of the round-off of the candidates' positions.
    """
    if resp.k is None:
        return 0.0
    kmax = np.abs(resp.k).max(axis=(1, 2))
    scale = np.abs(cs.xyz[:, 2]) + np.abs(a).max(axis=1) + abs(plate_x)
    return _ROUNDOFF * (float(np.linalg.norm(f)) + float(np.linalg.norm(kmax * scale)))


# ---------------------------------------------------------------- condensed (factorise once)
def _schur_cholmod(K, cidx, stats):
    """Factor ``K`` with the DOFs ``cidx`` ordered last; return (solve, S_cc).

    ``S_cc = (K⁻¹)[cidx][:, cidx]`` (dense, len(cidx)²) is obtained from the trailing block
    of the Cholesky factor (see the module notes).
    """
    from sksparse.cholmod import analyze, cholesky

    n = K.shape[0]
    nc = cidx.size
    mask = np.ones(n, dtype=bool)
    mask[cidx] = False
    inner = np.flatnonzero(mask)
    K = sp.csr_matrix(K)
    t0 = time.perf_counter()
    K_ii = K[inner][:, inner].tocsc()
    try:
        p_ii = analyze(K_ii, mode="supernodal", ordering_method="metis").P()
    except Exception:                       # CHOLMOD built without METIS
        p_ii = analyze(K_ii, mode="supernodal", ordering_method="amd").P()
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
    with single_threaded_blas():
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
        dofs = _dof_map(cs, np.asarray(free))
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
                                 _noise(resp, a, cs, plate_x, f))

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


# ---------------------------------------------------------------- refactorise every iteration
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
            from sksparse.cholmod import analyze

            t0 = time.perf_counter()
            try:
                self._symbolic = analyze(self.K, mode="supernodal", ordering_method="metis")
            except Exception:
                self._symbolic = analyze(self.K, mode="supernodal", ordering_method="amd")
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
        As for :class:`CondensedSolver`.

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
        self.dofs = _dof_map(cs, np.asarray(free))
        self._flat = self.dofs.reshape(-1)
        self._cpos = np.flatnonzero(self._flat >= 0)
        self._factor = _TangentFactorizer(self.K, backend, self.stats)
        self._kabs = float(abs(self.K).sum(axis=1).max()) if self.nf else 0.0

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

        The same linearisation as :meth:`CondensedSolver.predict`, on all free DOFs.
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

            def solve(r):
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

            noise = _noise(resp, a, cs, plate_x, load) + _ROUNDOFF * self._kabs * float(
                np.linalg.norm(x))
            return Linearization(R, float(np.linalg.norm(resp.load)), solve, resp, noise)

        return evaluate

    def fields(self, press, xs, block=32):
        """Free-DOF displacements of the steps (the unknowns themselves), in blocks."""
        xs = np.asarray(xs, dtype=float)
        for start in range(0, xs.shape[0], block):
            yield start, xs[start:start + block].T


def make_solver(mode, K, lift, free, cs, backend="auto"):
    """The solver of ``mode`` ("condensed" or "refactor"); see the module notes."""
    if mode == "condensed":
        return CondensedSolver(K, lift, free, cs, backend)
    if mode == "refactor":
        return RefactorSolver(K, lift, free, cs, backend)
    raise ValueError(f"solver mode must be one of {SOLVER_MODES}, got {mode!r}")
