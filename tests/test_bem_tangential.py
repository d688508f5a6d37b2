"""The incremental Tresca tangential solve of the boundary-element mesoscale: full sliding,
path independence, Masing's rule, pure-function state, and GW's sparse limit
(docs/model.md §6)."""

import numpy as np
import pytest

from meso_macro.meso.asperities import AsperityParams, totals
from meso_macro.meso.bem import BemSurface, initial_state, lattice_map, solve_normal, step, \
    stick_stiffness
from meso_macro.meso.bem.influence import LATTICE_C

E, NU, TAU, R, TOL = 1.5, 0.49, 0.4, 5.0, 1e-9
G = E / (2 * (1 + NU))
G_STAR = G / (2 - NU)


def _cap(tau=TAU, nu=NU, n=64, L=1.0):
    """One paraboloid cap, Hertz radius a = 8 px on an n^2 cell, pressed to Hertz's load:
    ``(surface, fn, u*)`` with GW's slip onset u* = pi tau a / (8 G*) (the path's scale)."""
    dx = L / n
    a = 8 * dx
    x = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, x)
    s = BemSurface(-(X ** 2 + Y ** 2) / (2 * R), dx, dx, E, nu, tau)
    fn = 4 * E / (1 - nu ** 2) * a ** 3 / (3 * R) / s.area
    g_star = E / (2 * (1 + nu)) / (2 - nu)
    return s, fn, np.pi * tau * a / (8 * g_star)


@pytest.fixture(scope="module")
def cap():
    """:func:`_cap` pressed: ``(surface, fn, state after pressing, u*)``."""
    s, fn, us = _cap()
    _, st0 = step(s, initial_state(s), fn, 0.0, 0.0, TOL)
    return s, fn, st0, us


def _path(s, st, fn, us):
    out = []
    for u in us:
        r, st = step(s, st, fn, u, 0.0, TOL)
        out.append(r.ftx)
    return np.array(out), st, r


def test_full_sliding_carries_tau_times_the_contact_fraction(cap):
    """Past the slip onset every contact point slides: ft = tau Sr to the tolerance."""
    s, fn, st0, us = cap
    _, _, r = _path(s, st0, fn, np.linspace(0, 3 * us, 13)[1:])
    assert not r.stick.any()
    assert r.ftx == pytest.approx(TAU * r.sr, rel=1e-6)


def test_monotone_incremental_sliding_equals_the_one_shot_step(cap):
    """At constant fn the slip zone only grows: eight increments to 0.8 u* and one step
    give the same ft (to 1e-3: the Cerruti cross term nu turns slip directions slightly
    along the path) and the same stick set but for a few pixels."""
    s, fn, st0, us = cap
    A = 0.8 * us
    ft, st, r = _path(s, st0, fn, np.linspace(0, A, 9)[1:])
    one, _ = step(s, st0, fn, A, 0.0, TOL)
    assert one.ftx == pytest.approx(ft[-1], rel=1e-3)
    assert np.sum(one.stick != r.stick) <= 0.02 * r.stick.sum()


def test_unloading_and_reloading_a_cap_follows_masings_rule(cap):
    """Masing: from the turning point (A, ft_A) the unloading curve is
    ft(s) = ft_A - 2 ft_virgin((A - s) / 2), here within 0.2 % of ft_A; reloading from -A
    mirrors it: ft(s) = -ft_A + 2 ft_virgin((s + A) / 2)."""
    s, fn, st0, us = cap
    A = 0.8 * us
    v = np.linspace(0, A, 9)[1:]
    vir, stA, _ = _path(s, st0, fn, v)
    ftA = vir[-1]
    un, stB, _ = _path(s, stA, fn, A - 2 * v)
    assert np.allclose(un, ftA - 2 * vir, rtol=0, atol=2e-3 * ftA)
    re, _, _ = _path(s, stB, fn, -A + 2 * v)
    assert np.allclose(re, -ftA + 2 * vir, rtol=0, atol=2e-3 * ftA)


def test_a_step_never_modifies_the_state_it_starts_from(cap):
    """Pure function: the old state's arrays are unchanged, so a step can be retried and
    gives the same result."""
    s, fn, st0, us = cap
    q, rel = st0.q.copy(), st0.rel.copy()
    r1, _ = step(s, st0, fn, 0.5 * us, 0.0, TOL)
    r2, _ = step(s, st0, fn, 0.5 * us, 0.0, TOL)
    assert np.array_equal(st0.q, q) and np.array_equal(st0.rel, rel)
    assert r1.ftx == r2.ftx


def test_two_dimensional_sliding_turns_the_traction_with_the_path(cap):
    """Slide along +x past full sliding, then along +y: the traction ends up along +y with
    |ft| = tau Sr (the discs' slip direction follows the slip increment)."""
    s, fn, st0, us = cap
    _, st, _ = _path(s, st0, fn, np.linspace(0, 3 * us, 7)[1:])
    for k in range(1, 13):
        r, st = step(s, st, fn, 3 * us, k * us / 2, TOL)
    assert abs(r.ftx) < 0.02 * TAU * r.sr
    assert r.fty == pytest.approx(TAU * r.sr, rel=0.02)


@pytest.mark.slow
def test_in_the_sparse_limit_bem_and_gw_agree_on_sr_kt_and_ft():
    """Four equal caps on a 2 x 2 lattice of spacing l, Hertz radius 16 px: Sr within 2 %
    of GW's pi a^2 N / Aa; kt within 2 % of GW's 8 G* a N / Aa once the lattice's mean-field
    compliance (2 - nu) C / (4 pi G l) per cap is added (the BEM measures s from the mean
    surface, GW from each asperity's far field); full sliding ft = tau Sr as GW."""
    n, L, beta = 256, 0.5, 0.01
    xy = (np.array([0.125, 0.375, 0.125, 0.375]), np.array([0.125, 0.125, 0.375, 0.375]))
    z = np.zeros(4)
    h, dx = lattice_map(z, xy, beta, L, n)
    s = BemSurface(h, dx, dx, E, NU, TAU)
    p = AsperityParams.from_material(E, NU, beta, TAU, L)
    a = 16 * dx
    delta = a * a / beta
    gw = totals(z, -delta, p)
    ns = solve_normal(s, gw.fn, TOL)
    assert ns.sr == pytest.approx(gw.sr, rel=0.02)
    kt = stick_stiffness(s, ns.pressure, TOL)
    ell = L / 2
    k_cap = 1.0 / (1.0 / (8 * G_STAR * a) + (2 - NU) * LATTICE_C / (4 * np.pi * G * ell))
    assert kt == pytest.approx(4 * k_cap / s.area, rel=0.02)
    st = initial_state(s)
    us = np.pi * TAU * a / (8 * G_STAR)
    for u in np.linspace(0, 3 * us, 7):
        r, st = step(s, st, gw.fn, u, 0.0, TOL)
    assert r.ftx == pytest.approx(TAU * gw.sr, rel=0.02)


def test_raising_fn_at_rest_keeps_the_tractions_and_new_contact_enters_unloaded(cap):
    """Points entering contact stick where they are: raising fn at fixed s leaves every old
    point's stick condition met by the old tractions, so q is unchanged on the old contact
    and zero on the new points (to the tolerance), and the contact grows."""
    s, fn, st0, us = cap
    r1, st1 = step(s, st0, fn, 0.5 * us, 0.0, TOL)
    r2, st2 = step(s, st1, 1.5 * fn, 0.5 * us, 0.0, TOL)
    new = st2.contact & ~st1.contact
    assert new.any() and not (st1.contact & ~st2.contact).any()
    assert np.abs(r2.q[:, new]).max() < 1e-6 * TAU
    assert np.abs(r2.q - r1.q)[:, st1.contact].max() < 1e-6 * TAU


def _coupled_and_not(tau, nu=0.49):
    """:func:`_cap` slid to three slip onsets, uncoupled and coupled: the last StepResult of
    each."""
    s, fn, us = _cap(tau, nu)
    res = []
    for coupled in (False, True):
        st = step(s, initial_state(s), fn, 0.0, 0.0, 1e-8, coupled=coupled)[1]
        for u in np.linspace(0, 3 * us, 7)[1:]:
            r, st = step(s, st, fn, u, 0.0, 1e-8, coupled=coupled)
        res.append(r)
    return fn, res


def test_the_coupled_step_converges_and_its_effect_scales_with_beta_tau_over_p():
    """Coupled normal-tangential solve (docs/model.md §6.4) on one cap slid past its slip
    onset at nu = 0.49: every increment reaches the fixed point (the contact set may settle
    with a few edge pixels exchanged), full sliding still carries ft = tau Sr (to 1e-3:
    pixels entering on the last exchange enter sticking, unloaded).  The shear traction's
    normal displacement is beta tau / p of the pressure's (beta = (1 - 2 nu) / (2 (1 - nu))
    = 0.0196, p = fn / Sr the mean contact pressure), so the change of Sr is below
    beta tau / p, and grows with tau."""
    beta = (1 - 2 * 0.49) / (2 * (1 - 0.49))
    effect = []
    for tau in (0.02, 0.1):
        fn, (n, c) = _coupled_and_not(tau)
        assert c.ftx == pytest.approx(tau * c.sr, rel=1e-3)
        d = abs(c.sr / n.sr - 1)
        assert d < beta * tau * n.sr / fn
        effect.append(d)
    assert effect[1] > effect[0]


def test_a_single_precision_solve_meets_its_tolerance_in_double_precision(cap):
    """At tol >= TrescaOptions().single_tol the transforms run in single precision: the returned q,
    with u recomputed in double, has the complementarity error below tol, and its ft agrees
    with the double-precision solve at 1e-9 within that tolerance."""
    from meso_macro.meso.bem import tresca
    from meso_macro.meso.bem.options import TrescaOptions

    s, fn, st0, us = cap
    tol = 1e-5
    assert tol >= TrescaOptions().single_tol
    on = st0.contact
    b = np.zeros((2,) + s.shape)
    b[0] = np.where(on, 0.5 * us, 0.0)
    sol = tresca.solve_tresca(s.ops, b, on, TAU, tol=tol)
    ref = tresca.solve_tresca(s.ops, b, on, TAU, tol=1e-9)
    u = np.stack(s.ops.tangential(sol.q[0], sol.q[1]))
    r = np.where(on, b - u, 0.0)
    c = 1.0 / s.ops.tangential_diag
    err = np.sqrt(np.sum((sol.q - tresca._proj(sol.q + c * r, on, TAU)) ** 2)) / (
        c * np.sqrt(np.sum(b[:, on] ** 2)))
    assert err < tol
    assert sol.q[0].mean() == pytest.approx(ref.q[0].mean(), rel=10 * tol)
