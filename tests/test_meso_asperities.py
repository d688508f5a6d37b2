"""One Hertz/Mindlin asperity against a rigid flat: the closed forms of docs/model.md §1.2."""

import math

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.meso.asperities import AsperityParams, effective_moduli, hertz, slip_onset, totals
from meso_macro.meso.exact import exact_breakpoints, exact_path

E, NU, BETA, TAU, SIDE = 1.5, 0.49, 0.010, 0.4, 1.0


@pytest.fixture
def p():
    return AsperityParams.from_material(E, NU, BETA, TAU, SIDE)


def test_effective_moduli_are_hertz_and_mindlin_combinations():
    """E* = E/(1-nu^2), G = E/(2(1+nu)), G* = G/(2-nu); for E = 1, nu = 0: 1, 1/2, 1/4."""
    assert effective_moduli(1.0, 0.0) == (1.0, 0.5, 0.25)
    es, g, gs = effective_moduli(E, NU)
    assert es == pytest.approx(E / (1 - NU**2), rel=1e-15)
    assert g == pytest.approx(E / (2 * (1 + NU)), rel=1e-15)
    assert gs == pytest.approx(E / (2 * (1 + NU)) / (2 - NU), rel=1e-15)


def test_one_asperity_load_area_and_stiffness_equal_the_closed_forms(p):
    """delta = 2 um: a = sqrt(beta delta), A = pi beta delta, w = 4/3 E* sqrt(beta) delta^1.5,
    k = 8 G* a, and the totals over Aa = 1 mm^2 are w/Aa, A/Aa, 2E*a/Aa, k/Aa."""
    delta = 0.002
    es = E / (1 - NU**2)
    gs = E / (2 * (1 + NU)) / (2 - NU)
    a = math.sqrt(BETA * delta)
    h = hertz(np.array([delta]), p)
    assert h.a[0] == pytest.approx(a, rel=1e-15)
    assert h.A[0] == pytest.approx(math.pi * BETA * delta, rel=1e-15)
    assert h.w[0] == pytest.approx(4 / 3 * es * math.sqrt(BETA) * delta**1.5, rel=1e-14)
    assert h.k[0] == pytest.approx(8 * gs * a, rel=1e-15)
    t = totals(np.array([delta + 0.5]), 0.5, p)
    assert t.fn == pytest.approx(h.w[0] / SIDE**2, rel=1e-12)
    assert t.sr == pytest.approx(h.A[0] / SIDE**2, rel=1e-12)
    assert t.kn == pytest.approx(2 * es * a / SIDE**2, rel=1e-12)
    assert t.kt == pytest.approx(8 * gs * a / SIDE**2, rel=1e-12)
    assert t.n_contact == 1


def test_unit_asperity_has_the_textbook_numbers():
    """E = 1, nu = 0, beta = 1, delta = 1, tau = 1: w = 4/3, A = pi, k = 2, u* = pi/2."""
    q = AsperityParams.from_material(1.0, 0.0, 1.0, 1.0, 1.0)
    h = hertz(np.array([1.0]), q)
    assert (h.w[0], h.A[0], h.k[0]) == pytest.approx((4 / 3, math.pi, 2.0), rel=1e-15)
    assert slip_onset(np.array([1.0]), q)[0] == pytest.approx(math.pi / 2, rel=1e-15)


def test_kn_is_minus_the_derivative_of_fn_with_respect_to_d(p):
    """kn = -dfn/dd, checked by a central difference on a 3-asperity surface."""
    z = np.array([0.004, 0.003, 0.0012])
    d, h = 0.001, 1e-7
    fd = -(totals(z, d + h, p).fn - totals(z, d - h, p).fn) / (2 * h)
    assert totals(z, d, p).kn == pytest.approx(fd, rel=1e-8)


def test_one_asperity_sticks_until_the_slip_onset_then_slides_at_tau_a(p):
    """F(u) = k u for u < u* = tau A / k, then tau A: the exact path's only break is at u*."""
    delta = 0.003
    h = hertz(np.array([delta]), p)
    ustar = TAU * h.A[0] / h.k[0]
    assert slip_onset(np.array([delta]), p)[0] == pytest.approx(ustar, rel=1e-15)
    assert ustar == pytest.approx(math.pi * TAU * math.sqrt(BETA * delta) / (8 * p.G_star))
    u = np.array([0.0, 0.25 * ustar, 0.999 * ustar, ustar, 1.5 * ustar, 10 * ustar])
    ft = exact_path(np.array([delta]), 0.0, u, p).ft
    want = np.minimum(h.k[0] * u, TAU * h.A[0]) / SIDE**2
    np.testing.assert_allclose(ft, want, rtol=1e-14, atol=0)
    ub, fb = exact_breakpoints(np.array([delta]), 0.0, p)
    np.testing.assert_allclose(ub, [0.0, ustar], rtol=1e-15)
    np.testing.assert_allclose(fb, [0.0, TAU * h.A[0] / SIDE**2], rtol=1e-14)


def test_asperity_out_of_contact_carries_nothing(p):
    """delta <= 0: a = A = w = k = 0."""
    h = hertz(np.array([-1e-3, 0.0]), p)
    for arr in h:
        assert np.all(arr == 0.0)
    assert totals(np.array([0.1]), 0.1, p).n_contact == 0


@pytest.mark.parametrize("bad", [dict(nu=0.5), dict(nu=-0.1), dict(E=0.0), dict(beta=-1.0),
                                 dict(tau=float("nan"))])
def test_nonphysical_parameters_are_rejected_as_input_errors(bad):
    """nu must be in [0, 0.5), E, beta > 0, tau >= 0 and finite."""
    kw = dict(E=E, nu=NU, beta=BETA, tau=TAU, side=SIDE)
    kw.update(bad)
    with pytest.raises(InputError):
        AsperityParams.from_material(**kw)
