"""The compliance of the contact candidates at set-up (meso_macro.fem.compliance): its leading
columns against direct sparse solves, the in-place reading of CHOLMOD's factor, and the
in-place spreading from DOFs to components.

The scene is the coarse hemisphere (hex edge 0.5 mm at the pole, 1.8k nodes, 104 candidates).
"""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from meso_macro.fem import compliance
from meso_macro.fem.cholmod_struct import trailing_factor_block
from meso_macro.fem.condensed import CondensedSolver
from meso_macro.fem.contact import candidate_set
from meso_macro.fem.hex8 import stiffness
from meso_macro.fem.dirichlet import node_dofs, reduce_dirichlet
from meso_macro.fem.mesh import hemisphere_mesh
from meso_macro.fem.options import CondensedOptions
from meso_macro.fem.solver import dof_map

E, NU, R, H = 1.5, 0.49, 11.0, 0.5


@pytest.fixture(scope="module")
def scene():
    """Free-DOF stiffness, unit-press lift, free DOFs and candidates of the quick mesh."""
    mesh = hemisphere_mesh(R, H, 2.5, 3.0)
    K = stiffness(mesh.nodes, mesh.cells, E, NU)
    top = np.asarray(mesh.top, dtype=np.int64)
    fixed = np.concatenate([node_dofs(top, (0, 1, 2)), node_dofs(mesh.symmetry, (1,))])
    values = np.concatenate([np.tile([0.0, 0.0, -1.0], top.size),
                             np.zeros(len(mesh.symmetry))])
    red = reduce_dirichlet(K, fixed, values)
    return red.K_ff, red.lift, red.free, candidate_set(mesh, 3.0)


def _direct_columns(K, free, cs, ncols):
    """``(K⁻¹)[dof i, dof j]`` for the 3c components i and the first ``ncols`` components j
    by a SuperLU solve of the unit columns (zero for components that are not DOFs)."""
    flat = dof_map(cs, np.asarray(free)).reshape(-1)
    cols = np.flatnonzero(flat[:ncols] >= 0)
    E_J = np.zeros((K.shape[0], cols.size))
    E_J[flat[cols], np.arange(cols.size)] = 1.0
    X = splu(sp.csc_matrix(K)).solve(E_J)
    out = np.zeros((flat.size, ncols))
    rows = np.flatnonzero(flat >= 0)
    out[rows[:, None], cols[None, :]] = X[flat[rows]]
    return out


@pytest.mark.parametrize("backend", ["cholmod", "splu"])
@pytest.mark.parametrize("fraction, chunk", [(1.0, 64), (0.5, 8)])
def test_compliance_columns_equal_direct_sparse_solves_at_the_candidate_dofs(
        scene, backend, fraction, chunk):
    """``S[:, :3b]`` of the set-up (all of S, and the columns of the candidates within half
    the candidate radius: far candidates ordered before the near ones) equals
    ``(K⁻¹ e_j)[dof i]`` from a SuperLU solve of each unit column, to 1e-10 of the largest
    entry, with zero rows/columns for the components that are not DOFs (symmetry plane);
    the stored block ``S[:3b, :3b]`` is exactly symmetric."""
    K, lift, free, cs = scene
    options = CondensedOptions(lead_fraction=fraction, lead_chunk=chunk)
    solver = CondensedSolver(K, lift, free, cs, backend=backend, options=options)
    S = solver.S
    b3 = 3 * solver.columns
    assert S.shape == (3 * cs.n, b3) and S.flags.c_contiguous
    assert (solver.columns == cs.n) == (fraction == 1.0)
    ref = _direct_columns(K, free, cs, b3)
    np.testing.assert_allclose(S, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    np.testing.assert_array_equal(S == 0.0, ref == 0.0)
    np.testing.assert_array_equal(S[:b3], S[:b3].T)


def test_the_factor_read_in_place_gives_the_compliance_of_the_factor_copied_by_L(
        scene, monkeypatch):
    """The set-up through ``Factor.L()`` (the fallback for another scikit-sparse) and through
    the supernodal factor's own memory give the same ``S`` to 1e-13 of its largest entry."""
    K, lift, free, cs = scene
    options = CondensedOptions(lead_fraction=0.5, lead_chunk=8)
    viewed = CondensedSolver(K, lift, free, cs, backend="cholmod", options=options).S
    monkeypatch.setattr(compliance, "trailing_factor_block", lambda f, m: (None, 0))
    copied = CondensedSolver(K, lift, free, cs, backend="cholmod", options=options).S
    np.testing.assert_allclose(viewed, copied, rtol=0, atol=1e-13 * np.abs(copied).max())


def _spd(n, density, dense_tail, seed):
    """Sparse SPD n × n whose trailing ``dense_tail`` rows/columns are coupled densely."""
    A = sp.random(n, n, density, random_state=seed)
    B = sp.random(n, dense_tail, 1.0, random_state=seed + 1)
    return sp.csc_matrix(A @ A.T + B @ B.T + n * sp.eye(n))


@pytest.mark.parametrize("n, density, tail, m", [(200, 0.01, 30, 30), (200, 0.01, 30, 50),
                                                 (200, 0.01, 0, 40), (120, 0.02, 20, 0)])
def test_the_trailing_factor_block_is_the_tail_of_L(n, density, tail, m):
    """``trailing_factor_block(f, m)`` has the lower triangle of ``L[n-m:, n-m:]`` of
    ``f.L()`` exactly and ``nnz = f.L().nnz``; it is a view of the factor's memory when one
    supernode holds the ``m`` trailing columns (a dense trailing block), else a copy."""
    from sksparse.cholmod import cholesky

    f = cholesky(_spd(n, density, tail, seed=n + m), mode="supernodal",
                 ordering_method="natural")
    block, nnz = trailing_factor_block(f, m)
    L = f.L().tocsc()
    assert block is not None and block.shape == (m, m) and nnz == L.nnz
    np.testing.assert_array_equal(np.tril(block), L[n - m:, n - m:].toarray())
    if tail >= m > 0:
        assert block.base is not None and not block.flags.owndata


def test_leading_columns_from_a_factor_are_those_of_the_inverse():
    """For a dense SPD ``A = T Tᵀ`` ordered ``[O, B]`` (|O| = 7, |B| = 13),
    ``leading_columns_from_factor`` gives ``[A⁻¹_BB; A⁻¹_OB]`` to 1e-12 relative."""
    rng = np.random.default_rng(3)
    M = rng.standard_normal((20, 20))
    A = M @ M.T + 20 * np.eye(20)
    T = np.linalg.cholesky(A)
    X = np.empty((20, 13))
    compliance.leading_columns_from_factor(np.asfortranarray(T), 7, X)
    inv = np.linalg.inv(A)
    np.testing.assert_allclose(X, np.r_[inv[7:, 7:], inv[:7, 7:]], rtol=0,
                               atol=1e-12 * np.abs(inv).max())


@pytest.mark.parametrize("chunk", [1, 3, 256])
def test_spreading_in_place_equals_a_scatter_into_zeros(chunk):
    """``expand_in_place`` of a DOF block (11 × 5) held at the start of a (16 × 8) array
    equals scattering it into zeros at the components ``cpos`` (gaps included, the first
    component not a DOF), for chunks of 1, 3 and 256 rows."""
    rng = np.random.default_rng(1)
    cpos = np.array([1, 2, 3, 5, 6, 8, 9, 10, 12, 13, 15])
    X = rng.standard_normal((11, 5))
    ref = np.zeros((16, 8))
    ref[cpos[:, None], cpos[None, :5]] = X
    S = np.full((16, 8), np.nan)
    S.reshape(-1)[:X.size] = X.reshape(-1)
    compliance.expand_in_place(S, cpos, 5, chunk=chunk)
    np.testing.assert_array_equal(S, ref)


def test_columns_grown_from_the_trailing_factor_block_equal_direct_sparse_solves(
        scene):
    """With the columns of 8 candidates computed at set-up and the rest grown 8 candidates at
    a time from the factor's trailing block alone (``(K⁻¹)[cand, J] = (T Tᵀ)⁻¹ E_J``), all
    of ``S`` equals ``(K⁻¹ e_j)[dof i]`` from SuperLU to 1e-10 of its largest entry, and the
    back-solve path (no trailing block) gives the same columns."""
    K, lift, free, cs = scene
    options = CondensedOptions(lead_fraction=0.1, lead_chunk=8)
    solver = CondensedSolver(K, lift, free, cs, backend="cholmod", options=options)
    assert solver.columns == 8 and solver.store.from_factor is not None
    solver.store.ensure(3 * cs.n)
    ref = _direct_columns(K, free, cs, 3 * cs.n)
    assert solver.columns == cs.n and solver.stats.grown_columns > 0
    np.testing.assert_allclose(solver.S, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    solves = CondensedSolver(K, lift, free, cs, backend="cholmod", options=options)
    solves.store.from_factor = None
    solves.store.ensure(3 * cs.n)
    np.testing.assert_allclose(solves.S, solver.S, rtol=0, atol=1e-12 * np.abs(ref).max())
