"""Sparse SPD factorisation backends and the elimination of prescribed DOFs."""
import re

import numpy as np
import pytest
import scipy.sparse as sp

from meso_macro.fem import dirichlet, hex8, linalg
from meso_macro.fem.mesh import box_mesh

HAVE_CHOLMOD = "cholmod" in linalg.available_backends()
HAVE_PARDISO = "pardiso" in linalg.available_backends()


@pytest.fixture(scope="module")
def system():
    """A clamped distorted block at nu = 0.49: K_ff (SPD) and a random load block."""
    mesh = box_mesh(4, 4, 3, 1.0, 1.0, 0.8, distort=0.25, seed=7)
    K = hex8.stiffness(mesh.nodes, mesh.cells, 1.5, 0.49)
    red = dirichlet.reduce_dirichlet(K, dirichlet.node_dofs(mesh.top), 0.0)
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


@pytest.mark.parametrize("hide", [(), ("cholmod",), ("cholmod", "pardiso")])
def test_auto_picks_the_first_importable_of_cholmod_pardiso_splu_and_solves_like_superlu(
        system, monkeypatch, hide):
    """``"auto"`` is the first importable backend in the order cholmod, pardiso, splu (the
    backends in ``hide`` made unimportable): CHOLMOD when scikit-sparse is installed, SuperLU
    when nothing else is; its solution of ``K x = b`` (5 right-hand sides) equals SuperLU's
    to 1e-12 of the largest entry."""
    K, b = system
    ref = linalg.factorize(K, "splu").solve(b)
    importable = linalg._importable
    monkeypatch.setattr(linalg, "_importable", lambda name: name not in hide and importable(name))
    present = [name for name, have in (("cholmod", HAVE_CHOLMOD), ("pardiso", HAVE_PARDISO))
               if have and name not in hide]
    expected = (present + ["splu"])[0]
    fac = linalg.factorize(K)
    assert linalg.available_backends()[0] == fac.backend == expected
    assert fac.backend == "cholmod" or not HAVE_CHOLMOD or "cholmod" in hide
    np.testing.assert_allclose(fac.solve(b), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_splu_warns_on_large_systems(system):
    """SuperLU above ``warn_dofs`` unknowns raises a SlowSolverWarning (threshold lowered)."""
    with pytest.warns(linalg.SlowSolverWarning):
        linalg.factorize(system[0], "splu", warn_dofs=10)


@pytest.mark.skipif(not HAVE_CHOLMOD, reason="no scikit-sparse")
def test_cholmod_refuses_an_indefinite_matrix(system):
    with pytest.raises(np.linalg.LinAlgError):
        linalg.factorize(-system[0], "cholmod")


def test_bad_arguments_are_refused_naming_the_argument_and_what_is_allowed():
    """An unknown backend names the backends allowed; a non-square matrix its shape; a
    right-hand side of the wrong length its shape and the shapes allowed."""
    allowed = re.escape("backend must be 'auto' or one of ('cholmod', 'pardiso', 'splu'), "
                        "got 'mumps'")
    with pytest.raises(ValueError, match=allowed):
        linalg.factorize(sp.identity(3, format="csr"), "mumps")
    with pytest.raises(ValueError, match=re.escape("matrix of shape (3, 4) is not square")):
        linalg.factorize(sp.csr_matrix((3, 4)), "splu")
    with pytest.raises(ValueError, match=re.escape("right-hand side of shape (4,), expected "
                                                   "(3,) or (3, k)")):
        linalg.factorize(sp.identity(3, format="csr"), "splu").solve(np.ones(4))
