"""Localization: the mesoscale surface driven by FE-like contact-node histories."""

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET
from meso_macro.config import resolve
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.exact import exact_path
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import surface_from_config
from meso_macro.stages.localize import characteristic_times

from conftest import synthetic_fem as _synthetic_fem


SCENE = {"surface": {"n": 24, "rz": 0.02}}


def _cfg_file(tmp_path, points=None, **extra):
    data = dict(SCENE, localize={"points": points or {"c": [0.0, 0.0]}})
    data.update(extra)
    p = tmp_path / "loc.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def synthetic_fem(*args, **kw):
    """The conftest helper with this module's scene (surface and material must match)."""
    return _synthetic_fem(*args, cfg=resolve(SCENE), **kw)


def test_constant_fn_and_monotone_u_reproduce_the_nft_curve_exactly(tmp_path):
    """At constant fn and monotone u from rest the kernel gives F(u) = Σ min(k_i u, τ A_i)."""
    cfgp = _cfg_file(tmp_path)
    cfg = resolve(yaml.safe_load(cfgp.read_text()))
    T = 60
    u = np.zeros((T, 1, 2))
    u[:, 0, 0] = np.linspace(0.0, 0.02, T)
    fem = synthetic_fem(tmp_path / "fem.h5", np.full((T, 1), 0.2), u)
    run_stage("localize", cfgp, tmp_path / "loc.h5", upstream={"fem": fem}, bars=QUIET)
    surf = surface_from_config(cfg, 0)
    p = AsperityParams.from_config(cfg)
    ref = exact_path(surf.z, solve_d(surf.z, 0.2, p), u[:, 0, 0], p)
    with h5py.File(tmp_path / "loc.h5") as f:
        ft = f["points/c/ft_meso"][()]
        assert np.max(np.abs(ft[:, 0] - ref.ft)) <= 1e-12 * ref.ft_slide
        assert np.all(ft[:, 1] == 0.0)
        assert np.allclose(f["points/c/sr"][()], ref.sr, rtol=1e-12)


def test_gross_sliding_under_a_pressing_then_sliding_history_gives_tau_sr(tmp_path):
    """Pressing to fn at rest, then sliding far past every slip onset: |ft| = τ Sr(fn)."""
    cfgp = _cfg_file(tmp_path)
    cfg = resolve(yaml.safe_load(cfgp.read_text()))
    n_p, n_s = 10, 40
    fn = np.r_[np.linspace(0.01, 0.15, n_p), np.full(n_s, 0.15)][:, None]
    ux = np.r_[np.zeros(n_p), np.linspace(0.0, 0.1, n_s)]
    u = np.zeros((fn.shape[0], 1, 2))
    u[:, 0, 0] = ux
    u[:, 0, 1] = 0.3 * ux
    plate_x = np.r_[np.zeros(n_p), np.linspace(0.0, 0.1, n_s)]
    fem = synthetic_fem(tmp_path / "fem.h5", fn, u, plate_x=plate_x)
    run_stage("localize", cfgp, tmp_path / "loc.h5", upstream={"fem": fem}, bars=QUIET)
    with h5py.File(tmp_path / "loc.h5") as f:
        ft = f["points/c/ft_meso"][-1]
        sr = f["points/c/sr"][-1]
        steps = f["points/c/map_steps"][()]
    tau = cfg["material"]["tau"]
    assert np.linalg.norm(ft) == pytest.approx(tau * sr, rel=1e-12)
    assert ft[1] / ft[0] == pytest.approx(0.3, rel=1e-9)        # along the sliding direction
    assert steps[0] == n_p and steps[0] <= steps[1] <= steps[2]


def test_a_point_in_contact_for_part_of_the_history_unloads_its_asperities(tmp_path):
    """fn -> 0 releases every asperity (ft = 0, Sr = 0); re-contact starts from rest."""
    cfgp = _cfg_file(tmp_path)
    T = 30
    fn = np.full((T, 1), 0.1)
    fn[10:20] = 0.0
    u = np.zeros((T, 1, 2))
    u[:, 0, 0] = np.linspace(0.0, 0.03, T)
    fem = synthetic_fem(tmp_path / "fem.h5", fn, u)
    run_stage("localize", cfgp, tmp_path / "loc.h5", upstream={"fem": fem}, bars=QUIET)
    with h5py.File(tmp_path / "loc.h5") as f:
        ft = f["points/c/ft_meso"][()]
        sr = f["points/c/sr"][()]
        maps = f["points/c/maps"][()]
    assert np.all(ft[10:20] == 0.0) and np.all(sr[10:20] == 0.0)
    assert np.all(sr[:10] > 0) and np.all(sr[20:] > 0)
    # re-contact at step 20 starts from q = 0: the first increment is elastic from rest
    assert np.linalg.norm(ft[20]) < np.linalg.norm(ft[9])
    assert maps.shape == (3, 24, 24) and np.all(maps >= 0)


def test_points_outside_the_contact_zone_are_refused(tmp_path):
    cfgp = _cfg_file(tmp_path, points={"edge": [1.0, 0.0]})
    T = 5
    fn = np.zeros((T, 3))
    fn[:, 0] = 0.1
    fem = synthetic_fem(tmp_path / "fem.h5", fn, np.zeros((T, 3, 2)))
    out = tmp_path / "loc.h5"
    r = CliRunner().invoke(main, ["localize", str(cfgp), "--fem", str(fem), "-o", str(out), "-q"])
    assert r.exit_code == 2
    assert "localize.points.edge" in r.stderr and "outside the contact zone" in r.stderr
    assert not out.exists()


def test_characteristic_times_are_end_of_pressing_transient_and_steady_sliding():
    """A = last step at rest; B = half the final |ft|; C inside the steady plateau."""
    t = np.arange(100.0)
    x = np.r_[np.zeros(20), np.linspace(0.01, 1.0, 80)]
    f = np.r_[np.linspace(0, 0.1, 20), 0.1 + 0.9 * (1 - np.exp(-np.arange(80) / 8.0))]
    (a, b, c), steady = characteristic_times(t, x, f)
    assert a == 19 and steady
    assert f[b] >= 0.5 * f[-1] > f[b - 1]
    assert abs(f[c] - f[-1]) <= 0.02 * f[-1] and c > b


def test_all_nodes_writes_the_nft_sr_at_each_nodes_fn_and_an_xdmf(tmp_path):
    """Sr of Greenwood-Williamson contact depends on fn alone (A_i = π β δ_i, δ_i from
    fn(d) = fn_t), not on the sliding: each touching node's field/sr(t) equals the NFT's Sr of
    the same surface realization interpolated at the node's fn(t) (here at the NFT's levels,
    so to round-off); a node that never touches is not in the field."""
    levels = [0.05, 0.1, 0.2]
    nftp = tmp_path / "nft.yaml"
    nftp.write_text(yaml.safe_dump(dict(SCENE, nft={"fn": levels, "realizations": 1,
                                                    "n_u": 11})))
    run_stage("nft", nftp, tmp_path / "nft.h5", bars=QUIET)
    with h5py.File(tmp_path / "nft.h5") as f:
        sr_levels = f["sr"][:, 0, -1]
    cfgp = _cfg_file(tmp_path, localize={"points": {"c": [0.0, 0.0]}, "all_nodes": True})
    T, c = 8, 4
    fn = np.empty((T, c))
    fn[:, 0], fn[:, 1], fn[:, 3] = 0.05, 0.1, 0.0
    fn[:, 2] = [0.05, 0.05, 0.1, 0.1, 0.2, 0.2, 0.1, 0.05]        # loading and unloading
    u = np.zeros((T, c, 2))
    u[:, :, 0] = np.linspace(0, 0.01, T)[:, None]
    fem = tmp_path / "fem.h5"
    synthetic_fem(fem, fn, u)
    # a 1-cell mesh so the XDMF has cells
    with h5py.File(fem, "a") as f:
        del f["mesh/cells"], f["mesh/nodes"]
        nodes = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                          [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
        f["mesh/nodes"] = nodes
        f["mesh/cells"] = np.arange(8)[None, :]
    run_stage("localize", cfgp, tmp_path / "loc.h5", upstream={"fem": fem}, bars=QUIET)
    with h5py.File(tmp_path / "loc.h5") as f:
        assert list(f["field/candidates"][()]) == [0, 1, 2]
        expected = np.interp(fn[:, :3], levels, sr_levels)
        assert np.allclose(f["field/sr"][()], expected, rtol=1e-12, atol=0.0)
    assert (tmp_path / "loc_sr.xdmf").exists() and (tmp_path / "loc_sr.h5").exists()


def test_plot_writes_the_friction_and_map_figures(tmp_path):
    cfgp = _cfg_file(tmp_path)
    T = 20
    u = np.zeros((T, 1, 2))
    u[:, 0, 0] = np.linspace(0.0, 0.02, T)
    fem = synthetic_fem(tmp_path / "fem.h5", np.full((T, 1), 0.2), u,
                        plate_x=np.r_[0.0, np.linspace(0.001, 0.02, T - 1)])
    run_stage("localize", cfgp, tmp_path / "loc.h5", upstream={"fem": fem}, bars=QUIET)
    r = CliRunner().invoke(main, ["plot", str(tmp_path / "loc.h5"), "-d", str(tmp_path / "fig")])
    assert r.exit_code == 0, r.output
    pngs = sorted(p.name for p in (tmp_path / "fig").glob("*.png"))
    assert pngs == ["loc_c_contact_maps.png", "loc_friction_vs_slip.png"]
    assert all((tmp_path / "fig" / n).read_bytes()[:4] == b"\x89PNG" for n in pngs)


def test_an_fem_artifact_of_another_scene_is_refused_naming_the_key(tmp_path):
    """Both scales are the same rubber: surface and material must match along the loop."""
    cfgp = _cfg_file(tmp_path)
    fem = _synthetic_fem(tmp_path / "fem.h5", np.full((3, 1), 0.1), np.zeros((3, 1, 2)),
                         cfg=resolve({"surface": {"n": 24, "rz": 0.02}, "material": {"E": 2.0}}))
    out = tmp_path / "loc.h5"
    r = CliRunner().invoke(main, ["localize", str(cfgp), "--fem", str(fem), "-o", str(out)])
    assert r.exit_code == 2 and not out.exists()
    assert "material.E" in r.stderr and "2.0" in r.stderr and "1.5" in r.stderr


def test_subsampling_across_contact_onset_adds_no_spurious_friction(tmp_path):
    """A node that touches late: with localize.subsample = 4 the friction stress at the kept
    steps equals the full-history one (no slip from the displacement made before contact)."""
    T = 41
    k = np.arange(T)
    fn = np.zeros((T, 1))
    fn[14:, 0] = np.linspace(0.02, 0.2, T - 14)       # touches at step 14 (kept: 12, 16)
    u = np.zeros((T, 1, 2))
    # fast while out of contact (10 um a step, far beyond the slip onset), slow once touching
    u[:, 0, 0] = np.where(k <= 13, -0.01 * (13 - k), 0.0005 * (k - 13))
    fem = synthetic_fem(tmp_path / "fem.h5", fn, u)
    res = {}
    for k in (1, 4):
        cfgp = _cfg_file(tmp_path)
        out = tmp_path / f"loc{k}.h5"
        run_stage("localize", cfgp, out, sets=[f"localize.subsample={k}"],
                  upstream={"fem": fem}, bars=QUIET)
        with h5py.File(out) as f:
            res[k] = (f["time"][()], f["points/c/ft_meso"][()])
    t1, f1 = res[1]
    t4, f4 = res[4]
    assert t4.size < t1.size
    sel = np.searchsorted(t1, t4)
    scale = np.abs(f1).max()
    # nothing before onset; afterwards only the step-size error of the coarser path (without
    # the onset steps the 10 um pre-contact jump would load the asperities to full sliding)
    assert np.all(f4[t4 < 14] == 0.0)
    assert np.max(np.abs(f4 - f1[sel])) <= 0.05 * scale
