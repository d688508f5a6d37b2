"""The BEM localization carried to the NFT's zero-pixel values (docs/model.md §6.8): the
level ratios ``r_ft = ft_0,ss / ft_h,ss`` and ``r_sr = Sr_0 / Sr_h`` of an extrapolated NFT
(nft.h5 top level over ``bem/grid/``), interpolated in ``log fn``, multiply the drive's ``ft``
and ``Sr``; without extrapolation the drive is the grid's, bit for bit.

Scene: the lattice of tests/test_bem_loop.py at the same density and pixel, 12 x 12 caps on
0.12 mm (96 pixels: more than 50 contact spots at each level, so that both are extrapolated)
under a one-node FE history at a constant fn equal to an NFT level, slid along the NFT's own
``u`` to ``u_max``.
"""

import h5py
import numpy as np
import pytest

from meso_macro.localization.bem_carry import Carry

FN = 0.15                                           # a level of the scene's nft.fn
TOL = 1e-4                                          # the scene's nft.bem.tol
SURFACE = {"n": 12, "side": 0.12}
NFT = {"fn": [0.15, 0.3], "light_contacts": 0, "protocols": False,
       "bem": {"pixels": 96, "tol": TOL}}


def test_the_carry_is_the_level_ratio_linear_in_log_fn_and_constant_beyond_the_ends():
    """Levels 0.1, 0.4 with ratios 1.10, 1.04 (ft) and 1.2, 1.0 (Sr): at the levels the
    ratios themselves, at fn = 0.2 = sqrt(0.1 * 0.4) their mean (linear in log fn), below
    0.1, out of contact (fn <= 0) and above 0.4 the end values; a level whose grid value is
    0 or infinite (full contact) has ratio 1."""
    c = Carry.of_levels([0.4, 0.1], [1.04, 2.2], [1.0, 2.0], [3.0, 1.2], [3.0, 1.0])
    np.testing.assert_allclose(c.fn, [0.1, 0.4])
    r_ft, r_sr = c.at(np.array([0.1, 0.2, 0.4, 0.01, 0.0, -1.0, 9.0]))
    np.testing.assert_allclose(r_ft, [1.1, 1.07, 1.04, 1.1, 1.1, 1.1, 1.04], rtol=1e-14)
    np.testing.assert_allclose(r_sr, [1.2, 1.1, 1.0, 1.2, 1.2, 1.2, 1.0], rtol=1e-14)
    full = Carry.of_levels([0.1, 0.2], [0.4, 0.4], [0.0, np.inf], [1.0, 1.0], [0.0, 1.0])
    np.testing.assert_array_equal(full.ft, [1.0, 1.0])
    np.testing.assert_array_equal(full.sr, [1.0, 1.0])


def test_below_the_lowest_level_the_carry_is_the_light_levels_ratio(tmp_path):
    """An extrapolated BEM nft.h5 with light levels 0.02, 0.05 below its levels 0.1, 0.2 (two
    realizations): the carry's knots are all four, the light ones ``light/ft_mean`` at
    ``u_max`` over the realization mean of ``light/grid/ft_ss`` (ft) and ``light/sr`` over
    ``light/grid/sr`` of the realization (Sr); between 0.05 and 0.1 linear in log fn.
    Without ``light/grid/`` the lowest configured level's ratio holds below it."""
    from meso_macro.localization.bem_carry import carry_from

    p = tmp_path / "nft.h5"
    with h5py.File(p, "w") as f:
        f["fn"] = [0.1, 0.2]
        f["ft"] = np.broadcast_to(np.array([[1.0, 3.0], [2.0, 6.0]])[:, :, None], (2, 2, 3))
        f["sr"] = np.broadcast_to(np.array([[0.5, 0.6], [0.8, 0.9]])[:, :, None], (2, 2, 3))
        f["bem/grid/ft_ss"] = [[0.8, 2.5], [1.9, 5.0]]
        f["bem/grid/sr"] = [[0.4, 0.5], [0.75, 0.8]]
        f["kt"] = f["bem/grid/kt"] = [[10.0, 20.0], [30.0, 40.0]]
        f["bem"].attrs["extrapolate"] = True
        f["light/fn"] = [0.02, 0.05]
        f["light/ft_mean"] = [[0.0, 0.1, 0.3], [0.0, 0.2, 0.6]]
        f["light/sr"] = [[0.1, 0.2], [0.3, 0.4]]
        f["light/grid/ft_ss"] = [[0.2, 0.4], [0.5, 0.7]]
        f["light/grid/sr"] = [[0.05, 0.1], [0.2, 0.25]]
        f["light/kt"] = f["light/grid/kt"] = [[1.0, 2.0], [3.0, 4.0]]
    with h5py.File(p) as f:
        c = carry_from(f, 1)
    np.testing.assert_allclose(c.fn, [0.02, 0.05, 0.1, 0.2])
    np.testing.assert_allclose(c.ft, [0.3 / 0.3, 0.6 / 0.6, 3.0 / 2.5, 6.0 / 5.0], rtol=1e-14)
    np.testing.assert_allclose(c.sr, [0.2 / 0.1, 0.4 / 0.25, 0.6 / 0.5, 0.9 / 0.8], rtol=1e-14)
    np.testing.assert_allclose(c.u, 1.0 / c.ft, rtol=1e-14)     # kt_0 = kt_h: the slide 1/r_ft
    x = np.sqrt(0.05 * 0.1)
    r_ft, r_sr = c.at(np.array([0.01, x]))
    np.testing.assert_allclose(r_ft, [1.0, 0.5 * (1.0 + 1.2)], rtol=1e-14)
    np.testing.assert_allclose(r_sr, [2.0, 0.5 * (1.6 + 1.2)], rtol=1e-14)
    with h5py.File(p, "a") as f:
        del f["light/grid"]
    with h5py.File(p) as f:
        c = carry_from(f, 1)
    np.testing.assert_allclose(c.fn, [0.1, 0.2])
    np.testing.assert_allclose(c.at(0.02)[0], 1.2, rtol=1e-14)


def _localize(d, cfgp, nft, *sets):
    """``mmc localize --all-nodes`` of a one-node history at FN slid along nft.h5 ``u``."""
    from click.testing import CliRunner
    from conftest import synthetic_fem

    from meso_macro.cli import main
    from meso_macro.config import load_config

    with h5py.File(nft) as f:
        ux = f["u"][()]
    T = ux.size + 1                                       # pressed, then the NFT's slide
    u = np.c_[np.r_[0.0, ux], np.zeros(T)]
    d.mkdir()
    synthetic_fem(d / "fem.h5", np.full((T, 1), FN), u[:, None, :],
                  nodes_xy=np.zeros((1, 2)), plate_x=np.r_[0.0, ux], cfg=load_config(cfgp))
    res = CliRunner().invoke(main, [str(a) for a in (
        "localize", cfgp, "--fem", d / "fem.h5", "--nft", nft, "--all-nodes", "-o",
        d / "loc.h5", "-q", "--set", f"localize.times=[0.0, 1.0, {T - 1}.0]", *sets)])
    assert res.exit_code == 0, res.output
    with h5py.File(d / "loc.h5") as f:
        g, fl = f["points/center"], f["field"]
        out = {k: g[k][()] for k in ("ft_meso", "sr", "carry_ft", "carry_sr", "carry_u", "fn",
                                     "u")}
        out["carried"] = bool(g.attrs["carried"])
        out["field"] = {k: fl[k][()] for k in ("ft_meso", "sr", "carry_ft", "carry_sr",
                                               "carry_u")}
        out["field_carried"] = bool(fl.attrs["carried"])
    return out


@pytest.fixture(scope="module")
def carried(tmp_path_factory):
    """The lattice's NFT (extrapolated, the default) and the localization on it."""
    from test_bem_loop import ok, scene

    d = tmp_path_factory.mktemp("carry")
    cfgp = scene(d, surface=SURFACE, nft=NFT)
    ok("nft", cfgp, "-o", d / "nft.h5", "-q")
    return d, cfgp, _localize(d / "on", cfgp, d / "nft.h5")


def test_at_a_constant_fn_the_carried_curve_is_the_extrapolated_nfts_own(carried):
    """Driven at fn = a level along the NFT's slide, the localized ft_meso is the NFT's
    zero-pixel curve (its top-level ft, ``a ft_h(c u)``, not bem/grid/'s): within 5e-3 of
    ft_ss along the rise (nft.h5's curve interpolates the grid's linearly between its points,
    the drive solves at ``c u`` itself) and within the solver tolerance 1e-4 at u_max; its sr
    is the NFT's Sr to 1e-6.  The carry is the level's: ratio ft_ss / bem/grid/ft_ss, and the
    slide's factor (kt / ft_ss) / (bem/grid/kt / bem/grid/ft_ss) at every step in contact; the
    point and the field are carried, and the field's node equals the point bit for bit."""
    d, _, r = carried
    with h5py.File(d / "nft.h5") as f:
        i = int(np.argmin(np.abs(f["fn"][()] - FN)))
        ft0, fth = float(f["ft"][i, 0, -1]), float(f["bem/grid/ft_ss"][i, 0])
        sr0, srh = float(f["sr"][i, 0, -1]), float(f["bem/grid/sr"][i, 0])
        assert bool(f["bem"].attrs["extrapolate"])
    assert abs(ft0 / fth - 1.0) > 10 * TOL              # the grid is off: the carry matters
    assert r["carried"] and r["field_carried"]
    np.testing.assert_allclose(r["carry_ft"], ft0 / fth, rtol=1e-14)
    np.testing.assert_allclose(r["carry_sr"], sr0 / srh, rtol=1e-14)
    with h5py.File(d / "nft.h5") as f:
        curve, kt0, kth = f["ft"][i, 0, :], float(f["kt"][i, 0]), float(f["bem/grid/kt"][i, 0])
    np.testing.assert_allclose(r["carry_u"], (kt0 / ft0) / (kth / fth), rtol=1e-14)
    dev = np.abs(r["ft_meso"][1:, 0] - curve) / ft0
    assert dev.max() <= 5e-3                   # measured 2.5e-3: nft.h5's curve is linear
    assert dev[-1] <= TOL                      # between its points; 4.9e-5 at u_max
    assert r["sr"][-1] == pytest.approx(sr0, rel=1e-6)
    for k in ("ft_meso", "sr", "carry_ft", "carry_sr", "carry_u"):
        np.testing.assert_array_equal(r["field"][k][:, 0], r[k])


def test_without_extrapolation_the_drive_is_the_grids_bit_for_bit(carried, tmp_path):
    """nft.bem.extrapolate false: points/ and field/ are not carried (attribute carried
    False, carry_ft = carry_sr = carry_u = 1) and ft_meso, sr equal the uncarried drive_bem
    of the same surface and history bit for bit; the carried run's, slid c times as far on
    the grid, are those times the carry in full sliding at u_max (Sr to 1e-6, the sliding
    component of ft to the solver tolerance)."""
    from test_bem_loop import ok

    from meso_macro.config import load_config
    from meso_macro.localization.bem_point import NodeHistory, drive_bem
    from meso_macro.stages._bem import bem_surface

    d, cfgp, on = carried
    ok("nft", cfgp, "--set", "nft.bem.extrapolate=false", "-o", tmp_path / "nft.h5", "-q")
    r = _localize(tmp_path / "off", cfgp, tmp_path / "nft.h5")
    assert not r["carried"] and not r["field_carried"]
    for k in ("carry_ft", "carry_sr", "carry_u"):
        np.testing.assert_array_equal(r[k], 1.0)
        np.testing.assert_array_equal(r["field"][k], 1.0)
    bs = bem_surface(load_config(cfgp), 0)[0]
    run, _ = drive_bem(bs, NodeHistory(r["fn"], r["u"], np.arange(r["fn"].size)), TOL,
                       map_at=(0, 0, 0))
    np.testing.assert_array_equal(r["ft_meso"], run.ft)
    np.testing.assert_array_equal(r["sr"], run.sr)
    assert on["ft_meso"][-1, 0] == pytest.approx(run.ft[-1, 0] * on["carry_ft"][-1],
                                                 rel=TOL)          # measured 5e-5
    np.testing.assert_allclose(on["sr"][-1], run.sr[-1] * on["carry_sr"][-1], rtol=1e-6)


def test_a_carried_traction_step_still_carries_the_fes_ft_and_a_displacement_step_scales(
        carried):
    """drive_bem with a carry r_ft = 0.9, r_sr = 0.95 at every fn (no kt given: the slide
    unscaled), on the scene's surface at fn = 0.15 MPa slid 0.4 um: a displacement drive
    reports exactly 0.9 ft and 0.95 Sr of the uncarried one; a traction drive (every step rigid) to 0.8 of that
    carried ft drives the grid to the target / 0.9 (exactly the uncarried traction drive to
    it, times 0.9) and so reports the target itself to 1e-3 of the carried tau Sr."""
    from meso_macro.config import load_config
    from meso_macro.localization.bem_point import NodeHistory, drive_bem
    from meso_macro.stages._bem import bem_surface

    _, cfgp, _ = carried
    bs = bem_surface(load_config(cfgp), 0)[0]
    carry = Carry.of_levels([0.15, 0.3], [0.9, 0.9], [1.0, 1.0], [0.95, 0.95], [1.0, 1.0])
    n = 5
    fn, idx = np.full(n, FN), np.arange(n)
    u = np.c_[np.linspace(0.0, 4e-4, n), np.zeros(n)]
    grid, _ = drive_bem(bs, NodeHistory(fn, u, idx), TOL, map_at=(0, 0, 0))
    run, _ = drive_bem(bs, NodeHistory(fn, u, idx), TOL, map_at=(0, 0, 0), carry=carry)
    np.testing.assert_array_equal(run.ft, grid.ft * 0.9)
    np.testing.assert_array_equal(run.sr, grid.sr * 0.95)
    target, rigid = 0.8 * run.ft, np.ones(n, bool)
    tr, _ = drive_bem(bs, NodeHistory(fn, u, idx, target, rigid), TOL, map_at=(0, 0, 0),
                      carry=carry)
    raw, _ = drive_bem(bs, NodeHistory(fn, u, idx, target / 0.9, rigid), TOL,
                       map_at=(0, 0, 0))
    assert tr.traction.all() and not tr.capped.any()
    np.testing.assert_array_equal(tr.ft, raw.ft * 0.9)
    tau = load_config(cfgp)["material"]["tau"]
    np.testing.assert_allclose(tr.ft, target, atol=1e-3 * tau * tr.sr.max())
