"""The law façade with the rate and state terms (friction/laws.py, friction/rate_subloading.py,
docs/model.md §8.3-§8.4): dispatch, steady state with the direct rate term, tangents."""

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.friction import rate_subloading as rs
from meso_macro.friction.laws import make_law
from oracles import fd_point

BASE = dict(alpha_n=200.0, alpha_t=150.0, tau=0.6, b=3.0, r=60.0)
TABLE = dict(BASE, sliding="table", stiffness="table", fn_levels=[0.05, 0.2, 0.5],
             T_levels=[0.08, 0.26, 0.47], alpha_t_levels=[60.0, 140.0, 260.0])
RATE = dict(F_s=0.7, F_k=0.5, kappa=40.0, xi=0.01, rate_c=0.03, rate_v0=1.0, rate_vreg=1e-3)


def _points(n=300, seed=5):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.0005, 0.003, n)
    du = rng.normal(0.0, 0.002, (n, 2))
    st = np.c_[rng.normal(0.0, 0.05, (n, 2)), rng.choice([0.0, 0.4, 1.0], n)]
    return p, du, st


@pytest.mark.parametrize("kw", [BASE, TABLE], ids=["exp", "table"])
def test_with_the_rate_terms_zero_the_law_is_the_rate_off_law_bit_for_bit(kw):
    """kappa = xi = rate_c = 0: make_law returns the rate-off law (no rate, 3 state columns)
    and its update equals the rate-off law's exactly (array_equal), whatever dt."""
    off = make_law("subloading", **kw)
    zero = make_law("subloading", **kw, kappa=0.0, xi=0.0, F_s=1.0, F_k=1.0, rate_c=0.0)
    assert zero.rate is None and zero.n_state == 3 and zero.at_step(7.0) is zero
    p, du, st = _points()
    a, b = off.update(p, du, st), zero.at_step(3.0).update(p, du, st)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_with_the_rate_terms_on_the_law_is_the_rate_and_state_return_mapping():
    """kappa, xi, c nonzero: Law.update at dt equals rate_subloading.update with
    [F_s, F_k, kappa, xi, c, V_0, V_r] exactly; the virgin state starts at F = F_s."""
    law = make_law("subloading", **BASE, **RATE)
    assert law.n_state == 4 and np.all(law.initial_state(3)[:, 3] == RATE["F_s"])
    p, du, st = _points()
    st = np.c_[st, np.full(len(p), 0.6)]
    got = law.at_step(0.2).update(p, du, st)
    ref = rs.update(p, du, 0.2, st, law.parameters, list(law.rprm))
    for x, y in zip(got, ref):
        assert np.array_equal(x, y)


@pytest.mark.parametrize("V", [1e-2, 1.0, 10.0])
def test_steady_sliding_with_the_direct_term_reaches_g_times_the_closed_form(V):
    """At constant fn and speed V: F -> F_ss(V) = (kV + xi)/(kV/F_k + xi/F_s) and
    |ft| -> g(V) F_ss(V) T_0(fn)/tau, g(V) = 1 + c ln((V + V_r)/V_0) (the plastic speed is V at
    steady sliding), within 1e-9 relative."""
    law = make_law("subloading", **BASE, **RATE)
    dt = 0.02 / V
    st = law.initial_state(1)
    step = law.at_step(dt)
    for _ in range(3000):
        fn, ft, _, st = step.update([0.001], [[V * dt, 0.0]], st, tangent=False)
    Fs, Fk, k, xi, c, v0, vr = law.rprm
    Fss = (k * V + xi) / (k * V / Fk + xi / Fs)
    g = 1.0 + c * np.log((V + vr) / v0)
    assert st[0, 3] == pytest.approx(Fss, rel=1e-9)
    assert ft[0, 0] == pytest.approx(g * Fss * law.strength(fn)[0] / BASE["tau"], rel=1e-9)
    assert rs.steady_yield(law.rprm, V) == pytest.approx(g * Fss, rel=1e-14)


def test_a_velocity_step_jumps_by_the_direct_factor_then_decays_to_the_new_steady_state():
    """V -> 10 V: the first step's stress rises by g(10V)/g(V) (F cannot move in one small
    step: within 2e-3), then decays to g(10V) F_ss(10V) T_0/tau (within 1e-6)."""
    law = make_law("subloading", **BASE, **RATE)
    V, dt = 0.1, 0.002
    st = law.initial_state(1)
    for _ in range(6000):
        fn, ft, _, st = law.update([0.001], [[V * dt, 0.0]], st, tangent=False, dt=dt)
    f0 = ft[0, 0]
    fn, ft, _, st = law.update([0.001], [[10 * V * dt, 0.0]], st, tangent=False, dt=dt)
    g = lambda v: 1.0 + RATE["rate_c"] * np.log((v + RATE["rate_vreg"]) / RATE["rate_v0"])
    assert ft[0, 0] / f0 == pytest.approx(g(10 * V) / g(V), rel=2e-3)
    for _ in range(6000):
        fn, ft, _, st = law.update([0.001], [[10 * V * dt, 0.0]], st, tangent=False, dt=dt)
    ss = rs.steady_yield(law.rprm, 10 * V) * law.strength(fn)[0] / BASE["tau"]
    assert ft[0, 0] == pytest.approx(ss, rel=1e-6)


def _fd(law, p, du, dt, st, h=1e-8):
    def update(pp, dd):
        fn, ft, _, _ = law.update([pp], [dd], st, tangent=False, dt=dt)
        return fn, ft

    return fd_point(update, p, du, h)


@pytest.mark.parametrize("kw", [BASE, TABLE], ids=["exp", "table"])
@pytest.mark.parametrize("case", ["elastic", "virgin", "partial", "sliding", "reversal"])
def test_the_tangent_with_the_direct_rate_term_matches_central_differences(kw, case):
    """C = d(ft_x, ft_y, fn)/d(du_x, du_y, p) with G = g(dlam/dt) F(dlam) in place of F
    (docs/model.md §8.4) against central differences (h = 1e-8 mm), within 1e-5 of the
    largest entry."""
    law = make_law("subloading", **kw, **RATE)
    p, F0, dt = 0.0012, 0.62, 0.05
    Tt = F0 * law.strength(law.parameters.alpha_n * p) / kw["tau"]
    st = {"elastic": [0.2 * Tt, 0.0, 0.5, F0], "virgin": [0.0, 0.0, 0.0, F0],
          "partial": [0.3 * Tt, 0.1 * Tt, 0.33, F0], "sliding": [Tt, 0.0, 1.0, F0],
          "reversal": [0.8 * Tt, 0.0, 0.8, F0]}[case]
    du = np.array({"elastic": [-0.0001, 0.00005], "virgin": [0.003, 0.001],
                   "partial": [0.002, -0.0007], "sliding": [0.004, 0.0005],
                   "reversal": [-0.02, 0.0002]}[case])
    st = np.array([st])
    _, _, C, _ = law.update([p], [du], st, dt=dt)
    fd = _fd(law, p, du, dt, st)
    assert np.max(np.abs(C[0] - fd)) <= 1e-5 * np.max(np.abs(fd))


def test_a_negative_direct_coefficient_is_refused():
    """c < 0 makes G' unbounded below as dt -> 0 (no unique root): InputError naming
    fit.rate.rate_c."""
    with pytest.raises(InputError) as e:
        make_law("subloading", **BASE, **dict(RATE, rate_c=-0.01))
    assert "fit.rate.rate_c" in str(e.value)


MODES = [[0.05, 0.005, 2.0, 0.005], [0.04, 0.004, 1.6, 0.0004]]


@pytest.mark.parametrize("V", [1e-2, 1.0])
def test_with_several_modes_steady_sliding_is_the_sum_of_their_closed_forms(V):
    """F = sum_j F_j, each F_j -> (k_j V + xi_j)/(k_j V/F_kj + xi_j/F_sj): the stress tends to
    g(V) sum_j F_ss,j(V) T_0/tau within 1e-9, each mode's state to its own closed form."""
    law = make_law("subloading", **BASE, **RATE, rate_modes=MODES)
    assert law.n_state == 6 and np.allclose(law.initial_state(1)[0, 3:], [0.7, 0.05, 0.04])
    dt = 0.02 / V
    st = law.initial_state(1)
    for _ in range(20000):
        fn, ft, _, st = law.update([0.001], [[V * dt, 0.0]], st, tangent=False, dt=dt)
    modes = [[RATE["F_s"], RATE["F_k"], RATE["kappa"], RATE["xi"]]] + MODES
    for j, (Fs, Fk, k, xi) in enumerate(modes):
        assert st[0, 3 + j] == pytest.approx((k * V + xi) / (k * V / Fk + xi / Fs), rel=1e-9)
    ss = rs.steady_yield(law.rprm, V) * law.strength(fn)[0] / BASE["tau"]
    assert ft[0, 0] == pytest.approx(ss, rel=1e-9)


@pytest.mark.parametrize("case", ["virgin", "partial", "sliding", "reversal"])
def test_the_tangent_with_several_modes_matches_central_differences(case):
    """G = g(V) sum_j F_j(dlam), G' = g' sum F_j + g sum F_j': C against central differences
    (h = 1e-8 mm) within 1e-5 of the largest entry."""
    law = make_law("subloading", **BASE, **RATE, rate_modes=MODES)
    p, dt = 0.0012, 0.05
    F = [0.62, 0.03, 0.035]
    Tt = sum(F) * law.strength(law.parameters.alpha_n * p) / BASE["tau"]
    st = {"virgin": [0.0, 0.0, 0.0], "partial": [0.3 * Tt, 0.1 * Tt, 0.33],
          "sliding": [Tt, 0.0, 1.0], "reversal": [0.8 * Tt, 0.0, 0.8]}[case]
    du = np.array({"virgin": [0.003, 0.001], "partial": [0.002, -0.0007],
                   "sliding": [0.004, 0.0005], "reversal": [-0.02, 0.0002]}[case])
    st = np.array([st + F])
    _, _, C, _ = law.update([p], [du], st, dt=dt)
    fd = _fd(law, p, du, dt, st)
    assert np.max(np.abs(C[0] - fd)) <= 1e-5 * np.max(np.abs(fd))


def _recovery_log_misfit(times, amp):
    """Hold a point at rest from F_j = F_kj; the recovery dF(t) of F = sum F_j at 9 times
    over 3-300 s (400 backward-Euler steps between them): the largest departure from its
    least-squares a + b log10(t), over the range of dF."""
    rate = dict(F_s=0.5 + amp, F_k=0.5, kappa=10.0, xi=(0.5 + amp) / times[0])
    modes = [[amp + 1e-3, 1e-3, 0.1, (amp + 1e-3) / tj] for tj in times[1:]]
    law = make_law("subloading", **BASE, **rate, rate_modes=modes)
    st = np.array([[0.0, 0.0, 0.0, 0.5] + [1e-3] * len(modes)])
    t = np.logspace(np.log10(3.0), np.log10(300.0), 9)
    F, t0 = [], 0.0
    for te in t:
        for _ in range(400):
            _, _, _, st = law.update([0.001], [[0.0, 0.0]], st, tangent=False,
                                     dt=(te - t0) / 400)
        t0 = te
        F.append(st[0, 3:].sum())
    dF = np.array(F) - F[0]
    A = np.c_[np.ones_like(t), np.log10(t)]
    return np.max(np.abs(A @ np.linalg.lstsq(A, dF, rcond=None)[0] - dF)) / np.ptp(dF)


def test_modes_with_log_spaced_recovery_times_follow_log_time_ageing():
    """Mode j recovers as F_sj - (F_sj - F_kj) exp(-t/t_j), t_j = F_sj/xi_j: four modes with
    t_j = 1, 10, 100, 1000 s and equal amplitudes recover within 2 % of a log-linear
    a + b log10(t) over 3-300 s (0.9 % measured); one mode with t = 30 s and their total
    amplitude departs by more than 10 % (13.7 %) (docs/model.md §8.6)."""
    assert _recovery_log_misfit([1.0, 10.0, 100.0, 1000.0], 0.02) < 0.02
    assert _recovery_log_misfit([30.0], 0.08) > 0.10
