"""The boundary-element mesoscale's normal problem against Hertz on the periodic grid
(docs/model.md §6)."""

import numpy as np
import pytest

from meso_macro.meso.bem import BemSurface, lattice_map, solve_normal, stick_stiffness
from meso_macro.meso.bem.influence import LATTICE_C

E, NU, TAU, R = 1.5, 0.49, 0.4, 5.0


def _cap(n, apx, L=1.0):
    """A paraboloid h = -r^2/(2R) centred on a pixel of an n^2 periodic cell of side L, loaded
    so that Hertz's contact radius is ``apx`` pixels."""
    dx = L / n
    a = apx * dx
    es = E / (1 - NU ** 2)
    P = 4 * es * a ** 3 / (3 * R)
    x = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, x)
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


def test_the_rms_pressure_error_converges_with_pixels_per_radius_at_order_near_one():
    """The rms error of p against Hertz at 8, 16, 32 px/radius decays as (px)^-m with the
    fitted m in [0.5, 2] (the edge's square-root profile limits the order)."""
    errs = [_hertz_errors(n, apx)[2] for n, apx in ((128, 8), (256, 16), (512, 32))]
    m = -np.polyfit(np.log([8, 16, 32]), np.log(errs), 1)[0]
    assert 0.5 <= m <= 2.0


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
