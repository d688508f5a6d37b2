"""The memory of the law on a BEM NFT (``fit.memory: curve``, docs/model.md §7): Masing
elements whose skeleton is the NFT's own mean curve at each level; ``auto`` picks it on a BEM
NFT (docs/accuracy.md, "History protocols on the BEM")."""

import h5py
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from meso_macro.friction.closed_forms import plastic_slip
from meso_macro.friction.driver import drive
from meso_macro.friction.iwan import curve_fractions, fractions, r_nodes
from meso_macro.friction.laws import make_law
from meso_macro.stages.fit import resolve_memory

T, AT, RR = 0.2, 40.0, 400.0


def _nft(tmp_path, model, keys=()):
    with h5py.File(tmp_path / f"{model}.h5", "w") as f:
        f.attrs["model"] = model
        for k in keys:
            f.create_dataset(k, data=np.zeros(1))
    return h5py.File(tmp_path / f"{model}.h5", "r")


def test_auto_resolves_to_curve_on_a_bem_nft_and_to_asperity_on_a_gw_nft(tmp_path):
    """resolve_memory("auto"): ``curve`` for nft.h5 attribute model = bem, ``asperity`` for a
    GW NFT holding d, delta_max and surface/beta, ``none`` for one without; an explicit value
    is kept."""
    with _nft(tmp_path, "bem") as bem:
        assert resolve_memory("auto", bem) == "curve"
        assert resolve_memory("iwan", bem) == "iwan"
    with _nft(tmp_path, "gw", ("d", "delta_max", "surface/beta")) as gw:
        assert resolve_memory("auto", gw) == "asperity"
    with _nft(tmp_path, "gw") as bare:
        assert resolve_memory("auto", bare) == "none"


def test_the_subloading_curve_sampled_at_the_skeleton_nodes_gives_back_its_fractions():
    """A curve sampled exactly at the nodes of the subloading skeleton,
    u_j = T R_j/αt + λ(R_j)/r: its plastic part u_j − T R_j/αt is λ(R_j)/r, so curve_fractions
    equals fractions to round-off."""
    R = r_nodes(16)
    u = np.r_[0.0, T * R / AT + plastic_slip(R) / RR]
    w, f = curve_fractions(u, np.r_[0.0, T * R], T, AT, RR)
    w0, f0 = fractions(T, AT, RR)
    np.testing.assert_allclose(w, w0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(f, f0, rtol=1e-12, atol=1e-15)


def _quadratic(u, a):
    """The skeleton of a uniform distribution of yields on (0, a]: F = T (2v − v²), v = u/a
    (capped at 1), initial stiffness 2T/a."""
    v = np.minimum(np.asarray(u) / a, 1.0)
    return T * (2.0 * v - v * v)


def test_the_element_law_unloads_along_masing_of_the_measured_curve():
    """With the skeleton from a measured curve F (here F = T (2v − v²), v = u/a, αt = 2T/a:
    not a subloading curve) the law's monotone curve is T R_j at its element yields y_j, and
    y_j is F⁻¹(T R_j) = a (1 − sqrt(1 − R_j)) times the first secant over αt, s_1/αt =
    1 − v_1/2 (:func:`~meso_macro.friction.iwan.node_fractions`); unloading from full sliding
    by 2 y_j gives T − 2 F(y_j) (Masing) to that factor (0.3 % of T)."""
    a = 0.004
    at = 2.0 * T / a
    u = np.linspace(0.0, 0.01, 2001)
    w, f = curve_fractions(u, _quadratic(u, a), T, at, RR)
    law = make_law("subloading", alpha_n=50.0, alpha_t=at, tau=0.4, b=1e3, r=RR,
                   sliding="table", fn_levels=[0.1], T_levels=[T], memory="iwan",
                   w_levels=[w], f_levels=[f])
    R = r_nodes(16)[:-1]
    y = (f * T / (w * at))[:-1]
    np.testing.assert_allclose(drive(law, np.r_[0.0, y], fn=0.1).ft[1:, 0], T * R,
                               rtol=1e-12)
    v1 = 1.0 - np.sqrt(1.0 - R[0])
    np.testing.assert_allclose(y, a * (1.0 - np.sqrt(1.0 - R)) * (1.0 - v1 / 2.0),
                               rtol=1e-4)
    back = 0.01 - 2.0 * y
    r = drive(law, np.r_[np.linspace(0.0, 0.01, 101), back], fn=0.1)
    np.testing.assert_allclose(r.ft[101:, 0], T - 2.0 * _quadratic(y, a), rtol=0,
                               atol=3e-3 * T)


def test_a_curve_short_of_T_at_u_max_is_continued_by_the_fitted_tail():
    """A curve ending at g_end = ft_end/T < R_M: the last node yields at
    y_M = T R_M/αt + p_end + (λ(R_M) − λ(g_end))/r, the first (g_1 < R_1 < g_2, between the
    first points) at y_1 = T R_1/αt + p(R_1), the PCHIP of p = u − T g/αt; the element
    yields are the nodes times one factor (:func:`~meso_macro.friction.iwan.node_fractions`),
    so y_M/y_1 is theirs to round-off, and the fractions sum to 1."""
    R = r_nodes(16)
    u = np.linspace(0.0, 0.002, 41)
    ft = T * 0.8 * (1.0 - np.exp(-u / 8e-3))          # initial slope 20 < αt
    w, f = curve_fractions(u, ft, T, AT, RR)
    assert w.sum() == pytest.approx(1.0, abs=1e-14) and f.sum() == pytest.approx(1.0, abs=1e-14)
    assert w[0] > 0 and w[-1] > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        y = f * T / (w * AT)
    g, ge = ft / T, ft[-1] / T
    assert g[1] < R[0] < g[2]
    pe = u[-1] - T * ge / AT
    first = T * R[0] / AT + PchipInterpolator(g, u - T * g / AT)(R[0])
    last = T * R[-1] / AT + pe + (plastic_slip(R[-1]) - plastic_slip(ge)) / RR
    assert y[-1] / y[0] == pytest.approx(last / first, rel=1e-12)


def test_apply_memory_curve_takes_the_nfts_kt_and_follows_its_monotone_curves():
    """A fit of curves F_l = T_l (2v − v²), v = u/a_l (kt_l = 2 T_l/a_l; not subloading
    curves: the fitted law with one r, and iwan on it, miss them by 0.7–1.8 % RMS), then memory
    curve: αt(fn_l) is kt_l exactly and the element law's monotone curves are within 0.1 % RMS
    of T_l of the data (the first-secant factor and the piecewise-linear skeleton between 16
    nodes: 0.02–0.04 %)."""
    from meso_macro.fit import FitOptions, LevelData, identify
    from meso_macro.fit.memory import apply_memory

    fn = np.array([0.05, 0.1, 0.2])
    Tl = 0.4 * (1.0 - np.exp(-6.0 * fn))
    a = np.array([0.004, 0.006, 0.01])
    u = np.linspace(0.0, 0.03, 121)
    ft = np.array([t * (2.0 * np.minimum(u / x, 1.0) - np.minimum(u / x, 1.0) ** 2)
                   for t, x in zip(Tl, a)])
    kt = 2.0 * Tl / a
    data = LevelData(fn, u, ft, kn=np.full(3, 100.0), kt=kt, tau=0.4, T_full=Tl)
    opts = FitOptions(fn_ref=0.1, evolution="cot", substeps=20, steady_window=0.1,
                      sliding="table", stiffness="kt")
    res = apply_memory(identify(data, opts), "curve")
    np.testing.assert_array_equal(res.alpha_t_levels, kt)
    assert res.params["memory"] == "iwan"
    assert np.max(res.rms / Tl) < 1e-3
