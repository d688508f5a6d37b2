"""The subloading law with Masing memory (memory: iwan; docs/model.md §7): closed forms, limits,
FD-checked consistent tangent."""

import numpy as np
import pytest

from meso_macro.friction.closed_forms import closed_form_u
from meso_macro.friction.driver import drive
from meso_macro.friction.iwan import fractions, r_nodes
from meso_macro.friction.laws import make_law
from oracles import fd_tangent

BASE = dict(alpha_n=50.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
LEVELS = [0.05, 0.1, 0.3]
M = 16


def _laws(**kw):
    plain = make_law("subloading", **BASE, **kw)
    W, F = zip(*(fractions(float(plain.strength(f)), float(plain.parameters.stiffness_at(f)),
                           BASE["r"], "cot", M) for f in LEVELS))
    return plain, make_law("subloading", **BASE, **(kw | {"fn_levels": LEVELS}), memory="iwan",
                           w_levels=W, f_levels=F)


def test_the_fractions_sum_to_one_and_reproduce_the_skeleton_at_its_nodes():
    """Σ w_j = Σ f_j = 1; monotone sliding from rest at a level: ft(u_j) = T R_j at the
    element yields u_j = (αt_1/αt) u(R_j) (u(R) the closed form; αt_1 the first secant)."""
    plain, law = _laws()
    T = float(plain.strength(0.1))
    w, f = fractions(T, 40.0, 400.0)
    assert w.sum() == pytest.approx(1.0, abs=1e-14) and f.sum() == pytest.approx(1.0, abs=1e-14)
    R = r_nodes(M)[:-1]
    uR = closed_form_u(R, 0.1, plain.params)
    y1 = uR[0]
    s1 = T * R[0] / y1
    u = np.r_[0.0, uR * s1 / 40.0]
    ft = drive(law, u, fn=0.1).ft[1:, 0]
    np.testing.assert_allclose(ft, T * R, rtol=1e-12)


def test_full_sliding_carries_T_and_a_normal_step_down_clips_to_the_new_T_at_once():
    """Past the last yield every element slides: |ft| = T(fn) (R = 1); lowering fn at rest
    (fractions independent of fn: one level) clips every element to f_j T(fn'), so
    ft = T(fn') at once (the mesoscale's Mindlin)."""
    plain = make_law("subloading", **BASE)
    w, f = fractions(float(plain.strength(0.1)), 40.0, BASE["r"])
    law = make_law("subloading", **BASE, memory="iwan", fn_levels=[0.1], w_levels=[w],
                   f_levels=[f])
    u = np.r_[np.linspace(0.0, 0.05, 101), 0.05]
    fn = np.r_[np.full(101, 0.1), 0.08]
    r = drive(law, u, fn=fn)
    assert r.ft[100, 0] == pytest.approx(float(law.strength(0.1)), rel=1e-13)
    assert r.R[100] == pytest.approx(1.0, abs=1e-13)
    assert r.ft[101, 0] == pytest.approx(float(law.strength(0.08)), rel=1e-13)


def test_unloading_from_full_sliding_follows_masing_and_reloading_returns_to_T():
    """An Iwan system unloads along ft = T − 2 F(Δ/2) (F its own virgin curve) and, reloaded
    to the reversal point, is back at T (memory)."""
    _, law = _laws()
    up = np.linspace(0.0, 0.05, 201)
    back = 0.05 - np.linspace(0.0, 0.02, 81)[1:]
    fwd = back[-1] + np.linspace(0.0, 0.02, 81)[1:]
    r = drive(law, np.r_[up, back, fwd], fn=0.1)
    virgin = drive(law, np.r_[0.0, (0.05 - back) / 2], fn=0.1).ft[1:, 0]
    T = float(law.strength(0.1))
    np.testing.assert_allclose(r.ft[201:281, 0], T - 2 * virgin, rtol=0, atol=1e-13 * T)
    assert r.ft[-1, 0] == pytest.approx(T, rel=1e-12)
    assert np.all(np.diff(r.ft[201:281, 0]) < 0)


def test_one_element_is_coulomb_with_a_spring():
    """M = 1: a single elastic–perfectly-plastic element, ft = min(αt u, T) at constant fn."""
    law = make_law("subloading", **BASE, memory="iwan", fn_levels=[0.1], w_levels=[[1.0]],
                   f_levels=[[1.0]])
    u = np.linspace(0.0, 0.01, 51)
    T = float(law.strength(0.1))
    np.testing.assert_allclose(drive(law, u, fn=0.1).ft[:, 0], np.minimum(40.0 * u, T),
                               rtol=1e-13, atol=1e-16)


@pytest.mark.parametrize("sliding,stiffness", [("exp", "constant"), ("table", "table")])
@pytest.mark.parametrize("case", ["stick", "mixed", "slide", "turn"])
def test_the_consistent_tangent_matches_central_differences(sliding, stiffness, case):
    """C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p) of the element law against central differences
    (relative 1e-6), with fn between two levels of the element table (w_j', f_j' ≠ 0) and the
    table forms' T', αt' terms."""
    kw = {}
    if sliding == "table":
        kw = dict(sliding="table", stiffness="table", fn_levels=LEVELS,
                  T_levels=[0.12, 0.2, 0.33], alpha_t_levels=[25.0, 40.0, 70.0])
    _, law = _laws(**kw)
    u_prev = {"stick": 1e-5, "mixed": 2e-4, "slide": 0.05, "turn": 0.05}[case]
    st = drive(law, np.array([0.0, u_prev]), fn=0.15).state[0]
    du = {"stick": [1e-6, 2e-7], "mixed": [3e-5, 1e-5], "slide": [2e-4, 0.0],
          "turn": [0.0, 3e-4]}[case]
    p = 0.16 / BASE["alpha_n"]
    C = law.update(np.array([p]), np.array([du]), st[None, :]).C[0]
    ref = fd_tangent(law, p, np.array(du), st, 1e-6)
    np.testing.assert_allclose(C, ref, rtol=2e-5, atol=2e-5 * np.abs(ref).max())
