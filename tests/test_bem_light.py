"""Light levels on the BEM (docs/model.md §7): the FE's contact edge below min(nft.fn) tested
on the interacting surface, as GW's are on independent asperities."""

import h5py
import numpy as np
import pytest

from test_bem_loop import ok, scene


@pytest.fixture(scope="module")
def light(tmp_path_factory):
    """A BEM NFT of the small lattice with nft.light_contacts 3, its GW twin, and a BEM NFT
    whose configured levels are the light ones; the folder and the three configs."""
    d = tmp_path_factory.mktemp("bemlight")
    nft = {"fn": [0.1, 0.2, 0.3], "n_u": 21, "light_contacts": 3, "protocols": False}
    (d / "bem").mkdir()
    (d / "gw").mkdir()
    cb = scene(d / "bem", nft=nft)
    cg = scene(d / "gw", nft={**nft, "model": "gw"})
    ok("nft", cb, "-o", d / "bem.h5", "-q")
    ok("nft", cg, "-o", d / "gw.h5", "-q")
    with h5py.File(d / "bem.h5") as f:
        fl = [float(x) for x in f["light/fn"][()]]
    (d / "direct").mkdir()
    cd = scene(d / "direct", nft={**nft, "fn": fl, "light_contacts": 0})
    ok("nft", cd, "-o", d / "direct.h5", "-q")
    return d


def test_a_bem_nft_tests_the_light_levels_gw_would_below_its_lowest_level(light):
    """The light levels are GW's (the same realization's summits set the load at which three of
    them touch): nft.h5 light/fn is the same on the BEM and on GW, increasing, below 0.1 MPa,
    at most a factor 2 apart."""
    with h5py.File(light / "bem.h5") as b, h5py.File(light / "gw.h5") as g:
        fb, fg = b["light/fn"][()], g["light/fn"][()]
        assert b.attrs["model"] == "bem"
    assert fb.size >= 2
    np.testing.assert_array_equal(fb, fg)
    assert np.all(np.diff(fb) > 0) and fb[-1] < 0.1
    assert np.all(np.r_[fb[1:], 0.1] / fb <= 2.0 * (1 + 1e-12))


def test_the_bem_light_levels_are_bem_levels_like_the_configured_ones(light):
    """Each light level is a BEM level: its Sr, kn, kt and steady ft equal those of a BEM NFT
    configured at the light levels (the same grid, companion and extrapolation), bit for bit,
    their raw grid values (light/grid/, what the localization's carry reads) those of its
    bem/grid/, and Sr grows with fn."""
    with h5py.File(light / "bem.h5") as b, h5py.File(light / "direct.h5") as d:
        np.testing.assert_array_equal(b["light/sr"][()], d["sr"][:, :, -1])
        for q in ("sr", "ft_ss", "kn", "kt"):
            np.testing.assert_array_equal(b[f"light/grid/{q}"][()], d[f"bem/grid/{q}"][()],
                                          err_msg=q)
        for q in ("kn", "kt", "d"):
            np.testing.assert_array_equal(b[f"light/{q}"][()], d[q][()], err_msg=q)
        np.testing.assert_array_equal(b["light/ft_mean"][()], d["ft_mean"][()])
        sr = b["light/sr"][:, 0]
    assert np.all(np.diff(sr) > 0)


def test_the_fit_of_a_bem_nft_interpolates_through_its_light_levels(light):
    """mmc fit reads light/ of a BEM NFT as table knots: the law's tables (params attributes
    fn_levels, T_levels) start at the lightest light level, with T = tau Sr there."""
    cfg = light / "bem" / "scene.yaml"
    ok("fit", cfg, "--nft", light / "bem.h5", "-o", light / "fit.h5", "-q")
    with h5py.File(light / "fit.h5") as f, h5py.File(light / "bem.h5") as b:
        fn_levels = np.asarray(f["params"].attrs["fn_levels"])
        T_levels = np.asarray(f["params"].attrs["T_levels"])
        fl, srl = b["light/fn"][()], b["light/sr"][:, 0]
    np.testing.assert_allclose(fn_levels[:fl.size], fl, rtol=1e-12)
    np.testing.assert_allclose(T_levels[:fl.size], 0.4 * srl, rtol=1e-9)
