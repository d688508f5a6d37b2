"""The NFT's light levels below min(nft.fn) and the law's tables through them (docs/model.md §7)."""

import math

import numpy as np
import pytest

from meso_macro.artifacts import atomic_artifact, open_artifact
from meso_macro.config import dump_config, resolve
from meso_macro.fit import FitOptions, identify
from meso_macro.friction.laws import make_law
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.light import LIGHT_RATIO, contact_load, light_levels
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import surface_from_config
from meso_macro.stages import nft as stage
from meso_macro.progress import TqdmBars
from meso_macro.stages._nft_levels import read_nft

SMALL = {"surface": {"n": 30, "rz": 0.02, "side": 0.3},
         "nft": {"fn": [0.05, 0.1, 0.25, 0.3], "realizations": 3, "n_u": 61,
                 "protocols": False, "light_contacts": 5},
         "fit": {"fn_ref": 0.25}}


@pytest.fixture(scope="module")
def light_nft(tmp_path_factory):
    cfg = resolve({k: dict(v) for k, v in SMALL.items()})
    path = tmp_path_factory.mktemp("light") / "nft.h5"
    with atomic_artifact(path, "nft", dump_config(cfg)) as f:
        stage.run(cfg, f, {}, TqdmBars(shown=False))
    return cfg, path


def _gw_T(cfg, fn):
    """Realization mean of ``τ Σ πβ (z_i − d)₊ / Aa`` with ``d`` solved for ``fn`` (§1.2)."""
    out = []
    for k in range(cfg["nft"]["realizations"]):
        s = surface_from_config(cfg, k)
        p = AsperityParams.for_surface(cfg, s)
        d = solve_d(s.z, fn, p)
        out.append(p.tau * math.pi * p.beta * np.sum(np.maximum(s.z - d, 0.0)) / p.area)
    return float(np.mean(out))


def test_contact_load_of_one_asperity_is_hertz_at_the_second_height():
    """n = 1: d = z_(2), fn = (4/3) E* sqrt(β) (z_(1) − z_(2))^{3/2} / Aa (Hertz, §1.2)."""
    p = AsperityParams.from_material(1.5, 0.49, 0.01, 0.4, side=1.0)
    z = np.array([0.001, 0.004, 0.0025, -0.002])
    want = 4.0 / 3.0 * p.E_star * math.sqrt(p.beta) * (0.004 - 0.0025) ** 1.5 / p.area
    assert contact_load(z, p, 1) == pytest.approx(want, rel=1e-12)
    assert contact_load(z, p, 0) == 0.0


def test_light_levels_are_geometric_from_the_median_load_up_to_below_fn_1():
    """fn_min = median load; ratios equal and ≤ LIGHT_RATIO; the next one reaches fn_1."""
    lv = light_levels(0.01, [1e-4, 3e-4, 2e-4])
    assert lv[0] == pytest.approx(2e-4)
    r = np.r_[lv, 0.01]
    ratios = r[1:] / r[:-1]
    np.testing.assert_allclose(ratios, ratios[0], rtol=1e-12)
    assert ratios[0] <= LIGHT_RATIO and lv[-1] < 0.01
    assert light_levels(0.01, [0.006]).size == 0


def test_nft_light_ratio_bounds_the_ratio_of_neighbouring_light_levels(tmp_path):
    """nft.light_ratio 1.41 over the 50-fold span from fn_min = 2e-4 to fn_1 = 0.01: the
    fewest equal ratios ≤ 1.41, m = ceil(ln 50 / ln 1.41) = 12 levels, ratio 50^(1/12) =
    1.3853; the config key reaches the function (schema default 2: 6 levels)."""
    from meso_macro.config import resolve

    lv = light_levels(0.01, [2e-4], 1.41)
    r = np.r_[lv, 0.01]
    np.testing.assert_allclose(r[1:] / r[:-1], 50 ** (1 / 12), rtol=1e-12)
    assert lv.size == 12
    assert light_levels(0.01, [2e-4]).size == 6
    assert resolve({})["nft"]["light_ratio"] == LIGHT_RATIO


def test_light_levels_reproduce_gw_full_sliding_stress_and_the_law_interpolates_it(light_nft):
    """At each light level τ Sr (nft.h5 light/sr) is GW's exact τ Σ πβδ_i/Aa at d(fn); the
    fitted T(fn) is that knot, and halfway (geometrically) between two light levels it is
    within 1.5 % of GW's exact mean, where the power-law extrapolation from fn_1 alone misses
    by more than 5 %."""
    cfg, path = light_nft
    with open_artifact(path, "nft") as f:
        lf = f["light/fn"][()]
        T_l = cfg["material"]["tau"] * f["light/sr"][()].mean(axis=1)
        assert f["light/ft_mean"].shape == (lf.size, cfg["nft"]["n_u"])
        res = identify(read_nft(f, FitOptions.from_section(cfg["fit"])).levels,
                       FitOptions.from_section(cfg["fit"]))
    assert lf.size >= 3 and lf[-1] < cfg["nft"]["fn"][0]
    for x, t in zip(lf, T_l):
        assert t == pytest.approx(_gw_T(cfg, x), rel=1e-9)
    law = make_law("subloading", **res.params)
    np.testing.assert_allclose(law.strength(lf), T_l, rtol=1e-12)
    mid = np.sqrt(lf[1:] * np.r_[lf[2:], cfg["nft"]["fn"][0]])
    exact = np.array([_gw_T(cfg, x) for x in mid])
    assert np.max(np.abs(law.strength(mid) / exact - 1.0)) < 0.015
    res.light = None
    bare = make_law("subloading", **res.params)
    assert np.max(np.abs(bare.strength(mid) / exact - 1.0)) > 0.05


def test_light_levels_leave_the_fit_at_the_configured_levels_unchanged(light_nft):
    """αn, αt(fn_ref), r and T(fn_l) (μ_ss) are the same with and without the light levels:
    the knots only extend the tables below fn_1."""
    cfg, path = light_nft
    opts = FitOptions.from_section(cfg["fit"])
    with open_artifact(path, "nft") as f:
        data = read_nft(f, opts).levels
    with_light = identify(data, opts)
    data.light = None
    without = identify(data, opts)
    for k in ("alpha_n", "alpha_t", "r"):
        assert getattr(with_light, k) == pytest.approx(getattr(without, k), rel=1e-9), k
    np.testing.assert_allclose(with_light.ft_ss_macro, without.ft_ss_macro, rtol=1e-12)
    assert len(with_light.params["fn_levels"]) > len(without.params["fn_levels"])


def test_asperity_memory_below_fn_1_follows_the_gw_curve_between_light_levels(light_nft):
    """memory asperity with the light levels: at fn halfway (geometrically) between two light
    levels the law's monotone curve is within 2 % (RMS over its steady stress) of GW's exact
    realization-mean curve ``Σ min(k_i u, c_i)/Aa`` at d(fn) (§1.6); fitted without them
    (tables extrapolated below fn_1) it misses by more than 5 % somewhere."""
    from meso_macro.fit.identify import macro_curves
    from meso_macro.fit.memory import apply_memory
    from meso_macro.meso.exact import exact_path
    from meso_macro.stages.fit import _meso_heights

    cfg, path = light_nft
    opts = FitOptions.from_section(cfg["fit"])
    fits = []
    with open_artifact(path, "nft") as f:
        for light in (True, False):
            data = read_nft(f, opts).levels
            data.light = data.light if light else None
            fits.append(apply_memory(identify(data, opts), "asperity",
                                     meso=_meso_heights(f, path)))
        lf = np.r_[f["light/fn"][()], cfg["nft"]["fn"][0]]
    u = fits[0].u
    err = np.zeros((2, lf.size - 1))
    for i, x in enumerate(np.sqrt(lf[:-1] * lf[1:])):
        curves = []
        for k in range(cfg["nft"]["realizations"]):
            s = surface_from_config(cfg, k)
            p = AsperityParams.for_surface(cfg, s)
            curves.append(exact_path(s.z, solve_d(s.z, x, p), u, p).ft)
        meso = np.mean(curves, axis=0)
        for j, res in enumerate(fits):
            macro = macro_curves(res.params, [x], u, res.substeps)[0][0]
            err[j, i] = np.sqrt(np.mean((macro - meso) ** 2)) / meso[-1]
    assert err[0].max() < 0.02
    assert err[1].max() > 0.05
