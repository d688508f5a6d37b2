"""The subloading law with asperity memory (memory: asperity; docs/model.md §7): the GW kernel
for a known height set, skeleton, Masing, contact loss, identification, FD-checked tangent."""

import math

from scipy.optimize import brentq

import numpy as np
import pytest

from meso_macro.fit.asperity_fit import basis, identify_heights
from meso_macro.friction.driver import drive
from meso_macro.friction.tables import evaluate
from meso_macro.meso import kernel as K
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.protocols import history
from oracles import fd_tangent, gw_asperity_law

BASE = dict(alpha_n=10.0, alpha_t=40.0, tau=0.6, b=1.0, r=100.0)
P = AsperityParams.from_material(1.0, 0.48, 0.01, 0.6, 1.0)
Z = np.random.default_rng(1).normal(0.0, 0.003, 40)
LEVELS = [0.002, 0.005, 0.01, 0.02]
LAW, D = gw_asperity_law(Z, P, LEVELS, **BASE)
T = np.array(LAW.parameters.T_levels)


def _gw(fn, u):
    q = K.new_state(Z.size)
    return K.drive(q, Z, fn, u, P)[0]


@pytest.mark.parametrize("name", ["unload_reload", "turn_90", "fn_step_up", "fn_step_down"])
def test_with_the_asperities_as_groups_the_law_is_the_gw_kernel_on_every_protocol(name):
    """At the levels' fn (s = T/Σ C δ = 1, e = max z − d exact) the law is §1.5's incremental
    kernel: ft equal to round-off (1e-12 of T) along the protocols, the fn steps going from
    one level to the next (a falling fn during partial slip included: the first leg ends at
    0.015 mm, short of full sliding at the heavier levels)."""
    s, u = history(name, 0.03, 101)
    for l in range(1, len(LEVELS) - 1):
        fn = np.full(s.size, LEVELS[l])
        fn[s > 1] = LEVELS[l + 1]
        fn[s < 1] = LEVELS[l - 1]
        np.testing.assert_allclose(drive(LAW, u, fn=fn).ft, _gw(fn, u), rtol=0,
                                   atol=1e-12 * T[l])


def test_monotone_sliding_at_a_level_is_the_skeleton_sum_of_min_k_u_c():
    """Constant fn_l, monotone u from rest: ft(u) = Σ_j min(k_j u, c_j) with
    c_j = C_j δ_j, k_j = C_j sqrt(δ_j)/γ (§1.6's exact path), ending at T_l."""
    prm = LAW.parameters
    u = np.linspace(0.0, 0.03, 61)
    ref = basis(prm.h_elements, prm.e_levels, u, prm.gamma) @ np.array(prm.c_elements)
    for l, f in enumerate(LEVELS):
        np.testing.assert_allclose(drive(LAW, u, fn=f).ft[:, 0], ref[l], rtol=1e-12,
                                   atol=1e-15)
        assert ref[l, -1] == pytest.approx(T[l], rel=1e-12)


def test_unloading_from_full_sliding_is_masing_and_reloading_returns_to_T():
    """From full sliding at fn_l, back by Δ: ft = T − 2 F(Δ/2) (F the virgin curve);
    forward again by Δ: back at T (memory of the reversal point)."""
    up = np.linspace(0.0, 0.04, 161)
    back = 0.04 - np.linspace(0.0, 0.01, 41)[1:]
    fwd = back[-1] + np.linspace(0.0, 0.01, 41)[1:]
    r = drive(LAW, np.r_[up, back, fwd], fn=LEVELS[2])
    F = drive(LAW, np.r_[0.0, (0.04 - back) / 2], fn=LEVELS[2]).ft[1:, 0]
    np.testing.assert_allclose(r.ft[161:201, 0], T[2] - 2 * F, rtol=0, atol=1e-13 * T[2])
    assert r.ft[-1, 0] == pytest.approx(T[2], rel=1e-12)


def test_a_group_leaving_contact_drops_its_force_and_reenters_unloaded():
    """Lowering fn until only the highest group touches (e < second depth) releases every
    other group's force (q_j = 0); raised back at rest, ft is the highest group's force alone
    (the others carry nothing until they slide: Mindlin–Deresiewicz)."""
    prm = LAW.parameters
    h = np.sort(prm.h_elements)
    tab = prm.kernel_args()[3][1:1 + len(LEVELS)]
    fn_low = brentq(lambda f: evaluate(tab, 1, f)[0] - 0.5 * h[1], 1e-12, LEVELS[0])
    u = np.r_[np.linspace(0.0, 0.02, 41), 0.02, 0.02]
    fn = np.r_[np.full(41, LEVELS[2]), fn_low, LEVELS[2]]
    r = drive(LAW, u, fn=fn)
    q = np.asarray(r.state).reshape(-1)[3:].reshape(-1, 2)
    top = int(np.argmin(prm.h_elements))
    assert np.count_nonzero(np.delete(q[:, 0], top)) == 0
    assert r.ft[-1, 0] == pytest.approx(q[top, 0], rel=1e-14) and q[top, 0] > 0


def test_the_identification_recovers_the_curves_of_a_known_height_set():
    """NNLS of §7 on the monotone curves of the law itself (a GW height set): every level's
    curve reproduced within 0.5 % of its steady stress, and the groups' T = Σ C δ at the
    levels within 0.5 %."""
    prm = LAW.parameters
    u = np.linspace(0.0, 0.03, 121)
    ft = np.stack([drive(LAW, u, fn=f).ft[:, 0] for f in LEVELS])
    e, h, C, rms, g = identify_heights(LEVELS, u, ft, D, Z.max(), prm.gamma)
    assert g == prm.gamma
    assert np.all(rms < 5e-3)
    np.testing.assert_allclose(np.maximum(e[:, None] - h[None, :], 0) @ C, T, rtol=5e-3)


def test_fit_gamma_finds_the_slip_onset_constant_of_the_curves():
    """With fit_gamma the scan (factors 2^(k/12) of the given γ) picks the γ of the curves'
    asperities when given one 2^(1/4) too large: the true γ to round-off, curves within 0.5 %."""
    prm = LAW.parameters
    u = np.linspace(0.0, 0.03, 121)
    ft = np.stack([drive(LAW, u, fn=f).ft[:, 0] for f in LEVELS])
    *_, rms, g = identify_heights(LEVELS, u, ft, D, Z.max(), prm.gamma * 2 ** 0.25,
                                  fit_gamma=True)
    assert g == pytest.approx(prm.gamma, rel=1e-12) and np.all(rms < 5e-3)


@pytest.mark.parametrize("fn", [0.0075, 0.0012])
@pytest.mark.parametrize("case", ["stick", "mixed", "slide", "turn"])
def test_the_consistent_tangent_matches_central_differences(case, fn):
    """C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p) against central differences (relative 1e-6)
    with fn between two levels (e', s' ≠ 0: every capacity and stiffness moves with fn) and
    below the first (e, T and kt on their power-law extrapolations)."""
    u_prev = {"stick": 1e-5, "mixed": 3e-3, "slide": 0.04, "turn": 0.04}[case]
    st = np.asarray(drive(LAW, np.array([0.0, u_prev]), fn=fn * 0.93).state).reshape(-1)
    du = {"stick": [1e-6, 2e-7], "mixed": [4e-4, 1e-4], "slide": [2e-3, 0.0],
          "turn": [0.0, 3e-3]}[case]
    p = fn / BASE["alpha_n"]
    C = LAW.update(np.array([p]), np.array([du]), st[None, :]).C[0]
    ref = fd_tangent(LAW, p, np.array(du), st, 1e-6)
    np.testing.assert_allclose(C, ref, rtol=2e-5, atol=2e-5 * np.abs(ref).max())


def test_the_slip_onset_constant_is_the_asperities_ratio_of_capacity_to_stiffness():
    """γ sqrt δ = c/k = τπβδ/(8G* sqrt(βδ)) for one asperity (§1.2)."""
    dl = 1e-3
    c, k = P.tau * math.pi * P.beta * dl, 8 * P.G_star * math.sqrt(P.beta * dl)
    assert LAW.parameters.gamma * math.sqrt(dl) == pytest.approx(c / k, rel=1e-14)


@pytest.mark.parametrize("name", ["unload_reload", "turn_90", "fn_step_down"])
def test_the_update_into_a_new_state_equals_the_in_place_drive_and_leaves_its_input(name):
    """The FE's ``update`` reads the old state and writes a new array; ``drive`` updates one
    array in place (old and new state the same memory).  Step by step along a protocol (the
    groups sticking, sliding, turning, leaving contact as fn falls) the two give the same
    state bit for bit, and ``update`` never writes into its input."""
    s, u = history(name, 0.03, 41)
    fn = np.where(s > 1, LEVELS[1], LEVELS[2])
    ref = drive(LAW, u, fn=fn)
    st = LAW.initial_state(1)
    u_prev = np.zeros(2)
    for i in range(s.size):
        old = st.copy()
        res = LAW.update(np.array([fn[i] / BASE["alpha_n"]]), (u[i] - u_prev)[None, :], st)
        np.testing.assert_array_equal(st, old)
        np.testing.assert_array_equal(res.ft[0], ref.ft[i])
        st, u_prev = np.asarray(res.state), u[i]
    np.testing.assert_array_equal(st.reshape(-1), np.asarray(ref.state).reshape(-1))
