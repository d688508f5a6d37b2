"""The estimated errors nft.h5 carries (docs/model.md §6.6) and nft.model auto's judgement of
the stiffnesses (docs/model.md §6.7).

* ``error/{sr, ft_ss, kn, kt}`` (L,): GW's standard error of the realization mean; the BEM's
  grid estimate with that standard error added in quadrature;
* ``auto/gw_vs_bem`` (J, 4): a scene where GW's Sr agrees with the BEM's but its kt does not
  must take the BEM.

Scenes are small: a 10 x 10 GW lattice, an 8 x 8 BEM lattice on 64 pixels, a 256^2 map of
16 paraboloid caps.
"""

import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_bem_loop import ok, scene  # noqa: E402

QUANTITIES = ("sr", "ft_ss", "kn", "kt")

# ---------------------------------------------------------------- GW standard error

GW = {"surface": {"n": 10, "side": 0.1, "rz": 0.02, "beta": 0.01},
      "nft": {"fn": [0.05, 0.15, 0.3], "n_u": 11, "u_max": 0.005, "protocols": False}}


def _gw(tmp_path, K):
    p = tmp_path / f"gw{K}.yaml"
    raw = yaml.safe_load(yaml.safe_dump(GW))
    raw["nft"]["realizations"] = K
    p.write_text(yaml.safe_dump(raw))
    ok("nft", p, "-o", tmp_path / f"gw{K}.h5", "-q")
    return tmp_path / f"gw{K}.h5"


def _values(f):
    """The (L, K) values each error/ dataset is the error of."""
    return {"sr": f["sr"][:, :, -1], "ft_ss": f["ft"][:, :, -1], "kn": f["kn"][()],
            "kt": f["kt"][()]}


def test_gw_errors_are_the_standard_error_of_the_realization_mean(tmp_path):
    """GW with K = 3 realizations: error/q = std_k(x, ddof 1) / sqrt(K) / |mean_k(x)| of
    x = sr(u_max), ft(u_max), kn, kt (L, K), exactly; positive and finite; the method
    attribute names the standard error of K = 3 realizations."""
    with h5py.File(_gw(tmp_path, 3)) as f:
        assert f["seeds"].shape[0] == 3
        vals = _values(f)
        for q in QUANTITIES:
            a = vals[q]
            want = a.std(axis=1, ddof=1) / np.sqrt(3) / np.abs(a.mean(axis=1))
            got = f[f"error/{q}"][()]
            assert got.shape == (len(GW["nft"]["fn"]),)
            np.testing.assert_array_equal(got, want, err_msg=q)
            assert np.all(np.isfinite(got) & (got > 0)), q
            method = f[f"error/{q}"].attrs["method"]
            assert "standard error" in method and "K = 3" in method, method


def test_gw_errors_of_one_realization_are_nan_and_say_so(tmp_path):
    """GW with K = 1: no sampling error can be estimated: error/q all NaN, the method
    attribute says one realization and no error estimated."""
    with h5py.File(_gw(tmp_path, 1)) as f:
        for q in QUANTITIES:
            assert np.all(np.isnan(f[f"error/{q}"][()])), q
            method = f[f"error/{q}"].attrs["method"]
            assert "one realization" in method and "no sampling error" in method, method


def test_standard_error_of_equal_realizations_is_zero_and_of_one_nan():
    """standard_error: equal realizations (inf included: full contact) give 0, a zero mean
    NaN, a single realization NaN."""
    from meso_macro.stages.nft import standard_error

    a = np.array([[1.0, 1.0, 1.0], [np.inf, np.inf, np.inf], [-1.0, 1.0, 0.0],
                  [1.0, 2.0, 3.0]])
    se = standard_error(a)
    assert se[0] == 0.0 and se[1] == 0.0 and np.isnan(se[2])
    assert se[3] == pytest.approx(1.0 / np.sqrt(3) / 2.0)
    assert np.all(np.isnan(standard_error(np.ones((4, 1)))))


def test_bem_errors_add_the_grid_estimate_and_the_standard_error_in_quadrature(tmp_path):
    """BEM with K = 2 realizations: error/q = sqrt(e_grid^2 + se^2), e_grid the grid estimate
    of the realization means of bem/grid/q and bem/companion/q (estimate(), the levels'
    fewest spots), se the standard error of the reported values; the method names both."""
    from meso_macro.meso.bem.convergence import estimate
    from meso_macro.stages._grid_error import spots
    from meso_macro.stages.nft import standard_error

    cfg = scene(tmp_path, nft={"fn": [0.05, 0.3], "realizations": 2, "n_u": 3})
    ok("nft", cfg, "-o", tmp_path / "nft.h5", "-q")
    with h5py.File(tmp_path / "nft.h5") as f:
        vals = _values(f)
        ratio, ext = float(f["bem"].attrs["companion_ratio"]), bool(f["bem"].attrs["extrapolate"])
        sp = spots(f["n_contact"][()], f["bem/radius_px"][()]).min(axis=1)
        for q in QUANTITIES:
            e = estimate(q, f[f"bem/grid/{q}"][()].mean(axis=1),
                         f[f"bem/companion/{q}"][()].mean(axis=1), ratio, ext, sp)
            want = np.sqrt(e.error ** 2 + standard_error(vals[q]) ** 2)
            np.testing.assert_allclose(f[f"error/{q}"][()], want, rtol=1e-12, err_msg=q)
            np.testing.assert_allclose(f[f"bem/grid_error/{q}"][()], e.grid_error,
                                       rtol=1e-12, err_msg=q)
            method = f[f"error/{q}"].attrs["method"]
            assert method.startswith("grid:") and "in quadrature" in method, method


# ---------------------------------------------------------------- auto and kt


def test_decide_takes_the_bem_when_only_kt_disagrees():
    """decide(): Sr, ft and kn ratios 1.0 and a kt ratio 0.7 -> "bem" (|0.7 - 1| > 0.05), and
    worst() names kt; with kt's own tolerance raised to 0.35 (the BEM's estimated error of
    kt) GW is kept; every ratio within the tolerance -> "gw"."""
    from meso_macro.stages._auto import decide, worst

    r = np.array([[1.0, 1.0, 1.0, 0.7], [1.0, 1.0, 1.0, 1.0]])
    assert decide(r, 0.05) == "bem"
    label, ratio, fn, tol = worst(r, 0.05, np.array([0.05, 0.3]))
    assert (label, ratio, fn, tol) == ("kt", 0.7, 0.05, 0.05)
    assert decide(r, np.array([[0.05, 0.05, 0.05, 0.35]] * 2)) == "gw"
    assert decide(np.ones((3, 4)) * 1.04, 0.05) == "gw"
    assert decide(np.array([[1.0, 1.0, np.inf, 1.0]]), 0.05) == "bem"


#: The clustered map: 4 clusters of 4 paraboloid caps (R = 0.02 mm) in a line along x, caps
#: 3 contact radii (12 um) apart, clusters 64 um apart; 256^2 pixels of 0.5 um; at the judged
#: levels each cap's Hertz radius is a = 8 px (4 um) or 1.5^(1/3) a.
DX, A_CAP, R_CAP, N_PX = 0.0005, 0.004, 0.02, 256
E, NU = 1.5, 0.49


def _clusters(path):
    """Write the clustered map (x-major .npy, mm) to ``path``; the first judged level (MPa):
    16 Hertz loads 4 E* a^3 / (3 R) over the cell."""
    rng = np.random.default_rng(0)
    side = N_PX * DX
    centres = []
    for cx in (0.25, 0.75):
        for cy in (0.25, 0.75):
            for i in range(4):
                jit = (0.1 + 0.8 * rng.random(2)) * DX        # no two pixels tie at the top
                centres.append((cx * side + (i - 1.5) * 3 * A_CAP + jit[0], cy * side + jit[1]))
    c = (np.arange(N_PX) + 0.5) * DX
    X, Y = np.meshgrid(c, c)
    h = np.full((N_PX, N_PX), -np.inf)
    for x0, y0 in centres:
        ddx = (X - x0 + side / 2) % side - side / 2
        ddy = (Y - y0 + side / 2) % side - side / 2
        h = np.maximum(h, -(ddx ** 2 + ddy ** 2) / (2 * R_CAP))
    np.save(path, h.T)
    P = 4 * E / (1 - NU ** 2) * A_CAP ** 3 / (3 * R_CAP)
    return len(centres) * P / side ** 2, side


@pytest.fixture(scope="module")
def clustered(tmp_path_factory):
    """mmc nft with nft.model auto on the clustered map: ``(result, nft.h5 path)``."""
    d = tmp_path_factory.mktemp("clusters")
    fn0, side = _clusters(d / "clusters.npy")
    fn = [float(f"{fn0:.4g}"), float(f"{1.5 * fn0:.4g}")]
    cfg = {"surface": {"source": "file", "file": "clusters.npy", "file_lx": side,
                       "file_ly": side, "file_unit": "mm", "detrend": "none", "spikes": 0.0},
           "material": {"E": E, "nu": NU, "tau": 0.4},
           "nft": {"fn": fn, "realizations": 1, "u_max": 0.008, "n_u": 5, "model": "auto",
                   "model_tol": 0.05, "protocols": False, "bem": {"tol": 1e-4}},
           "fit": {"fn_ref": fn[0]}}
    (d / "scene.yaml").write_text(yaml.safe_dump(cfg))
    res = ok("nft", d / "scene.yaml", "-o", d / "nft.h5", "-q")
    return res, d / "nft.h5"


def test_auto_takes_the_bem_where_sr_agrees_but_the_clusters_kt_does_not(clustered):
    """Clusters of caps 3 contact radii apart: GW sums independent Mindlin contacts, the BEM's
    contacts in a cluster share their far field (each neighbour adds about 2a/(pi d) of a
    contact's compliance, along the slide (2 - nu) times more, 4 a / (pi d (2 - nu)), than
    across, 4 (1 - nu) a / (pi d (2 - nu))), so with the caps lined up along +x GW's kt is
    far above the BEM's while Sr (the radii barely change: the neighbours' field is nearly
    uniform over a contact) agrees: |Sr ratio - 1| < 0.05 at both judged levels, |kt ratio
    - 1| > 0.1 and above kn's; auto chooses the BEM and the printed line names kt as the
    worst quantity (measured: Sr 0.973-0.989, kn 1.300-1.365, kt 1.484-1.588)."""
    res, path = clustered
    line = [ln for ln in res.output.splitlines() if "nft.model auto" in ln]
    assert len(line) == 1, res.output
    with h5py.File(path) as f:
        r = f["auto/gw_vs_bem"][()]
        assert f.attrs["model"] == "bem" and f["auto"].attrs["choice"] == "bem"
        assert f["auto"].attrs["worst"] == "kt"
        assert int(f["params"].attrs["N"]) == 16          # one summit per cap
    assert r.shape == (2, 4)
    sr, ft, kn, kt = r.T
    assert np.all(np.abs(sr - 1) < 0.05) and np.all(np.abs(ft - 1) < 0.05), r
    assert np.all(np.abs(kt - 1) > 0.1) and np.all(np.abs(kt - 1) > np.abs(kn - 1)), r
    assert " worst kt " in line[0] and line[0].endswith("-> bem"), line[0]
