"""The history protocols on the boundary-element mesoscale (docs/model.md §6.3, §7; docs/bem.md):
the BEM surface pressed to each protocol's fn(t) and slid along its 2-D u(t) by the
incremental Tresca solver, written as GW's protocols/{name}/ and read by mmc fit.

Scenes are small: four equal caps 40 um apart (GW is the BEM's sparse limit there, the scene
of tests/test_bem_loop.py), an 8 x 8 lattice on 64 pixels, a 14 x 14 lattice with enough
contact spots to be extrapolated, and one Hertz cap for the closed forms.
"""

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.config import load_config
from meso_macro.fit.memory import TURN_MAX
from meso_macro.meso.protocols import DU, PROTOCOLS, U1, history
from oracles import dataset_units

#: Four equal caps 40 um apart on 0.08 mm at one level (Hertz radius about 6 um).  256
#: pixels at tol 1e-5: the grid's contact fraction is then within 1.4 % of Hertz's at every
#: fn the protocols reach (0.018-0.036 MPa); at 192 pixels or tol 1e-4 it is up to 6 % off
#: at some of them (the spots' edges fall on the pixels alike, so the error does not
#: average).  The increments (7.5 um) are 3-4 slip distances: every point after the first is
#: in full sliding, where GW's spring-sliders and the BEM's Cattaneo-Mindlin contacts agree;
#: within a rise they part (the BEM's kt is 1.5 x GW's there, docs/model.md §6.7).
SPARSE = {"surface": {"n": 2, "side": 0.08, "rz": 0.0, "beta": 0.01},
          "nft": {"fn": [0.03], "realizations": 1, "u_max": 0.03, "n_u": 5, "model": "bem",
                  "light_contacts": 0, "bem": {"pixels": 256, "tol": 1e-5}}}
#: The 8 x 8 lattice of tests/test_bem_loop.py (64 pixels): three levels, a rise the fit
#: resolves.
LATTICE = {"surface": {"n": 8, "side": 0.08, "rz": 0.02, "beta": 0.01},
           "nft": {"fn": [0.05, 0.15, 0.3], "realizations": 1, "u_max": 0.005, "n_u": 21,
                   "model": "bem", "bem": {"pixels": 64, "tol": 1e-4}}}
#: A 14 x 14 lattice (112 pixels): 87-91 contact spots per level, so Sr and ft are
#: extrapolated to zero pixel size (docs/model.md §6.6).
EXTRAPOLATED = {"surface": {"n": 14, "side": 0.14, "rz": 0.02, "beta": 0.01},
                "nft": {"fn": [0.15, 0.3], "realizations": 1, "u_max": 0.005, "n_u": 11,
                        "model": "bem", "bem": {"pixels": 112, "tol": 1e-4}}}


def scene(path, base, **nft):
    """``base`` with ``nft`` keys replaced, written to ``path``."""
    raw = yaml.safe_load(yaml.safe_dump(base))
    raw["nft"].update(nft)
    path.write_text(yaml.safe_dump(raw))
    return path


def ok(*args, bars=None):
    res = CliRunner().invoke(main, [str(a) for a in args], obj=bars)
    assert res.exit_code == 0, res.output
    return res


def nft(folder, base, name="nft.h5", *sets, **keys):
    """``mmc nft`` of ``base`` (updated by ``keys``) into folder/name; its path."""
    cfg = scene(folder / (name + ".yaml"), base, **keys)
    ok("nft", cfg, "-o", folder / name, "-q", *sets)
    return folder / name


@pytest.fixture(scope="module")
def sparse(tmp_path_factory):
    """The BEM and the GW NFT of SPARSE: ``(bem.h5, gw.h5, config path)``."""
    d = tmp_path_factory.mktemp("sparse")
    return (nft(d, SPARSE, "bem.h5"), nft(d, SPARSE, "gw.h5", model="gw"),
            d / "bem.h5.yaml")


@pytest.fixture(scope="module")
def lattice(tmp_path_factory):
    """The BEM NFT of LATTICE: its folder (nft.h5, nft.h5.yaml)."""
    d = tmp_path_factory.mktemp("lattice")
    nft(d, LATTICE)
    return d


def _read(path, name):
    with h5py.File(path) as f:
        return {k: f[f"protocols/{name}/{k}"][()] for k in ("fn", "u", "ft", "ft_mean",
                                                              "sr_mean")}


def test_on_caps_far_apart_the_bem_protocols_reproduce_gw_where_the_contacts_slide(sparse):
    """Four equal caps 40 um apart (GW the BEM's sparse limit): every protocol's ft_mean of
    the BEM is within 2 % of the level's steady stress of GW's at every point, and its
    contact fraction within 2 % of GW's: the reversal, Mindlin's normal steps (ft kept when
    fn rises, clipped when it falls), the falling fn of the ramp.  After the 90 degree turn
    the stiffer BEM contacts (kt 1.5 x GW's, the mean-plane reference of docs/model.md §6.7)
    turn faster: there |ft| is within 2 % of GW's, both turn monotonically toward +y and the
    BEM's direction is at least as far round as GW's."""
    bem, gw, _ = sparse
    with h5py.File(gw) as f:
        ss = f["ft_mean"][0, -1]
    for name in PROTOCOLS:
        b, g = _read(bem, name), _read(gw, name)
        np.testing.assert_array_equal(b["u"], g["u"])
        np.testing.assert_array_equal(b["fn"], g["fn"])
        e = np.linalg.norm(b["ft_mean"][0] - g["ft_mean"][0], axis=1) / ss
        np.testing.assert_allclose(b["sr_mean"], g["sr_mean"], rtol=0.02, err_msg=name)
        turned = b["u"][:, 1] > 0
        assert np.all(e[~turned] <= 0.02), (name, e)
        if name != "turn_90":
            assert not turned.any()
            continue
        mb, mg = (np.linalg.norm(x["ft_mean"][0, turned], axis=1) for x in (b, g))
        np.testing.assert_allclose(mb, mg, rtol=0.02)
        ab, ag = (np.arctan2(x["ft_mean"][0, turned, 1], x["ft_mean"][0, turned, 0])
                  for x in (b, g))
        assert np.all(np.diff(ab) > 0) and np.all(np.diff(ag) > 0)
        assert np.all(ab >= ag) and ab[-1] > np.radians(85)


def test_a_bem_nft_writes_every_protocol_with_gws_shapes_and_the_tables_units(sparse):
    """nft.h5 of nft.model bem holds protocols/{name}/ fn (L, T), u (T, 2), ft (L, K, T, 2),
    ft_mean (L, T, 2), sr_mean (L, T) for all five protocols, each with the shape of the GW
    NFT's of the same scene, and exactly the output table's datasets and units for its
    config; its summary names the protocols."""
    from meso_macro.outputs import expected

    bem, gw, cfg = sparse
    assert dataset_units(bem) == expected("nft", load_config(cfg))
    with h5py.File(bem) as b, h5py.File(gw) as g:
        assert b.attrs["model"] == "bem" and g.attrs["model"] == "gw"
        assert list(b["protocols"]) == sorted(PROTOCOLS)
        for name in PROTOCOLS:
            T = history(name, SPARSE["nft"]["u_max"], SPARSE["nft"]["n_u"])[1].shape[0]
            want = {"fn": (1, T), "u": (T, 2), "ft": (1, 1, T, 2), "ft_mean": (1, T, 2),
                    "sr_mean": (1, T)}
            for k, shape in want.items():
                assert b[f"protocols/{name}/{k}"].shape == shape == \
                    g[f"protocols/{name}/{k}"].shape, (name, k)


def test_the_first_leg_of_every_bem_protocol_is_the_monotone_nft_curve(sparse):
    """Every protocol starts by sliding along +x at fn_l from the pressed contact, as the
    monotone test does: its first-leg points at the NFT's sliding points (u = h, 2h for all
    but fn_ramp_down_partial, whose first leg ends at UP u_max) equal nft.h5 ft there to
    1e-4 of the steady stress (the same solves, warm-started alike), and their component
    along y (the Cerruti cross term of a slide along x) is below 1e-5 of it."""
    bem, _, _ = sparse
    with h5py.File(bem) as f:
        ft, u_nft, ss = f["ft"][0, 0], f["u"][()], f["ft"][0, 0, -1]
        for name in PROTOCOLS:
            p, u = f[f"protocols/{name}/ft"][0, 0], f[f"protocols/{name}/u"][()]
            n = int(np.argmax(np.diff(u[:, 0]) <= 0)) + 1
            lead = [(i, j) for i in range(1, n) for j in range(u_nft.size)
                    if u[i, 1] == 0 and np.isclose(u[i, 0], u_nft[j], rtol=1e-12, atol=0)]
            assert len(lead) >= (2 if name != "fn_ramp_down_partial" else 0), name
            for i, j in lead:
                assert abs(p[i, 0] - ft[j]) <= 1e-4 * ss, (name, i)
            assert np.all(np.abs(p[:n, 1]) < 1e-5 * ss)


def test_extrapolated_bem_protocols_are_carried_to_the_campaigns_values(tmp_path):
    """A lattice with enough contact spots to be extrapolated (nft.bem.extrapolate): the
    campaign grid's steady ft is 5-7 % above the zero-pixel value the campaign reports, and
    the protocols are carried to the latter as the monotone curve is (driven along c u(t),
    scaled by ft_0/ft_h): unload_reload ends at the campaign's steady ft within 0.1 %, its
    first leg lies within 2 % of the steady stress of the carried monotone curve, and
    fn_step_down's end equals the campaign's Sr-scaled sliding at 0.8 fn (tau Sr_0 within
    0.5 % of ft, sr_mean carried by the same Sr_0/Sr_h)."""
    from meso_macro.stages._grid_error import spots

    path = nft(tmp_path, EXTRAPOLATED)
    with h5py.File(path) as f:
        assert np.all(spots(f["n_contact"][()], f["bem/radius_px"][()]) >= 50)
        grid, ss = f["bem/grid/ft_ss"][:, 0], f["ft"][:, 0, -1]
        assert np.all(grid / ss - 1 > 0.03)
        ur = f["protocols/unload_reload/ft_mean"][()]
        np.testing.assert_allclose(ur[:, -1, 0], ss, rtol=1e-3)
        n1 = int(round(U1 * (EXTRAPOLATED["nft"]["n_u"] - 1)))
        lead = ur[:, 1:n1 + 1, 0] - f["ft_mean"][:, 1:n1 + 1]
        assert np.all(np.abs(lead) <= 0.02 * ss[:, None])
        down = f["protocols/fn_step_down/ft_mean"][:, -1, 0]
        sr = f["protocols/fn_step_down/sr_mean"][:, -1]
        np.testing.assert_allclose(down, 0.4 * sr, rtol=5e-3)


def _cap():
    """One paraboloid cap (Hertz radius 8 pixels on 64^2) and its Hertz load: as
    tests/test_bem_tangential.py; ``(surface, fn, u*)`` with GW's slip onset u*."""
    from meso_macro.meso.bem import BemSurface

    E, nu, tau, R, n = 1.5, 0.49, 0.4, 5.0, 64
    dx = 1.0 / n
    a = 8 * dx
    x = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, x)
    s = BemSurface(-(X ** 2 + Y ** 2) / (2 * R), dx, dx, E, nu, tau)
    fn = 4 * E / (1 - nu ** 2) * a ** 3 / (3 * R) / s.area
    return s, fn, np.pi * tau * a / (8 * E / (2 * (1 + nu)) / (2 - nu))


def test_driving_the_protocols_together_equals_driving_each_alone_and_unloads_by_masing():
    """drive_histories shares the protocols' common first leg (solved once): each history's
    ft and sr equal those of driving it alone, bit for bit.  On one Hertz cap slid to
    A = 0.8 u* (partial slip), unload_reload unloads by Masing's rule ft = ft_A - 2 F((A -
    s)/2), reloads by ft = ft_B + 2 F((s - B)/2) back to ft_A and then follows the virgin
    curve F again (memory), F the cap's monotone curve driven on its own; within 0.3 % of
    ft_A."""
    from meso_macro.meso.bem.history import drive_histories

    s, fn, us = _cap()
    tol, n_u = 1e-9, 17
    u_max = 0.8 * us / U1
    hist = {n: (fn * sc, u) for n, (sc, u) in
            ((n, history(n, u_max, n_u)) for n in PROTOCOLS)}
    together, _ = drive_histories(s, hist, tol)
    for n in ("unload_reload", "fn_ramp_down_partial"):
        alone, _ = drive_histories(s, {n: hist[n]}, tol)
        for a, b in zip(alone[n], together[n]):
            np.testing.assert_array_equal(a, b)
    h = u_max / (n_u - 1)
    v = np.arange(0, 2 * n_u - 1) * h / 2
    virgin, _ = drive_histories(s, {"F": (np.full(v.size, fn), np.c_[v, 0 * v])}, tol)
    F = virgin["F"][0][:, 0]
    ft, u = together["unload_reload"][0][:, 0], hist["unload_reload"][1][:, 0]
    back = np.flatnonzero(np.diff(u) < 0)
    iA, iB = back[0], back[-1] + 1
    A, B = u[iA], u[iB]
    assert A == pytest.approx(U1 * u_max) and B == pytest.approx((U1 - DU) * u_max)
    tol_f = 3e-3 * ft[iA]
    s_dn = u[iA:iB + 1]
    np.testing.assert_allclose(ft[iA:iB + 1], ft[iA] - 2 * np.interp((A - s_dn) / 2, v, F),
                               rtol=0, atol=tol_f)
    later = np.arange(u.size) > iB
    up = np.flatnonzero(later & (u <= A * (1 + 1e-9)))
    np.testing.assert_allclose(ft[up], ft[iB] + 2 * np.interp((u[up] - B) / 2, v, F), rtol=0,
                               atol=tol_f)
    past = np.flatnonzero(later & (u > A * (1 + 1e-9)))
    assert past.size and up.size
    np.testing.assert_allclose(ft[past], np.interp(u[past], v, F), rtol=0, atol=tol_f)


@pytest.mark.parametrize("memory", ["auto", "none"])
def test_mmc_fit_on_a_bem_nft_reports_and_writes_each_protocols_error(lattice, tmp_path,
                                                                       memory):
    """mmc fit on a BEM NFT with protocols (fit.memory auto, which resolves to curve for a
    BEM NFT, the iwan elements' law, and none): one printed line per protocol with its worst
    RMS, and fit.h5
    protocols/{name}/rms_rel (L,), finite and non-negative, beside ft_meso (the NFT's
    ft_mean) and ft_macro (L, T, 2); curve's turning factors identified from turn_90 in
    params/turn_levels."""
    cfg = lattice / "nft.h5.yaml"
    res = ok("fit", cfg, "--nft", lattice / "nft.h5", "-o", tmp_path / "fit.h5",
             "--set", f"fit.memory={memory}")
    for name in PROTOCOLS:
        assert sum(f"protocol {name}" in ln and "worst rms" in ln
                   for ln in res.output.splitlines()) == 1, res.output
    with h5py.File(tmp_path / "fit.h5") as f, h5py.File(lattice / "nft.h5") as n:
        assert f["params"].attrs["memory"] == ("iwan" if memory == "auto" else memory)
        assert f["params"].attrs.get("fit_memory") == ("curve" if memory == "auto" else None)
        assert ("turning factors phi" in res.output) == (memory == "auto")
        if memory == "auto":          # curve: its turning factors, one per knot
            phi = f["params"].attrs["turn_levels"]
            assert phi.shape == f["params"].attrs["fn_levels"].shape
            assert np.all((phi >= 0.0) & (phi <= TURN_MAX))
        else:
            assert "turn_levels" not in f["params"].attrs
        for name in PROTOCOLS:
            rms = f[f"protocols/{name}/rms_rel"][()]
            assert rms.shape == (3,) and np.all(np.isfinite(rms)) and np.all(rms >= 0)
            np.testing.assert_array_equal(f[f"protocols/{name}/ft_meso"][()],
                                          n[f"protocols/{name}/ft_mean"][()])
            assert f[f"protocols/{name}/ft_macro"].shape == n[f"protocols/{name}/ft_mean"].shape


def test_a_failing_bem_protocol_step_exits_1_naming_the_protocol_level_and_step(tmp_path,
                                                                              monkeypatch):
    """A protocol increment whose solve still fails after its cut-backs ends mmc nft with
    exit 1 and one line naming the protocol, the level, the realization and the step, and
    leaves no artifact."""
    from meso_macro.errors import NumericalError
    from meso_macro.meso.bem import history as bem_history

    real = bem_history.step

    def step(surface, state, fn, sx, sy, tol, **kw):
        if sy > 0:
            raise NumericalError("tangential BEM solve: stalled (test)")
        return real(surface, state, fn, sx, sy, tol, **kw)

    monkeypatch.setattr(bem_history, "step", step)
    cfg = scene(tmp_path / "c.yaml", LATTICE, fn=[0.05], n_u=5)
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(tmp_path / "n.h5"), "-q"])
    assert res.exit_code == 1, res.output
    line = res.output.strip().splitlines()[-1]
    for part in ("BEM protocol failed at level 0 (fn = 0.05 MPa)", "realization 0",
                 "turn_90 step 3 of 5", "stalled (test)"):
        assert part in line, line
    assert not (tmp_path / "n.h5").exists()


def test_the_progress_bar_of_a_bem_nft_counts_the_protocols_and_ends_full(tmp_path):
    """The bar's total is L K (2 + P) for a BEM NFT with protocols (campaign grid, companion
    and one tick per protocol) and its updates add up to it exactly; L K 2 without them."""
    from meso_macro.testing import Tally

    tally = Tally()
    seen = tally.bars
    for protocols, per in ((True, 2 + len(PROTOCOLS)), (False, 2)):
        cfg = scene(tmp_path / "c.yaml", LATTICE, fn=[0.05, 0.15], n_u=5, protocols=protocols)
        ok("nft", cfg, "-o", tmp_path / f"n{protocols}.h5", "-q", bars=tally)
        bars = [b for b in seen if b.desc == "nft"]
        assert bars[-1].total == 2 * 1 * per and bars[-1].n == bars[-1].total
        assert all(b.n == b.total for b in seen)


def test_a_campaign_merged_from_its_parts_holds_the_whole_campaigns_protocols(tmp_path):
    """mmc nft --part for each (level, realization) runs that pair's protocols; --merge
    assembles them: protocols/{name}/ of the merged artifact equal the one-job campaign's
    within 0.2 % of each dataset's largest value, the solver tolerance (only the warm start
    of each level's first pressing differs)."""
    cfg = scene(tmp_path / "c.yaml", LATTICE, fn=[0.05, 0.2], n_u=5)
    ok("nft", cfg, "-o", tmp_path / "whole.h5", "-q")
    parts = []
    for lv in range(2):
        parts.append(tmp_path / f"p{lv}.h5")
        ok("nft", cfg, "--part", f"{lv},0", "-o", parts[-1], "-q")
    ok("nft", cfg, *[a for p in parts for a in ("--merge", p)], "-o", tmp_path / "m.h5", "-q")
    for name in PROTOCOLS:
        a, b = _read(tmp_path / "whole.h5", name), _read(tmp_path / "m.h5", name)
        for k in a:
            scale = np.max(np.abs(a[k]))
            np.testing.assert_allclose(b[k], a[k], rtol=0, atol=2e-3 * scale,
                                       err_msg=(name, k))
