"""Identification of the subloading-friction law (docs/model.md §3) and the ``fit`` stage.

The macro law at constant fn from rest has the closed form ``u(R) = T R/αt + λ(R)`` with
``λ = −(2/(π r)) ln cos(π R/2)`` (cot) or ``−Ei(ln R)/r`` (log) and ``T = τ (1 − exp(−b fn))``;
``fit`` recovers ``b`` from the steady stresses, ``αn = kn(fn_ref)`` and ``αt, r`` from the curve
at ``fn_ref``.
"""

import json
import math

import numpy as np
import pytest
import yaml

from meso_macro.artifacts import atomic_artifact, open_artifact, put
from meso_macro.config import dump_config, resolve
from meso_macro.errors import ArtifactError, InputError
from meso_macro.fit import FitOptions, LevelData, check_levels, fit_b, identify, macro_curves
from meso_macro.stages.law import law_from_fit
from meso_macro.stages import fit as fit_stage
from meso_macro.progress import TqdmBars

FN = np.array([0.01, 0.025, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3])


def options(**fit) -> FitOptions:
    """The fit's options from the schema's defaults with the ``fit`` keys ``fit`` set."""
    return FitOptions.from_section(resolve({"fit": fit})["fit"])


# ----------------------------------------------------------------------------- synthetic
@pytest.mark.parametrize("evolution,r", [("cot", 400.0), ("log", 600.0)])
def test_fit_recovers_known_parameters_from_noisy_synthetic_curves(evolution, r):
    """Curves made by the law itself (αt = 35 MPa/mm, b = 4 /MPa) with 1 % multiplicative
    noise give back αt, r, b within 2 %.  The curves are integrated with 50 substeps, the fit
    with 5, so the fit does not share the generator's discretisation error.

    2001 sliding points to 0.02 mm (steady by the end); the standard deviation of the
    recovered r over 20 noise seeds is 0.7 % (cot) and 0.8 % (log), and ∂ln r/∂ln b ≈ −3.7, so
    the steady-window mean (fit.steady_window) matters for b.
    """
    true = dict(alpha_n=60.0, alpha_t=35.0, tau=0.4, b=4.0, r=r, evolution=evolution)
    u = np.linspace(0.0, 0.02, 2001)
    ft, R = macro_curves(true, FN, u, substeps=50)    # finer than the fit's 5: no inverse crime
    assert R[:, -1].min() > 0.999
    noisy = ft * (1 + 0.01 * np.random.default_rng(0).standard_normal(ft.shape))
    res = identify(LevelData(FN, u, noisy, kn=np.full(8, 60.0), kt=np.full(8, 30.0), tau=0.4),
                   options(fn_ref=0.25, evolution=evolution, substeps=5, sliding="exp",
                           stiffness="constant"))
    assert res.alpha_n == 60.0
    for k in ("alpha_t", "r", "b"):
        assert abs(getattr(res, k) / true[k] - 1) < 0.02, (k, getattr(res, k), true[k])
    assert res.residuals()["rms_ref_rel"] < 0.015


def test_b_is_exact_on_noiseless_steady_stresses():
    """ft_ss = τ (1 − exp(−b fn)) exactly: least squares returns b to 1e-8."""
    b, info = fit_b(FN, 0.4 * -np.expm1(-3.3 * FN), 0.4)
    assert abs(b / 3.3 - 1) < 1e-8


def test_levels_are_checked_and_fn_ref_interpolated():
    """< 3 levels or fn_ref outside the levels are refused naming nft.fn / fit.fn_ref; inside,
    alpha_n is kn linearly interpolated in fn."""
    with pytest.raises(InputError, match="nft.fn"):
        check_levels([0.1, 0.2], 0.15, path="nft.h5")
    with pytest.raises(InputError, match=r"fit\.fn_ref.*outside"):
        check_levels(FN, 0.5, path="nft.h5")
    with pytest.raises(InputError, match="fit.fn_ref"):
        check_levels(FN, 0.005)
    assert check_levels(FN, 0.25) == (6, 6, 0.0)
    i, j, w = check_levels(FN, 0.225)
    assert (i, j) == (5, 6) and abs(w - 0.5) < 1e-12
    true = dict(alpha_n=60.0, alpha_t=35.0, tau=0.4, b=4.0, r=400.0, evolution="cot")
    u = np.linspace(0.0, 0.02, 201)
    ft, _ = macro_curves(true, FN, u, substeps=5)
    kn = 300.0 * FN
    res = identify(LevelData(FN, u, ft, kn, np.full(8, 30.0), 0.4),
                   options(fn_ref=0.225, substeps=5))
    assert abs(res.alpha_n - 300.0 * 0.225) < 1e-9


# ----------------------------------------------------------------------------- small NFT
def gw_nft(path, fn_levels, n=30, K=3, M=101, rz=0.02, seed=0):
    """A small NFT artifact from the formulas of docs/model.md §1.3 and §1.6."""
    from scipy.optimize import brentq

    cfg = resolve({"surface": {"n": n, "rz": rz, "seed": seed},
                   "nft": {"fn": list(map(float, fn_levels)), "realizations": K, "n_u": M}})
    E, nu, tau = cfg["material"]["E"], cfg["material"]["nu"], cfg["material"]["tau"]
    beta, Aa, umax = cfg["surface"]["beta"], cfg["surface"]["side"] ** 2, cfg["nft"]["u_max"]
    Es, G = E / (1 - nu * nu), E / (2 * (1 + nu))
    Gs = G / (2 - nu)
    u = np.linspace(0, umax, M)
    L = len(fn_levels)
    ft = np.zeros((L, K, M))
    sr = np.zeros((L, K, M))
    kn, kt, d = (np.zeros((L, K)) for _ in range(3))
    for k in range(K):
        z = np.random.default_rng([seed, k]).normal(0, rz / 6, n * n)

        def fn_of(dd):
            de = np.clip(z - dd, 0, None)
            return (4 / 3) * Es * math.sqrt(beta) * np.sum(de ** 1.5) / Aa

        for lv, f in enumerate(fn_levels):
            dd = brentq(lambda x: fn_of(x) - f, z.min() - 1.0, z.max(), xtol=1e-15)
            de = np.clip(z - dd, 0, None)
            a = np.sqrt(beta * de)
            A = math.pi * beta * de
            ki = 8 * Gs * a
            ft[lv, k] = np.minimum(np.outer(u, ki), tau * A).sum(axis=1) / Aa
            sr[lv, k] = A.sum() / Aa
            kn[lv, k], kt[lv, k], d[lv, k] = 2 * Es * a.sum() / Aa, ki.sum() / Aa, dd
    with atomic_artifact(path, "nft", dump_config(cfg)) as f:
        put(f, "fn", np.asarray(fn_levels, float), "MPa")
        put(f, "u", u, "mm")
        put(f, "ft", ft, "MPa")
        put(f, "sr", sr, "-")
        put(f, "ft_mean", ft.mean(axis=1), "MPa")
        put(f, "ft_std", ft.std(axis=1, ddof=1), "MPa")
        put(f, "mu_ss", ft[:, :, -1] / np.asarray(fn_levels)[:, None], "-")
        put(f, "kn", kn, "MPa/mm")
        put(f, "kt", kt, "MPa/mm")
        put(f, "d", d, "mm")
    return path, cfg


def run_fit(tmp_path, nft_path, cfg, name="fit.h5"):
    out = tmp_path / name
    with open_artifact(nft_path, "nft") as nft:
        with atomic_artifact(out, "fit", dump_config(cfg), inputs=[nft_path]) as f:
            summary = fit_stage.run(cfg, f, {"nft": nft}, TqdmBars(shown=False))
    return out, summary


def test_fit_stage_on_a_small_nft_reports_small_residuals(tmp_path):
    """On a 30×30 GW surface (3 realizations, 5 levels) the fitted law follows the NFT curve
    at fn_ref within 3 % RMS, and its steady stresses equal the NFT's to round-off: every
    asperity slides in the steady window (ft = τ Sr there, checked), so the window mean is
    τ Sr_l, which is the default table's T(fn_l) (rms_ss_rel ≤ 1e-12).  fit.h5 carries
    docs/outputs.md's datasets with units and /params attributes, and law_from_fit rebuilds
    the law."""
    nft_path, cfg = gw_nft(tmp_path / "nft.h5", [0.05, 0.1, 0.15, 0.25, 0.3])
    with open_artifact(nft_path, "nft") as f:
        window = f["u"][()] >= 0.9 * f["u"][-1]
        ft, sr = f["ft"][:, :, window], f["sr"][:, :, window]
    assert np.allclose(ft, cfg["material"]["tau"] * sr, rtol=1e-12, atol=0)
    out, summary = run_fit(tmp_path, nft_path, cfg)
    res = summary["residuals"]
    assert summary["form"] == "table-kt"
    assert res["rms_ref_rel"] < 0.03, res
    json.dumps(summary)
    with open_artifact(out, "fit") as f:
        for k in ("alpha_n", "alpha_t", "r", "b", "tau", "fn_ref", "evolution"):
            assert k in f["params"].attrs
        L, M = 5, 101
        shapes = {"fn": (L,), "ft_ss_meso": (L,), "ft_ss_macro": (L,), "u": (M,),
                  "ft_meso_ref": (M,), "ft_macro_ref": (M,), "rms": (L,), "ft_macro": (L, M),
                  "ft_meso": (L, M), "mu_ss_meso": (L,), "mu_ss_macro": (L,)}
        for k, shp in shapes.items():
            assert f[k].shape == shp, k
        for name, ds in f.items():
            if hasattr(ds, "shape"):
                assert "units" in ds.attrs, name
        assert f["params"].attrs["tau"] == cfg["material"]["tau"]
        assert f["residuals"].attrs["rms_ss_rel"] <= 1e-12
        assert abs(f["rms"][3] - f["residuals"].attrs["rms_ref"]) < 1e-12  # 0.25 is level 3
        law = law_from_fit(f)
        assert law.params["alpha_t"] == f["params"].attrs["alpha_t"]
    law2 = law_from_fit(out)
    assert law2.params == law.params


def test_fit_refuses_nft_artifacts_that_cannot_constrain_it(tmp_path):
    """Two levels, or fn_ref outside the levels: InputError naming the file and the key."""
    nft_path, cfg = gw_nft(tmp_path / "two.h5", [0.1, 0.25], n=10, K=2, M=21)
    with pytest.raises(InputError, match=r"two\.h5.*nft\.fn"):
        run_fit(tmp_path, nft_path, cfg)
    nft_path, cfg = gw_nft(tmp_path / "low.h5", [0.05, 0.1, 0.15], n=10, K=2, M=21)
    with pytest.raises(InputError, match=r"fit\.fn_ref.*low\.h5"):
        run_fit(tmp_path, nft_path, cfg)
    assert not (tmp_path / "fit.h5").exists()


def test_fit_refuses_an_incomplete_nft_artifact(tmp_path):
    """An nft artifact without ft_mean is refused with ArtifactError naming the dataset."""
    cfg = resolve({})
    p = tmp_path / "bad.h5"
    with atomic_artifact(p, "nft", dump_config(cfg)) as f:
        put(f, "fn", FN, "MPa")
        put(f, "u", np.linspace(0, 0.02, 11), "mm")
    with open_artifact(p, "nft") as nft:
        with pytest.raises(ArtifactError, match="ft_mean"):
            fit_stage.run(cfg, None, {"nft": nft}, TqdmBars(shown=False))


def _drawn_lines(monkeypatch):
    """Patch the fit figures' ``save`` to record, per PNG name, every axis's lines as
    ``(x, y, linestyle, marker)`` before the figure is written."""
    from meso_macro.plot import fit as plot_fit

    drawn, save = {}, plot_fit.save

    def record(fig, path):
        drawn[path.name] = [[(np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(),
                                                                            float),
                              ln.get_linestyle(), ln.get_marker()) for ln in ax.get_lines()]
                            for ax in fig.axes]
        return save(fig, path)

    monkeypatch.setattr(plot_fit, "save", record)
    return drawn


def _has_line(lines, x, y, style=None, marker=None):
    """One of ``lines`` draws exactly ``(x, y)`` (to 1e-12), with the style/marker if given."""
    return any(lx.shape == np.shape(x) and np.allclose(lx, x, rtol=1e-12, atol=0)
               and np.allclose(ly, y, rtol=1e-12, atol=0)
               and style in (None, ls) and marker in (None, mk) for lx, ly, ls, mk in lines)


def test_fit_figures_draw_the_artifacts_curves(tmp_path, monkeypatch):
    """mmc plot fit.h5 draws fit.h5's own data: Fig 3 the NFT mean curve of every level
    (solid, u in µm) and the macro law's curve (open circles, every k-th point); Fig 4 the
    NFT's and the law's μ_ss = ft_ss/fn at the levels and the law's T(fn)/fn (dashed);
    the forms figure every form's 100·rms_rel and 100·|steady_err|.  Two artifacts: 7 PNGs,
    one joint Fig 4 holding both surfaces' points."""
    from meso_macro.plot.fit import plot

    drawn = _drawn_lines(monkeypatch)
    outs = []
    for rz, name in ((0.02, "a"), (0.0565, "b")):
        nft_path, cfg = gw_nft(tmp_path / f"nft_{name}.h5", [0.05, 0.15, 0.3], n=12, K=2,
                               M=41, rz=rz)
        outs.append(run_fit(tmp_path, nft_path, cfg, f"fit_{name}.h5")[0])
    pngs = plot(outs, tmp_path / "fig")
    assert sorted(p.name for p in pngs) == sorted(drawn) and len(pngs) == 7
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in pngs)
    for out in outs:
        with open_artifact(out, "fit") as f:
            fn, u, meso, macro = (f[k][()] for k in ("fn", "u", "ft_meso", "ft_macro"))
            ss_meso, ss_macro = f["ft_ss_meso"][()], f["ft_ss_macro"][()]
            forms = {k: (g["rms_rel"][()], g["steady_err"][()]) for k, g in f["forms"].items()
                     if "rms_rel" in g}
            law = law_from_fit(f)
        (fig3,) = drawn[f"{out.stem}_fig3_ft_u.png"]
        step = max(1, u.size // 18)
        for lvl in range(fn.size):
            assert _has_line(fig3, 1e3 * u, meso[lvl], style="-"), lvl
            assert _has_line(fig3, 1e3 * u[::step], macro[lvl, ::step], marker="o"), lvl
        for fig4 in (drawn[f"{out.stem}_fig4_mu_fn.png"][0], drawn["fit_fig4_mu_fn.png"][0]):
            assert _has_line(fig4, fn, ss_meso / fn) and _has_line(fig4, fn, ss_macro / fn)
        x = np.linspace(fn[0] * 0.8, fn[-1] * 1.05, 200)
        assert _has_line(drawn[f"{out.stem}_fig4_mu_fn.png"][0], x, law.strength(x) / x,
                         style="--")
        rms_ax, err_ax = drawn[f"{out.stem}_forms.png"]
        assert len(forms) == 4
        for rms_rel, steady_err in forms.values():
            assert _has_line(rms_ax, fn, 100 * rms_rel)
            assert _has_line(err_ax, fn, 100 * np.abs(steady_err))


# ----------------------------------------------------------------------------- CLI
def test_cli_fit_in_process_with_the_real_nft_stage(tmp_path):
    """mmc nft → mmc fit in-process: exit 0 and small residuals; fn_ref outside the levels
    and a 2-level NFT exit 2 with one line naming fit.fn_ref / nft.fn."""
    from click.testing import CliRunner

    from meso_macro import cli

    cfg = tmp_path / "quick.yaml"
    cfg.write_text(yaml.safe_dump({"surface": {"n": 30}, "nft": {
        "fn": [0.05, 0.1, 0.25, 0.3], "realizations": 3, "n_u": 101}}))
    run = CliRunner()
    nft = tmp_path / "nft.h5"
    r = run.invoke(cli.main, ["nft", str(cfg), "-o", str(nft), "-q"])
    assert r.exit_code == 0, r.output
    fit = tmp_path / "fit.h5"
    r = run.invoke(cli.main, ["fit", str(cfg), "--nft", str(nft), "-o", str(fit), "-q"])
    assert r.exit_code == 0, r.output
    with open_artifact(fit, "fit") as f:
        assert f["residuals"].attrs["rms_ref_rel"] < 0.03
    r = run.invoke(cli.main, ["fit", str(cfg), "--nft", str(nft), "-o",
                              str(tmp_path / "x.h5"), "-q", "--set", "fit.fn_ref=0.4"])
    assert r.exit_code == 2 and "fit.fn_ref" in r.output
    assert len(r.output.strip().splitlines()) == 1
    assert not (tmp_path / "x.h5").exists()
    nft2 = tmp_path / "nft2.h5"
    r = run.invoke(cli.main, ["nft", str(cfg), "-o", str(nft2), "-q", "--set",
                              "nft.fn=[0.1, 0.25]"])
    assert r.exit_code == 0, r.output
    r = run.invoke(cli.main, ["fit", str(cfg), "--nft", str(nft2), "-o",
                              str(tmp_path / "y.h5"), "-q", "--set", "nft.fn=[0.1, 0.25]"])
    assert r.exit_code == 2 and "nft.fn" in r.output, r.output


def test_fit_refuses_a_curve_whose_rise_is_not_resolved(tmp_path):
    """With n_u = 11 over 20 um the stick-to-slip rise (~4 um) holds < 4 points: r is not
    identifiable, so fit exits 2 naming nft.n_u instead of returning a wrong r."""
    import yaml
    from click.testing import CliRunner

    from meso_macro.cli import main

    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump({"surface": {"n": 20, "side": 0.2},
                                   "nft": {"fn": [0.05, 0.1, 0.25], "realizations": 2,
                                           "n_u": 11}}))
    r = CliRunner()
    assert r.invoke(main, ["nft", str(cfg), "-o", str(tmp_path / "n.h5"), "-q"]).exit_code == 0
    res = r.invoke(main, ["fit", str(cfg), "--nft", str(tmp_path / "n.h5"), "-o",
                          str(tmp_path / "f.h5"), "-q"])
    assert res.exit_code == 2 and "nft.n_u" in res.stderr and not (tmp_path / "f.h5").exists()


# ----------------------------------------------------------------------------- law forms
def test_on_a_wide_scene_exp_misses_the_targets_and_the_default_form_meets_them(tmp_path):
    """GW surface (40×40, 3 realizations), Rz 40 µm, fn 0.01-0.5 MPa (a 50× range): the
    default form (table-kt: T = τ Sr_NFT by PCHIP, αt = c kt(fn)) meets steady error ≤ 1 %
    and curve RMS ≤ 2 % of the steady stress at every level, while the paper's exp-constant
    form, fitted on the same data and stored beside it (forms/exp-constant), misses them."""
    levels = [0.01, 0.03, 0.1, 0.2, 0.35, 0.5]
    nft_path, cfg = gw_nft(tmp_path / "nft.h5", levels, n=40, K=3, M=201, rz=0.04)
    out, summary = run_fit(tmp_path, nft_path, cfg)
    assert summary["form"] == "table-kt"
    with open_artifact(out, "fit") as f:
        assert np.abs(f["steady_err"][()]).max() <= 0.01
        assert f["rms_rel"][()].max() <= 0.02
        g = f["forms/exp-constant"]
        assert np.abs(g["steady_err"][()]).max() > 0.03, g["steady_err"][()]
        assert g["rms_rel"][()].max() > 0.04, g["rms_rel"][()]
        assert set(f["forms"]) == {"table-kt", "table-constant", "exp-kt", "exp-constant"}
        assert np.array_equal(f["forms/table-kt/rms"][()], f["rms"][()])
    per_level = [x for x in summary["lines"] if x.startswith("table-kt fn=")]
    assert len(per_level) == len(levels)
    assert sum(x.startswith("form ") for x in summary["lines"]) == 4


def _table_kt_curves():
    """A table-kt law (c = 1.09, r = 1500 /mm; T = 0.24 fn^0.9, kt = 240 fn^0.8) driven on
    4001 points with 50 substeps and sampled at 201: ``(fn, T, kt, c, r, u, ft)``."""
    fn = np.array([0.01, 0.025, 0.05, 0.1, 0.2, 0.3])
    T = 0.4 * 0.6 * fn ** 0.9
    kt = 240.0 * fn ** 0.8
    c, r = 1.09, 1500.0
    true = dict(alpha_n=50.0, alpha_t=1.0, tau=0.4, b=2.0, r=r, sliding="table",
                stiffness="table", fn_levels=list(fn), T_levels=list(T),
                alpha_t_levels=list(c * kt))
    u_fine = np.linspace(0.0, 0.02, 4001)
    ft_fine, _ = macro_curves(true, fn, u_fine, substeps=50)
    return fn, T, kt, c, r, u_fine[::20], ft_fine[:, ::20]


def test_fit_recovers_a_known_table_law_from_curves_made_with_a_finer_step():
    """No inverse crime: curves of a table-kt law (c = 1.09, r = 1500 /mm) generated on
    4001 points with 50 substeps, sampled at 201 points and fitted with 20 substeps per
    interval, give back c and r within 0.5 % and 1 %."""
    fn, T, kt, c, r, u, ft = _table_kt_curves()
    res = identify(LevelData(fn, u, ft, kn=np.full(6, 50.0), kt=kt, tau=0.4,
                             T_full=T),
                   options(fn_ref=0.1, substeps=20, sliding="table", stiffness="kt"))
    assert abs(res.alpha_t_scale / c - 1) < 0.005, res.alpha_t_scale
    assert abs(res.r / r - 1) < 0.01, res.r
    assert np.allclose(res.alpha_t_levels, res.alpha_t_scale * kt, rtol=1e-12)


def test_fit_refuses_a_form_the_nft_cannot_identify_with_exit_2_and_one_line(tmp_path):
    """alpha_t following kt needs kt > 0 at every level: an NFT with kt = 0 at one level
    makes `mmc fit` (fit.stiffness=kt) exit 2 with one line naming fit.stiffness and write
    nothing; with fit.stiffness=constant the fit runs and records the refused forms."""
    import h5py
    from click.testing import CliRunner

    from meso_macro.cli import main

    nft_path, cfg = gw_nft(tmp_path / "nft.h5", [0.05, 0.1, 0.25, 0.3], n=20, K=2, M=101)
    with h5py.File(nft_path, "r+") as f:
        kt = f["kt"][()]
        kt[0] = 0.0
        f["kt"][...] = kt
    cfgp = tmp_path / "c.yaml"
    cfgp.write_text(yaml.safe_dump({"surface": {"n": 20},
                                    "nft": {"fn": [0.05, 0.1, 0.25, 0.3]}}))
    run = CliRunner()
    res = run.invoke(main, ["fit", str(cfgp), "--nft", str(nft_path), "-o",
                            str(tmp_path / "f.h5"), "-q"])
    assert res.exit_code == 2 and "fit.stiffness" in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "f.h5").exists()
    res = run.invoke(main, ["fit", str(cfgp), "--nft", str(nft_path), "-o",
                            str(tmp_path / "g.h5"), "-q", "--set", "fit.stiffness=constant"])
    assert res.exit_code == 0, res.output
    with open_artifact(tmp_path / "g.h5", "fit") as f:
        assert "fit.stiffness" in f["forms/exp-kt"].attrs["refused"]
        assert f["params"].attrs["form"] == "table-constant"


def test_rigid_levels_are_capped_at_k_max_and_left_out_of_the_alpha_t_r_fit():
    """The table-kt law above (c = 1.09, r = 1500 /mm) plus two levels in full contact on
    the BEM (ft = tau for every u > 0, kn = kt = inf, T = tau: a rigid-plastic interface,
    docs/model.md §3.6, §6.5).  Their rise is resolved by no sliding point, so they take no
    part in the least squares: the law's alpha_t at the other levels (c times kt in series
    with k_max) comes back within 1 % (kt/k_max reaches 0.9 % there, which one scale c
    absorbs only on average) and r within 1 %; the rigid levels' knots are T = tau and
    alpha_t = c k_max, and alpha_n is kn(fn_ref) in series with k_max."""
    fn, T, kt, c, r, u, ft = _table_kt_curves()
    k_max = 1.0e4
    rigid = np.where(u > 0, 0.4, 0.0)
    fn2 = np.r_[fn, 0.4, 0.5]
    ft2 = np.vstack([ft, rigid, rigid])
    inf2 = np.array([np.inf, np.inf])
    res = identify(LevelData(fn2, u, ft2, kn=np.r_[np.full(6, 50.0), inf2],
                             kt=np.r_[kt, inf2], tau=0.4, T_full=np.r_[T, 0.4, 0.4]),
                   options(fn_ref=0.1, substeps=20, sliding="table", stiffness="kt",
                           k_max=k_max))
    assert res.fitted.tolist() == [True] * 6 + [False] * 2
    np.testing.assert_allclose(res.alpha_t_levels[:6], c * kt, rtol=0.01)
    assert abs(res.r / r - 1) < 0.01, res.r
    assert res.alpha_n == pytest.approx(1.0 / (1.0 / 50.0 + 1.0 / k_max), rel=1e-14)
    assert res.k_max == k_max
    np.testing.assert_allclose(res.alpha_t_levels[6:], res.alpha_t_scale * k_max, rtol=1e-12)
    np.testing.assert_allclose(res.T_levels[6:], 0.4)
    assert all("not in the alpha_t, r fit" in line for line in res.lines()[6:])


def test_k_max_defaults_to_a_thousand_contact_elements_stiffness():
    """fit.k_max null is 1000 E / h_contact (1000 x 1.5 / 0.2 = 7500 MPa/mm on the paper
    mesh); a number is taken as given."""
    cfg = resolve({"material": {"E": 1.5}, "fem": {"mesh": {"h_contact": 0.2}}})
    assert fit_stage.k_max_of(cfg) == pytest.approx(7500.0, rel=1e-12)
    cfg["fit"]["k_max"] = 123.0
    assert fit_stage.k_max_of(cfg) == 123.0


def test_fig3_marks_the_levels_left_out_of_the_alpha_t_r_fit(tmp_path, monkeypatch):
    """A level whose fitted flag is False (a rigid step, docs/model.md §3.6) is drawn dotted
    and its legend entry says it is not in the αt, r fit; a measured map's title names the
    scan instead of an Rz it does not have."""
    from meso_macro.plot import fit as plot_fit
    from meso_macro.plot.style import pyplot, surface_label

    assert surface_label({"source": "file", "file": "/data/plu-1.plu", "rz": 0.02}) == \
        "scan plu-1.plu"
    assert surface_label({"source": "gaussian", "rz": 0.0565}) == "Rz = 56.5 µm"
    seen = {}

    def record(fig, path):
        (ax,) = fig.axes
        seen["lines"] = [(ln.get_linestyle(), ln.get_label(), np.asarray(ln.get_ydata()))
                         for ln in ax.get_lines()]
        seen["title"] = ax.get_title()
        return path

    monkeypatch.setattr(plot_fit, "save", record)
    u = np.linspace(0, 2e-3, 21)
    meso = np.stack([0.3 * (1 - np.exp(-u / 2e-4)), np.where(u > 0, 0.4, 0.0)])
    d = {"fn": np.array([0.005, 0.2]), "u": u, "ft_meso": meso, "ft_macro": meso * 0.99,
         "ft_meso_std": None, "fitted": np.array([True, False]),
         "surface": surface_label({"source": "file", "file": "plu-1.plu"}),
         "params": {"form": "exp-constant", "alpha_t": 9949.0, "r": 7776.0, "b": 1.0}}
    plot_fit._fig3(pyplot(), d, tmp_path / "f_fig3_ft_u.png")
    by_label = {lab: (ls, y) for ls, lab, y in seen["lines"]}
    ls, y = by_label["0.005 MPa"]
    assert ls == "-" and np.array_equal(y, meso[0])
    ls, y = by_label["0.2 MPa (not in αt, r fit)"]
    assert ls == ":" and np.array_equal(y, meso[1])
    assert seen["title"].startswith("scan plu-1.plu") and "Rz" not in seen["title"]
