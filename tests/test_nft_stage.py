"""The nft stage: a campaign written into an artifact, reproducible from the seed."""

import numpy as np
import pytest

from meso_macro.artifacts import atomic_artifact, open_artifact
from meso_macro.config import dump_config, resolve
from meso_macro.errors import InputError
from meso_macro.stages.nft import campaign_from_config as campaign
from meso_macro.stages import nft as stage
from meso_macro.progress import TqdmBars

SMALL = {"surface": {"n": 20, "rz": 0.02}, "nft": {"fn": [0.05, 0.1, 0.25],
         "realizations": 3, "n_u": 41}}

UNITS = {"fn": "MPa", "u": "mm", "ft": "MPa", "sr": "-", "ft_mean": "MPa", "ft_std": "MPa",
         "mu_ss": "-", "kn": "MPa/mm", "kt": "MPa/mm", "d": "mm"}


def small(**over):
    raw = {k: dict(v) for k, v in SMALL.items()}
    for key, v in over.items():
        sec, name = key.split("__")
        raw.setdefault(sec, {})[name] = v
    return resolve(raw)


def write(path, cfg):
    with atomic_artifact(path, "nft", dump_config(cfg)) as f:
        summary = stage.run(cfg, f, {}, TqdmBars(shown=False))
    return summary


def read_all(path):
    with open_artifact(path, "nft") as f:
        return {k: f[k][()] for k in f if not hasattr(f[k], "keys")}


def test_stage_writes_every_interface_dataset_with_shape_and_units(tmp_path):
    """fn (L) u (M) ft, sr (L,K,M) ft_mean, ft_std (L,M) mu_ss, kn, kt, d (L,K), with units;
    ft_mean/ft_std are the realization mean/std and mu_ss = ft(u_max)/fn."""
    cfg = small()
    out = tmp_path / "nft.h5"
    s = write(out, cfg)
    L, K, M = 3, 3, 41
    shapes = {"fn": (L,), "u": (M,), "ft": (L, K, M), "sr": (L, K, M), "ft_mean": (L, M),
              "ft_std": (L, M), "mu_ss": (L, K), "kn": (L, K), "kt": (L, K), "d": (L, K)}
    with open_artifact(out, "nft") as f:
        for name, shape in shapes.items():
            assert f[name].shape == shape, name
            assert f[name].attrs["units"] == UNITS[name], name
        ft = f["ft"][()]
        np.testing.assert_allclose(f["ft_mean"][()], ft.mean(axis=1), rtol=1e-15)
        np.testing.assert_allclose(f["ft_std"][()], ft.std(axis=1, ddof=1), rtol=1e-14)
        np.testing.assert_allclose(f["mu_ss"][()], ft[:, :, -1] / f["fn"][()][:, None],
                                   rtol=1e-15)
        assert f["u"][0] == 0.0 and f["u"][-1] == pytest.approx(0.02)
        assert f["seeds"].shape == (K, 2)
        assert f.attrs["stage"] == "nft"
    assert s["levels"] == L and s["realizations"] == K and s["N"] == 400


def test_the_steady_state_is_reached_and_equals_tau_times_sr(tmp_path):
    """By u_max every contact slides: ft(u_max) = tau Sr for each level and realization."""
    cfg = small()
    write(tmp_path / "a.h5", cfg)
    data = read_all(tmp_path / "a.h5")
    np.testing.assert_allclose(data["ft"][:, :, -1], 0.4 * data["sr"][:, :, -1], rtol=1e-12)


def test_same_seed_gives_identical_datasets_and_another_seed_different_ones(tmp_path):
    """Realization k is drawn from default_rng([seed, k]): two runs with seed 0 write
    bit-identical datasets; seed 1 changes every realization's curve."""
    for name, cfg in (("a", small()), ("b", small()), ("c", small(surface__seed=1))):
        write(tmp_path / f"{name}.h5", cfg)
    a, b, c = (read_all(tmp_path / f"{name}.h5") for name in "abc")
    for name in UNITS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    for name in ("ft", "sr", "mu_ss", "kn", "kt", "d"):
        assert not np.array_equal(a[name], c[name]), name
    assert np.all(np.abs(a["d"] - c["d"]) > 0)


def test_more_realizations_extend_the_campaign_without_changing_earlier_ones():
    """Realization k depends only on (seed, k): K = 2 is the first two of K = 3."""
    r2 = campaign(small(nft__realizations=2))
    r3 = campaign(small())
    np.testing.assert_array_equal(r2.ft, r3.ft[:, :2])


def test_incremental_method_gives_the_exact_curves_to_round_off():
    """nft.method = incremental (time-stepped kernel) equals the exact sorted-onset path."""
    ex = campaign(small())
    inc = campaign(small(nft__method="incremental"))
    np.testing.assert_allclose(inc.ft, ex.ft, rtol=0, atol=1e-12 * ex.ft.max())
    np.testing.assert_allclose(inc.sr, ex.sr, rtol=1e-13)
    np.testing.assert_array_equal(inc.d, ex.d)


def test_friction_coefficient_falls_with_pressure_and_is_higher_for_the_smoother_surface():
    """The paper's Fig. 4 trends: mu_ss decreases with fn, and Rz = 20 um > Rz = 56.5 um."""
    fn = [0.01, 0.05, 0.15, 0.3]
    smooth = campaign(small(surface__n=40, nft__fn=fn)).mu_ss.mean(axis=1)
    rough = campaign(small(surface__n=40, surface__rz=0.0565, nft__fn=fn)).mu_ss.mean(axis=1)
    assert np.all(np.diff(smooth) < 0) and np.all(np.diff(rough) < 0)
    assert np.all(smooth > rough)


def test_campaign_rejects_an_unsorted_level_list_even_without_the_config_loader():
    """campaign() checks fn itself: a hand-built config with unsorted levels is bad input."""
    cfg = small()
    cfg["nft"]["fn"] = [0.2, 0.1]
    with pytest.raises(InputError):
        campaign(cfg)


def test_progress_callback_counts_levels_times_realizations():
    """progress receives L per realization for the test and L per protocol for each of the
    Kp realizations the history protocols run on (nft.protocols, nft.protocol_realizations,
    default 1): L*K + L*Kp*P in total, L*K without them."""
    from meso_macro.meso.protocols import PROTOCOLS

    seen = []
    campaign(small(), progress=seen.append)
    assert sum(seen) == 3 * 3 + 3 * 1 * len(PROTOCOLS)
    seen = []
    campaign(small(nft__protocol_realizations="all"), progress=seen.append)
    assert sum(seen) == 3 * 3 * (1 + len(PROTOCOLS))
    seen = []
    campaign(small(nft__protocols=False), progress=seen.append)
    assert sum(seen) == 3 * 3


def test_plot_writes_a_curve_figure_per_artifact_and_one_shared_mu_figure(tmp_path):
    """Fig. 3 analog per artifact plus one Fig. 4 analog with both roughness levels."""
    from meso_macro.plot.nft import plot

    write(tmp_path / "rz20.h5", small())
    write(tmp_path / "rz56.h5", small(surface__rz=0.0565))
    files = plot([tmp_path / "rz20.h5", tmp_path / "rz56.h5"], tmp_path / "fig")
    names = sorted(p.name for p in files)
    assert names == ["mu_ss_vs_fn.png", "rz20_ft_u.png", "rz56_ft_u.png"]
    for p in files:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_the_library_campaign_takes_surfaces_parameters_and_levels_without_a_config():
    """meso.nft.campaign(realize, K, fn, u) knows no config: hand-built realizations (the
    config's own Gaussian lattice) give the campaign of the config exactly; and with every tip
    radius scaled by 4, Hertz w_i = (4/3) E* sqrt(beta) delta_i^(3/2) doubles at the same
    compression, fn(d; 4 beta) = 2 fn(d; beta), so the separation at fn is the original
    surface's separation at fn / 2."""
    from meso_macro.meso.asperities import AsperityParams
    from meso_macro.meso.nft import campaign as library_campaign, sliding_points
    from meso_macro.meso.surface import surface_from_config

    cfg = small()
    c = cfg["nft"]
    u = sliding_points(c["u_max"], c["n_u"])

    def realize(k, beta_scale=1.0):
        s = surface_from_config(cfg, k)
        p = AsperityParams.for_surface(cfg, s)
        return s, (p if beta_scale == 1.0 else p.with_radii(np.full(s.z.size,
                                                                    p.beta * beta_scale)))

    lib = library_campaign(realize, c["realizations"], c["fn"], u)
    ref = campaign(cfg)
    for name in ("ft", "sr", "d", "kn", "kt", "mu_ss", "seeds"):
        np.testing.assert_array_equal(getattr(lib, name), getattr(ref, name), err_msg=name)
    blunt = library_campaign(lambda k: realize(k, 4.0), c["realizations"], c["fn"], u)
    half = library_campaign(realize, c["realizations"], np.asarray(c["fn"]) / 2.0, u)
    np.testing.assert_allclose(blunt.d, half.d, rtol=0, atol=1e-12 * cfg["surface"]["rz"])
    assert np.all(blunt.d > ref.d)


def test_protocols_on_fewer_realizations_are_carried_to_the_mean_of_all(tmp_path):
    """nft.protocol_realizations = 1 of K = 3: protocols/{name}/ft holds realization 0 only
    (L, 1, T, 2), the group's attribute realizations is 1, and ft_mean is realization 0's
    curve times mean_K ft_ss / ft_ss_0 per level (the monotone test as a control variate);
    with all realizations ft_mean is their plain mean, and realization 0's curves are the same
    in both runs bit for bit."""
    one, every = tmp_path / "one.h5", tmp_path / "all.h5"
    write(one, small())
    write(every, small(nft__protocol_realizations="all"))
    with open_artifact(one, "nft") as a, open_artifact(every, "nft") as b:
        assert a["protocols"].attrs["realizations"] == 1
        assert b["protocols"].attrs["realizations"] == 3
        ss = a["ft"][:, :, -1]
        scale = ss.mean(axis=1) / ss[:, 0]
        for name in a["protocols"]:
            fa, fb = a[f"protocols/{name}/ft"][()], b[f"protocols/{name}/ft"][()]
            assert fa.shape[1] == 1 and fb.shape[1] == 3
            np.testing.assert_array_equal(fa[:, 0], fb[:, 0])
            np.testing.assert_allclose(a[f"protocols/{name}/ft_mean"][()],
                                       fa[:, 0] * scale[:, None, None], rtol=1e-14)
            np.testing.assert_array_equal(b[f"protocols/{name}/ft_mean"][()], fb.mean(axis=1))
