"""Sparse SPD factorisation backends and the elimination of prescribed DOFs."""
import numpy as np
import pytest
import scipy.sparse as sp

from meso_macro.fem import hex8, linalg
from meso_macro.fem.mesh import box_mesh

HAVE_CHOLMOD = "cholmod" in linalg.available_backends()
HAVE_PARDISO = "pardiso" in linalg.available_backends()


@pytest.fixture(scope="module")
def system():
    """A clamped distorted block at nu = 0.49: K_ff (SPD) and a random load block."""
    mesh = box_mesh(4, 4, 3, 1.0, 1.0, 0.8, distort=0.25, seed=7)
    K = hex8.stiffness(mesh.nodes, mesh.cells, 1.5, 0.49)
    red = linalg.reduce_dirichlet(K, linalg.node_dofs(mesh.top), 0.0)
    b = np.random.default_rng(0).standard_normal((red.K_ff.shape[0], 5))
    return red.K_ff, b


def _backends():
    return [pytest.param("cholmod", marks=pytest.mark.skipif(not HAVE_CHOLMOD,
                                                             reason="no scikit-sparse")),
            pytest.param("pardiso", marks=pytest.mark.skipif(not HAVE_PARDISO,
                                                             reason="no pypardiso")),
            "splu"]


@pytest.mark.parametrize("backend", _backends())
def test_every_backend_solves_one_and_many_right_hand_sides(system, backend):
    """K x = b to 1e-10 relative for b of shape (n,) and (n, k); shapes are kept."""
    K, b = system
    fac = linalg.factorize(K, backend)
    assert fac.backend == backend and fac.n == K.shape[0] and fac.time_factor >= 0.0
    x1 = fac.solve(b[:, 0])
    xk = fac.solve(b)
    assert x1.shape == (K.shape[0],) and xk.shape == b.shape
    for x, rhs in ((x1, b[:, 0]), (xk, b)):
        assert np.abs(K @ x - rhs).max() <= 1e-10 * np.abs(rhs).max()
    if backend != "pardiso":
        assert fac.nnz_factor >= K.shape[0]


def test_auto_prefers_cholmod_when_importable(system):
    expected = "cholmod" if HAVE_CHOLMOD else linalg.available_backends()[0]
    assert linalg.factorize(system[0]).backend == expected


def test_splu_warns_on_large_systems(system, monkeypatch):
    """SuperLU above SPLU_WARN_DOFS unknowns raises a SlowSolverWarning (threshold lowered)."""
    monkeypatch.setattr(linalg, "SPLU_WARN_DOFS", 10)
    with pytest.warns(linalg.SlowSolverWarning):
        linalg.factorize(system[0], "splu")


@pytest.mark.skipif(not HAVE_CHOLMOD, reason="no scikit-sparse")
def test_cholmod_refuses_an_indefinite_matrix(system):
    with pytest.raises(np.linalg.LinAlgError):
        linalg.factorize(-system[0], "cholmod")


def test_bad_arguments():
    with pytest.raises(ValueError):
        linalg.factorize(sp.identity(3, format="csr"), "mumps")
    with pytest.raises(ValueError):
        linalg.factorize(sp.identity(3, format="csr"), "splu").solve(np.ones(4))


def test_node_dofs_are_node_major():
    assert linalg.node_dofs([2, 5], [0, 2]).tolist() == [6, 8, 15, 17]
    assert linalg.node_dofs([1]).tolist() == [3, 4, 5]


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
    red = linalg.reduce_dirichlet(K, fixed, g)
    assert red.fixed.tolist() == [2, 7, 9] and red.values.tolist() == [-1.0, 0.5, 2.0]
    u = red.expand(np.linalg.solve(red.K_ff.toarray(), f[red.free] + red.lift))
    assert np.allclose(u[fixed], g)
    residual = K @ u - f
    assert np.abs(residual[red.free]).max() < 1e-12 * np.abs(f).max()
    assert np.allclose(red.lift, -red.K_fc @ red.values)


def test_repeated_prescribed_dofs_must_agree():
    """Repeats with equal values are merged; different values are a ValueError."""
    K = _small_spd()
    red = linalg.reduce_dirichlet(K, [3, 3, 4], [1.0, 1.0, 0.0])
    assert red.fixed.tolist() == [3, 4] and red.K_ff.shape == (10, 10)
    with pytest.raises(ValueError):
        linalg.reduce_dirichlet(K, [3, 3], [1.0, 2.0])
    with pytest.raises(ValueError):
        linalg.reduce_dirichlet(K, [12], [0.0])


def test_blocks_of_prescribed_values_give_blocks_of_lifts():
    """values of shape (nc, k) give a lift (nf, k) and expand to (ndof, k)."""
    K = _small_spd()
    g = np.array([[1.0, 0.0], [0.0, 2.0]])
    red = linalg.reduce_dirichlet(K, [0, 5], g)
    assert red.lift.shape == (10, 2)
    u = red.expand(np.zeros((10, 2)))
    assert u.shape == (12, 2) and np.array_equal(u[[0, 5]], g)
