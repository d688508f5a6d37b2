"""The element law of memory: curve (docs/model.md §7), the turning rule and the area
release: their closed forms, the limits in which they are the plain element law, and the
FD-checked consistent tangent."""

import numpy as np
import pytest

from meso_macro.friction.driver import drive
from meso_macro.friction.iwan import fractions
from meso_macro.friction.laws import make_law
from oracles import fd_tangent

BASE = dict(alpha_n=50.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
LEVELS = [0.05, 0.1, 0.3]
TURN = [0.2, 0.35, 0.5]
M = 16


def _laws(turn=TURN, **kw):
    """The element law on three levels without and with the turning factors ``turn``."""
    plain = make_law("subloading", **BASE, **kw)
    W, F = zip(*(fractions(float(plain.strength(f)), float(plain.parameters.stiffness_at(f)),
                           BASE["r"], "cot", M) for f in LEVELS))
    el = dict(fn_levels=LEVELS, memory="iwan", w_levels=W, f_levels=F)
    return (make_law("subloading", **BASE, **(kw | el)),
            make_law("subloading", **BASE, **(kw | el), turn_levels=turn))


def _one(phi):
    """One element (Coulomb with a spring ``αt = 40``) with the turning factor ``phi``."""
    return make_law("subloading", **BASE, memory="iwan", fn_levels=[0.1], w_levels=[[1.0]],
                    f_levels=[[1.0]], turn_levels=[phi])


@pytest.mark.parametrize("phi", [0.0, 0.3, 0.9])
def test_a_sliding_element_turned_sideways_is_one_minus_phi_as_stiff(phi):
    """At its capacity c = T along +x, one step Δu = (0, d) gives the trial
    q* = (c, (1 − φ) k d) and the radial return q = c q*/|q*|: exactly that force."""
    law = _one(phi)
    T, k = float(law.strength(0.1)), 40.0
    u0 = 2.0 * T / k
    for d in (1e-6, 1e-4, 5e-3):
        u = np.array([[0.0, 0.0], [u0, 0.0], [u0, d]])
        ft = drive(law, u, fn=0.1).ft[-1]
        qy = (1.0 - phi) * k * d
        np.testing.assert_allclose(ft, T * np.array([T, qy]) / np.hypot(T, qy), rtol=1e-13)


def test_an_element_below_its_capacity_turns_with_the_share_of_its_force():
    """At |q_o| = ρ c (ρ < 1) the factor is φ ρ: a sideways step small enough to stick
    gives Δq_y = (1 − φ ρ) k d."""
    phi, k = 0.6, 40.0
    law = _one(phi)
    T = float(law.strength(0.1))
    u0 = 0.5 * T / k                    # ρ = 1/2
    d = 1e-6
    ft = drive(law, np.array([[0.0, 0.0], [u0, 0.0], [u0, d]]), fn=0.1).ft[-1]
    assert ft[0] == pytest.approx(0.5 * T, rel=1e-13)
    assert ft[1] == pytest.approx((1.0 - 0.5 * phi) * k * d, rel=1e-12)


def test_collinear_histories_under_a_rising_strength_do_not_see_the_rules():
    """Along ±x (reversals, a normal-stress ramp up) every increment is parallel to every
    element's force (Δu·t = 0) and T never falls (λ = 1): the law with turning factors is
    the plain one (to rounding: the two kernels compile their sums apart)."""
    plain, turning = _laws()
    u = np.r_[np.linspace(0, 0.004, 41), np.linspace(0.004, 0.001, 31)[1:],
              np.linspace(0.001, 0.006, 51)[1:]]
    fn = np.r_[np.full(41, 0.1), np.linspace(0.1, 0.2, 30), np.full(50, 0.2)]
    a, b = drive(plain, u, fn=fn), drive(turning, u, fn=fn)
    np.testing.assert_allclose(b.ft, a.ft, rtol=1e-13, atol=1e-16)
    assert np.all(b.ft[:, 1] == 0.0)


def test_a_falling_strength_releases_every_force_in_its_proportion():
    """Stuck below their capacities at fn = 0.1 MPa, the elements keep λ = T(fn')/T(fn) of
    their forces when fn falls to fn' = 0.07 MPa at rest (the share their remaining contact
    carries), where the plain element law keeps the stuck ones whole; a rise back keeps
    them (λ = 1)."""
    plain, turning = _laws(turn=[0.0, 0.0, 0.0])
    an = BASE["alpha_n"]
    st = drive(turning, np.linspace(0, 0.0008, 9), fn=0.1).state
    zero = np.zeros((1, 2))
    down = turning.update(np.array([0.07 / an]), zero, st)
    back = turning.update(np.array([0.1 / an]), zero, down.state)
    lam = float(turning.strength(0.07)) / float(turning.strength(0.1))
    assert 0.0 < st[0, 2] < 0.9
    np.testing.assert_allclose(down.state[0, 3:], lam * st[0, 3:], rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(back.state[0, 3:], down.state[0, 3:], rtol=1e-13, atol=1e-18)
    kept = plain.update(np.array([0.07 / an]), zero, st)
    assert kept.ft[0, 0] > down.ft[0, 0] * (1.0 + 0.5 * (1.0 - lam) / lam)


def test_zero_turning_factors_are_the_plain_element_law_along_a_circle():
    """φ = 0 at every knot: the turning element's trial is the plain one, so a path that
    turns continuously (a circle after a straight run, fn rising: λ = 1) gives the plain
    law's forces to rounding."""
    plain, turning = _laws(turn=[0.0, 0.0, 0.0])
    th = np.linspace(0.0, 2.0 * np.pi, 121)
    u = np.r_[np.c_[np.linspace(0, 0.003, 31), np.zeros(31)],
              np.c_[0.003 * np.cos(th[1:]), 0.003 * np.sin(th[1:])]]
    fn = np.r_[np.full(31, 0.1), 0.1 + 0.1 * th[1:] / (2.0 * np.pi)]
    np.testing.assert_allclose(drive(turning, u, fn=fn).ft, drive(plain, u, fn=fn).ft,
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("sliding,stiffness", [("exp", "constant"), ("table", "table")])
@pytest.mark.parametrize("case", ["stick", "mixed", "slide", "turn", "oblique", "release"])
def test_the_turning_tangent_matches_central_differences(sliding, stiffness, case):
    """C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p) of the law with turning factors against
    central differences (relative 1e-6), with fn between two knots (φ' ≠ 0, w', f' ≠ 0):
    the non-symmetric C_01 ≠ C_10, the ρ' term of the elements below their capacity and,
    with fn falling from 0.15 to 0.14 MPa, the release's λ' = T'/T_old included."""
    kw = {}
    if sliding == "table":
        kw = dict(sliding="table", stiffness="table", fn_levels=LEVELS,
                  T_levels=[0.12, 0.2, 0.33],
                  alpha_t_levels=[25.0, 40.0, 70.0])
    _, law = _laws(**kw)
    u_prev = {"stick": [1e-5, 0.0], "mixed": [2e-4, 0.0], "slide": [0.05, 0.0],
              "turn": [0.05, 0.0], "oblique": [1.5e-4, 1.5e-4],
              "release": [1.5e-4, 1.5e-4]}[case]
    st = drive(law, np.array([[0.0, 0.0], u_prev]), fn=0.15).state[0]
    du = {"stick": [1e-6, 2e-7], "mixed": [3e-5, 1e-5], "slide": [2e-4, 0.0],
          "turn": [0.0, 3e-4], "oblique": [8e-5, -3e-5], "release": [8e-5, -3e-5]}[case]
    p = (0.14 if case == "release" else 0.16) / BASE["alpha_n"]
    C = law.update(np.array([p]), np.array([du]), st[None, :]).C[0]
    ref = fd_tangent(law, p, np.array(du), st, 1e-6)
    np.testing.assert_allclose(C, ref, rtol=2e-5, atol=2e-5 * np.abs(ref).max())
    if case in ("turn", "oblique", "release"):
        assert abs(C[0, 1] - C[1, 0]) > 1e-4 * np.abs(C[:2, :2]).max()


def test_turning_factors_outside_zero_to_one_are_refused():
    """φ must lie in [0, 1): φ = 1 would leave a sliding element no stiffness across its
    force."""
    with pytest.raises(ValueError, match="turn_levels"):
        _one(1.0)
    with pytest.raises(ValueError, match="turn_levels needs memory iwan"):
        make_law("subloading", **BASE, turn_levels=[0.2])
