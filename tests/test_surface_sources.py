"""surface.source self_affine and file: reading, levelling, repairs, bad input (one line,
exit 2), the surface/ group, the lattice round trip through a file, and the four real scans
through the whole loop."""

from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET
from meso_macro.config import resolve
from meso_macro.errors import InputError
from meso_macro.meso import topography
from meso_macro.meso.surface import heights, surface_from_config

TOPO = Path(__file__).resolve().parents[1] / "data" / "topography"
NFT = {"fn": [0.05, 0.1, 0.25], "realizations": 1, "n_u": 21}


def _npy(path, h_yx):
    """Write a (ny, nx) map as SurfaceTopography's npy (x-major: (nx, ny)); no sizes, no unit."""
    np.save(path, np.ascontiguousarray(np.asarray(h_yx).T))
    return path


def _file_cfg(tmp_path, f, **surface):
    s = {"source": "file", "file": str(f), "file_lx": 0.3, "file_ly": 0.3, "file_unit": "mm"}
    s.update(surface)
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump({"surface": s, "nft": NFT}))
    return p


def _rough(n=96, seed=0, side=0.3):
    """A rough periodic test map (short cutoff 4 px: many summits on a small grid)."""
    s = resolve({"surface": {"source": "self_affine", "n": n, "side": side,
                             "short_cutoff": 4 * side / n}})["surface"]
    return topography.synthesize(s, seed, 0).h


def _exit2(tmp_path, cfg, *extra):
    out = tmp_path / "nft.h5"
    r = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(out), "-q", *extra])
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.output
    assert not out.exists()
    return lines[0]


def lattice_as_paraboloids(z, n, m, side, beta):
    """The Gaussian lattice as a height map: every cell of m x m px (m odd) a paraboloid
    z_i - r^2/(2 beta) about the cell centre (its apex on the centre pixel)."""
    dx = side / (n * m)
    c = (np.arange(n * m) % m - (m - 1) / 2) * dx
    X, Y = np.meshgrid(c, c)
    return np.kron(z.reshape(n, n), np.ones((m, m))) - (X ** 2 + Y ** 2) / (2 * beta)


@pytest.mark.parametrize("fmt", ["npy", "asc"])
def test_lattice_round_trip_through_a_file_gives_the_same_nft(tmp_path, fmt):
    """The n x n Gaussian lattice written as a paraboloid height map (npy, read by numpy, or an
    ASCII matrix, read by SurfaceTopography; sizes and unit from the config keys) and read
    back: N summits at the cell centres with z_i exactly and beta_i = beta to round-off, so
    ft, sr, d, mu_ss equal the lattice NFT to 1e-9."""
    n, side = 12, 0.12
    z = heights(0.02, n, 0, 0)
    h = lattice_as_paraboloids(z, n, 3, side, 0.01)
    if fmt == "npy":
        f = _npy(tmp_path / "lattice.npy", h)
    else:                                   # rows along y, columns along x; exact digits
        f = tmp_path / "lattice.asc"
        np.savetxt(f, h, fmt="%.17g")
    cfg = _file_cfg(tmp_path, f, file_lx=side, file_ly=side, detrend="none", spikes=0.0)
    run_stage("nft", cfg, tmp_path / "file.h5")
    lat = tmp_path / "lat.yaml"
    lat.write_text(yaml.safe_dump({"surface": {"n": n, "side": side}, "nft": NFT}))
    run_stage("nft", lat, tmp_path / "lat.h5")
    with h5py.File(tmp_path / "file.h5") as a, h5py.File(tmp_path / "lat.h5") as b:
        assert a["surface/z"].shape == (n * n,)
        assert np.array_equal(np.sort(a["surface/z"][()]), np.sort(z))
        assert np.allclose(a["surface/beta"][()], 0.01, rtol=1e-9)
        assert np.allclose(np.sort(a["surface/x"][()]), np.sort(b["surface/x"][()]), atol=1e-12)
        for k in ("ft", "sr", "d", "mu_ss", "kn", "kt"):
            assert np.allclose(a[k][()], b[k][()], rtol=1e-9, atol=1e-15), k
        assert a["surface/heights"].shape == (3 * n, 3 * n)
        assert a["surface/heights"].attrs["dx"] == pytest.approx(side / (3 * n), rel=1e-14)


def test_surface_group_has_the_fixed_names_units_and_statistics(tmp_path):
    """nft.h5 surface/: heights (ny, nx) mm with dx, dy; x, y, z, beta (N,) mm; m0, m2, m4,
    nayak_alpha and density / mean radius / height std counted and from Nayak; mmc info prints
    them and mmc plot draws the map with its summits, the PSD and the histograms."""
    f = _npy(tmp_path / "rough.npy", _rough(96, 0)[:, :80])
    cfg = _file_cfg(tmp_path, f, file_lx=0.25, file_ly=0.3)
    run_stage("nft", cfg, tmp_path / "nft.h5")
    with h5py.File(tmp_path / "nft.h5") as h:
        g = h["surface"]
        assert g["heights"].shape == (96, 80) and g["heights"].attrs["units"] == "mm"
        assert g["heights"].attrs["dx"] == pytest.approx(0.25 / 80)
        assert g["heights"].attrs["dy"] == pytest.approx(0.3 / 96)
        N = g["z"].shape[0]
        for k in ("x", "y", "z", "beta"):
            assert g[k].shape == (N,) and g[k].attrs["units"] == "mm"
        for k in ("m0", "m2", "m4", "nayak_alpha", "density_counted", "density_nayak",
                  "mean_radius_counted", "mean_radius_nayak", "height_std_counted",
                  "height_std_nayak"):
            assert np.isfinite(g.attrs[k]) and g.attrs[k] > 0, k
        assert g.attrs["density_counted"] == pytest.approx(N / (0.25 * 0.3))
        assert h["params"].attrs["area"] == pytest.approx(0.25 * 0.3)
    r = CliRunner().invoke(main, ["info", str(tmp_path / "nft.h5")])
    assert "McCool/Nayak" in r.output and "Nayak alpha" in r.output
    assert "surface/heights" in r.output
    r = CliRunner().invoke(main, ["plot", str(tmp_path / "nft.h5"), "-d", str(tmp_path / "fig")])
    assert r.exit_code == 0, r.output
    for kind in ("map", "psd", "hist"):
        png = tmp_path / "fig" / f"nft_surface_{kind}.png"
        assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_missing_points_are_never_read_as_height_zero(tmp_path):
    """A NaN pixel in a map of negative heights: read as 0 it would be the highest point and a
    summit.  It is filled (recorded), its value lies within its neighbours' range, and no
    summit's stencil touches it."""
    h = _rough(64, 1) - 1.0                  # every height about -1 mm
    iy, ix = 30, 30
    h[iy, ix] = np.nan
    f = _npy(tmp_path / "hole.npy", h)
    s = resolve({"surface": {"source": "file", "file": str(f), "file_lx": 0.3, "file_ly": 0.3,
                             "file_unit": "mm", "detrend": "none"}})["surface"]
    surf = surface_from_config({"surface": s}, 0)
    hm = surf.heightmap
    assert hm.filled[iy, ix] and hm.filled.sum() == 1
    nb = hm.h[iy - 1:iy + 2, ix - 1:ix + 2].copy()
    nb[1, 1] = np.nan
    assert np.nanmin(nb) <= hm.h[iy, ix] <= np.nanmax(nb) < -0.5
    assert any("1 missing points" in r for r in hm.repairs)
    near = (np.abs(surf.y / hm.dy - 0.5 - iy) <= 1.01) & (np.abs(surf.x / hm.dx - 0.5 - ix) <= 1.01)
    assert not near.any()


def test_a_spike_is_treated_as_missing_and_recorded(tmp_path):
    """One pixel 1000 sigma high is a spike: marked, filled, one repair line, no summit on it."""
    h = _rough(64, 2)
    h[20, 40] = 1000 * h.std()
    f = _npy(tmp_path / "spike.npy", h)
    s = resolve({"surface": {"source": "file", "file": str(f), "file_lx": 0.3, "file_ly": 0.3,
                             "file_unit": "mm"}})["surface"]
    surf = surface_from_config({"surface": s}, 0)
    assert surf.heightmap.filled[20, 40]
    assert any(r.startswith("1 spikes") for r in surf.heightmap.repairs)
    assert surf.z.max() < 10 * h[np.isfinite(h)].std()


def test_a_tilted_scan_is_levelled_and_says_so(tmp_path):
    """A map plus a plane of slope 0.1 (>> its roughness): plane levelling gives the summits of
    the untilted map (plane-levelled) to 1e-12, and the repair line names the trend."""
    h = _rough(64, 3)
    X, Y = np.meshgrid(np.arange(64), np.arange(64))
    base = dict(source="file", file_lx=0.3, file_ly=0.3, file_unit="mm", spikes=0.0)
    out = []
    for name, m in (("flat", h), ("tilt", h + 0.1 * 0.3 / 64 * (X + 0.5 * Y))):
        s = resolve({"surface": dict(base, file=str(_npy(tmp_path / f"{name}.npy", m)))})
        out.append(surface_from_config(s, 0))
    assert out[0].z.size == out[1].z.size
    assert np.allclose(out[0].z, out[1].z, rtol=0, atol=1e-12)
    assert any("plane trend removed" in r for r in out[1].heightmap.repairs)


@pytest.mark.parametrize("case, key", [
    ("unknown", "unknown or unreadable height-map format"),
    ("profile", "1-D profile"),
    ("nosizes", "surface.file_lx"),
    ("nounit", "surface.file_unit"),
    ("missing_file", "no such file"),
    ("refuse", "surface.missing"),
    ("few", "summits"),
    ("realizations", "nft.realizations"),
    ("nofile", "surface.file"),
])
def test_bad_height_map_input_exits_2_with_one_line(tmp_path, case, key):
    """Unknown format, 1-D profile, no sizes, no unit, no file, masked points with
    missing: refuse, too few summits, several realizations of a scan, source file without a
    file: one line naming the key or the problem, exit 2, no artifact."""
    rough = _npy(tmp_path / "rough.npy", _rough(48, 4))
    s = {"source": "file", "file": str(rough), "file_lx": 0.3, "file_ly": 0.3,
         "file_unit": "mm"}
    nft = dict(NFT)
    if case == "unknown":
        (tmp_path / "junk.dat").write_bytes(bytes(range(256)) * 20)
        s["file"] = str(tmp_path / "junk.dat")
    elif case == "profile":
        np.save(tmp_path / "p.npy", np.random.default_rng(0).random(200))
        s["file"] = str(tmp_path / "p.npy")
    elif case == "nosizes":
        del s["file_lx"], s["file_ly"]
    elif case == "nounit":
        del s["file_unit"]
    elif case == "missing_file":
        s["file"] = str(tmp_path / "absent.x3p")
    elif case == "refuse":
        h = _rough(48, 4)
        h[5, 5] = np.nan
        s.update(file=str(_npy(tmp_path / "m.npy", h)), missing="refuse")
    elif case == "few":
        X, Y = np.meshgrid(np.arange(32), np.arange(32))
        s["file"] = str(_npy(tmp_path / "dome.npy", -((X - 16.0) ** 2 + (Y - 16.0) ** 2)))
    elif case == "realizations":
        nft["realizations"] = 3
    elif case == "nofile":
        del s["file"]
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml.safe_dump({"surface": s, "nft": nft}))
    assert key in _exit2(tmp_path, cfg)


def test_a_file_source_has_exactly_one_realization():
    """surface_from_config(cfg, 1) of a file source: InputError (the scan is realization 0)."""
    cfg = resolve({"surface": {"source": "file", "file": "/nonexistent.x3p"}})
    with pytest.raises(InputError, match="one realization"):
        surface_from_config(cfg, 1)


def _mode_psd(h, side, short_cutoff):
    """``(log k, log |FFT h|^2)`` of every Fourier mode with ``1 <= k <= side/short_cutoff - 1``
    (``k = q L/(2 pi)``: inside the self-affine band, clear of the cutoff)."""
    n = h.shape[0]
    k = np.fft.fftfreq(n, 1.0 / n)
    K = np.hypot(*np.meshgrid(k, k, indexing="ij"))
    m = (K >= 1) & (K <= side / short_cutoff - 1)
    return np.log(K[m]), np.log(np.abs(np.fft.fft2(h))[m] ** 2)


def test_self_affine_source_runs_the_nft_with_maps_of_the_requested_spectrum(tmp_path):
    """source self_affine (H = 0.8, rms slope 0.1 requested): K realizations, surface/ of
    realization 0 with a periodic map; an under-resolved cutoff shows in the summary.

    The stored map has the requested rms slope (central differences, periodic) to
    round-off.  Its PSD follows ``C(q) ~ q^(-2-2H)``: the mode-by-mode log-log regression gives
    H within 0.3 of 0.8 (one 64 x 64 map: the estimate's spread over seeds is 0.12, from the
    random amplitudes), and against the same-seed map of H = 0.5, whose random amplitudes are
    the same, ``C_0.8/C_0.5 ~ q^(-0.6)`` exactly (slope -0.6 to 1e-9)."""
    side, lam = 0.3, 4 * 0.3 / 64
    surface = {"source": "self_affine", "n": 64, "side": side, "short_cutoff": lam,
               "hurst": 0.8, "rms_slope": 0.1}
    p = tmp_path / "sa.yaml"
    p.write_text(yaml.safe_dump({"surface": surface, "nft": dict(NFT, realizations=2)}))
    summary = run_stage("nft", p, tmp_path / "sa.h5")
    assert any("under-resolved" in w for w in summary["warnings"])
    with h5py.File(tmp_path / "sa.h5") as h:
        assert h["surface"].attrs["source"] == "self_affine"
        assert h["ft"].shape[1] == 2 and np.all(np.isfinite(h["ft"][()]))
        z = h["surface/heights"][()]
    dx = side / 64
    gx = (np.roll(z, -1, 1) - np.roll(z, 1, 1)) / (2 * dx)
    gy = (np.roll(z, -1, 0) - np.roll(z, 1, 0)) / (2 * dx)
    assert np.sqrt(np.mean(gx ** 2 + gy ** 2)) == pytest.approx(0.1, rel=1e-12)
    logk, logc = _mode_psd(z, side, lam)
    hurst = -(np.polyfit(logk, logc, 1)[0] + 2) / 2
    assert abs(hurst - 0.8) < 0.3, hurst
    half = resolve({"surface": dict(surface, hurst=0.5)})["surface"]
    _, logc_half = _mode_psd(topography.synthesize(half, 0, 0).h, side, lam)
    assert np.polyfit(logk, logc - logc_half, 1)[0] == pytest.approx(-0.6, abs=1e-9)


@pytest.mark.parametrize("name", ["plu-1.plu", "frt-1.frt", "al3d-1.al3d", "x3p-2.x3p"])
def test_real_scans_read_level_and_run_nft_fit_fem_localize(tmp_path, name):
    """Each real instrument file: read with its own sizes and unit, levelled (recorded),
    summits found, then nft -> fit -> fem -> localize on the quick scene (slide 0.5 mm) write
    their artifacts with finite friction."""
    root = Path(__file__).resolve().parents[1]
    scene = yaml.safe_load((root / "configs" / "quick.yaml").read_text())
    scene["surface"].update(source="file", file=str(TOPO / name))
    scene["nft"]["realizations"] = 1
    scene["fem"]["slide"] = 0.5
    scene["localize"]["points"] = {"center": [0.0, 0.0]}
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(scene))
    s = run_stage("nft", cfg, tmp_path / "nft.h5", bars=QUIET)
    assert s["summits"] >= 10 and any("levelled" in r for r in s["repairs"])
    run_stage("fit", cfg, tmp_path / "fit.h5", bars=QUIET, upstream={"nft": tmp_path / "nft.h5"})
    run_stage("fem", cfg, tmp_path / "fem.h5", bars=QUIET, upstream={"fit": tmp_path / "fit.h5"},
              options={"output": tmp_path / "fem.h5", "resume": False})
    run_stage("localize", cfg, tmp_path / "loc.h5", bars=QUIET,
              upstream={"fem": tmp_path / "fem.h5", "nft": tmp_path / "nft.h5"})
    with h5py.File(tmp_path / "loc.h5") as h:
        assert np.all(np.isfinite(h["points/center/ft_meso"][()]))
        assert h["points/center/maps"].shape[1] == s["summits"]


def test_a_relative_surface_file_is_relative_to_the_config_file(tmp_path, monkeypatch):
    """surface.file: scan.npy in sub/c.yaml resolves to sub/scan.npy (absolute, recorded so),
    whatever the working directory; a --set value is relative to the working directory."""
    from meso_macro.config import load_config
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "c.yaml").write_text(yaml.safe_dump({"surface": {"source": "file",
                                                            "file": "scan.npy"}}))
    monkeypatch.chdir(tmp_path)
    assert load_config(sub / "c.yaml")["surface"]["file"] == str((sub / "scan.npy").resolve())
    cfg = load_config(sub / "c.yaml", ["surface.file=other.npy"])
    assert cfg["surface"]["file"] == str((tmp_path / "other.npy").resolve())


def test_the_shipped_measured_plu_config_names_the_scan_in_the_repository():
    """configs/measured-plu.yaml: a file source on ../data/topography/plu-1.plu (relative
    to configs/, inside the repository), one realization, levelled by a plane."""
    from meso_macro.config import load_config
    cfg = load_config(Path(__file__).resolve().parents[1] / "configs" / "measured-plu.yaml")
    s = cfg["surface"]
    assert s["source"] == "file" and Path(s["file"]) == TOPO.resolve() / "plu-1.plu"
    assert Path(s["file"]).is_file()
    assert cfg["nft"]["realizations"] == 1 and s["detrend"] == "plane"


@pytest.mark.parametrize("mode", ["height", "plane", "curvature"])
def test_detrend_is_the_least_squares_polynomial_over_the_valid_points(mode):
    """trend(h, valid, mode) (separable normal equations) equals numpy's lstsq on the design
    matrix of the monomials x^a y^b over the valid points, to 1e-12, with and without holes."""
    rng = np.random.default_rng(0)
    h = rng.standard_normal((30, 40)) + np.outer(np.arange(30), np.arange(40)) * 1e-2
    for valid in (rng.random(h.shape) > 0.3, np.ones(h.shape, bool)):
        t, c = topography.trend(h, valid, mode)
        x = (np.arange(40) + 0.5) / 40 - 0.5
        y = (np.arange(30) + 0.5) / 30 - 0.5
        X, Y = np.meshgrid(x, y)
        cols = [X ** a * Y ** b for a, b in topography.DETREND[mode]]
        ref, *_ = np.linalg.lstsq(np.column_stack([q[valid] for q in cols]), h[valid],
                                  rcond=None)
        assert np.allclose(c, ref, rtol=0, atol=1e-12)
        assert np.allclose(t, sum(k * q for k, q in zip(ref, cols)), atol=1e-12)
