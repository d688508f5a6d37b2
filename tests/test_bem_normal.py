"""The boundary-element mesoscale's normal problem against Hertz on the periodic grid
(docs/model.md §6)."""

import numpy as np
import pytest

from meso_macro.meso.bem import BemSurface, lattice_map, solve_normal, stick_stiffness
from meso_macro.meso.bem.influence import LATTICE_C

E, NU, TAU, R = 1.5, 0.49, 0.4, 5.0


def _cap(n, apx, L=1.0, off=(0.0, 0.0)):
    """A paraboloid h = -r^2/(2R) centred on a pixel of an n^2 periodic cell of side L (moved
    by ``off`` pixels along x and y), loaded so that Hertz's contact radius is ``apx``
    pixels."""
    dx = L / n
    a = apx * dx
    es = E / (1 - NU ** 2)
    P = 4 * es * a ** 3 / (3 * R)
    x = (np.arange(n) - n // 2 - off[0]) * dx
    y = (np.arange(n) - n // 2 - off[1]) * dx
    X, Y = np.meshgrid(x, y)
    return BemSurface(-(X ** 2 + Y ** 2) / (2 * R), dx, dx, E, NU, TAU), X, Y, a, P, es


def _hertz_errors(n, apx):
    s, X, Y, a, P, es = _cap(n, apx)
    ns = solve_normal(s, P / s.area, 1e-12)
    p = ns.pressure
    on = p > 0
    r2 = (X ** 2 + Y ** 2)[on]
    c = np.linalg.lstsq(np.vstack([np.ones(r2.size), r2]).T, p[on] ** 2, rcond=None)[0]
    a_fit = np.sqrt(-c[0] / c[1])
    p0 = 3 * P / (2 * np.pi * a * a)
    ph = p0 * np.sqrt(np.maximum(1 - (X ** 2 + Y ** 2) / a ** 2, 0))
    prof = float(np.sqrt(np.mean((p - ph)[ph > 0] ** 2))) / p0
    delta_h = a * a / R + P * LATTICE_C / (np.pi * es * 1.0)
    return a_fit / a - 1, -ns.d / delta_h - 1, prof, s, ns, a


def test_a_paraboloid_cap_gives_hertz_radius_approach_and_pressure_within_one_percent():
    """Hertz: a = (3PR/(4E*))^(1/3), p = p0 sqrt(1 - r^2/a^2), p0 = 3P/(2 pi a^2), approach
    delta = a^2/R plus the periodic cell's P C / (pi E* L), C = 4 zeta(1/2) beta(1/2):
    a (fit of p^2 linear in r^2), delta and the rms pressure error within 1 % at 16 px/radius."""
    ea, ed, ep, *_ = _hertz_errors(256, 16)
    assert abs(ea) < 0.01
    assert abs(ed) < 0.01
    assert ep < 0.01


def _rms_pressure_error(n, apx, off, tol=1e-8):
    """rms of ``p - p_Hertz`` over Hertz's contact disc, relative to ``p0``, of the cap on
    ``n^2`` pixels with its centre moved by ``off`` pixels."""
    s, X, Y, a, P, es = _cap(n, apx, off=off)
    p = solve_normal(s, P / s.area, tol).pressure
    p0 = 3 * P / (2 * np.pi * a * a)
    ph = p0 * np.sqrt(np.maximum(1 - (X ** 2 + Y ** 2) / a ** 2, 0))
    return float(np.sqrt(np.mean((p - ph)[ph > 0] ** 2))) / p0


def test_the_rms_pressure_error_converges_at_first_order_in_the_pixel_size():
    """The rms error of p against Hertz (a = 1/16 of the cell) at 8, 16, 32 px/radius decays
    as (px)^-m with m = 1 +- 0.15: first order in the pixel size h (docs/model.md §6.6),
    since the error lives in a band of about one pixel at the edge, where the square-root
    profile is off by ~p0 sqrt(h/a), so rms ~ h/a.  Which pixels the edge crosses scatters a
    single cap's error by several per cent from one grid to the next (the pairwise order of
    one centred cap wanders by +-0.15), so the error is averaged over 4 sub-pixel positions
    of the cap's centre, the same fractions of a pixel on every grid; this test's m is
    0.95."""
    offs = np.random.default_rng(0).random((4, 2))
    errs = [np.mean([_rms_pressure_error(16 * apx, apx, o) for o in offs])
            for apx in (8, 16, 32)]
    m = -np.polyfit(np.log([8, 16, 32]), np.log(errs), 1)[0]
    assert abs(m - 1.0) <= 0.15


def test_the_full_stick_tangential_stiffness_of_one_contact_is_mindlins_8_g_star_a():
    """Mindlin (rigid flat on an elastic body): k = 8 G* a, G* = G/(2 - nu), plus the
    periodic cell's compliance (2 - nu) C / (4 pi G L): within 2 % at 16 px/radius."""
    *_, s, ns, a = _hertz_errors(256, 16)
    G = E / (2 * (1 + NU))
    k = stick_stiffness(s, ns.pressure, 1e-10) * s.area
    k_per = 1.0 / (1.0 / (8 * G / (2 - NU) * a) + (2 - NU) * LATTICE_C / (4 * np.pi * G))
    assert k == pytest.approx(k_per, rel=0.02)


def test_the_lattice_map_is_the_maximum_of_the_caps_with_minimum_image_distance():
    """h(x) = max_i (z_i - |x - x_i|^2/(2 beta)), periodic: brute force on a 4-cap lattice."""
    rng = np.random.default_rng(1)
    z = rng.normal(0, 0.003, 4)
    x = np.array([0.1, 0.6, 0.1, 0.6])
    y = np.array([0.1, 0.1, 0.95, 0.6])
    h, dx = lattice_map(z, (x, y), 0.01, 1.0, 64)
    c = (np.arange(64) + 0.5) * dx
    X, Y = np.meshgrid(c, c)
    ddx = (X[None] - x[:, None, None] + 0.5) % 1.0 - 0.5
    ddy = (Y[None] - y[:, None, None] + 0.5) % 1.0 - 0.5
    ref = np.max(z[:, None, None] - (ddx ** 2 + ddy ** 2) / 0.02, axis=0)
    assert float(np.abs(h - ref).max()) < 1e-12


def _pair_stiffness(n, apx, D_over_a, lx_cells=1, two=True):
    """Full-stick kt (N/mm) of one cap, or of two caps a distance ``D_over_a * a`` apart
    along x, in an ``lx_cells L x L`` periodic cell (L = 1 mm, n pixels per L)."""
    dx = 1.0 / n
    a = apx * dx
    x = (np.arange(n * lx_cells) - n * lx_cells // 2) * dx
    y = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, y)
    if two:
        D = D_over_a * a
        h = np.maximum(-((X - D / 2) ** 2 + Y ** 2), -((X + D / 2) ** 2 + Y ** 2)) / (2 * R)
    else:
        h = -(X ** 2 + Y ** 2) / (2 * R)
    s = BemSurface(h, dx, dx, E, NU, TAU)
    P = 4 * E / (1 - NU ** 2) * a ** 3 / (3 * R) * (2 if two else 1)
    ns = solve_normal(s, P / s.area, 1e-10)
    return stick_stiffness(s, ns.pressure, 1e-10) * s.area


def test_two_far_apart_caps_are_stiff_as_the_sum_of_one():
    """Two caps a cell length L apart in a 2L x L cell are the same periodic lattice as one
    cap in L x L: kt(pair) = 2 kt(one) to the solver's tolerance (the rectangular cell's
    kernel, 8 px per radius)."""
    k1 = _pair_stiffness(128, 8, 0.0, 1, two=False)
    k2 = _pair_stiffness(128, 8, 128.0 / 8, 2, two=True)
    assert k2 == pytest.approx(2 * k1, rel=1e-6)


def test_two_close_caps_are_twelve_percent_softer_than_the_sum():
    """Two equal caps 3 a apart (each at its Hertz radius a, 16 px per radius): each one's
    traction displaces the other's contact, kt(pair) / (2 kt(one)) = 0.877 (converged
    reference of this solver at 32 px per radius, 0.8772; 0.8813 at 16 and 0.8686 at 8):
    asserted in [0.86, 0.89]; at 6 a apart the ratio is 0.99-0.995."""
    k1 = _pair_stiffness(256, 16, 0.0, 1, two=False)
    k2 = _pair_stiffness(256, 16, 3.0, 1, two=True)
    assert 0.86 <= k2 / (2 * k1) <= 0.89


def _wavy(n=64, lam=1.0, g=1e-3, E=1.5, nu=0.49, tau=0.4):
    """Westergaard's wavy surface h = g cos(2 pi x / lambda) on n x n pixels, and its full
    contact pressure p* = pi E* g / lambda."""
    from meso_macro.meso.bem import BemSurface

    x = (np.arange(n) + 0.5) * lam / n
    h = np.tile(g * np.cos(2 * np.pi * x / lam), (n, 1))
    return BemSurface(h, lam / n, lam / n, E, nu, tau), np.pi * E / (1 - nu ** 2) * g / lam


def test_beyond_westergaards_full_contact_pressure_the_interface_is_rigid_plastic():
    """A wavy surface h = g cos(2 pi x / lambda) comes into full contact at Westergaard's
    p* = pi E* g / lambda.  At 0.8 p* a gap remains (Sr < 1, finite kn and kt).  At 1.2 p*
    every pixel touches: no gap is left to close and no mean-free displacement can follow
    the flat, so kn = kt = inf, and since a uniform traction costs no elastic energy
    (K_t q = 0) the Tresca problem's unique minimiser for any s_x > 0 is q = tau x
    everywhere: ft = tau Sr = tau exactly (docs/model.md §6.5)."""
    from meso_macro.meso.bem import run_campaign

    s, p_star = _wavy()
    u = [0.0, 1e-5, 1e-4]
    out = run_campaign(s, [0.8 * p_star, 1.2 * p_star], u, 1e-6)
    assert out["sr"][0, -1] < 1.0 and not out["full_contact"][0]
    assert np.isfinite(out["kn"][0]) and np.isfinite(out["kt"][0])
    assert out["full_contact"][1] and np.all(out["sr"][1] == 1.0)
    assert out["kn"][1] == np.inf and out["kt"][1] == np.inf
    assert out["ft"][1, 0] == 0.0
    np.testing.assert_allclose(out["ft"][1, 1:], 0.4, rtol=1e-9)


def test_on_full_contact_a_turn_of_the_flat_turns_the_whole_traction_at_once():
    """From q = tau x on full contact, moving the flat along +y: every point slips, and
    q = tau y uniform satisfies the flow rule (the slip increment b - K_t q = (0, ds) is
    parallel to q because K_t q = 0): the mean traction turns to (0, tau) in one
    increment (rigid-plastic)."""
    from meso_macro.meso.bem.tangential import initial_state, step

    s, p_star = _wavy()
    st = initial_state(s)
    for sx in (0.0, 1e-4, 2e-4):
        r, st = step(s, st, 1.2 * p_star, sx, 0.0, 1e-6)
    r, st = step(s, st, 1.2 * p_star, 2e-4, 1e-4, 1e-6)
    assert abs(r.ftx) < 1e-6 * 0.4
    assert r.fty == pytest.approx(0.4, rel=1e-6)
