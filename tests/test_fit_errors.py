"""The estimated errors of the NFT's values carried into fit.h5 and drawn by ``mmc plot``.

nft.h5 ``error/sr`` and ``error/ft_ss`` are relative errors per level (attribute ``method``).
fit.h5 ``errors/T`` and ``errors/mu_ss`` are the absolute ones of the values the fit takes
from the NFT, in closed form:

    errors/T_l     = error/sr_l · τ Sr_l             (Sr_l the realization mean at u_max)
    errors/T_l     = error/ft_ss_l · ft_ss_l         (an nft.h5 without sr: T_l is ft_ss_l)
    errors/mu_ss_l = error/ft_ss_l · mu_ss_l         (mu_ss_l the realization mean)

each with the nft.h5 dataset's ``method``; NaN stays NaN, and an nft.h5 without ``error/``
gives NaN and the method "not estimated (the nft artifact has no error/)".  The nft artifact
is made by ``mmc nft`` in-process once per module; each test copies it and writes its own
``error/`` with :func:`meso_macro.artifacts.put` (Fletcher32 like every dataset, so the
artifact still passes its checksums).
"""

import shutil

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.artifacts import artifact_config, open_artifact, put
from meso_macro.cli import main
from meso_macro.stages._nft_levels import NOT_ESTIMATED

SR_METHOD = "test: prescribed relative error of Sr"
FT_METHOD = "test: prescribed relative error of the steady ft"
REL_SR = np.array([0.02, 0.0, np.nan])
REL_FT = np.array([0.031, 0.012, 0.004])


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A config of 3 levels on a 20 x 20 surface, 2 realizations, and its nft.h5 by mmc nft."""
    d = tmp_path_factory.mktemp("fit_errors")
    cfg = d / "c.yaml"
    cfg.write_text(yaml.safe_dump({"surface": {"n": 20, "rz": 0.02}, "nft": {
        "fn": [0.05, 0.1, 0.25], "realizations": 2, "n_u": 41, "protocols": False}}))
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(d / "nft.h5"), "-q"])
    assert res.exit_code == 0, res.output
    return cfg, d / "nft.h5"


def with_errors(made, tmp_path, errors=None, drop=()):
    """A copy of the module's nft.h5 with ``error/`` replaced by ``errors`` (name ->
    (values, method)), or without ``error/`` (``errors`` None), and without ``drop``."""
    nft = tmp_path / "nft.h5"
    shutil.copy(made[1], nft)
    with h5py.File(nft, "r+") as f:
        for name in ("error", *drop):
            if name in f:
                del f[name]
        if errors is not None:
            g = f.create_group("error")
            for name, (values, method) in errors.items():
                put(g, name, np.asarray(values, float), "-", method=method,
                    doc=f"relative estimated error of {name}")
    return nft


def fit(made, nft, tmp_path, name="fit.h5"):
    """``mmc fit`` in-process on ``nft``; the run's result and the fit.h5 path."""
    out = tmp_path / name
    res = CliRunner().invoke(main, ["fit", str(made[0]), "--nft", str(nft), "-o", str(out),
                                    "-q"])
    return res, out


def read(path, *names):
    with open_artifact(path) as f:
        return [(f[n][()], str(f[n].attrs["method"])) for n in names]


PRESCRIBED = {"sr": (REL_SR, SR_METHOD), "ft_ss": (REL_FT, FT_METHOD),
              "kn": (np.full(3, 0.01), "test"), "kt": (np.full(3, 0.01), "test")}


def test_fit_writes_the_error_of_t_as_error_sr_times_tau_sr_and_of_mu_ss_from_error_ft_ss(
        made, tmp_path):
    """errors/T = error/sr · τ mean_k Sr[:, k, -1] and errors/mu_ss = error/ft_ss · mean_k
    mu_ss exactly (the same floating-point operations), NaN where error/sr is NaN, 0 where it
    is 0; each dataset carries its nft.h5 method; mmc fit's line states the largest relative
    error of T over the levels, 2 %."""
    nft = with_errors(made, tmp_path, PRESCRIBED)
    res, out = fit(made, nft, tmp_path)
    assert res.exit_code == 0, res.output
    with open_artifact(nft, "nft") as f:
        tau = float(artifact_config(f)["material"]["tau"])
        T = tau * np.asarray(f["sr"][:, :, -1], float).mean(axis=1)
        mu = np.asarray(f["mu_ss"][()], float).mean(axis=1)
    (eT, mT), (emu, mmu) = read(out, "errors/T", "errors/mu_ss")
    np.testing.assert_array_equal(eT, REL_SR * T)
    np.testing.assert_array_equal(emu, REL_FT * mu)
    assert eT[1] == 0.0 and np.isnan(eT[2]) and eT.shape == (3,)
    assert (mT, mmu) == (SR_METHOD, FT_METHOD)
    line = [ln for ln in res.output.splitlines() if "error of T" in ln]
    assert line == [f"mmc fit: error of T (NFT sliding stress): at most 2 % over the levels "
                    f"({SR_METHOD})"]


def test_an_nft_without_sr_takes_the_error_of_t_from_error_ft_ss_times_the_steady_ft(
        made, tmp_path):
    """Without nft.h5 sr the fit's T_l is the steady-window mean ft_ss_l (fit.h5 ft_ss_meso),
    so errors/T = error/ft_ss · ft_ss_meso exactly, with error/ft_ss's method."""
    nft = with_errors(made, tmp_path, PRESCRIBED, drop=("sr",))
    res, out = fit(made, nft, tmp_path)
    assert res.exit_code == 0, res.output
    (eT, mT), = read(out, "errors/T")
    with open_artifact(out, "fit") as f:
        np.testing.assert_array_equal(eT, REL_FT * f["ft_ss_meso"][()])
    assert mT == FT_METHOD


def test_an_nft_artifact_without_error_gives_nan_errors_and_says_they_are_not_estimated(
        made, tmp_path):
    """An nft.h5 older than error/: fit runs, errors/T and errors/mu_ss are NaN at every level
    with method "not estimated (the nft artifact has no error/)", and mmc fit's line says so."""
    nft = with_errors(made, tmp_path, None)
    res, out = fit(made, nft, tmp_path)
    assert res.exit_code == 0, res.output
    for err, method in read(out, "errors/T", "errors/mu_ss"):
        assert err.shape == (3,) and np.isnan(err).all() and method == NOT_ESTIMATED
    assert f"mmc fit: error of T (NFT sliding stress): {NOT_ESTIMATED}" in res.output


@pytest.mark.parametrize("values,what", [(np.full(4, 0.01), "shape"),
                                         (np.array([0.01, -0.01, 0.01]), "negative")])
def test_an_error_dataset_of_another_shape_or_negative_is_refused_in_one_line(
        made, tmp_path, values, what):
    """error/sr of 4 values for 3 levels, or a negative relative error: exit 2, one line naming
    nft.h5 and error/sr, no fit.h5."""
    nft = with_errors(made, tmp_path, {"sr": (values, SR_METHOD), "ft_ss": (REL_FT, FT_METHOD)})
    res, out = fit(made, nft, tmp_path)
    assert res.exit_code == 2, res.output
    line = res.stderr.strip()
    assert "\n" not in line and "nft.h5" in line and "error/sr" in line and what in line
    assert not out.exists()


def _recording(monkeypatch, module):
    """Patch ``module.save`` to keep every figure's axes and caption text before saving."""
    seen, save = {}, module.save

    def record(fig, path):
        seen[path.name] = ([list(ax.containers) for ax in fig.axes],
                           " ".join(t.get_text() for t in fig.texts).replace("\n", " "))
        return save(fig, path)

    monkeypatch.setattr(module, "save", record)
    return seen


def _half_bars(container) -> list[float]:
    """Half length of each point's vertical bar of an ErrorbarContainer (NaN: no bar)."""
    (segs,) = container.lines[2]
    return [float(s[1, 1] - s[0, 1]) / 2 if len(s) else np.nan for s in segs.get_segments()]


def _capped(containers):
    from matplotlib.container import ErrorbarContainer

    return [c for c in containers if isinstance(c, ErrorbarContainer) and c.lines[1]]


def test_mmc_plot_draws_mu_and_sr_of_the_nft_and_mu_of_the_fit_with_their_estimated_errors(
        made, tmp_path, monkeypatch):
    """nft figure: mu_ss(fn) and Sr(fn) panels with capped bars of error/ft_ss · mean mu_ss and
    error/sr · mean Sr at u_max (none where NaN); fit Fig. 4: capped bars errors/mu_ss; the
    captions name the methods.  PNGs are written."""
    from meso_macro.plot import fit as plot_fit, nft as plot_nft

    nft = with_errors(made, tmp_path, PRESCRIBED)
    res, out = fit(made, nft, tmp_path)
    assert res.exit_code == 0, res.output
    seen = _recording(monkeypatch, plot_nft)
    pngs = plot_nft.plot([nft], tmp_path / "fig")
    seen_fit = _recording(monkeypatch, plot_fit)
    pngs += plot_fit.plot([out], tmp_path / "fig")
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    with open_artifact(nft, "nft") as f:
        mu = f["mu_ss"][()].mean(axis=1)
        sr = f["sr"][:, :, -1].mean(axis=1)
    (mu_ax, sr_ax), caption = seen["nft_mu_ss.png"]
    (c_mu,), (c_sr,) = _capped(mu_ax), _capped(sr_ax)
    np.testing.assert_allclose(_half_bars(c_mu), REL_FT * mu, rtol=1e-9)
    np.testing.assert_allclose(_half_bars(c_sr), REL_SR * sr, rtol=1e-9, atol=1e-15)
    assert FT_METHOD in caption and SR_METHOD in caption
    (fig4,), caption = seen_fit["fit_fig4_mu_fn.png"]
    (c_fit,) = _capped(fig4)
    (emu, _), = read(out, "errors/mu_ss")
    np.testing.assert_allclose(_half_bars(c_fit), emu, rtol=1e-9)
    assert FT_METHOD in caption and "±1 estimated error" in caption


def test_mmc_plot_of_an_nft_without_error_draws_no_estimated_bars_and_says_why(
        made, tmp_path, monkeypatch):
    """An nft.h5 without error/ (and its fit.h5): no capped error bars on either figure, and
    the caption says the errors are not estimated."""
    from meso_macro.plot import fit as plot_fit, nft as plot_nft

    nft = with_errors(made, tmp_path, None)
    res, out = fit(made, nft, tmp_path)
    assert res.exit_code == 0, res.output
    seen = _recording(monkeypatch, plot_nft)
    plot_nft.plot([nft], tmp_path / "fig")
    seen_fit = _recording(monkeypatch, plot_fit)
    plot_fit.plot([out], tmp_path / "fig")
    for axes, caption in (seen["nft_mu_ss.png"], seen_fit["fit_fig4_mu_fn.png"]):
        assert all(not _capped(c) for c in axes)
        assert caption.startswith("No estimated-error bars: not estimated"), caption
