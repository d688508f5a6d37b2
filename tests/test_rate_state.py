"""Rate and state (friction/rate_state.py): the Dieterich junction, the ageing law and the
static–kinetic strength of the law, against their closed forms."""

import math

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.friction.rate_state import (RateState, age, junction_strength, steady_strength,
                                            strength_update, velocity_step_strength)

P = RateState(tau0=0.5, a=0.012, b=0.016, v0=0.1, dc=0.002)


def test_steady_sliding_weakens_as_a_minus_b_per_e_fold_of_speed():
    """tau_ss(v) = tau0 + (a - b) ln(v/v0): the regularized strength at theta = Dc/v agrees
    within 1e-9 MPa over three decades above v0 (the arcsinh form departs from the log by
    O((2 v0/v)^2 exp(-2 Psi/a)), below 1e-30 here)."""
    v = np.geomspace(0.1, 100.0, 13)
    tau = junction_strength(P, v, P.theta_steady(v))
    assert np.max(np.abs(tau - P.steady(v))) < 1e-9
    slope = np.polyfit(np.log(v), tau, 1)[0]
    assert slope == pytest.approx(P.a - P.b, rel=1e-9)


def test_the_regularized_strength_vanishes_linearly_at_rest():
    """tau -> a (v/2v0) exp(Psi/a) as v -> 0: zero at rest, linear in v."""
    th = 10.0
    t1, t2 = junction_strength(P, [1e-30, 2e-30], th)
    assert junction_strength(P, 0.0, th) == 0.0
    assert t2 / t1 == pytest.approx(2.0, rel=1e-9)


def test_the_ageing_law_at_constant_speed_is_integrated_exactly():
    """theta(t) = Dc/v + (theta0 - Dc/v) exp(-v t/Dc): one step or a thousand give the same;
    at rest theta grows by the hold time."""
    v, th0, T = 1.0, 0.5, 0.01
    one = age(P, th0, v, T)
    many = th0
    for _ in range(1000):
        many = age(P, many, v, T / 1000)
    exact = P.dc / v + (th0 - P.dc / v) * math.exp(-v * T / P.dc)
    assert one == pytest.approx(exact, rel=1e-13)
    assert many == pytest.approx(exact, rel=1e-11)
    assert age(P, th0, 0.0, 7.0) == pytest.approx(th0 + 7.0, rel=1e-15)


def test_a_velocity_step_peaks_by_a_ln_ratio_and_decays_over_dc():
    """v1 -> v2 at imposed speed: tau jumps by a ln(v2/v1) above tau_ss(v1), then decays to
    tau_ss(v2); for a small step the decay is exp(-slip/Dc) (linearized ageing law):
    tau - tau_ss(v2) = (a ln(v2/v1)) - b ln(v2/v1)(1 - exp(-s/Dc)) to second order."""
    v1, v2 = 1.0, 1.1
    s = np.linspace(0.0, 10 * P.dc, 50)
    tau = velocity_step_strength(P, v1, v2, s)
    assert tau[0] == pytest.approx(P.steady(v1) + P.a * math.log(v2 / v1), rel=1e-12)
    assert tau[-1] == pytest.approx(P.steady(v2), abs=1e-6)
    r = math.log(v2 / v1)
    lin = P.steady(v1) + P.a * r - P.b * r * (1.0 - np.exp(-s / P.dc))
    assert np.max(np.abs(tau - lin)) < P.b * r * r
    # the exact ageing law stepped along the slip reproduces the closed form
    th, ds = P.dc / v1, s[1] - s[0]
    for k in range(1, s.size):
        th = age(P, th, v2, ds / v2)
    assert P.tau0 + P.a * math.log(v2 / P.v0) + P.b * math.log(P.v0 * th / P.dc) == \
        pytest.approx(tau[-1], rel=1e-12)


def test_the_static_peak_grows_as_b_ln_hold_time():
    """After a hold t_h from steady sliding, theta = Dc/v + t_h, so the peak on resliding at
    v grows by b ln(10) per decade of hold once t_h >> Dc/v."""
    v = 1.0
    holds = np.array([1.0, 10.0, 100.0, 1000.0])
    th = age(P, P.theta_steady(v), 0.0, holds)
    peak = junction_strength(P, v, th)
    assert np.allclose(np.diff(peak), P.b * math.log(10.0), rtol=1e-3)


def test_the_strength_of_the_law_reaches_its_closed_form_steady_state():
    """F_ss(V) = (kappa V + xi)/(kappa V/F_k + xi/F_s): the backward-Euler update at dlam =
    V dt converges to it from F_s, and F_s (V -> 0) and F_k (V -> inf) bound it."""
    Fs, Fk, kap, xi = 0.6, 0.4, 50.0, 0.02
    for V in (1e-4, 1e-2, 1.0):
        F, dt = Fs, 0.05 / max(V, 1e-3)
        for _ in range(4000):
            F, _ = strength_update(F, Fs, Fk, kap, xi, V * dt, dt)
        assert F == pytest.approx(steady_strength(Fs, Fk, kap, xi, V), rel=1e-10)
    assert steady_strength(Fs, Fk, kap, xi, 0.0) == pytest.approx(Fs)
    assert steady_strength(Fs, Fk, kap, xi, 1e12) == pytest.approx(Fk, rel=1e-9)


def test_the_strength_update_derivative_matches_finite_differences():
    """dF_new/d(dlam) in closed form against a second-order difference (h = 1e-7 mm; one-sided
    at dlam = 0, where the slip cannot be negative)."""
    args = (0.55, 0.6, 0.4, 50.0, 0.02)
    for dlam, dt in ((1e-3, 0.1), (0.0, 1.0), (0.02, 0.0)):
        _, d = strength_update(*args, dlam, dt)
        h = 1e-7

        def f(x):
            return strength_update(*args, x, dt)[0]

        if dlam > 0:
            fd = (f(dlam + h) - f(dlam - h)) / (2 * h)
        else:                               # one-sided, second order: dlam >= 0
            fd = (-3 * f(0.0) + 4 * f(h) - f(2 * h)) / (2 * h)
        assert d == pytest.approx(fd, rel=1e-6)


def test_without_rate_terms_the_strength_stays():
    """kappa = xi = 0: F_new = F, bit for bit."""
    assert strength_update(0.517, 0.6, 0.4, 0.0, 0.0, 0.3, 9.0) == (0.517, 0.0)


@pytest.mark.parametrize("section, key", [({"a": 0.01, "b": 0.0, "v0": 1, "dc": 1}, "tau0"),
                                          ({"tau0": 1, "a": -1, "b": 0, "v0": 1, "dc": 1}, "a"),
                                          ({"tau0": 1, "a": 0.01, "b": 0, "v0": 1, "dc": 0}, "dc")])
def test_bad_junction_parameters_are_refused_naming_the_key(section, key):
    """A missing or out-of-range parameter: InputError naming material.rate_state.<key>."""
    with pytest.raises(InputError) as e:
        RateState.from_config(section)
    assert f"material.rate_state.{key}" in str(e.value)
