"""The subloading law with its rate and state terms (friction/rate_subloading.py, docs/model.md
§8.3): limits, steady state, recovery and the consistent tangent."""

import math

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.friction import rate_subloading as rs
from oracles import fd_point
from meso_macro.friction import subloading
from meso_macro.friction.params import RateParams, SubloadingParams
from meso_macro.friction.rate_state import steady_strength

LAW = SubloadingParams(alpha_n=200.0, alpha_t=150.0, tau=0.6, b=3.0, r=60.0)
TABLE = SubloadingParams(alpha_n=200.0, alpha_t=150.0, tau=0.6, b=3.0, r=60.0,
                         sliding="table", stiffness="table", fn_levels=(0.05, 0.2, 0.5),
                         T_levels=(0.08, 0.26, 0.47), alpha_t_levels=(60.0, 140.0, 260.0))
RATE = np.array([0.7, 0.5, 40.0, 0.01])          # F_s, F_k, kappa, xi


def _random_points(rng, n, law):
    p = rng.uniform(0.0002, 0.003, n)
    du = rng.normal(0.0, 0.002, (n, 2))
    R = rng.choice([0.0, 0.3, 0.9, 1.0], n)
    ang = rng.uniform(0, 2 * np.pi, n)
    T = law.strength(law.alpha_n * p)
    ft = (R * T)[:, None] * np.c_[np.cos(ang), np.sin(ang)]
    return p, du, ft, R


@pytest.mark.parametrize("law", [LAW, TABLE], ids=["exp", "table"])
def test_without_rate_terms_it_is_the_rate_off_law(law):
    """kappa = xi = 0 and F = tau: the same fn, ft and R as the rate-off return mapping (to
    1e-12 relative: a different root finder), F stays tau."""
    rng = np.random.default_rng(3)
    p, du, ft, R = _random_points(rng, 400, law)
    fn0, ft0, _, ns0 = subloading.update(p, du, np.c_[ft, R], law, tangent=False)
    st = np.c_[ft, R, np.full(p.size, law.tau)]
    fn1, ft1, _, ns1 = rs.update(p, du, 0.1, st, law, [1.0, 1.0, 0.0, 0.0], tangent=False)
    assert np.array_equal(fn0, fn1)
    assert np.allclose(ft1, ft0, rtol=1e-12, atol=1e-14)
    assert np.allclose(ns1[:, 2], ns0[:, 2], rtol=1e-11, atol=1e-13)
    assert np.all(ns1[:, 3] == law.tau)


@pytest.mark.parametrize("V", [1e-3, 0.1, 10.0])
def test_steady_sliding_reaches_the_closed_form_strength(V):
    """At constant fn and sliding speed V the friction stress tends to F_ss(V) Sr(fn) with
    F_ss(V) = (kappa V + xi)/(kappa V/F_k + xi/F_s) (the plastic slip rate is V at steady
    sliding; the backward-Euler fixed point is exact)."""
    p, dt = np.array([0.001]), 0.02 / V
    st = np.array([[0.0, 0.0, 0.0, RATE[0]]])
    for _ in range(3000):
        fn, ft, _, st = rs.update(p, np.array([[V * dt, 0.0]]), dt, st, LAW, RATE,
                                  tangent=False)
    Fss = steady_strength(*RATE[:2], RATE[2], RATE[3], V)
    assert st[0, 3] == pytest.approx(Fss, rel=1e-9)
    assert ft[0, 0] == pytest.approx(Fss * LAW.strength(fn)[0] / LAW.tau, rel=1e-9)


def test_at_rest_the_strength_recovers_to_static_exponentially():
    """Held still (du = 0): dF/dt = xi (1 - F/F_s), F(t) = F_s + (F_0 - F_s) exp(-xi t/F_s);
    backward Euler with 2000 steps over 300 s is within 1e-3 relative of it."""
    Fs, Fk, kap, xi = RATE
    st = np.array([[0.0, 0.0, 0.0, Fk]])
    t_end, n = 300.0, 2000
    for _ in range(n):
        _, _, _, st = rs.update([0.001], [[0.0, 0.0]], t_end / n, st, LAW, RATE, tangent=False)
    exact = Fs + (Fk - Fs) * math.exp(-xi * t_end / Fs)
    assert st[0, 3] == pytest.approx(exact, rel=1e-3)


def _fd_tangent(p, du, dt, st, law, h=1e-8):
    def update(pp, dd):
        fn, ft, _, _ = rs.update([pp], [dd], dt, st, law, RATE, tangent=False)
        return fn, ft

    return fd_point(update, p, du, h)


@pytest.mark.parametrize("law", [LAW, TABLE], ids=["exp", "table"])
@pytest.mark.parametrize("case", ["elastic", "virgin", "partial", "sliding", "reversal", "unloading"])
def test_the_consistent_tangent_matches_central_differences(law, case):
    """dC = d(ft_x, ft_y, fn)/d(du_x, du_y, p) in closed form (implicit differentiation of h)
    against central differences, h = 1e-8 mm, within 1e-5 of the largest entry."""
    p = 0.0012
    T = law.strength(law.alpha_n * p)
    F0 = 0.62
    Tt = F0 * T / law.tau
    st = {"elastic": [0.2 * Tt, 0.0, 0.5, F0], "virgin": [0.0, 0.0, 0.0, F0],
          "partial": [0.3 * Tt, 0.1 * Tt, 0.33, F0], "sliding": [Tt, 0.0, 1.0, F0],
          "reversal": [0.8 * Tt, 0.0, 0.8, F0], "unloading": [0.8 * Tt, 0.0, 0.8, F0]}[case]
    du = {"elastic": [-0.0001, 0.00005], "virgin": [0.003, 0.001],
          "partial": [0.002, -0.0007], "sliding": [0.004, 0.0005],
          "reversal": [-0.02, 0.0002], "unloading": [-0.003, 0.0002]}[case]
    st = np.array([st])
    du = np.array(du)
    _, _, C, _ = rs.update([p], [du], 0.05, st, law, RATE)
    fd = _fd_tangent(p, du, 0.05, st, law)
    assert np.max(np.abs(C[0] - fd)) <= 1e-5 * np.max(np.abs(fd))


def test_a_softening_faster_than_the_elastic_stiffness_is_refused():
    """kappa (F_s/F_k - 1) Sr(fn) >= alpha_t: InputError naming fit.rate.kappa."""
    with pytest.raises(InputError) as e:
        rs.check_softening(LAW, RateParams(kappa=1000.0, xi=0.01, F_s=0.7, F_k=0.5), 1.0)
    assert "fit.rate.kappa" in str(e.value)
    assert rs.check_softening(LAW, RateParams(kappa=40.0, xi=0.01, F_s=0.7, F_k=0.5),
                              1.0).shape == (4,)
