"""The summit finder against surfaces with known answers: caps of known radii, paraboloid
lattices (exact curvature), isotropic Gaussian self-affine maps against Nayak/McCool."""

import math

import numpy as np
import pytest

from meso_macro.config import resolve
from meso_macro.meso import summits, topography
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.nft import run_realization, sliding_points
from meso_macro.meso.surface import surface_from_map
from meso_macro.meso.topography import HeightMap

DX, DY = 1.0e-3, 1.5e-3          # mm: anisotropic pixels


def cap_map(radii, heights, centres, shape, dx, dy, base=0.0):
    """Spherical caps h = z - R + sqrt(R^2 - r^2) (clipped at ``base``) on a flat (ny, nx)."""
    ny, nx = shape
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dy)
    h = np.full(shape, base)
    for R, z, (cx, cy) in zip(radii, heights, centres):
        r2 = (X - cx) ** 2 + (Y - cy) ** 2
        cap = np.where(r2 < R * R, z - R + np.sqrt(np.maximum(R * R - r2, 0.0)), base)
        h = np.maximum(h, cap)
    return h


def _caps():
    """12 caps on a 4 x 3 layout, apex on a pixel centre, >= 10 px per footprint radius."""
    rng = np.random.default_rng(3)
    R = 0.05 * (1 + rng.random(12))                 # tip radii 50-100 um
    z = 1e-3 * (3 + 2 * rng.random(12))              # cap heights 3-5 um above the flat
    ix = np.array([40, 120, 200, 280] * 3)
    iy = np.repeat([30, 90, 150], 4)
    centres = list(zip((ix + 0.5) * DX, (iy + 0.5) * DY))
    h = cap_map(R, z, centres, (180, 320), DX, DY)
    foot = np.sqrt(2 * R * z)
    assert np.all(foot / DY >= 10) and np.all(foot / DX >= 10)
    return h, R, z, ix, iy


def test_spherical_caps_give_exactly_their_count_heights_and_radii_within_one_percent():
    """12 caps of radii R_i on a flat: exactly 12 summits (the flat has only ties), at the apex
    pixels, z_i exact, beta_i = 1/kappa_i with |beta_i/R_i - 1| < 1 % at >= 10 px per cap
    radius (central differences: kappa = (1/R)(1 + (dx^2 + dy^2)/(8 R^2) + ...))."""
    h, R, z, ix, iy = _caps()
    sm = summits.find_summits(h, DX, DY)
    assert sm.z.size == 12
    order = np.lexsort((sm.ix, sm.iy))
    assert np.array_equal(sm.ix[order], ix) and np.array_equal(sm.iy[order], iy)
    assert np.allclose(sm.z[order], z, rtol=1e-12)
    assert np.all(np.abs(sm.beta[order] / R - 1) < 0.01)
    assert np.allclose(sm.x[order], (ix + 0.5) * DX) and np.allclose(sm.y[order], (iy + 0.5) * DY)


def test_nft_of_the_cap_surface_equals_the_hertz_mindlin_sum_over_the_caps():
    """NFT of the summit surface vs sum over the caps with their true R_i, z_i:
    fn = (4/3) E* sum sqrt(R_i) delta_i^1.5 / Aa fixes d, then
    ft(u) = sum min(8 G* sqrt(R_i delta_i) u, tau pi R_i delta_i) / Aa; agree within 1 %."""
    h, R, z, _, _ = _caps()
    hm = HeightMap(h, DX, DY, False, np.zeros(h.shape, bool))
    s = resolve({})["surface"]
    surf = surface_from_map(hm, s, 0, 0)
    cfg = resolve({"material": {"E": 1.5, "nu": 0.49, "tau": 0.4}})
    p = AsperityParams.for_surface(cfg, surf)
    assert p.area == pytest.approx(320 * DX * 180 * DY, rel=1e-14)
    fn = np.array([1e-4, 5e-4])
    u = sliding_points(2e-4, 41)
    r = run_realization(surf.z, fn, u, p, "exact")
    for l, f in enumerate(fn):
        # closed form: bisection on d for the caps' own R_i
        lo, hi = z.max() - 1.0, z.max()
        for _ in range(200):
            d = 0.5 * (lo + hi)
            w = 4 / 3 * p.E_star * np.sum(np.sqrt(R) * np.maximum(z - d, 0) ** 1.5) / p.area
            lo, hi = (d, hi) if w > f else (lo, d)
        dl = np.maximum(z - d, 0)
        ft = np.minimum(8 * p.G_star * np.sqrt(R * dl)[None, :] * u[:, None],
                        (p.tau * math.pi * R * dl)[None, :]).sum(axis=1) / p.area
        assert np.allclose(r["ft"][l], ft, rtol=0.01, atol=1e-3 * ft.max())
        assert r["d"][l] == pytest.approx(d, abs=0.01 * dl.max())


def test_paraboloid_caps_give_the_radius_to_round_off():
    """h = z - r^2/(2 beta): the central second difference of a quadratic is exact, so
    beta_i = beta to 1e-9 even at 1 px per cell side (3 x 3 px cells)."""
    n, m, beta = 8, 3, 0.01
    z = np.random.default_rng(0).normal(0, 3e-3, (n, n))
    c = (np.arange(n * m) % m - (m - 1) / 2) * DX
    X, Y = np.meshgrid(c, c)
    h = np.kron(z, np.ones((m, m))) - (X ** 2 + Y ** 2) / (2 * beta)
    sm = summits.find_summits(h, DX, DX, periodic=True)
    assert sm.z.size == n * n
    assert np.allclose(sm.beta, beta, rtol=1e-9)
    assert np.array_equal(sm.z, z.ravel())


def test_ties_border_pixels_and_excluded_stencils_are_not_summits():
    """A flat plateau (ties) has no summit; a maximum on the border of a scan is not one
    (no full stencil) but is one on a periodic map; a stencil touching an excluded point is
    dropped."""
    h = np.zeros((7, 7))
    h[2:4, 2:4] = 1.0                                   # a 2 x 2 plateau: ties
    assert summits.find_summits(h, 1, 1).z.size == 0
    g = np.zeros((7, 7))
    g[0, 3] = 1.0
    assert summits.find_summits(g, 1, 1).z.size == 0
    assert summits.find_summits(g, 1, 1, periodic=True).z.size == 1
    k = np.zeros((7, 7))
    k[3, 3] = 1.0
    ex = np.zeros((7, 7), bool)
    ex[4, 4] = True
    assert summits.find_summits(k, 1, 1).z.size == 1
    assert summits.find_summits(k, 1, 1, exclude=ex).z.size == 0


@pytest.fixture(scope="module")
def gaussian_maps():
    """Two isotropic Gaussian fourier_synthesis maps, 1024^2, short cutoff 16 px, H = 0.8."""
    s = resolve({"surface": {"source": "self_affine", "n": 1024, "side": 1.0,
                             "short_cutoff": 16 / 1024, "hurst": 0.8}})["surface"]
    return [topography.synthesize(s, 7, k) for k in range(2)]


def test_isotropic_gaussian_summits_match_nayak_mccool_within_stated_tolerances(gaussian_maps):
    """Pooled over 2 maps (~1400 summits): counted density vs eta = m4/(6 pi sqrt(3) m2)
    within 6 %, mean curvature vs (8/3) sqrt(m4/pi) within 4 %, summit-height std vs
    sqrt(1 - 0.8968/alpha) sigma within 5 % (profile moments m0 = M0, m2 = M2/2,
    m4 = 3 M4/8; tolerances: the realization spread measured at 1024^2, 16 px)."""
    cnt, curv, std, ref = [], [], [], []
    for hm in gaussian_maps:
        sm = summits.find_summits(hm.h, hm.dx, hm.dy, True)
        nk = summits.nayak(*summits.profile_moments(hm.h, hm.dx, hm.dy, True))
        c = summits.counted(sm, 1.0)
        cnt.append(c["density"] / nk["density"])
        curv.append(c["mean_curvature"] / nk["mean_curvature"])
        std.append(c["height_std"] / nk["height_std"])
    assert abs(np.mean(cnt) - 1) < 0.06
    assert abs(np.mean(curv) - 1) < 0.04
    assert abs(np.mean(std) - 1) < 0.05


def test_profile_moments_convert_from_the_isotropic_moments(gaussian_maps):
    """m2 = M2/2 equals the direction average of the mean square spectral slope
    (<h_x^2> + <h_y^2>)/2 to 1e-6 (an identity), and m4 = 3 M4/8 matches <h_xx^2> and
    <h_yy^2> of an isotropic map within 5 % (isotropy)."""
    hm = gaussian_maps[0]
    m0, m2, m4 = summits.profile_moments(hm.h, hm.dx, hm.dy, True)
    n = hm.h.shape[0]
    q = 2 * np.pi * np.fft.fftfreq(n, hm.dx)
    H = np.fft.fft2(hm.h)
    hx = np.fft.ifft2(1j * q[None, :] * H).real
    hy = np.fft.ifft2(1j * q[:, None] * H).real
    assert m0 == pytest.approx(np.mean(hm.h ** 2), rel=1e-6)
    assert m2 == pytest.approx(0.5 * (np.mean(hx ** 2) + np.mean(hy ** 2)), rel=1e-6)
    hxx = np.fft.ifft2(-(q[None, :] ** 2) * H).real
    hyy = np.fft.ifft2(-(q[:, None] ** 2) * H).real
    assert m4 == pytest.approx(np.mean(hxx ** 2), rel=0.05)
    assert m4 == pytest.approx(np.mean(hyy ** 2), rel=0.05)


def test_an_under_resolved_short_cutoff_is_warned_about():
    """A short cutoff of 4 px (< 16) adds the 'under-resolved' warning to the map; 16 px
    does not."""
    s = resolve({"surface": {"source": "self_affine", "n": 64, "side": 0.1,
                             "short_cutoff": 4 * 0.1 / 64}})["surface"]
    assert any("under-resolved" in w for w in topography.synthesize(s, 0, 0).info["warnings"])
    s["short_cutoff"] = 16 * 0.1 / 64
    assert topography.synthesize(s, 0, 0).info["warnings"] == []


def test_self_affine_map_is_rescaled_exactly_to_sigma_and_reproducible():
    """rms height = Rz/6 to 1e-12 (the synthesis meets it only on average); same (seed, k),
    same map; another k, another map."""
    s = resolve({"surface": {"source": "self_affine", "n": 64, "rz": 0.012}})["surface"]
    a, b, c = (topography.synthesize(s, 0, k) for k in (0, 0, 1))
    assert math.sqrt(np.mean(a.h ** 2)) == pytest.approx(0.002, rel=1e-12)
    assert np.array_equal(a.h, b.h) and not np.array_equal(a.h, c.h)


def test_lowpass_halves_the_amplitude_at_its_wavelength():
    """The Gaussian low-pass has transfer 1/2 at lambda: a periodic sine of wavelength lambda
    comes out at half amplitude (to 1 %: a sampled, truncated kernel), one of 8 lambda nearly
    unchanged."""
    n, dx = 256, 1e-3
    x = (np.arange(n) + 0.5) * dx
    lam = n * dx / 8
    h = np.tile(np.sin(2 * np.pi * x / lam), (n, 1))
    out = summits.lowpass(h, dx, dx, lam, periodic=True)
    assert np.abs(out).max() == pytest.approx(0.5, rel=0.01)
    slow = np.tile(np.sin(2 * np.pi * x / (8 * lam)), (n, 1))
    assert np.abs(summits.lowpass(slow, dx, dx, lam, True)).max() > 0.98
