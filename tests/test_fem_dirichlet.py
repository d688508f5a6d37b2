"""The elimination of prescribed (Dirichlet) DOFs (meso_macro.fem.dirichlet): the reduced
solve against the dense solution, repeated DOFs, blocks of prescribed values."""
import numpy as np
import pytest
import scipy.sparse as sp

from meso_macro.fem import dirichlet


def test_node_dofs_are_node_major():
    assert dirichlet.node_dofs([2, 5], [0, 2]).tolist() == [6, 8, 15, 17]
    assert dirichlet.node_dofs([1]).tolist() == [3, 4, 5]


def _small_spd(n=12, seed=1):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    return sp.csr_matrix(a @ a.T + n * np.eye(n))


def test_reduced_solve_matches_the_dense_solution_with_prescribed_values():
    """u[free] from K_ff u_f = f_f + lift, u[fixed] = g, satisfies K u = f + r with the
    reaction r nonzero only at the prescribed DOFs."""
    K = _small_spd()
    f = np.arange(12.0)
    fixed, g = np.array([7, 2, 9]), np.array([0.5, -1.0, 2.0])
    red = dirichlet.reduce_dirichlet(K, fixed, g)
    assert red.fixed.tolist() == [2, 7, 9] and red.values.tolist() == [-1.0, 0.5, 2.0]
    u = red.expand(np.linalg.solve(red.K_ff.toarray(), f[red.free] + red.lift))
    assert np.allclose(u[fixed], g)
    residual = K @ u - f
    assert np.abs(residual[red.free]).max() < 1e-12 * np.abs(f).max()
    assert np.allclose(red.lift, -red.K_fc @ red.values)


def test_repeated_prescribed_dofs_must_agree():
    """Repeats with equal values are merged; different values are a ValueError."""
    K = _small_spd()
    red = dirichlet.reduce_dirichlet(K, [3, 3, 4], [1.0, 1.0, 0.0])
    assert red.fixed.tolist() == [3, 4] and red.K_ff.shape == (10, 10)
    with pytest.raises(ValueError, match="a DOF is prescribed twice with different values"):
        dirichlet.reduce_dirichlet(K, [3, 3], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"prescribed DOFs outside 0\.\.11"):
        dirichlet.reduce_dirichlet(K, [12], [0.0])


def test_blocks_of_prescribed_values_give_blocks_of_lifts():
    """values of shape (nc, k) give a lift (nf, k) and expand to (ndof, k)."""
    K = _small_spd()
    g = np.array([[1.0, 0.0], [0.0, 2.0]])
    red = dirichlet.reduce_dirichlet(K, [0, 5], g)
    assert red.lift.shape == (10, 2)
    u = red.expand(np.zeros((10, 2)))
    assert u.shape == (12, 2) and np.array_equal(u[[0, 5]], g)
