"""Subloading-friction and Coulomb laws: invariants, closed forms, limits, order, extremes.

Closed forms used here (constant fn, monotone u from the virgin state, continuous time):

* cot law, ``αt → ∞``:  ``cos(π R/2) = exp(−π r u/2)``  (docs/model.md §2.6);
* cot law, finite αt:   ``u(R) = T R/αt − (2/(π r)) ln cos(π R/2)``;
* log law, finite αt:   ``u(R) = T R/αt − Ei(ln R)/r``;
* Coulomb limit: ``r → ∞``, ``b → 0``, ``τ b = μ`` gives ``T → μ fn`` and ``R = min(1, R*)``.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from meso_macro.errors import ArtifactError
from meso_macro.friction import state as st
from meso_macro.friction.driver import drive
from meso_macro.friction.laws import make_law, stick_slip
from meso_macro.stages.law import law_from_config, law_from_fit
from meso_macro.friction.subloading import closed_form_R_rigid, closed_form_u

PRM = dict(alpha_n=60.0, alpha_t=35.0, tau=0.4, b=4.0, r=400.0)
FN = 0.24


def sub(evolution="cot", **kw):
    return make_law("subloading", **{**PRM, "evolution": evolution, **kw})


def random_history(rng, n_steps, n_points, monotone=False):
    """Random 2-D u(t) and p(t) histories (mm) with loading, unloading and re-contact."""
    if monotone:
        du = np.abs(rng.normal(0, 2e-4, (n_steps, n_points, 1))) * np.array([1.0, 0.3])
        p = np.full((n_steps, n_points), 0.004)
    else:
        du = rng.normal(0, 3e-4, (n_steps, n_points, 2))
        p = 0.004 + 0.003 * np.sin(np.linspace(0, 6, n_steps))[:, None] \
            + rng.normal(0, 5e-4, (n_steps, n_points))
    return np.cumsum(du, axis=0), p


# ----------------------------------------------------------------------------- invariants
@pytest.mark.parametrize("evolution", ["cot", "log"])
def test_after_every_plastic_step_ft_lies_on_the_surface_and_R_stays_in_0_1(evolution):
    """|ft| = R T(fn) to round-off after each plastic step, 0 ≤ R ≤ 1, over random 2-D
    histories with unloading, normal-load changes, open contact and re-contact."""
    law = sub(evolution)
    rng = np.random.default_rng(3)
    u, p = random_history(rng, 300, 64)
    s = law.initial_state(64)
    for k in range(1, u.shape[0]):
        fn, ft, C, s1 = law.update(p[k], u[k] - u[k - 1], s)
        R = s1[:, st.R]
        assert np.all((R >= 0) & (R <= 1))
        T = law.strength(fn)
        trial = s[:, :2] + law.parameters.alpha_t * (u[k] - u[k - 1])
        plastic = (fn > 0) & (np.hypot(*trial.T) > s[:, st.R] * T)
        mag = np.hypot(ft[:, 0], ft[:, 1])
        assert np.allclose(mag[plastic], (R * T)[plastic], rtol=4e-15, atol=1e-300)
        assert np.all(ft[fn == 0] == 0) and np.all(R[fn == 0] == 0)
        s = s1


@pytest.mark.parametrize("evolution", ["cot", "log"])
def test_R_never_decreases_under_monotone_loading(evolution):
    """Monotone sliding at constant fn (non-decreasing |u| along a fixed direction mix): R_k+1 ≥ R_k."""
    law = sub(evolution)
    rng = np.random.default_rng(5)
    u, p = random_history(rng, 400, 32, monotone=True)
    res = drive(law, u, p=p)
    assert np.all(np.diff(res.R, axis=0) >= -1e-15)
    assert res.R[-1].min() > 0.99


def test_the_update_is_pure_and_the_no_tangent_variant_agrees():
    """The input state is never modified; tangent=False returns the same fn, ft, state."""
    law = sub()
    rng = np.random.default_rng(0)
    s0 = np.c_[rng.normal(0, 0.05, (50, 2)), rng.uniform(0, 1, 50)]
    s0[:, 2] = np.minimum(np.hypot(s0[:, 0], s0[:, 1]) / law.strength(FN), 1.0)
    keep = s0.copy()
    p = rng.uniform(-0.001, 0.006, 50)
    du = rng.normal(0, 1e-3, (50, 2))
    a = law.update(p, du, s0)
    b = law.update(p, du, s0, tangent=False)
    assert np.array_equal(s0, keep)
    assert b.C is None
    assert np.array_equal(a.fn, b.fn) and np.array_equal(a.ft, b.ft)
    assert np.array_equal(a.state, b.state)


def test_first_contact_and_recontact_start_from_the_virgin_state():
    """Open contact zeroes the state; the next contact behaves like the first one."""
    law = sub()
    du = np.array([[2e-3, 0.0]])
    first = law.update([0.004], du, law.initial_state(1))
    opened = law.update([-0.001], du, first.state)
    assert np.all(opened.state == 0)
    again = law.update([0.004], du, opened.state)
    assert np.array_equal(again.ft, first.ft) and np.array_equal(again.state, first.state)


def test_zero_strength_gives_zero_friction_without_nan():
    """τ = 0 or b = 0 (T ≡ 0): ft = 0, R = 1 when pushed, finite tangent."""
    for kw in ({"tau": 0.0}, {"b": 0.0}):
        out = sub(**kw).update([0.004, 0.004], [[1e-3, 0], [0, 0]], np.zeros((2, 3)))
        assert np.all(out.ft == 0) and list(out.state[:, 2]) == [1.0, 0.0]
        assert np.all(np.isfinite(out.C))


# ----------------------------------------------------------------------------- closed forms
def test_rigid_closed_form_cos_pi_R_over_2_equals_exp_minus_pi_r_u_over_2():
    """U = r cot(πR/2), constant fn, αt → ∞ (1e9): cos(πR/2) = exp(−π r u/2).

    Backward Euler's error at u ≥ u_end/10 falls as 1/N; at N = 16000 steps it is < 1e-3.
    """
    law = sub(alpha_t=1e9)
    r = PRM["r"]
    errs = []
    for N in (4000, 16000):
        u = np.linspace(0.0, 0.01, N + 1)
        res = drive(law, u, fn=FN)
        m = u >= 0.001
        e = np.abs(np.cos(0.5 * math.pi * res.R) - np.exp(-0.5 * math.pi * r * u))[m].max()
        errs.append(e)
        assert np.abs(res.R - closed_form_R_rigid(u, r)).max() < 0.05
    assert errs[1] < 1e-3
    assert 3.0 < errs[0] / errs[1] < 5.0  # first order: 4x the steps, 4x smaller


@pytest.mark.parametrize("evolution", ["cot", "log"])
def test_finite_stiffness_closed_form_u_of_R(evolution):
    """u(R) = T R/αt + λ(R) with λ = −(2/(πr)) ln cos(πR/2) (cot) or −Ei(ln R)/r (log):
    the driven law at 20 000 steps agrees to 2e-4 in R."""
    law = sub(evolution)
    u = np.linspace(0.0, 0.02, 20001)
    res = drive(law, u, fn=FN)
    for k in (2000, 5000, 10000, 20000):
        R_exact = brentq(lambda R: float(closed_form_u(R, FN, law.parameters)) - u[k],
                         0.0, 1.0 - 1e-15, xtol=1e-15)
        assert abs(res.R[k] - R_exact) < 2e-4


@pytest.mark.parametrize("evolution", ["cot", "log"])
def test_backward_euler_converges_at_first_order(evolution):
    """Error of R(u_end) vs the closed form for N = 40..640 steps: measured order in 0.8–1.2."""
    law = sub(evolution)
    ue = 0.012
    R_exact = brentq(lambda R: float(closed_form_u(R, FN, law.parameters)) - ue, 0.0,
                     1.0 - 1e-15, xtol=1e-15)
    Ns = np.array([40, 80, 160, 320, 640])
    errs = np.array([abs(drive(law, np.linspace(0, ue, N + 1), fn=FN).R[-1] - R_exact)
                     for N in Ns])
    order = -np.polyfit(np.log(Ns), np.log(errs), 1)[0]
    assert 0.8 <= order <= 1.2, (order, errs)


def test_subloading_tends_to_coulomb_for_large_r_small_b_with_tau_b_equal_mu():
    """r → ∞, b → 0, τ b = μ: the subloading response tends to Coulomb's along random 2-D
    histories with stick, slip, unloading and reversal.  The max difference of ft, relative to
    μ fn, falls like ~r^(-1/2) (the rounded corner at R → 1): < 1e-6 at r = 1e13, b = 1e-9."""
    mu = 0.5
    coul = make_law("coulomb", mu=mu, alpha_n=60.0, alpha_t=35.0)
    rng = np.random.default_rng(11)
    # small increments: reversal within a step stays below the one-step-check limitation
    du = rng.normal(0, 2e-4, (600, 20, 2)) + np.array([1e-4, 0.0])
    u = np.cumsum(du, axis=0)
    p = np.full((600, 20), 0.004)
    c = drive(coul, u, p=p)
    scale = mu * 60.0 * 0.004
    diffs = []
    for r in (1e9, 1e11, 1e13):
        b = 1e-9
        lim = make_law("subloading", alpha_n=60.0, alpha_t=35.0, tau=mu / b, b=b, r=r)
        a = drive(lim, u, p=p)
        assert np.abs(a.fn - c.fn).max() < 1e-12
        diffs.append(np.abs(a.ft - c.ft).max() / scale)
    assert diffs[0] / diffs[1] > 5 and diffs[1] / diffs[2] > 5
    assert diffs[2] < 1e-6
    assert stick_slip(a.state, a.fn[-1]).tolist() == stick_slip(c.state, c.fn[-1]).tolist()


# ----------------------------------------------------------------------------- extremes
@pytest.mark.parametrize("kind", ["cot", "log", "coulomb"])
def test_no_nan_at_the_extremes(kind):
    """p = 0, Δu = 0, Δu = 1e6 × slip onset, αt 1e-6..1e9, fn 1e-12..1e3, R_n at 0 and 1:
    finite fn, ft, C, and 0 ≤ R ≤ 1."""
    for at in (1e-6, 1.0, 35.0, 1e9):
        if kind == "coulomb":
            law = make_law("coulomb", mu=0.5, alpha_n=60.0, alpha_t=at)
        else:
            law = make_law("subloading", alpha_n=60.0, alpha_t=at, tau=0.4, b=4.0, r=400.0,
                           evolution=kind)
        cases = []
        for fn in (0.0, 1e-12, 1e-6, 0.24, 1e3):
            p = fn / 60.0
            T = max(float(law.strength(fn)), 1e-300)
            onset = T / at
            for du in (0.0, 1e-6 * onset, onset, 1e6 * onset):
                for R in (0.0, 0.5, 1.0):
                    for d in ((1.0, 0.0), (-0.6, 0.8)):
                        cases.append((p, du * d[0], du * d[1], R * T, 0.0, R))
        a = np.array(cases)
        out = law.update(a[:, 0], a[:, 1:3], a[:, 3:6])
        for x in out:
            assert np.all(np.isfinite(x))
        assert np.all((out.state[:, 2] >= 0) & (out.state[:, 2] <= 1))


# ----------------------------------------------------------------------------- façade
def test_state_layout_is_declared_once():
    """State (n, 3) float64 = [ft_x, ft_y, R]; laws report n_state = 3."""
    assert (st.N_STATE, st.FT_X, st.FT_Y, st.R) == (3, 0, 1, 2)
    assert st.initial_state(4).shape == (4, 3)
    assert sub().n_state == 3 and make_law("coulomb", mu=0.3, alpha_n=1, alpha_t=1).n_state == 3
    with pytest.raises(ValueError):
        st.as_state(np.zeros((4, 2)))


def test_stick_slip_classification():
    """Slip when R ≥ 1 − 1e-9 (subloading) / |ft| = μ fn (Coulomb); fn ≤ 0 is open."""
    s = np.array([[0.1, 0, 0.5], [0.2, 0, 1 - 1e-10], [0.2, 0, 1 - 1e-6], [0, 0, 0]])
    assert list(stick_slip(s, fn=[1, 1, 1, 0])) == [1, 2, 1, 0]
    coul = make_law("coulomb", mu=0.5, alpha_n=60.0, alpha_t=35.0)
    out = coul.update([0.004, 0.004], [[1e-4, 0], [1.0, 0]], np.zeros((2, 3)))
    assert list(coul.stick_slip(out.state, out.fn)) == [1, 2]


def test_make_law_refuses_bad_parameters():
    """Unknown kinds, missing, unknown and out-of-range parameters raise ValueError."""
    with pytest.raises(ValueError):
        make_law("amontons", mu=1)
    with pytest.raises(ValueError):
        make_law("subloading", alpha_n=1, alpha_t=1, tau=1, b=1)
    with pytest.raises(ValueError):
        make_law("coulomb", mu=0.5, alpha_n=1, alpha_t=1, r=3)
    with pytest.raises(ValueError):
        sub(alpha_t=-1.0)
    with pytest.raises(ValueError):
        sub(evolution="tanh")


def test_law_from_fit_accepts_a_mapping_and_refuses_another_evolution():
    """law_from_fit(params) rebuilds the law; a different evolution than fitted is refused."""
    law = law_from_fit({**PRM, "evolution": "log"}, alpha_t=50.0)
    assert law.kind == "subloading" and law.params["evolution"] == "log"
    assert law.params["alpha_t"] == 50.0 and law.params["r"] == PRM["r"]
    with pytest.raises(ArtifactError, match="fit.evolution"):
        law_from_fit({**PRM, "evolution": "log"}, evolution="cot")
    with pytest.raises(ArtifactError, match="missing"):
        law_from_fit({"alpha_n": 1.0})


def test_law_from_config_builds_coulomb_with_documented_defaults():
    """fem.law.type = coulomb: αn = 100 E/h_contact when null, αt = αn when null."""
    from meso_macro.config import resolve

    cfg = resolve({"fem": {"law": {"type": "coulomb", "mu": 0.7}}})
    law = law_from_config(cfg)
    an = 100 * cfg["material"]["E"] / cfg["fem"]["mesh"]["h_contact"]
    assert law.params == {"mu": 0.7, "alpha_n": an, "alpha_t": an}


def test_driver_accepts_1d_2d_and_many_point_histories():
    """u (M,), (M, 2), (M, n, 2); p or fn scalar, (M,) or (M, n); one of p, fn required."""
    law = sub()
    u1 = np.linspace(0, 0.01, 11)
    a = drive(law, u1, fn=FN)
    b = drive(law, np.c_[u1, 0 * u1], p=FN / PRM["alpha_n"])
    c = drive(law, np.repeat(np.c_[u1, 0 * u1][:, None, :], 3, axis=1),
              fn=np.full((11, 3), FN))
    assert a.ft.shape == (11, 2) and c.ft.shape == (11, 3, 2)
    assert np.allclose(a.ft, b.ft, rtol=1e-14) and np.allclose(c.ft[:, 1], a.ft, rtol=1e-14)
    assert a.ft[0, 0] == 0.0 and np.allclose(a.fn, FN)
    with pytest.raises(ValueError):
        drive(law, u1)
    with pytest.raises(ValueError):
        drive(law, u1, p=0.1, fn=0.1)
    with pytest.raises(ValueError):
        drive(law, u1, fn=FN, substeps=0)


def test_plastic_slip_refuses_an_unknown_evolution_naming_the_allowed_ones():
    """``plastic_slip(R, evolution)`` has closed forms for ``cot`` and ``log`` only; any other
    name is a ValueError that lists both (not a NameError from the message itself)."""
    from meso_macro.friction.closed_forms import plastic_slip

    with pytest.raises(ValueError, match=r"evolution must be one of cot, log, got 'bogus'"):
        plastic_slip([0.5], "bogus")
