"""The paper's report (meso_macro.paper.report): mesoscale figures with their estimated errors,
and the verdicts of the tendencies with their margins, rendered from a synthetic study folder."""

import h5py
import numpy as np
import pytest

from meso_macro.paper import report
from meso_macro.artifacts import atomic_artifact, put
from meso_macro.config import dump_config, resolve

FN = (0.05, 0.1, 0.2)
GW_METHOD = "standard error of the realization mean"
BEM_METHOD = "grid error (Richardson), in quadrature with the realization standard error"


def nft_artifact(path, mu, rz, sr=(0.1, 0.2, 0.3), kn=(1500.0, 2500.0, 4000.0),
                 model="gw"):
    """A published nft.h5 (root attributes, checksummed datasets) with two identical
    realizations of the per-level μ_ss, Sr, kn (kt = kn / 2) and ft = μ fn on 5 samples."""
    mu, sr, kn, fn = (np.asarray(x, float) for x in (mu, sr, kn, FN))
    K, M = 2, 5
    with atomic_artifact(path, "nft", dump_config(resolve({}))) as f:
        put(f, "fn", fn, "MPa")
        put(f, "u", np.linspace(0.0, 0.01, M), "mm")
        put(f, "mu_ss", np.repeat(mu[:, None], K, 1), "-")
        put(f, "sr", np.repeat(np.repeat(sr[:, None, None], K, 1), M, 2), "-")
        put(f, "ft_mean", np.repeat((mu * fn)[:, None], M, 1), "MPa")
        put(f, "kn", np.repeat(kn[:, None], K, 1), "MPa/mm")
        put(f, "kt", np.repeat(kn[:, None] / 2, K, 1), "MPa/mm")
        f.create_group("params").attrs["rz"] = rz
        f.attrs["model"] = model
        f.attrs["wall_time_s"] = 1.5
    return path


def inject_errors(path, method, **rel):
    """Add ``error/<name>`` (relative, per level) to a published nft.h5 with the library's
    checksummed ``put``, so that the report's checksum verification still passes."""
    with h5py.File(path, "r+") as f:
        for name, e in rel.items():
            put(f, f"error/{name}", np.broadcast_to(np.asarray(e, float), (len(FN),)).copy(),
                "-", method=method, doc=f"relative estimated error of {name}")


@pytest.fixture
def no_figures(monkeypatch):
    """The report without its figures (the plot functions are tested with the stages)."""
    monkeypatch.setattr(report, "_figures", lambda study, outdir: {})
    monkeypatch.setattr(report, "_bem_figures", lambda folder, bem, gw: [])


def _rows(md, first_cell):
    return [[c.strip() for c in ln.split("|")[1:-1]] for ln in md.splitlines()
            if ln.startswith(f"| {first_cell} |")]


def test_the_report_prints_every_mesoscale_figure_with_the_error_injected_into_nft_h5(
        tmp_path, no_figures):
    """error/ft_ss 2 %, error/sr 1 %, error/kn 10 % and error/kt NaN on Rz 20 µm's NFT: its
    level rows read μ_ss 0.800 ± 0.016, Sr 0.1000 ± 0.0010, T = τ Sr (τ = 0.4 MPa, the
    default) 0.04000 ± 0.00040 (Sr's 1 %), kn 1500 ± 150 and kt without ±; the NFT without
    error/ prints its figures bare; the method is said once, before the table, with the
    artifact without error/ named."""
    nft_artifact(tmp_path / "nft-rz20.h5", (0.8, 0.7, 0.6), 0.02)
    nft_artifact(tmp_path / "nft-rz56.h5", (0.5, 0.45, 0.4), 0.0565)
    inject_errors(tmp_path / "nft-rz20.h5", GW_METHOD, ft_ss=0.02, sr=0.01, kn=0.1,
                  kt=np.nan)
    md = report.write_report(tmp_path).read_text()
    nft_part = md.split("## 1.")[1].split("## 2.")[0]
    rows = _rows(nft_part, "nft-rz20")
    assert rows[0] == ["nft-rz20", "20.0", "0.05", "0.800 ± 0.016", "0.1000 ± 0.0010",
                       "0.04000 ± 0.00040", "1500 ± 150", "750.0"]
    assert [r[3] for r in rows] == ["0.800 ± 0.016", "0.700 ± 0.014", "0.600 ± 0.012"]
    assert len(rows) == 3 and all("±" not in c for r in _rows(nft_part, "nft-rz56") for c in r)
    assert md.count(GW_METHOD) == 1
    assert nft_part.index(GW_METHOD) < nft_part.index("| nft-rz20 |")
    assert "nft-rz56 has no `error/`" in nft_part


def test_an_nft_without_error_estimates_renders_and_its_tendencies_hold_or_fail(
        tmp_path, no_figures):
    """Two NFTs without error/ (older artifacts): the report renders, no figure carries ±,
    and the NFT's tendencies are holds (μ falls) and fails (the rougher surface's μ is the
    larger here), their margins (the smallest drop, 0.04) saying the error is not
    estimated."""
    nft_artifact(tmp_path / "nft-rz20.h5", (0.4, 0.36, 0.3), 0.02)
    nft_artifact(tmp_path / "nft-rz56.h5", (0.5, 0.45, 0.4), 0.0565)
    md = report.write_report(tmp_path).read_text()
    assert "±" not in md
    assert "no NFT of this study has `error/` (nft-rz20, nft-rz56;" in md
    assert ("*μ falls with fn (Fig. 4)*: **holds** (Δ = +0.04 at nft-rz20 0.05 → 0.1 MPa, "
            "error not estimated)") in md
    assert "*The smoother surface has the larger μ (Fig. 4)*: **fails**" in md
    assert "**within error**" not in md


def test_the_bem_comparison_tables_the_errors_and_the_verdicts_with_their_margins(
        tmp_path, no_figures):
    """A GW folder with 1 % errors and a bem/ folder whose 5 % grid errors exceed the drops
    of its μ (0.01 between levels): the BEM-vs-GW table carries ± on both mesoscales (the
    Sr ratio with the combined relative error), the tendency table shows μ falls with fn
    holding under GW and within error under the BEM with the margin (the step closest to its
    error: Rz 20 µm's first, 0.01 against sqrt(0.04² + 0.0395²)), the smoother surface's
    larger μ holding under both, and counts the verdicts; both methods are said once, in
    section 1."""
    for rz, mu in (("rz20", (0.8, 0.7, 0.6)), ("rz56", (0.5, 0.45, 0.4))):
        nft_artifact(tmp_path / f"nft-{rz}.h5", mu, 0.02)
        inject_errors(tmp_path / f"nft-{rz}.h5", GW_METHOD, ft_ss=0.01, sr=0.01)
    for rz, mu in (("rz20", (0.8, 0.79, 0.78)), ("rz56", (0.5, 0.49, 0.48))):
        nft_artifact(tmp_path / "bem" / f"nft-{rz}.h5", mu, 0.02, sr=(0.2, 0.4, 0.6),
                     model="bem")
        inject_errors(tmp_path / "bem" / f"nft-{rz}.h5", BEM_METHOD, ft_ss=0.05, sr=0.02)
    md = report.write_report(tmp_path).read_text()
    bem_part = md.split("## 6.")[1]
    row = _rows(bem_part, "rz20")[0]
    assert row == ["rz20", "0.05", "0.800 ± 0.008", "0.800 ± 0.040", "0.1000 ± 0.0010",
                   "0.2000 ± 0.0040", f"0.500 ± {0.5 * np.hypot(0.01, 0.02):.3f}"]
    mu_row = _rows(bem_part, "μ falls with fn (Fig. 4)")[0]
    assert mu_row[1] == "**holds**" and mu_row[3] == "**within error**"
    assert mu_row[4] == "Δ = +0.01 at nft-rz20 0.05 → 0.1 MPa against a combined error of 0.056"
    smoother = _rows(bem_part, "The smoother surface has the larger μ (Fig. 4)")[0]
    assert smoother[1] == smoother[3] == "**holds**"
    assert ("Under the BEM 2 of the paper's 7 tendencies were evaluated (the runs `make "
            "paper` writes into bem/): 1 hold, 1 within error, 0 fail.") in bem_part
    assert md.count(GW_METHOD) == 1 and md.count(BEM_METHOD) == 1
    assert md.index(BEM_METHOD) < md.index("## 2.")
