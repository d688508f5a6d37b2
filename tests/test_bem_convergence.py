"""Grid convergence of the boundary-element mesoscale (docs/model.md §6.6): the Richardson
step and the estimated errors (meso_macro.meso.bem.convergence), the band-limited resampling
of a map, the friction rise carried to the limit's slope and plateau, a single Hertz cap on
the grid, and the campaign grid through ``mmc nft`` (nft.bem.extrapolate, nft.bem.pixels
auto).

Scenes are small: a cap on 32-128 pixels, lattices of 64-128 pixels a side.
"""

import re
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_bem_loop import mmc, ok, scene  # noqa: E402

from meso_macro.meso.bem.convergence import (  # noqa: E402
    MIN_SPOTS, REMAINDER, band_fraction, estimate, resample_map, richardson, scale_rise)

# ---------------------------------------------------------------- richardson


@pytest.mark.parametrize("ratio", [2.0, 1.5, 3.0])
def test_richardson_recovers_the_limit_of_a_first_order_sequence_to_rounding(ratio):
    """X(h) = X0 + c h on pixels h and rho h: X(h) + (X(h) - X(rho h)) / (rho - 1) = X0
    exactly (to rounding), elementwise, whatever the sign of c and the ratio rho."""
    X0 = np.array([0.2, 1.0, -3.0, 7.5])
    c = np.array([0.7, -2.0, 5.0, 0.0])
    h = 0.01
    got = richardson(X0 + c * h, X0 + c * ratio * h, ratio=ratio)
    np.testing.assert_allclose(got, X0, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("order", [2.0, 0.5, 1.3])
@pytest.mark.parametrize("ratio", [2.0, 1.5])
def test_richardson_of_order_p_recovers_the_limit_of_an_order_p_sequence(order, ratio):
    """X(h) = X0 + c h^p: X(h) + (X(h) - X(rho h)) / (rho^p - 1) = X0 with order = p; the
    first-order step (the default) does not recover it (p != 1)."""
    X0, c, h = 0.3, 4.0, 0.05
    fine, coarse = X0 + c * h ** order, X0 + c * (ratio * h) ** order
    assert float(richardson(fine, coarse, ratio, order)) == pytest.approx(X0, rel=1e-13)
    assert abs(float(richardson(fine, coarse, ratio)) - X0) > 1e-3 * X0


def test_richardson_keeps_the_fine_value_where_either_is_not_finite():
    """Full contact (inf) on either grid: the fine value itself, no extrapolation."""
    got = richardson([np.inf, 2.0, np.inf], [3.0, np.inf, np.inf])
    np.testing.assert_array_equal(got, [np.inf, 2.0, np.inf])


# ---------------------------------------------------------------- estimate

X0 = np.array([0.12, 0.30, 0.55])
C = np.array([0.8, -0.5, 0.3])
H = 0.05
XH = X0 * (1 + C * H)            # the campaign grid (pixel h)
X2H = X0 * (1 + 2 * C * H)       # a coarser companion (2 h)
XH2 = X0 * (1 + C * H / 2)       # a finer companion (h / 2)


@pytest.mark.parametrize("name", ["sr", "ft_ss"])
def test_estimate_extrapolates_a_first_order_quantity_to_its_limit(name):
    """Coarser companion (ratio 2), extrapolate true: value = X0 (the limit), error =
    REMAINDER (|X_h - X0| / X0)^2, grid_error = |X_h - X0| / X0, every level extrapolated;
    grid and companion recorded as given."""
    e = estimate(name, XH, X2H, 2.0, True)
    np.testing.assert_allclose(e.value, X0, rtol=1e-13)
    np.testing.assert_allclose(e.error, REMAINDER * (np.abs(XH - X0) / X0) ** 2, rtol=1e-10)
    np.testing.assert_allclose(e.grid_error, np.abs(XH - X0) / X0, rtol=1e-10)
    assert e.extrapolated.all()
    np.testing.assert_array_equal(e.grid, XH)
    np.testing.assert_array_equal(e.companion, X2H)
    assert "Richardson" in e.method


@pytest.mark.parametrize("name", ["sr", "ft_ss"])
def test_estimate_without_extrapolation_keeps_the_grid_value_and_its_distance_to_the_limit(name):
    """extrapolate false: value = X_h (the campaign grid's, unchanged bit for bit), error =
    grid_error = |X_h - X0| / X0 (the whole correction), nothing extrapolated."""
    e = estimate(name, XH, X2H, 2.0, False)
    np.testing.assert_array_equal(e.value, XH)
    np.testing.assert_allclose(e.error, np.abs(XH - X0) / X0, rtol=1e-10)
    np.testing.assert_allclose(e.grid_error, e.error, rtol=0)
    assert not e.extrapolated.any()


def test_a_finer_companion_is_the_fine_grid_of_the_pair():
    """ratio 0.5 (companion at h / 2): the limit is still X0, the extrapolated value's error
    is REMAINDER (|X_{h/2} - X0| / X0)^2 (the finer grid's correction), the campaign grid's own
    error |X_h - X0| / X0; without extrapolation the value is X_h with that error."""
    e = estimate("sr", XH, XH2, 0.5, True)
    np.testing.assert_allclose(e.value, X0, rtol=1e-13)
    np.testing.assert_allclose(e.error, REMAINDER * (np.abs(XH2 - X0) / X0) ** 2, rtol=1e-10)
    np.testing.assert_allclose(e.grid_error, np.abs(XH - X0) / X0, rtol=1e-10)
    off = estimate("sr", XH, XH2, 0.5, False)
    np.testing.assert_array_equal(off.value, XH)
    np.testing.assert_allclose(off.error, np.abs(XH - X0) / X0, rtol=1e-10)


@pytest.mark.parametrize("name", ["kn", "kt"])
def test_stiffnesses_are_never_extrapolated(name):
    """kn, kt: with extrapolate the finer grid's value (the campaign grid's with a coarser
    companion, the companion's with a finer one) and the two grids' difference over it as
    error; without, the campaign grid's, error |X_c - X_h| / X_h; never flagged
    extrapolated."""
    e = estimate(name, XH, X2H, 2.0, True)
    np.testing.assert_array_equal(e.value, XH)
    np.testing.assert_allclose(e.error, np.abs(X2H - XH) / XH, rtol=1e-12)
    e = estimate(name, XH, XH2, 0.5, True)
    np.testing.assert_array_equal(e.value, XH2)
    np.testing.assert_allclose(e.error, np.abs(XH - XH2) / XH2, rtol=1e-12)
    for comp, r in ((X2H, 2.0), (XH2, 0.5)):
        e = estimate(name, XH, comp, r, False)
        np.testing.assert_array_equal(e.value, XH)
        np.testing.assert_allclose(e.error, np.abs(comp - XH) / XH, rtol=1e-12)
        assert not e.extrapolated.any()


@pytest.mark.parametrize("extrapolate", [True, False])
@pytest.mark.parametrize("name", ["kn", "kt"])
def test_full_contact_on_both_grids_has_error_zero_and_on_one_grid_nan(name, extrapolate):
    """kn = kt = inf (every pixel touches): inf on both grids, error 0 (nothing to estimate:
    both grids agree exactly); inf on one grid only, NaN (not estimated); finite levels
    alongside keep their finite errors."""
    g = np.array([np.inf, np.inf, 50.0, 40.0])
    c = np.array([np.inf, 80.0, np.inf, 44.0])
    e = estimate(name, g, c, 2.0, extrapolate)
    assert e.error[0] == 0.0 and e.grid_error[0] == 0.0
    assert np.isnan(e.error[1]) and np.isnan(e.error[2])
    assert e.error[3] == pytest.approx(0.1)


@pytest.mark.parametrize("extrapolate", [True, False])
def test_full_contact_sr_one_on_both_grids_has_error_zero(extrapolate):
    """Sr = 1 (and ft = tau) on both grids: the limit is 1, the error 0."""
    for name, v in (("sr", 1.0), ("ft_ss", 0.4)):
        e = estimate(name, [v, 0.2], [v, 0.22], 2.0, extrapolate)
        assert e.value[0] == v and e.error[0] == 0.0 and e.grid_error[0] == 0.0


def test_levels_with_too_few_spots_are_not_extrapolated_and_carry_the_two_grid_difference():
    """spots < MIN_SPOTS: value = the campaign grid's, not flagged extrapolated, error at
    least the whole two-grid difference |X_h - X_2h| / X_h (and at least its distance to the
    limit); levels with MIN_SPOTS or more are extrapolated as usual."""
    sp = [MIN_SPOTS - 1, MIN_SPOTS, 10 * MIN_SPOTS]
    e = estimate("sr", XH, X2H, 2.0, True, spots=sp)
    assert list(e.extrapolated) == [False, True, True]
    assert e.value[0] == XH[0]
    assert e.error[0] >= abs(XH[0] - X2H[0]) / XH[0] * (1 - 1e-12)
    assert e.error[0] >= abs(XH[0] - X0[0]) / X0[0] * (1 - 1e-12)
    np.testing.assert_allclose(e.value[1:], X0[1:], rtol=1e-13)
    np.testing.assert_allclose(e.error[1:], REMAINDER * (np.abs(XH - X0)[1:] / X0[1:]) ** 2,
                               rtol=1e-10)
    off = estimate("sr", XH, X2H, 2.0, False, spots=sp)
    assert off.error[0] >= abs(XH[0] - X2H[0]) / XH[0] * (1 - 1e-12)


def test_an_unknown_quantity_is_refused():
    """estimate() knows sr, ft_ss, kn and kt only."""
    with pytest.raises(ValueError):
        estimate("mu", [1.0], [1.0], 2.0, True)


# ---------------------------------------------------------------- resample_map


@pytest.mark.parametrize("shape, up", [((24, 32), (48, 64)), ((15, 21), (30, 42)),
                                       ((15, 21), (45, 35)), ((16, 17), (33, 40))])
def test_resampling_a_map_finer_and_back_returns_it(shape, up):
    """A random periodic map (even and odd sides) on a finer grid and back: the map to
    1e-12 (a finer grid adds no Fourier coefficient; the Nyquist mode of an even side is
    split in two and folded back); the mean is kept both ways."""
    h = np.random.default_rng(3).standard_normal(shape)
    fine = resample_map(h, up)
    assert fine.shape == up
    assert fine.mean() == pytest.approx(h.mean(), abs=1e-13)
    back = resample_map(fine, shape)
    np.testing.assert_allclose(back, h, rtol=0, atol=1e-12)


def _trig(shape, L=(0.7, 1.3)):
    """A band-limited trigonometric map (modes up to 3 along y, 4 along x) at the pixel
    centres (j + 1/2) L / m of an (my, mx) grid over Ly x Lx."""
    my, mx = shape
    Ly, Lx = L
    y = (np.arange(my) + 0.5) * Ly / my
    x = (np.arange(mx) + 0.5) * Lx / mx
    Y, X = np.meshgrid(y, x, indexing="ij")
    kx, ky = 2 * np.pi / Lx, 2 * np.pi / Ly
    return (0.3 + np.cos(2 * kx * X + 0.4) + 0.5 * np.sin(3 * ky * Y - 1.1)
            + 0.2 * np.cos(4 * kx * X + 1 * ky * Y + 0.7) + 0.1 * np.sin(kx * X - 2 * ky * Y))


@pytest.mark.parametrize("new", [(25, 31), (40, 48), (10, 12), (9, 11), (16, 20)])
def test_a_band_limited_map_resampled_is_the_function_at_the_new_pixel_centres(new):
    """f(x, y) = a sum of Fourier modes below both grids' Nyquist frequency, sampled at the
    centres of a 16 x 20 grid: resampled onto (my, mx) it equals f at (j + 1/2) L / m, finer
    or coarser, even or odd sides, to 1e-12."""
    h = _trig((16, 20))
    np.testing.assert_allclose(resample_map(h, new), _trig(new), rtol=0, atol=1e-12)


def test_a_mode_at_the_coarser_grids_nyquist_frequency_is_folded_into_one_exactly():
    """32 -> 16 pixels along x of f = cos(2 pi 8 x / L + 0.6) (+ a low mode): at the coarse
    grid's Nyquist frequency the two modes +-8 fold into one, and the result is still f at
    the coarse pixel centres (where cos(pi (j + 1/2) + 0.6) = -+sin 0.6)."""
    L = 1.0

    def f(m):
        x = (np.arange(m) + 0.5) * L / m
        return np.tile(np.cos(2 * np.pi * 8 * x / L + 0.6) + 0.4 * np.sin(2 * np.pi * x / L),
                       (6, 1))

    np.testing.assert_allclose(resample_map(f(32), (6, 16)), f(16), rtol=0, atol=1e-12)


def test_band_fraction_of_low_modes_is_zero_and_of_white_noise_three_quarters():
    """band_fraction = the variance above half the Nyquist frequency along either axis:
    ~0 for a map of modes below n/4 only; for white noise (flat spectrum) the fraction of
    wavenumbers with |ky| >= ny/4 or |kx| >= nx/4, 1 - (1/2)^2 = 0.75."""
    assert band_fraction(_trig((64, 64))) < 1e-20
    assert band_fraction(np.zeros((32, 32))) == 0.0
    w = np.random.default_rng(5).standard_normal((128, 128))
    assert band_fraction(w) == pytest.approx(0.75, abs=0.02)
    x = (np.arange(64) + 0.5) / 64
    assert band_fraction(np.tile(np.cos(2 * np.pi * 20 * x), (64, 1))) == pytest.approx(1.0)


# ---------------------------------------------------------------- scale_rise


def _mindlin(u, T, kt):
    """Cattaneo-Mindlin rise ft = T (1 - (1 - u/u*)^(3/2)) for u < u*, T beyond, with
    u* = 3 T / (2 kt): initial slope kt, plateau T."""
    us = 1.5 * T / kt
    return T * (1 - np.clip(1 - u / us, 0.0, None) ** 1.5)


@pytest.mark.parametrize("kt_f, ft_f", [(1.3, 0.9), (0.8, 1.1), (1.0, 1.25), (2.0, 1.0)])
def test_the_carried_rise_has_the_new_initial_slope_and_plateau(kt_f, ft_f):
    """A Mindlin-shaped rise (kt 50 MPa/mm, T 0.2 MPa) on 601 points to 3 u* carried to
    kt_to = f kt, ft_to = g T: its initial slope (the first increment's finite difference)
    is kt_to within 0.5 %, its plateau ft_to, and the whole curve the Mindlin rise of kt_to,
    ft_to (the shape depends on kt u / ft_ss alone) within 1e-3 T."""
    kt, T = 50.0, 0.2
    u = np.linspace(0.0, 3 * 1.5 * T / kt, 601)
    ft = _mindlin(u, T, kt)
    kt_to, ft_to = kt_f * kt, ft_f * T
    out = scale_rise(u, ft, kt, kt_to, T, ft_to)
    assert out[0] == 0.0
    assert (out[1] - out[0]) / (u[1] - u[0]) == pytest.approx(kt_to, rel=5e-3)
    assert out[-1] == pytest.approx(ft_to, rel=1e-12)
    np.testing.assert_allclose(out, _mindlin(u, ft_to, kt_to), rtol=0, atol=1e-3 * T)


def test_an_infinite_or_zero_stiffness_scales_the_rise_only():
    """kt inf (full contact) on either side: the values scaled by ft_to / ft_from, no change
    of the u axis."""
    u = np.linspace(0, 1, 11)
    ft = np.minimum(u, 0.5)
    np.testing.assert_allclose(scale_rise(u, ft, np.inf, np.inf, 0.5, 0.6), 1.2 * ft)
    np.testing.assert_allclose(scale_rise(u, ft, 1.0, 0.0, 0.5, 0.6), 1.2 * ft)


# ---------------------------------------------------------------- one Hertz cap

E, NU, TAU, R_CAP = 1.5, 0.49, 0.4, 5.0
L_CELL = 1.0
A_HERTZ = L_CELL / 8                      # contact radius: 8 px per radius on 64 px
FN_HERTZ = 4 * E / (1 - NU ** 2) * A_HERTZ ** 3 / (3 * R_CAP) / L_CELL ** 2
SR_HERTZ = np.pi * A_HERTZ ** 2 / L_CELL ** 2
OFFSETS = np.random.default_rng(0).random((8, 2))     # of the cap centre, in fine pixels


def _cap_solution(n, off, stiffness=False):
    """A paraboloid -r^2/(2R) on an n^2 periodic cell of side 1 centred at (L/2, L/2) + off
    (mm), pressed to Hertz's load for a = L/8: ``(Sr, kt per cap or None)``."""
    from meso_macro.meso.bem import BemSurface, solve_normal, stick_stiffness

    dx = L_CELL / n
    c = (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(c, c)
    x0, y0 = L_CELL / 2 + off[0], L_CELL / 2 + off[1]
    s = BemSurface(-((X - x0) ** 2 + (Y - y0) ** 2) / (2 * R_CAP), dx, dx, E, NU, TAU)
    ns = solve_normal(s, FN_HERTZ, 1e-10)
    kt = stick_stiffness(s, ns.pressure, 1e-10) * s.area if stiffness else None
    return ns.sr, kt


@pytest.fixture(scope="module")
def hertz_caps():
    """For 4, 8 and 16 pixels per radius (n = 32, 64, 128): Sr of the cap on n and on n/2
    pixels at every offset (the same physical centre on both grids, offsets in pixels of
    n), and the full-stick kt per cap on n at 8 and 16."""
    pairs, kt = {}, {}
    for ppr in (4, 8, 16):
        n = int(round(L_CELL / A_HERTZ)) * ppr
        res = [_cap_solution(n, o * L_CELL / n, stiffness=ppr > 4) for o in OFFSETS]
        coarse = np.array([_cap_solution(n // 2, o * L_CELL / n)[0] for o in OFFSETS])
        pairs[ppr] = (np.array([r[0] for r in res]), coarse)
        if ppr > 4:
            kt[ppr] = np.array([r[1] for r in res])
    return pairs, kt


def test_one_hertz_caps_extrapolated_contact_radius_is_within_one_percent_at_8_px(hertz_caps):
    """Hertz: P = 4 E* a^3 / (3 R) gives the contact radius a (L/8 here).  One cap's grid
    error depends on where its edge falls between the pixels; over 8 random sub-pixel
    offsets of the centre the mean of a0 = sqrt(Sr0 Aa / pi), Sr0 = richardson of the grid
    at n and n/2 pixels per radius, is within 1 % of a at 8 pixels per radius (measured:
    -0.40 % at 8, -1.3 % at 4, -0.19 % at 16; single offsets -2.3 to +1.7 % at 8; the raw
    grid's mean Sr is +3.2 % at 8)."""
    pairs, _ = hertz_caps
    for ppr, tol in ((8, 0.01), (16, 0.01), (4, 0.03)):
        fine, coarse = pairs[ppr]
        a0 = np.sqrt(richardson(fine, coarse) * L_CELL ** 2 / np.pi)
        assert abs(a0.mean() / A_HERTZ - 1) < tol, (ppr, a0.mean() / A_HERTZ - 1)
    fine, _ = pairs[8]
    assert fine.mean() / SR_HERTZ - 1 > 0.02        # the raw grid is off (first order)


def test_the_estimated_grid_error_brackets_the_true_one_within_a_factor_3(hertz_caps):
    """The estimated relative error of the raw Sr (mean over the offsets of
    estimate(...).grid_error, the raw value's distance to its own Richardson limit) against
    the true error of the raw mean Sr against Hertz's pi a^2 / Aa: their ratio within
    [1/3, 3] at 4, 8 and 16 pixels per radius (measured 1.61, 1.28, 1.29); and the raw error
    falls with the pixels (first order: about halves per doubling)."""
    pairs, _ = hertz_caps
    true = {}
    for ppr in (4, 8, 16):
        fine, coarse = pairs[ppr]
        est = np.mean([estimate("sr", [f], [c], 2.0, True).grid_error[0]
                       for f, c in zip(fine, coarse)])
        true[ppr] = abs(fine.mean() / SR_HERTZ - 1)
        assert 1 / 3 <= est / true[ppr] <= 3, (ppr, est, true[ppr])
    assert true[16] < true[8] < true[4] and true[16] < 0.6 * true[8]


def test_one_caps_full_stick_kt_is_mindlins_with_the_cell_term_within_2_percent(hertz_caps):
    """Mindlin: k = 8 G* a per cap (G* = G / (2 - nu)), plus the periodic cell's compliance
    (2 - nu) C / (4 pi G L) (tests/test_bem_tangential.py, LATTICE_C): the BEM's full-stick
    kt Aa within 2 % of it at 8 and at 16 pixels per radius, for every offset, its mean
    within 1 % (measured: -0.60 % at 8, -0.71 % at 16; single offsets -1.5 to -0.2 %)."""
    from meso_macro.meso.bem.influence import LATTICE_C

    _, kt = hertz_caps
    G = E / (2 * (1 + NU))
    k_cap = 1.0 / (1.0 / (8 * G / (2 - NU) * A_HERTZ)
                   + (2 - NU) * LATTICE_C / (4 * np.pi * G * L_CELL))
    for ppr in (8, 16):
        np.testing.assert_allclose(kt[ppr], k_cap, rtol=0.02, err_msg=str(ppr))
        assert abs(kt[ppr].mean() / k_cap - 1) < 0.01


# ---------------------------------------------------------------- nft.bem.extrapolate

#: 16 x 16 caps on 0.16 mm (the paper's density), 128 px (1.25 um): about 30 contact spots at
#: 0.02 MPa (fewer than MIN_SPOTS: not extrapolated) and 100 at 0.15 MPa (extrapolated).
LATTICE = {"surface": {"n": 16, "side": 0.16, "rz": 0.02, "beta": 0.01},
           "nft": {"fn": [0.02, 0.15], "n_u": 5, "bem": {"pixels": 128, "tol": 1e-4}}}


@pytest.fixture(scope="module")
def extrapolation(tmp_path_factory):
    """The LATTICE scene run with nft.bem.extrapolate false and true: the two folders."""
    out = {}
    for ext in (False, True):
        d = tmp_path_factory.mktemp(f"extrap_{ext}")
        nft = dict(LATTICE["nft"], bem=dict(LATTICE["nft"]["bem"], extrapolate=ext))
        cfg = scene(d, surface=LATTICE["surface"], nft=nft)
        ok("nft", cfg, "-o", d / "nft.h5", "-q")
        out[ext] = d
    return out


def _read(path):
    with h5py.File(path) as f:
        r = {n: f[n][()] for n in ("u", "fn", "sr", "ft", "kn", "kt", "n_contact")}
        r.update({f"grid/{q}": f[f"bem/grid/{q}"][()] for q in ("sr", "ft_ss", "kn", "kt")})
        r.update({f"comp/{q}": f[f"bem/companion/{q}"][()]
                  for q in ("sr", "ft_ss", "kn", "kt")})
        r["radius_px"] = f["bem/radius_px"][()]
        r["attrs"] = dict(f["bem"].attrs)
    return r


def test_without_extrapolation_the_campaign_reports_the_grid_values_bit_for_bit(extrapolation):
    """nft.bem.extrapolate false: sr, ft at u_max, kn, kt equal bem/grid/{sr, ft_ss, kn, kt}
    exactly, and the whole curves equal a direct run_levels on the same surface
    (realization 0 on nft.bem.pixels) bit for bit."""
    from meso_macro.config import load_config
    from meso_macro.stages._bem import bem_surface, run_levels

    d = extrapolation[False]
    r = _read(d / "nft.h5")
    assert not r["attrs"]["extrapolate"]
    np.testing.assert_array_equal(r["sr"][:, :, -1], r["grid/sr"])
    np.testing.assert_array_equal(r["ft"][:, :, -1], r["grid/ft_ss"])
    np.testing.assert_array_equal(r["kn"], r["grid/kn"])
    np.testing.assert_array_equal(r["kt"], r["grid/kt"])
    cfg = load_config(d / "scene.yaml")
    bs, _ = bem_surface(cfg, 0)
    direct = run_levels(cfg, bs, r["fn"], r["u"])
    for q in ("sr", "ft"):
        np.testing.assert_array_equal(r[q][:, 0], direct[q], err_msg=q)
    for q in ("kn", "kt"):
        np.testing.assert_array_equal(r[q][:, 0], direct[q], err_msg=q)


def test_with_extrapolation_the_raw_grid_is_kept_and_sr_is_the_richardson_limit(extrapolation):
    """nft.bem.extrapolate true: bem/grid/* are the same raw values as without (bit for
    bit), and so are bem/companion/*; Sr at u_max is richardson(bem/grid/sr,
    bem/companion/sr) (companion at 2 x the pixel) where the level has at least MIN_SPOTS
    contact spots, and the raw grid's where it has fewer (the scene has one level of each);
    ft at u_max likewise from ft_ss (to 1e-3: the carried rise); kn, kt the grid's (the finer
    of the pair)."""
    from meso_macro.stages._grid_error import spots

    off, on = _read(extrapolation[False] / "nft.h5"), _read(extrapolation[True] / "nft.h5")
    assert on["attrs"]["extrapolate"] and on["attrs"]["companion_ratio"] == 2.0
    for q in ("sr", "ft_ss", "kn", "kt"):
        np.testing.assert_array_equal(on[f"grid/{q}"], off[f"grid/{q}"], err_msg=q)
        np.testing.assert_array_equal(on[f"comp/{q}"], off[f"comp/{q}"], err_msg=q)
    many = spots(on["n_contact"], on["radius_px"]) >= MIN_SPOTS
    assert many.any() and not many.all(), spots(on["n_contact"], on["radius_px"])
    sr0 = np.where(many, richardson(on["grid/sr"], on["comp/sr"]), on["grid/sr"])
    np.testing.assert_allclose(on["sr"][:, :, -1], sr0, rtol=1e-13)
    assert np.all(on["sr"][:, :, -1][many] != on["grid/sr"][many])
    np.testing.assert_array_equal(on["sr"][:, :, -1][~many], on["grid/sr"][~many])
    ft0 = np.where(many, richardson(on["grid/ft_ss"], on["comp/ft_ss"]), on["grid/ft_ss"])
    np.testing.assert_allclose(on["ft"][:, :, -1], ft0, rtol=1e-3)
    np.testing.assert_array_equal(on["kn"], on["grid/kn"])
    np.testing.assert_array_equal(on["kt"], on["grid/kt"])


# ---------------------------------------------------------------- nft.bem.pixels auto

AUTO_NFT = {"fn": [0.05, 0.3], "n_u": 5, "bem": {"pixels": "auto", "tol": 1e-4}}


def _auto_run(tmp_path, sr_tol, env=None):
    """SCENE (8 x 8 caps on 0.08 mm) with nft.bem.pixels auto and nft.bem.sr_tol: the
    result, its stderr lines naming nft.bem.pixels auto, and nft.h5's bem attributes."""
    from click.testing import CliRunner

    from meso_macro.cli import main

    cfg = scene(tmp_path, nft=dict(AUTO_NFT, bem=dict(AUTO_NFT["bem"], sr_tol=sr_tol)))
    res = CliRunner(env=env).invoke(main, ["nft", str(cfg), "-o", str(tmp_path / "nft.h5"),
                                           "-q"])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stderr.splitlines() if "nft.bem.pixels auto:" in ln]
    with h5py.File(tmp_path / "nft.h5") as f:
        attrs = dict(f["bem"].attrs)
    return res, lines, attrs


def _px(line):
    m = re.search(r"(\d+) x (\d+) pixels of ([\d.]+) um", line)
    assert m, line
    return int(m.group(1)), int(m.group(2))


def test_pixels_auto_with_a_generous_tolerance_stops_at_the_first_grid(tmp_path):
    """nft.bem.sr_tol 0.5: one stderr line "nft.bem.pixels auto: 64 x 64 pixels of 1.25 um;
    estimated error ... %; memory ... GB; expected campaign time ..." (the first candidate,
    pixels of at most beta / 2.5, at least 64), and nft.h5 bem attrs pixels = (64, 64) with
    the line itself in pixels_auto."""
    res, lines, attrs = _auto_run(tmp_path, 0.5)
    assert len(lines) == 1, res.stderr
    line = lines[0]
    assert _px(line) == (64, 64)
    assert "estimated error" in line and "%" in line and "<= nft.bem.sr_tol 0.5" in line
    assert re.search(r"memory [\d.e+-]+ GB", line) and "expected campaign time" in line
    assert tuple(attrs["pixels"]) == (64, 64)
    assert attrs["pixels_auto"] in line


def test_pixels_auto_with_a_tighter_tolerance_refines_the_grid(tmp_path):
    """nft.bem.sr_tol 0.06: the 64 px grid's estimated Sr error at 0.05 MPa (8.8 %, the two
    grids' difference: fewer than MIN_SPOTS spots) exceeds it, the 128 px one (4.7 %) meets
    it: the line names 128 x 128 and the campaign ran there."""
    res, lines, attrs = _auto_run(tmp_path, 0.06)
    assert len(lines) == 1, res.stderr
    assert _px(lines[0]) == (128, 128) and "<= nft.bem.sr_tol 0.06" in lines[0]
    err = float(re.search(r"fn = 0.05 MPa ([\d.]+) %", lines[0]).group(1))
    assert err <= 6.0
    assert tuple(attrs["pixels"]) == (128, 128)


def test_pixels_auto_beyond_the_memory_says_it_runs_the_finest_grid_that_fits(tmp_path):
    """sr_tol 1e-3 (unreachable on small grids) with MMC_MEMORY_BYTES between the 128 and
    the 256 px grids' estimate: the search stops at 128 px and the line says the error
    exceeds nft.bem.sr_tol on the finest grid that fits in memory."""
    from meso_macro.meso.bem import grid_bytes

    budget = (grid_bytes(128, 128) + grid_bytes(256, 256)) // 2
    res, lines, attrs = _auto_run(tmp_path, 1e-3, env={"MMC_MEMORY_BYTES": str(budget)})
    assert len(lines) == 1, res.stderr
    assert _px(lines[0]) == (128, 128)
    assert "> nft.bem.sr_tol 0.001" in lines[0] and "finest grid that fits" in lines[0]
    assert tuple(attrs["pixels"]) == (128, 128)


def test_part_with_pixels_auto_exits_2_naming_the_key(tmp_path):
    """mmc nft --part 0,0 with nft.bem.pixels auto: a sweep job cannot choose its own grid:
    exit 2, one line naming nft.bem.pixels, no artifact."""
    cfg = scene(tmp_path, nft=AUTO_NFT)
    res = mmc("nft", cfg, "--part", "0,0", "-o", tmp_path / "p.h5", "-q")
    assert res.exit_code == 2, res.output
    msg = res.output.strip()
    assert "\n" not in msg and "nft.bem.pixels" in msg
    assert not (tmp_path / "p.h5").exists()
