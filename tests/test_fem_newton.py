"""Newton, the condensed (factorise-once) solver against refactorising, and robustness.

The scene is the coarse hemisphere (hex edge 0.5 mm at the pole, 1.8k nodes) so that every run
takes a second or two.
"""

import numpy as np
import pytest

from meso_macro.errors import NumericalError
from meso_macro.fem.analysis import Schedule, build_model, run
from meso_macro.fem.dirichlet import reduce_dirichlet
from meso_macro.fem.mesh import hemisphere_mesh
from meso_macro.fem.condensed import CondensedSolver
from meso_macro.fem.newton import Linearization, NewtonError, newton
from meso_macro.fem.options import CondensedOptions
from meso_macro.friction.laws import make_law

E, NU, R, H = 1.5, 0.49, 11.0, 0.5
ALPHA = 100 * E / H                                   # the default penalty, 100 E / h_contact
COULOMB = make_law("coulomb", mu=0.5, alpha_n=ALPHA, alpha_t=ALPHA)
SUBLOADING = make_law("subloading", alpha_n=60.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)


@pytest.fixture(scope="module")
def mesh():
    return hemisphere_mesh(R, H, 2.5, 3.0)


@pytest.fixture(scope="module")
def model(mesh):
    return build_model(mesh, E, NU, 3.0)


def _schedule(press=0.25, slide=0.1, dt=0.2, n_press=5, dt_max=None):
    return Schedule(press=press, n_press=n_press, t_press=1.0, velocity=0.1, slide=slide,
                    dt=dt, dt_min=1e-6, dt_max=dt if dt_max is None else dt_max)


def _finite(hist):
    return all(np.all(np.isfinite(hist[k])) for k in ("force", "fn", "ft", "u", "R", "p", "x"))


# ---------------------------------------------------------------- the Newton function
def _toy(x):
    """R(x) = (x0³ + x1 − 1, x1³ − x0 + 1) / reference 1: root (1, 0), smooth."""
    r = np.array([x[0] ** 3 + x[1] - 1.0, x[1] ** 3 - x[0] + 1.0])
    J = np.array([[3 * x[0] ** 2, 1.0], [-1.0, 3 * x[1] ** 2]])
    return Linearization(r, 1.0, lambda b, atol=0.0: np.linalg.solve(J, b))


def test_newton_converges_quadratically_on_a_smooth_system():
    """r_{k+1} <= C r_k² on R(x) = (x0³ + x1 − 1, x1³ − x0 + 1), root (1, 0)."""
    res = newton(_toy, np.array([1.3, 0.4]), tol=1e-14, max_iter=20)
    np.testing.assert_allclose(res.x, [1.0, 0.0], atol=1e-13)
    h = np.array(res.history)
    assert res.iterations == h.size - 1 and res.residual <= 1e-14
    tail = [(a, b) for a, b in zip(h[:-1], h[1:]) if a < 1e-2 and b > 1e-15]
    assert tail and all(b <= 10.0 * a * a for a, b in tail), h


def test_newton_refuses_a_nan_residual_and_stops_at_the_iteration_limit():
    """NaN residual → NewtonError; no convergence within max_iter → NewtonError with history."""
    def nan(x):
        return Linearization(np.array([np.nan]), 1.0, lambda b, atol=0.0: b)

    with pytest.raises(NewtonError, match="non-finite residual"):
        newton(nan, np.zeros(1), tol=1e-8, max_iter=5)

    def slow(x):                                       # contraction by 1/2: linear convergence
        return Linearization(np.array([x[0]]), 1.0, lambda b, atol=0.0: 0.5 * b)

    with pytest.raises(NewtonError, match="no convergence in 4") as err:
        newton(slow, np.ones(1), tol=1e-12, max_iter=4)
    assert len(err.value.history) == 5 and isinstance(err.value, NumericalError)


# ---------------------------------------------------------------- the condensed solver
def test_compliance_of_the_candidates_is_the_inverse_stiffness_block(mesh):
    """S = P K⁻¹ Pᵀ from the trailing Cholesky block (CHOLMOD) equals K⁻¹ columns by SuperLU."""
    pytest.importorskip("sksparse.cholmod")
    from meso_macro.fem.contact import candidate_set
    from meso_macro.fem.hex8 import stiffness
    from meso_macro.fem.dirichlet import node_dofs

    K = stiffness(mesh.nodes, mesh.cells, E, NU)
    fixed = np.r_[node_dofs(mesh.top), node_dofs(mesh.symmetry, (1,))]
    red = reduce_dirichlet(K, fixed, 0.0)
    cs = candidate_set(mesh, 1.5)
    chol = CondensedSolver(red.K_ff, red.lift, red.free, cs, backend="cholmod")
    lu = CondensedSolver(red.K_ff, red.lift, red.free, cs, backend="splu")
    assert chol.stats.factorizations == 1 and chol.stats.solves <= 2
    np.testing.assert_allclose(chol.S, lu.S, rtol=0, atol=1e-10 * np.abs(lu.S).max())
    np.testing.assert_allclose(chol.S, chol.S.T, atol=1e-12 * np.abs(lu.S).max())


def test_factorising_once_gives_the_solution_of_refactorising_every_iteration(mesh, model):
    """Condensed Newton (one factorisation) and full Newton (K + Pᵀ k P refactorised at every
    iteration) converge to the same forces and contact states, pressing and sliding."""
    ref = build_model(mesh, E, NU, 3.0, mode="refactor")
    sch = _schedule(slide=0.05, dt=0.25, n_press=3)
    a = run(model, COULOMB, sch).arrays()
    b = run(ref, COULOMB, sch).arrays()
    np.testing.assert_allclose(a["time"], b["time"])
    np.testing.assert_allclose(a["force"], b["force"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(a["fn"], b["fn"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(a["ft"], b["ft"], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(a["n_slip"], b["n_slip"])
    assert model.solver.stats.factorizations == 1
    assert ref.solver.stats.factorizations >= b["iterations"].sum()


def test_gmres_corrections_give_the_history_of_a_dense_lu_at_every_iteration(mesh):
    """The condensed mode's corrections (GMRES to 1e-12, preconditioned with a kept float32 LU)
    against a float64 LU of I + k S at every correction, subloading law, pressing and sliding:
    the same steps, each within two iterations of the other (the line search may take another
    branch on round-off), forces within 1e-7 of the reaction, nodal fn and ft within 1e-6 MPa;
    and GMRES ran with fewer LUs than corrections (the preconditioner is reused).  (This
    scene's systems are small: GMRES is forced for all sizes.)"""
    model = build_model(mesh, E, NU, 3.0, options=CondensedOptions(krylov_min_size=0))
    lu = build_model(mesh, E, NU, 3.0, mode="condensed-lu")
    sch = _schedule(slide=0.1, dt=0.05, n_press=4)
    st = model.solver.stats
    before = (st.dense_factorizations, st.krylov_iterations)
    a = run(model, SUBLOADING, sch).arrays()
    lus, its = st.dense_factorizations - before[0], st.krylov_iterations - before[1]
    b = run(lu, SUBLOADING, sch).arrays()
    np.testing.assert_array_equal(a["time"], b["time"])
    assert np.abs(a["iterations"] - b["iterations"]).max() <= 2
    scale = np.abs(b["force"]).max()
    np.testing.assert_allclose(a["force"], b["force"], rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(a["fn"], b["fn"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(a["ft"], b["ft"], rtol=0, atol=1e-6)
    assert its > 0 and 0 < lus < lu.solver.stats.dense_factorizations


# ---------------------------------------------------------------- quadratic convergence
def test_newton_converges_quadratically_in_a_frictional_sliding_step(model):
    """Subloading law, partial slip at X = 0.06 mm: once |R| < 1e-2 |F|, every contraction above
    round-off satisfies r_{k+1} <= 100 r_k² and the convergence order
    log(r_{k+1}/r_k) / log(r_k/r_{k-1}) is >= 1.6."""
    hist = run(model, SUBLOADING, _schedule(slide=0.06, dt=0.2)).arrays()
    seq = np.array(hist["residuals"][-1])
    print("residual sequence of the sliding step at X = 0.06 mm:", seq)
    assert 0.0 < hist["R"][-1].max() < 1.0             # partial slip: the smooth transition
    live = seq[seq > 1e-13]
    pairs = [(a, b) for a, b in zip(live[:-1], live[1:]) if a < 1e-2]
    assert len(pairs) >= 2, seq
    assert all(b <= 100.0 * a * a for a, b in pairs), seq
    orders = np.log(live[2:] / live[1:-1]) / np.log(live[1:-1] / live[:-2])
    assert orders[-1] >= 1.6, (seq, orders)


# ---------------------------------------------------------------- stability
class _PressRetract:
    """Press to 0.2 mm, then retract to −0.1 mm (top face above its rest position) while the
    plate slides 0.1 mm: contact is lost."""

    dt_min = 1e-6

    def phases(self):
        yield "press", 0.0, 1.0, 0.2, 0.2
        yield "retract", 1.0, 2.0, 0.1, 0.1

    def at(self, t):
        if t <= 1.0:
            return 0.2 * t, 0.0
        return 0.2 - 0.3 * (t - 1.0), 0.1 * (t - 1.0)


def test_retracting_the_plate_until_contact_is_lost_gives_zero_force_not_nan(model):
    """After retraction fn = ft = 0, R = 0 at every candidate, force exactly 0, all finite."""
    hist = run(model, COULOMB, _PressRetract()).arrays()
    assert _finite(hist)
    assert hist["force"][5, 2] > 0.5                     # pressed
    assert np.all(hist["force"][-3:] == 0.0)
    assert np.all(hist["fn"][-1] == 0.0) and np.all(hist["R"][-1] == 0.0)
    assert hist["n_contact"][-1] == 0


def test_zero_pressing_never_touches_and_gives_no_nan(model):
    """press = 0: the pole just touches the plate with zero force; sliding changes nothing."""
    hist = run(model, COULOMB, _schedule(press=0.0, slide=0.1)).arrays()
    assert _finite(hist)
    assert np.all(hist["force"] == 0.0) and np.all(hist["n_contact"] == 0)


def test_nearly_incompressible_rubber_nu_04999_solves_without_nan(mesh, model):
    """ν = 0.4999 with B-bar: finite, converged, P within 5 % above the ν = 0.49 value
    (E* = E/(1 − ν²) grows by 1.3 %)."""
    stiff = build_model(mesh, E, 0.4999, 3.0)
    a = run(stiff, COULOMB, _schedule(slide=0.05)).arrays()
    b = run(model, COULOMB, _schedule(slide=0.05, n_press=5)).arrays()
    assert _finite(a)
    P, P0 = a["force"][5, 2], b["force"][5, 2]
    assert P0 < P < 1.05 * P0


def test_a_penalty_ten_thousand_times_the_default_solves_without_nan(model):
    """αn = αt = 10⁴ × 100 E/h: every step converges (to tol, or to the round-off level of a
    penalty k = A αn ~ 10⁵ N/mm, about 10⁻⁷ of the reaction), P within 1 % of the default's
    (the default penalty's penetration is already small)."""
    law = make_law("coulomb", mu=0.5, alpha_n=1e4 * ALPHA, alpha_t=1e4 * ALPHA)
    a = run(model, law, _schedule(slide=0.05)).arrays()
    b = run(model, COULOMB, _schedule(slide=0.05)).arrays()
    assert _finite(a) and np.all(a["residual"] <= 1e-6)
    end_a, end_b = (np.flatnonzero(np.isclose(h["time"], 1.0))[0] for h in (a, b))
    assert a["force"][end_a, 2] == pytest.approx(b["force"][end_b, 2], rel=1e-2)


def test_a_step_far_too_large_is_rescued_by_cut_back(model):
    """Pressing in one step, then the whole 1 mm of sliding in one step, at most 8 iterations:
    the steps fail, are halved until they converge, grow back, and end in gross sliding
    Q/P = μ to 1 %."""
    sch = _schedule(slide=1.0, dt=10.0, dt_max=10.0, n_press=1)
    hist = run(model, COULOMB, sch, max_iter=8).arrays()
    assert _finite(hist)
    assert hist["cutbacks"].sum() >= 1
    assert hist["time"][-1] == pytest.approx(sch.t_end)
    Q, P = hist["force"][-1, 0], hist["force"][-1, 2]
    assert Q / P == pytest.approx(0.5, rel=1e-2)


def test_a_failure_below_dt_min_says_where(model):
    """With one iteration allowed and dt_min = dt, the first pressing step fails with a
    NumericalError naming the phase, step, time, press and plate position."""
    sch = Schedule(press=0.25, n_press=1, t_press=1.0, velocity=0.1, slide=0.1, dt=0.1,
                   dt_min=0.9, dt_max=0.1)
    with pytest.raises(NumericalError, match=r"press step 1 from t = 0 s to 1 s .*press 0.25"):
        run(model, COULOMB, sch, max_iter=1)


@pytest.mark.parametrize("krylov", [False, True])
def test_compliance_columns_grown_on_demand_give_the_history_of_the_full_compliance(
        mesh, krylov):
    """S computed at set-up only for the first 8 candidates (by radius) and back-solved 8
    candidates at a time when the contact reaches beyond them, against all of S computed at
    set-up, subloading law, pressing 0.25 mm and sliding 0.2 mm: the same step times, forces
    within 1e-7 of the reaction, nodal fn and ft within 1e-6 MPa (the Newton tolerance); the
    grown columns equal those of the full S to 1e-10 of its largest entry, and fewer
    candidates' columns are stored than there are candidates (krylov: GMRES forced, so the
    kept preconditioner reads the grown S and gets rows beyond its LU)."""
    min_size = 0 if krylov else CondensedOptions().krylov_min_size
    sch = _schedule(press=0.25, slide=0.2, dt=0.1, n_press=5)
    full = build_model(mesh, E, NU, 3.0, options=CondensedOptions(
        lead_fraction=1.0, krylov_min_size=min_size))
    grown = build_model(mesh, E, NU, 3.0, options=CondensedOptions(
        lead_fraction=0.1, lead_chunk=8, krylov_min_size=min_size))
    assert grown.solver.columns == 8
    b = run(full, SUBLOADING, sch).arrays()
    a = run(grown, SUBLOADING, sch).arrays()
    touching = np.flatnonzero(np.any(b["fn"] != 0.0, axis=0))
    c, kept = grown.contact.n, grown.solver.columns
    assert 8 < touching.max() < kept < c and grown.solver.stats.grown_columns > 0
    np.testing.assert_array_equal(a["time"], b["time"])
    scale = np.abs(b["force"]).max()
    np.testing.assert_allclose(a["force"], b["force"], rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(a["fn"], b["fn"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(a["ft"], b["ft"], rtol=0, atol=1e-6)
    S = full.solver.S
    np.testing.assert_allclose(grown.solver.S, S[:, :3 * kept], rtol=0,
                               atol=1e-10 * np.abs(S).max())
    if krylov:
        assert grown.solver.stats.krylov_iterations > 0 and grown.solver.stats.row_updates > 0
