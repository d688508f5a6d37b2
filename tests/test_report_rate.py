"""The report's friction-in-time section (meso_macro/paper/rate.py), rendered from a synthetic
rate/ folder whose numbers have closed forms, and without one."""

import numpy as np
import pytest

from meso_macro.artifacts import atomic_artifact, put
from meso_macro.config import dump_config, resolve
from meso_macro.paper import rate, report

FN = np.array([0.1, 0.25])
PHASE = np.array([0, 1, 1, 2, 2, 1, 1, 2, 2, 1, 1], dtype=np.int8)
FX = np.array([0.0, 0.3, 0.5, 0.5, 0.5, 0.6, 0.5, 0.5, 0.5, 0.7, 0.5])


def _fem(path, fx, velocity, phase=None, holds=None):
    """A fem.h5 whose contact/fn at the last step is (0.1, 0.2, 0) MPa on areas (1, 3, 1) mm²
    (mean pressure (0.1 + 0.6) / 4 = 0.175 MPa) and whose force is (-fx, 0, 1) N."""
    fx = np.atleast_1d(np.asarray(fx, float))
    T = fx.size
    cfg = resolve({"fem": {"velocity": velocity}})
    with atomic_artifact(path, "fem", dump_config(cfg)) as f:
        put(f, "time", np.arange(T, dtype=float), "s")
        put(f, "force", np.c_[-fx, np.zeros(T), np.ones(T)], "N")
        put(f, "contact/fn", np.tile([0.1, 0.2, 0.0], (T, 1)), "MPa")
        put(f, "mesh/contact_area", np.array([1.0, 3.0, 1.0]), "mm^2")
        if phase is not None:
            put(f, "phase", phase, "-")
            put(f, "holds", np.asarray(holds, float), "s")


def _nft(path):
    """rate/mu_ss rows (0.5, 0.6, 0.7) and (0.35, 0.45, 0.55) at v = 0.01, 0.1, 1 mm/s; a
    slide-hold-slide with u = (0, 1, 2, 2, 3, 3, 4) um (first hold after point 2) whose steady
    |ft_mean| is (0.05, 0.1) MPa and peaks ((0.06, 0.07), (0.11, 0.13)) after holds 1, 100 s."""
    with atomic_artifact(path, "nft", dump_config(resolve({}))) as f:
        put(f, "fn", FN, "MPa")
        put(f, "rate/v", np.array([0.01, 0.1, 1.0]), "mm/s")
        put(f, "rate/mu_ss", np.array([[0.5, 0.6, 0.7], [0.35, 0.45, 0.55]]), "-")
        u = np.c_[np.array([0, 1, 2, 2, 3, 3, 4]) * 1e-3, np.zeros(7)]
        ftm = np.zeros((2, 7, 2))
        ftm[:, 2, 0] = (0.05, 0.1)
        put(f, "protocols/slide_hold_slide/u", u, "mm")
        put(f, "protocols/slide_hold_slide/ft_mean", ftm, "MPa")
        put(f, "protocols/slide_hold_slide/peak", np.array([[0.06, 0.07], [0.11, 0.13]]), "MPa")
        put(f, "protocols/slide_hold_slide/t_hold", np.array([1.0, 100.0]), "s")


def _loc(path):
    """points/center: |ft_meso| = FX / 10 and |ft_macro| = FX / 10 but 0.063 at the first
    peak; closure 3 %, history 5 %."""
    meso = np.c_[FX / 10, np.zeros(FX.size)]
    macro = meso.copy()
    macro[5, 0] = 0.063
    with atomic_artifact(path, "localize", dump_config(resolve({}))) as f:
        g = f.create_group("points/center")
        g.attrs.update(closure=0.03, closure_history=0.05)
        put(g, "time", np.arange(FX.size, dtype=float), "s")
        put(g, "ft_meso", meso, "MPa")
        put(g, "ft_macro", macro, "MPa")
        put(g, "hold_steps", np.array([5, 9]), "-")
        put(g, "hold_times", np.array([5.0, 9.0]), "s")
        put(g, "peak_meso", np.array([0.06, 0.07]), "MPa")
        put(g, "peak_macro", np.array([0.063, 0.07]), "MPa")


@pytest.fixture
def no_figures(monkeypatch):
    monkeypatch.setattr(report, "_figures", lambda study, outdir: {})
    monkeypatch.setattr(report, "_bem_figures", lambda folder, bem, gw: [])


def _rows(md, first_cell):
    return [[c.strip() for c in ln.split("|")[1:-1]] for ln in md.splitlines()
            if ln.startswith(f"| {first_cell} |")]


def test_without_rate_runs_the_section_says_how_to_make_them(tmp_path, no_figures):
    """An empty study folder: the report renders and section 7 is the sentence naming
    `make paper-rate`."""
    md = report.write_report(tmp_path).read_text()
    part = md.split("## 7.")[1].splitlines()
    assert part[0] == " Friction in time (docs/rate.md)" and part[2] == rate.MISSING


def test_the_rate_section_tables_the_closed_form_numbers_of_the_synthetic_runs(
        tmp_path, no_figures):
    """Mean pressure 0.175 MPa, halfway between the levels: μ_ss(v) = (0.425, 0.525, 0.625)
    at 0.01, 0.1, 1 mm/s and 0.725 at 10 mm/s (extrapolated in ln v); F_t/F_n = Fx/Fz; the
    FE's peaks after the holds 0.6 and 0.7 N over its steady 0.5 N give 1.2 and 1.4, the NFT's
    (1.2, 1.4) and (1.1, 1.3) at the two levels give 1.15 and 1.35; the localized node's meso
    peaks over its steady 0.05 MPa give 1.2 and 1.4, the FE's 1.26 and 1.4, the peak
    closures |0.06 − 0.063| / 0.063 = 4.76 % and 0 %; a PNG figure is drawn."""
    d = tmp_path / "rate"
    d.mkdir()
    _nft(d / "nft.h5")
    for v, fx in ((0.01, 0.5), (1.0, 0.55), (10.0, 0.6)):
        _fem(d / f"fem-v{v:g}.h5", [fx], v)
    _fem(d / "fem-shs.h5", FX, 0.1, PHASE, [1.0, 100.0])
    _loc(d / "loc-shs-center.h5")
    md = report.write_report(tmp_path).read_text()
    part = md.split("## 7.")[1]
    assert _rows(part, "fem-v0.01")[0] == ["fem-v0.01", "0.01", "1", "0.5", "0.5000", "0.1750",
                                           "0.4250", "1.176"]
    assert _rows(part, "fem-v1")[0][6] == "0.6250"
    assert _rows(part, "fem-v10")[0][6] == "0.7250 (extrapolated)"
    assert [r[1:] for r in _rows(part, "1")[:1]] == [["1.2000", "1.1500"]]
    assert [r[1:] for r in _rows(part, "100")[:1]] == [["1.4000", "1.3500"]]
    loc_rows = [r for r in _rows(part, "1") + _rows(part, "100") if len(r) == 6]
    assert [r[2] for r in loc_rows] == ["1.2000", "1.4000"]
    assert [r[4] for r in loc_rows] == ["1.2600", "1.4000"]
    assert [r[5] for r in loc_rows] == [f"{0.003 / 0.063:.2%}", "0.00%"]
    assert "steady loop closure 3.00%, over the whole history 5.00%" in part
    assert (tmp_path / "figures" / "rate" / "rate.png").stat().st_size > 0
    assert "![rate](figures/rate/rate.png)" in part
