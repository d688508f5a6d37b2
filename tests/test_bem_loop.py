"""The boundary-element mesoscale through the loop: nft.model bem | auto, the
BEM NFT read by fit, fem and localize, point localization on the BEM surface, bad input, and
a BEM campaign split into sweep jobs.

Scenes are small (an 8 x 8 lattice on 0.08 mm at the paper's density, 64^2 pixels, a few
sliding points) so that each BEM solve takes a fraction of a second.
"""

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.config import load_config
from oracles import dataset_units

ROOT = Path(__file__).resolve().parents[1]

#: 8 x 8 asperities on 0.08 mm (10^4 /mm^2, as the paper), 64 pixels: 1.25 um each.
SCENE = {
    "surface": {"n": 8, "side": 0.08, "rz": 0.02, "beta": 0.01},
    "nft": {"fn": [0.05, 0.15, 0.3], "realizations": 1, "u_max": 0.005, "n_u": 21,
            "model": "bem", "bem": {"pixels": 64, "tol": 1e-4}},
    "fem": {"slide": 0.3, "dt": 0.3, "n_press": 3, "field_every": 0, "xdmf": False,
            "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0}},
    "localize": {"points": {"center": [0.0, 0.0]}},
}


def scene(folder: Path, **sections) -> Path:
    """``SCENE`` with sections updated (nested one level), written as folder/scene.yaml."""
    raw = yaml.safe_load(yaml.safe_dump(SCENE))
    for sec, vals in sections.items():
        raw.setdefault(sec, {}).update(vals)
    p = folder / "scene.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


def mmc(*args):
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res


def ok(*args):
    res = mmc(*args)
    assert res.exit_code == 0, res.output
    return res


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    """nft (bem) -> fit -> fem -> localize (point) on SCENE; the folder."""
    d = tmp_path_factory.mktemp("bemloop")
    cfg = scene(d)
    ok("nft", cfg, "-o", d / "nft.h5", "-q")
    ok("fit", cfg, "--nft", d / "nft.h5", "-o", d / "fit.h5", "-q")
    ok("fem", cfg, "--fit", d / "fit.h5", "-o", d / "fem.h5", "-q")
    ok("localize", cfg, "--fem", d / "fem.h5", "--nft", d / "nft.h5", "-o", d / "loc.h5", "-q")
    return d


def test_a_bem_nft_holds_exactly_the_tables_datasets_and_the_root_attribute_model(loop):
    """nft.h5 of nft.model bem: the output table's datasets for its config, each with its
    units, every listed attribute, root attribute model = "bem"; and the localization on it
    likewise (its pressure and state maps included)."""
    from meso_macro.outputs import expected, expected_attributes

    c = load_config(loop / "scene.yaml")
    for stage, name in (("nft", "nft.h5"), ("localize", "loc.h5")):
        assert dataset_units(loop / name) == expected(stage, c), name
        with h5py.File(loop / name) as f:
            missing = [(g, a) for g, a in expected_attributes(stage, c)
                       if g not in f or a not in f[g].attrs]
            assert not missing, (name, missing)
            assert f.attrs["model"] == "bem"


def test_surface_heights_is_the_very_map_the_bem_solved(loop):
    """surface/heights (ny, nx) with dx, dy equals lattice_map of realization 0 at
    nft.bem.pixels, shifted to zero mean (meso.bem.map_surface), to round-off."""
    from meso_macro.meso import bem
    from meso_macro.meso.surface import surface_from_config

    c = load_config(loop / "scene.yaml")
    s = surface_from_config(c, 0)
    h, dx = bem.lattice_map(s.z, s.xy(), 0.01, 0.08, 64)
    with h5py.File(loop / "nft.h5") as f:
        g = f["surface/heights"]
        assert g.shape == (64, 64) and g.attrs["dx"] == pytest.approx(dx)
        np.testing.assert_allclose(g[()], h - h.mean(), atol=1e-15)


def test_the_bem_nft_slides_to_tau_times_sr_and_its_kt_is_the_initial_slope(loop):
    """Full sliding (Tresca): ft(u_max) = tau Sr(u_max) to the solver tolerance at every
    level (u_max = 10 um is far past the stick limit tau / kt); kt (the stick stiffness of the
    pressed contact) equals the slope ft(u_1) / u_1 of the first increment within 10 % while
    that increment sticks (u_1 = 1 um << tau Sr / kt)."""
    with h5py.File(loop / "nft.h5") as f:
        ft, sr, kt, u = f["ft"][:, 0], f["sr"][:, 0], f["kt"][:, 0], f["u"][()]
    np.testing.assert_allclose(ft[:, -1], 0.4 * sr[:, -1], rtol=1e-3)
    slip_onset = 0.4 * sr[:, -1] / kt
    assert np.all(slip_onset > 2 * u[1])
    np.testing.assert_allclose(ft[:, 1] / u[1], kt, rtol=0.10)


def test_fit_fem_and_localize_run_unchanged_on_the_bem_nft(loop):
    """The loop consumed the BEM artifact: fit identified a law from it (alpha_n = kn(fn_ref)
    lies between the BEM's kn at the levels around fn_ref = 0.25 MPa), the FE slid, and the
    point localization's friction stress never exceeds the Tresca limit tau Sr of the BEM
    surface at its node and points along the slide (+x) at the end (within 2 %: a random
    map slid along x carries a small mean traction across it)."""
    with h5py.File(loop / "nft.h5") as f:
        kn = f["kn"][:, 0]
    with h5py.File(loop / "fit.h5") as f:
        an = f["params"].attrs["alpha_n"]
        assert kn[1] <= an <= kn[2] and f["params"].attrs["alpha_t"] > 0
    with h5py.File(loop / "fem.h5") as f:
        assert abs(f["force"][-1, 0]) > 0
    with h5py.File(loop / "loc.h5") as f:
        g = f["points/center"]
        ft, sr = g["ft_meso"][()], g["sr"][()]
    assert np.all(np.linalg.norm(ft, axis=1) <= 0.4 * sr * (1 + 2e-3) + 1e-12)
    assert ft[-1, 0] > 0 and abs(ft[-1, 1]) < 0.02 * ft[-1, 0]   # a random map: not 0


def test_the_point_maps_are_the_pressure_support_of_the_bem_grid(loop):
    """points/center/maps (3, ny, nx) is 1 exactly where the BEM pressure at A, B, C is
    positive, 0 elsewhere; state is open exactly there too; Sr at each map time is the
    support's pixel fraction."""
    with h5py.File(loop / "loc.h5") as f:
        g = f["points/center"]
        maps, p, st = g["maps"][()], g["pressure"][()], g["state"][()]
        steps, sr = g["map_steps"][()], g["sr"][()]
    assert maps.shape == p.shape == st.shape == (3, 64, 64)
    np.testing.assert_array_equal(maps, (p > 0).astype(float))
    np.testing.assert_array_equal(st == 0, p <= 0)
    np.testing.assert_allclose(maps.mean(axis=(1, 2)), sr[steps], atol=1e-12)


def test_mmc_plot_draws_the_bem_real_contact_image(loop, tmp_path):
    """mmc plot on the BEM localization writes the contact-map figure of the point."""
    res = ok("plot", loop / "loc.h5", "-d", tmp_path)
    assert (tmp_path / "loc_center_contact_maps.png").is_file(), res.output


@pytest.mark.parametrize("mode", ["patch", "zone"])
def test_patch_and_zone_refuse_a_bem_nft_in_one_line(loop, tmp_path, mode):
    """localize.mode patch | zone with a BEM NFT: exit 2, one line naming localize.mode and
    why (no asperities to place), nothing written."""
    res = mmc("localize", loop / "scene.yaml", "--fem", loop / "fem.h5", "--nft",
              loop / "nft.h5", "--set", f"localize.mode={mode}", "-o", tmp_path / "l.h5", "-q")
    assert res.exit_code == 2
    msg = res.output.strip()
    assert "\n" not in msg and "localize.mode" in msg and "BEM" in msg and "point" in msg
    assert not (tmp_path / "l.h5").exists()


def _drive_history(tmp_path, ux, uy, fn):
    """Localize the BEM NFT of SCENE on a one-node FE history (conftest.synthetic_fem);
    ``ft_meso`` (T, 2) and ``sr`` (T,) of the point."""
    from conftest import synthetic_fem

    cfgp = scene(tmp_path)
    ok("nft", cfgp, "--set", "nft.fn=[0.1]", "-o", tmp_path / "nft.h5", "-q")
    T = len(fn)
    synthetic_fem(tmp_path / "fem.h5", np.asarray(fn)[:, None], np.c_[ux, uy][:, None, :],
                  nodes_xy=np.zeros((1, 2)), plate_x=np.r_[0.0, np.linspace(0, 1, T - 1)],
                  cfg=load_config(cfgp))
    ok("localize", cfgp, "--fem", tmp_path / "fem.h5", "--nft", tmp_path / "nft.h5",
       "--set", "nft.fn=[0.1]", "--set", "localize.times=[0.0, 2.0, 3.0]", "-o",
       tmp_path / "loc.h5", "-q")
    with h5py.File(tmp_path / "loc.h5") as f:
        return f["points/center/ft_meso"][()], f["points/center/sr"][()]


def test_a_bem_localization_follows_varying_fn_and_contact_loss(tmp_path):
    """A prescribed node history: pressed at 0.1 MPa, slid along +x to 5 um at 0.12 MPa and
    to 10 um at 0.1 MPa (both far past the stick limit tau Sr / kt, about 1 um: full
    sliding, |ft| = tau Sr along x, Sr following fn), lifted off (fn = 0: ft = Sr = 0) and
    pressed again without slip (ft = 0: the memory is cleared and the slide counted from
    there; Sr that of the same fn to the solver tolerance)."""
    ux = np.r_[0.0, 0.0, 0.005, 0.01, 0.01, 0.01]
    fn = np.r_[0.1, 0.1, 0.12, 0.1, 0.0, 0.1]
    ft, sr = _drive_history(tmp_path, ux, np.zeros_like(ux), fn)
    np.testing.assert_allclose(np.linalg.norm(ft[2:4], axis=1), 0.4 * sr[2:4], rtol=2e-3)
    assert sr[2] > sr[3] > 0 and np.all(np.abs(ft[2:4, 1]) < 1e-2 * ft[2:4, 0])
    assert sr[4] == 0 and np.all(ft[4] == 0)
    assert sr[5] == pytest.approx(sr[3], rel=1e-2) and np.all(np.abs(ft[5]) < 1e-9)


def test_a_bem_localization_turns_its_friction_with_a_2d_slide(tmp_path):
    """Slid along +x to 10 um (full sliding, |ft| = tau Sr along x), then along +y in 1-4 um
    steps to 12 um.  The mean traction never exceeds the Tresca bound |ft| <= tau Sr; it
    turns monotonically toward +y and, 8 um past the turn (far beyond the stick limit, about
    1 um), is back on the bound along +y.  Right after the turn it dips below the bound: a
    uniform rotation of q = tau e on a contact island would displace the island's centre
    more than the flat (u = K_t dq is largest there), so the centres stick for a moment
    (|q| < tau) -- the elastic interaction within a contact that an independent asperity
    kernel does not have."""
    ux = np.r_[0.0, 0.0, 0.005, 0.01, 0.01, 0.01, 0.01, 0.01]
    uy = np.r_[0.0, 0.0, 0.0, 0.0, 0.001, 0.004, 0.008, 0.012]
    ft, sr = _drive_history(tmp_path, ux, uy, np.full(ux.size, 0.1))
    mag, bound = np.linalg.norm(ft[3:], axis=1), 0.4 * sr[3:]
    assert np.all(mag <= bound * (1 + 1e-3))
    np.testing.assert_allclose(mag[[0, -1]], bound[[0, -1]], rtol=2e-3)
    assert mag[1] < bound[1] * (1 - 5e-3)
    angle = np.arctan2(ft[3:, 1], ft[3:, 0])
    assert np.all(np.diff(angle) > 0) and ft[-1, 1] > 10 * abs(ft[-1, 0])


def test_auto_keeps_gw_on_a_sparse_light_scene_and_takes_the_bem_on_a_dense_one(tmp_path, loop):
    """nft.model auto: 4 equal caps 40 um apart pressed lightly (Hertz radius 4-5 um, about
    10 pixels: independent contacts, and by symmetry each carries fn Aa / N whatever the
    neighbours do) keep GW, model = "gw"; the paper-density lattice at up to 0.3 MPa (Sr of
    tens of %, interacting) takes the BEM.  Both write auto/ with choice and
    gw_vs_bem (J, 4): the columns Sr, ft, kn, kt are auto/<q>[:, 0] / auto/<q>[:, 1] at the
    judged levels (the lowest, fit.fn_ref when inside, the highest), and print one line with
    the ratios, the worst one and the decision; GW is kept exactly when every ratio is within
    its auto/tolerance.  The sparse caps' kt agrees only with the periodic cell's term added
    to GW's contacts (without it GW's kt is about 30 % below the BEM's).  The campaign auto chose takes the judgement's lowest
    level instead of solving it again: its curves and stiffnesses are those of nft.model bem
    on the same scene, bit for bit."""
    sparse = tmp_path / "sparse"
    dense = tmp_path / "dense"
    sparse.mkdir()
    dense.mkdir()
    cs = scene(sparse, surface={"n": 2, "side": 0.08, "rz": 0.0},
               nft={"model": "auto", "fn": [0.01, 0.02], "model_tol": 0.05, "n_u": 5,
                    "u_max": 0.01, "bem": {"pixels": 192, "tol": 1e-4}})
    cd = scene(dense, nft={"model": "auto"})
    for folder, cfg, want in ((sparse, cs, "gw"), (dense, cd, "bem")):
        res = ok("nft", cfg, "-o", folder / "nft.h5", "-q")
        line = [ln for ln in res.output.splitlines() if "nft.model auto" in ln]
        assert len(line) == 1 and line[0].endswith(f"-> {want}"), res.output
        with h5py.File(folder / "nft.h5") as f:
            assert f.attrs["model"] == want and f["auto"].attrs["choice"] == want
            r, tol = f["auto/gw_vs_bem"][()], f["auto/tolerance"][()]
            pairs = [f[f"auto/{q}"][()] for q in ("sr", "ft", "kn", "kt")]
            fn_j = f["auto"].attrs["fn"]
        assert r.shape == (fn_j.size, 4) and tol.shape == r.shape
        np.testing.assert_allclose(r, np.column_stack([p[:, 0] / p[:, 1] for p in pairs]))
        assert np.all(tol >= 0.05)
        assert bool(np.all(np.abs(r - 1) <= tol)) == (want == "gw")
    with h5py.File(dense / "nft.h5") as a, h5py.File(loop / "nft.h5") as b:
        for name in ("ft", "sr", "kn", "kt", "d"):
            np.testing.assert_array_equal(a[name][()], b[name][()], err_msg=name)


def test_auto_keeps_gw_on_caps_far_apart_resolved_by_three_pixels_per_radius(tmp_path):
    """The four sparse caps at 64 pixels on 0.08 mm (1.25 um: a Hertz radius of 4-5 um is
    3-4 pixels): the BEM's raw Sr is a few % off GW's, which is the BEM's own grid error,
    not interaction.  Four spots are too few to extrapolate, so the BEM's estimated error
    of Sr is the whole two-grid difference (auto/tolerance above nft.model_tol), and auto
    keeps GW: it judges the BEM by what the BEM can know about its own accuracy."""
    cfg = scene(tmp_path, surface={"n": 2, "side": 0.08, "rz": 0.0},
                nft={"model": "auto", "fn": [0.01, 0.02], "model_tol": 0.05, "n_u": 5,
                     "u_max": 0.01, "bem": {"pixels": 64, "tol": 1e-4}})
    ok("nft", cfg, "-o", tmp_path / "nft.h5", "-q")
    with h5py.File(tmp_path / "nft.h5") as f:
        r, tol = f["auto/gw_vs_bem"][()], f["auto/tolerance"][()]
        assert f["auto"].attrs["choice"] == "gw"
    assert np.all(tol[:, 0] > 0.05)
    assert np.all(np.abs(r - 1.0) <= tol)


def test_too_few_pixels_per_contact_radius_warn_naming_the_key(tmp_path):
    """At 16 pixels on 0.08 mm (5 um) the lightest level's contacts are under 3 pixels in
    radius: the summary warns, naming nft.bem.pixels."""
    cfg = scene(tmp_path, nft={"bem": {"pixels": 16, "tol": 1e-4}, "n_u": 3})
    res = ok("nft", cfg, "-o", tmp_path / "nft.h5", "-q")
    assert "nft.bem.pixels" in res.output and "pixels in radius" in res.output


def test_a_grid_beyond_the_memory_exits_2_with_the_estimate(tmp_path):
    """nft.bem.pixels 16384: grid_bytes(16384, 16384) is about 100 GB, more than this
    machine: exit 2, one line with the estimate in GB naming nft.bem.pixels, no artifact."""
    from meso_macro.meso.bem import grid_bytes

    cfg = scene(tmp_path, nft={"bem": {"pixels": 16384, "tol": 1e-4}})
    res = mmc("nft", cfg, "-o", tmp_path / "nft.h5", "-q")
    assert res.exit_code == 2
    msg = res.output.strip()
    assert "\n" not in msg and "nft.bem.pixels" in msg and "GB" in msg
    assert f"{grid_bytes(16384, 16384) / 1e9:.3g}" in msg
    assert not (tmp_path / "nft.h5").exists()


@pytest.mark.parametrize("case", ["too_small", "all_missing"])
def test_an_unusable_instrument_map_exits_2_in_one_line(tmp_path, case):
    """A file source the BEM cannot solve: a 12 x 12 scan (fewer than 16 pixels a side) or a
    scan whose points are all missing: exit 2, one line naming the file, no artifact."""
    rng = np.random.default_rng(0)
    h = rng.standard_normal((12, 12) if case == "too_small" else (64, 64)) * 1e-3
    if case == "all_missing":
        h[:] = np.nan
    np.save(tmp_path / "scan.npy", h)
    cfg = scene(tmp_path, surface={"source": "file", "file": "scan.npy", "file_lx": 0.1,
                                   "file_ly": 0.1, "file_unit": "mm"})
    res = mmc("nft", cfg, "-o", tmp_path / "nft.h5", "-q")
    assert res.exit_code == 2, res.output
    msg = res.output.strip()
    assert "\n" not in msg and "scan.npy" in msg
    assert not (tmp_path / "nft.h5").exists()


def test_a_campaign_merged_from_its_parts_is_the_whole_campaign(tmp_path):
    """mmc nft --part L,K for every (level, realization), then --merge: the datasets equal
    the one-job campaign's to the solver tolerance (each level is its own pressing and
    slide; only the warm starts differ), and the merged artifact says model bem."""
    cfg = scene(tmp_path, nft={"fn": [0.05, 0.2], "realizations": 2, "n_u": 5})
    ok("nft", cfg, "-o", tmp_path / "whole.h5", "-q")
    parts = []
    for l in range(2):
        for k in range(2):
            parts.append(tmp_path / f"p{l}{k}.h5")
            ok("nft", cfg, "--part", f"{l},{k}", "-o", parts[-1], "-q")
    ok("nft", cfg, *[a for p in parts for a in ("--merge", p)], "-o", tmp_path / "m.h5", "-q")
    with h5py.File(tmp_path / "whole.h5") as a, h5py.File(tmp_path / "m.h5") as b:
        assert b.attrs["model"] == "bem"
        for n in ("ft", "sr", "mu_ss", "kn", "kt", "d", "ft_mean", "surface/heights"):
            np.testing.assert_allclose(b[n][()], a[n][()], rtol=2e-3, atol=1e-9, err_msg=n)
    res = mmc("nft", cfg, *[a for p in parts[:3] for a in ("--merge", p)], "-o",
              tmp_path / "m2.h5", "-q")
    assert res.exit_code == 2 and "missing" in res.output


def test_the_sweep_dry_run_lists_one_job_per_level_and_realization_with_resources(tmp_path):
    """mmc sweep -n on a BEM scene: one nft_part job per (level, realization) with 2 threads
    (MMC_BEM_WORKERS=2) and mem_mb = 500 + the grid's estimate, and one nft job merging them;
    nothing is run."""
    pytest.importorskip("snakemake")
    from meso_macro.meso.bem import grid_bytes

    scene(tmp_path, nft={"realizations": 2})
    (tmp_path / "sw.yaml").write_text(yaml.safe_dump(
        {"scene": "scene.yaml", "grid": {"fem.press": [0.2]}}))
    proc = subprocess.run([sys.executable, "-m", "meso_macro.cli", "sweep",
                           str(tmp_path / "sw.yaml"), "-d", str(tmp_path / "out"), "-n"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    text = proc.stdout + proc.stderr
    blocks = [b for b in text.split("\nrule ")[1:] if b.startswith("nft_part:")]
    assert len(blocks) == 3 * 2
    mem = 500 + -(-grid_bytes(64, 64) // 2 ** 20)
    for b in blocks:
        assert "threads: 2" in b and f"mem_mb={mem}" in b and "MMC_BEM_WORKERS=2" in b
        assert "--part" in b
    merge = [b for b in text.split("\nrule ")[1:] if b.startswith("nft:")]
    assert len(merge) == 1 and merge[0].count("--merge") == 6
    assert not list((tmp_path / "out").glob("**/*.h5"))
