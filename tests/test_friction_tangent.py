"""The consistent tangent of the friction laws agrees with central finite differences.

``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)`` in closed form (implicit differentiation of
``h(R) = R − R_n − U(R)(|ft*| − R T)/αt = 0``, see ``meso_macro.friction.subloading``) against
central differences of the return mapping, relative error ``max|C − C_fd| / max|C| ≤ 1e-6``.
"""

import math

import numpy as np
import pytest

from meso_macro.friction.laws import make_law
from oracles import fd_tangent as _fd_tangent

AN, AT, TAU, B, R_ = 60.0, 35.0, 0.4, 4.0, 400.0
P0 = 0.004                                # fn = 0.24 MPa
T0 = TAU * (1 - math.exp(-B * AN * P0))   # sliding stress at P0
ONSET = T0 / AT                           # elastic slip scale T/αt (mm)


def law_of(kind):
    if kind == "coulomb":
        return make_law("coulomb", mu=0.6, alpha_n=AN, alpha_t=AT)
    return make_law("subloading", alpha_n=AN, alpha_t=AT, tau=TAU, b=B, r=R_, evolution=kind)


def fd_tangent(law, p, du, state, rel=1e-6):
    """Central differences at one point (``fd_tangent`` of tests/oracles.py), with the Δu step
    scale floored at 1e-3 of the slip onset."""
    return _fd_tangent(law, p, du, state, 1e-3 * ONSET, rel)


def state_at(R, direction=(1.0, 0.0), T=T0):
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    return [R * T * d[0], R * T * d[1], R]


# (name, p, du, state): one state of each regime, away from the elastic/plastic switch
SUBLOADING_CASES = [
    ("elastic (unloading inside the surface)", P0, (-0.2 * ONSET, 0.05 * ONSET),
     state_at(0.6)),
    ("plastic, loading along ft", P0, (0.05 * ONSET, 0.0), state_at(0.5)),
    ("plastic, loading oblique to ft", P0, (0.1 * ONSET, -0.07 * ONSET), state_at(0.4, (1, 1))),
    ("plastic from the virgin state (R_n = 0)", P0, (0.3 * ONSET, 0.1 * ONSET), [0, 0, 0]),
    ("near R = 0 (tiny first step)", P0, (1e-5 * ONSET, 2e-6 * ONSET), [0, 0, 0]),
    ("near R = 0 (R_n = 1e-6)", P0, (2e-6 * ONSET, 0.0), state_at(1e-6)),
    ("near R = 1", P0, (0.01 * ONSET, 0.002 * ONSET), state_at(0.999)),
    ("on R = 1 (steady sliding)", P0, (0.2 * ONSET, 0.05 * ONSET), state_at(1.0)),
    ("near-zero fn", 1e-9, (1e-3 * ONSET, 2e-4 * ONSET), [0, 0, 0]),
    ("large Δu (1e3 × slip onset)", P0, (1e3 * ONSET, 3e2 * ONSET), state_at(0.3)),
    ("unloading in fn (fn drops, ft held)", 0.7 * P0, (0.0, 1e-3 * ONSET), state_at(0.9)),
    ("reversal of sliding", P0, (-3.0 * ONSET, 0.2 * ONSET), state_at(1.0)),
]

COULOMB_CASES = [
    ("stick", P0, (0.2 * ONSET, 0.1 * ONSET), [0.01, 0.0, 0.0]),
    ("slip", P0, (2.0 * ONSET, 0.5 * ONSET), [0.05, 0.02, 0.0]),
    ("slip near-zero fn", 1e-9, (1e-3 * ONSET, 1e-4 * ONSET), [0, 0, 0]),
    ("slip, large Δu", P0, (1e3 * ONSET, -2e2 * ONSET), [0, 0, 0]),
    ("unloading after slip (stick)", P0, (-0.5 * ONSET, 0.0), [0.6 * AN * P0, 0.0, 1.0]),
]


@pytest.mark.parametrize("evolution", ["cot", "log"])
@pytest.mark.parametrize("name,p,du,state", SUBLOADING_CASES, ids=[c[0] for c in SUBLOADING_CASES])
def test_subloading_tangent_matches_central_differences(evolution, name, p, du, state):
    """Closed-form tangent = central FD to 1e-6 (relative to max|C|) in every listed state."""
    law = law_of(evolution)
    fn, ft, C, ns = law.update([p], [du], [state])
    Cfd = fd_tangent(law, p, du, state)
    err = np.abs(C[0] - Cfd).max() / np.abs(C[0]).max()
    assert err < 1e-6, (name, err, C[0], Cfd)


@pytest.mark.parametrize("name,p,du,state", COULOMB_CASES, ids=[c[0] for c in COULOMB_CASES])
def test_coulomb_tangent_matches_central_differences(name, p, du, state):
    """Coulomb tangent (stick αt I; slip (μ fn αt/s)(I − n nᵀ), ∂ft/∂p = μ αn n) = FD to 1e-6."""
    law = law_of("coulomb")
    _, _, C, _ = law.update([p], [du], [state])
    Cfd = fd_tangent(law, p, du, state)
    err = np.abs(C[0] - Cfd).max() / np.abs(C[0]).max()
    assert err < 1e-6, (name, err, C[0], Cfd)


def test_the_plastic_tangent_is_not_symmetric_and_fn_ignores_du():
    """∂ft/∂p ≠ 0 while ∂fn/∂Δu = 0: the 3×3 tangent is non-symmetric; ∂fn/∂p = αn."""
    law = law_of("cot")
    _, _, C, _ = law.update([P0], [(0.1 * ONSET, 0.02 * ONSET)], [state_at(0.5)])
    C = C[0]
    assert np.all(C[2, :2] == 0.0)
    assert C[2, 2] == AN
    assert np.abs(C[:2, 2]).max() > 0.0
    assert not np.allclose(C, C.T)


def test_open_contact_has_a_zero_tangent():
    """p ≤ 0: fn = 0, ft = 0, R = 0 and C = 0 for every law."""
    for kind in ("cot", "log", "coulomb"):
        fn, ft, C, ns = law_of(kind).update([0.0, -1.0], [(1e-3, 0), (0, 1e-3)],
                                            [state_at(0.5), state_at(1.0)])
        assert np.all(fn == 0) and np.all(ft == 0) and np.all(ns == 0) and np.all(C == 0)


def test_the_tangent_is_frame_invariant():
    """Rotating Δu and the state by Q rotates ft by Q and the in-plane tangent to Q C Qᵀ."""
    law = law_of("cot")
    th = 0.7
    Q = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    du = np.array([0.1 * ONSET, -0.05 * ONSET])
    st = np.array(state_at(0.4, (1, 0.3)))
    _, ft, C, _ = law.update([P0], [du], [st])
    st2 = np.r_[Q @ st[:2], st[2]]
    _, ft2, C2, _ = law.update([P0], [Q @ du], [st2])
    assert np.allclose(ft2[0], Q @ ft[0], rtol=1e-12, atol=1e-15)
    assert np.allclose(C2[0, :2, :2], Q @ C[0, :2, :2] @ Q.T, rtol=1e-10, atol=1e-12)
    assert np.allclose(C2[0, :2, 2], Q @ C[0, :2, 2], rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("module", ["subloading", "coulomb"])
def test_the_kernels_with_and_without_tangent_keep_separate_numba_cache_indexes(module):
    """numba keeps one on-disk cache index per Python function (qualified name and line):
    the two kernel variants are distinct module-level functions, so two processes compiling
    them on a cold cache cannot write one index that points at the other's machine code
    (closures of one function share an index and numbered data files)."""
    import importlib

    mod = importlib.import_module(f"meso_macro.friction.{module}")
    k1, k0 = mod.kernel(True), mod.kernel(False)
    f1, f0 = k1.py_func, k0.py_func
    assert f1.__closure__ is None and f0.__closure__ is None
    assert (f1.__qualname__, f1.__code__.co_firstlineno) != \
        (f0.__qualname__, f0.__code__.co_firstlineno)
    assert k1._cache._cache_file._index_path != k0._cache._cache_file._index_path
