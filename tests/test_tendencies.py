"""The paper's tendencies decided from a study folder (meso_macro.paper.tendencies)."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from meso_macro.artifacts import put
from meso_macro.paper.tendencies import (COUNT, Margin, Verdict, decide, evaluate,
                                         gross_sliding_time)


class Folder:
    """A study of plain h5 files (the artifact checks are the report's, not tested here)."""

    def __init__(self, folder: Path):
        self.paths = {p.stem: p for p in sorted(folder.glob("*.h5"))}

    def names(self, kind):
        return [n for n in self.paths if n.startswith(kind + "-")]

    def open(self, name, stage):
        return h5py.File(self.paths[name], "r")


def _nft(path, mu, rz):
    with h5py.File(path, "w") as f:
        f["fn"] = np.linspace(0.01, 0.3, len(mu))
        f["mu_ss"] = np.asarray(mu, float)[:, None]
        f.create_group("params").attrs["rz"] = rz


def inject_errors(path, method="standard error of the realization mean", **rel):
    """Add nft.h5 ``error/<name>`` (relative, one value per level or one for all) to the NFT
    at ``path``, written with the library's own checksummed ``put`` as the stage does."""
    with h5py.File(path, "r+") as f:
        L = f["fn"].shape[0]
        for name, e in rel.items():
            put(f, f"error/{name}", np.broadcast_to(np.asarray(e, float), (L,)).copy(), "-",
                method=method, doc=f"relative estimated error of {name}")


def _fem(path, fx):
    with h5py.File(path, "w") as f:
        f["force"] = np.array([[0.0, 0, -2.0], [fx, 0, -2.0]])


def _loc(path, points):
    """points: {name: (fn_C, sr_C, time of gross sliding)}; the node's u(t) sticks (zero
    velocity) until that time after A (t = 1), then slides at 0.1 mm/s."""
    t = np.arange(0.0, 20.0, 0.5)
    with h5py.File(path, "w") as f:
        for pt, (fn, sr, tg) in points.items():
            g = f.create_group(f"points/{pt}")
            g["time"] = t
            g["u"] = np.c_[0.1 * np.maximum(t - 1.0 - tg, 0.0), 0 * t]
            g["map_steps"] = np.array([2, 10, 30])
            g["fn"] = np.full(t.size, fn)
            g["sr"] = np.full(t.size, sr)
            g.attrs["closure"] = 0.01


def _study(tmp_path, mu56=(0.6, 0.55, 0.5), sr_pts=(0.5, 0.45, 0.3)):
    _nft(tmp_path / "nft-rz20.h5", (0.9, 0.8, 0.7), 0.02)
    _nft(tmp_path / "nft-rz56.h5", mu56, 0.0565)
    _fem(tmp_path / "fem-rz20-p0.25.h5", 1.0)
    _fem(tmp_path / "fem-rz56-p0.25.h5", 0.7)
    _loc(tmp_path / "loc-rz20-p0.25-center.h5", {"center": (0.2, 0.4, 3.0)})
    _loc(tmp_path / "loc-rz20-p0.45-center.h5", {"center": (0.27, 0.5, 7.0)})
    _loc(tmp_path / "loc-rz20-p0.45-points.h5", {k: (f, s, 5.0) for k, f, s in zip(
        ("i", "ii", "iii"), (0.27, 0.23, 0.15), sr_pts)})
    _loc(tmp_path / "loc-rz20-p0.35-center.h5", {"center": (0.25, 0.44, 5.0)})
    _loc(tmp_path / "loc-rz56-p0.35-center.h5", {"center": (0.25, 0.31, 5.0)})
    return Folder(tmp_path)


def test_a_complete_study_decides_all_seven_tendencies_in_the_papers_order(tmp_path):
    """Every run present: COUNT = 7 tendencies, Figs. 4, 4, 6, 8, 13, 14, 11, all holding on
    numbers built to satisfy them."""
    t = evaluate(_study(tmp_path))
    assert len(t) == COUNT == 7
    assert [x.claim.split("(Fig. ")[1][:-1] for x in t] == ["4", "4", "6", "8", "13", "14", "11"]
    assert all(x.verdict is Verdict.HOLDS for x in t)


def test_a_tendency_the_numbers_contradict_does_not_hold(tmp_path):
    """μ of the rough surface rising with fn breaks 'μ falls with fn' and (above the smooth
    one's) 'smoother has the larger μ'; Sr rising toward the edge breaks Fig. 14 only."""
    t = {x.claim: x.verdict for x in evaluate(_study(tmp_path, mu56=(0.6, 0.7, 0.8),
                                                      sr_pts=(0.3, 0.45, 0.5)))}
    assert t["μ falls with fn (Fig. 4)"] is Verdict.FAILS
    assert t["The smoother surface has the larger μ (Fig. 4)"] is Verdict.FAILS
    assert t["The real contact area is larger at the centre (Fig. 14)"] is Verdict.FAILS
    assert t["Normal stress falls toward the edge (Fig. 13)"] is Verdict.HOLDS


def test_missing_runs_leave_their_tendencies_out(tmp_path):
    """Only the Rz 20 µm NFT: one tendency (μ falls with fn), none made up."""
    _nft(tmp_path / "nft-rz20.h5", (0.9, 0.8, 0.7), 0.02)
    assert [x.claim for x in evaluate(Folder(tmp_path))] == ["μ falls with fn (Fig. 4)"]


def test_gross_sliding_time_is_when_the_node_reaches_half_its_final_velocity(tmp_path):
    """u = 0 until t = 1 + t_g, then 0.1 (t - 1 - t_g): the first step at half the final
    velocity ends at t = 1 + t_g + 0.5 (0.5 s steps), measured from A (t = 1)."""
    _loc(tmp_path / "loc-x.h5", {"c": (0.1, 0.1, 3.0)})
    with h5py.File(tmp_path / "loc-x.h5") as f:
        assert gross_sliding_time(f["points/c"]) == pytest.approx(3.5)


def _by_claim(folder):
    return {x.claim: x for x in evaluate(folder)}


MU_FALLS = "μ falls with fn (Fig. 4)"
SMOOTHER = "The smoother surface has the larger μ (Fig. 4)"


def test_a_study_without_error_estimates_decides_every_tendency_on_the_values_alone(tmp_path):
    """NFTs without error/ (older artifacts): the NFT tendencies hold or fail, never within
    error, and their margin says the error is not estimated; the FE's carries no error."""
    t = _by_claim(_study(tmp_path, mu56=(0.6, 0.599, 0.5)))
    assert t[MU_FALLS].verdict is Verdict.HOLDS
    assert np.isnan(t[MU_FALLS].margin.error) and "error not estimated" in str(t[MU_FALLS].margin)
    assert t[MU_FALLS].margin.diff == pytest.approx(0.001)
    fem = t["The steady friction force decreases as the roughness increases (Fig. 6)"]
    assert fem.margin.error is None and fem.margin.diff == pytest.approx(0.3)


def test_drops_of_mu_larger_than_their_combined_error_hold(tmp_path):
    """1 % relative errors on both NFTs: the smallest drops (0.05 of Rz 56.5 µm's μ) are far
    above sqrt(e1² + e2²); μ falls and the smoother surface's μ is larger, both hold, and the
    margin names the comparison closest to its error (the drop from μ 0.6, the larger
    errors)."""
    folder = _study(tmp_path)
    for rz in ("rz20", "rz56"):
        inject_errors(tmp_path / f"nft-{rz}.h5", ft_ss=0.01, sr=0.01)
    t = _by_claim(folder)
    assert t[MU_FALLS].verdict is Verdict.HOLDS
    assert t[SMOOTHER].verdict is Verdict.HOLDS
    m = t[MU_FALLS].margin
    assert m.where == "nft-rz56 0.01 → 0.155 MPa"
    assert m.diff == pytest.approx(0.05) and m.error == pytest.approx(np.hypot(0.006, 0.0055))


def test_a_drop_of_mu_smaller_than_its_combined_error_is_within_error(tmp_path):
    """Rz 56.5 µm's μ 0.6, 0.59, 0.5 with a 2 % error: the drop 0.01 between the first two
    levels is smaller than sqrt(0.012² + 0.0118²) = 0.0168, so μ falls with fn is within
    error (the ordering is in the values, not beyond the error); the smoother surface's μ,
    larger by 0.3 at every level, still holds."""
    folder = _study(tmp_path, mu56=(0.6, 0.59, 0.5))
    inject_errors(tmp_path / "nft-rz56.h5", ft_ss=0.02)
    inject_errors(tmp_path / "nft-rz20.h5", ft_ss=0.02)
    t = _by_claim(folder)
    assert t[MU_FALLS].verdict is Verdict.WITHIN_ERROR
    m = t[MU_FALLS].margin
    assert m.where == "nft-rz56 0.01 → 0.155 MPa"
    assert m.diff == pytest.approx(0.01) and m.error == pytest.approx(np.hypot(0.012, 0.0118))
    assert t[SMOOTHER].verdict is Verdict.HOLDS
    assert "0.600 ± 0.012" in t[MU_FALLS].detail


def test_a_smoother_surface_whose_lead_is_inside_the_errors_is_within_error(tmp_path):
    """Rz 20 µm's μ above Rz 56.5 µm's by 0.02 at the lowest level, with 5 % errors
    (combined about 0.063): the smoother surface has the larger μ within error only."""
    folder = _study(tmp_path, mu56=(0.88, 0.7, 0.5))
    for rz in ("rz20", "rz56"):
        inject_errors(tmp_path / f"nft-{rz}.h5", ft_ss=0.05)
    t = _by_claim(folder)
    assert t[SMOOTHER].verdict is Verdict.WITHIN_ERROR
    assert t[SMOOTHER].margin.where == "fn = 0.01 MPa"


def test_a_rise_of_mu_fails_even_when_it_is_within_the_error(tmp_path):
    """Rz 56.5 µm's μ 0.6, 0.61, 0.5 with a 5 % error: the values rise between the first two
    levels, so the claimed fall is not in the values: fails (within error is only for an
    ordering that is present); the margin is that rise, negative."""
    folder = _study(tmp_path, mu56=(0.6, 0.61, 0.5))
    inject_errors(tmp_path / "nft-rz56.h5", ft_ss=0.05)
    t = _by_claim(folder)
    assert t[MU_FALLS].verdict is Verdict.FAILS
    assert t[MU_FALLS].margin.diff == pytest.approx(-0.01)


def test_decide_gives_the_verdict_and_the_deciding_comparison():
    """decide: every difference positive and above its error holds; one below its error is
    within error; one not positive (or NaN) fails; NaN errors and FE numbers (no errors)
    decide on the values; nothing to compare holds."""
    assert decide([0.2, 0.1], [0.05, 0.01])[0] is Verdict.HOLDS
    v, m = decide([0.2, 0.1], [0.05, 0.2], "MPa", ["a", "b"])
    assert v is Verdict.WITHIN_ERROR and m == Margin(0.1, 0.2, "MPa", "b")
    v, m = decide([0.2, -0.1], [0.05, 0.2], "", ["a", "b"])
    assert v is Verdict.FAILS and m.where == "b"
    assert decide([0.2, np.nan])[0] is Verdict.FAILS
    assert decide([0.01, 0.02], [np.nan, np.nan])[0] is Verdict.HOLDS
    v, m = decide([0.3], None, "N")
    assert v is Verdict.HOLDS and m.error is None and str(m) == "Δ = +0.3 N"
    assert decide([], [])[0] is Verdict.HOLDS
    assert str(Margin(0.01, 0.0168, "", "x")) == "Δ = +0.01 at x against a combined error of 0.017"
    assert str(Margin(0.01, np.nan)) == "Δ = +0.01, error not estimated"


def test_the_report_sets_the_tendencies_of_a_second_study_beside_the_first(tmp_path):
    """The report's table of the rate-on (or BEM) tendencies beside the main ones
    (meso_macro.paper.report._tendencies_beside): one row per claim in the paper's order, the
    verdicts of both, and the count of the second study: with the rough surface's μ rising
    (two tendencies broken), 7 evaluated, 5 hold, 0 within error, 2 fail."""
    from meso_macro.paper.report import _tendencies_beside

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    base = evaluate(_study(tmp_path / "a"))
    other = _study(tmp_path / "b", mu56=(0.6, 0.7, 0.8))
    lines = []
    _tendencies_beside(other, base, lines, "rate on", "rate effects", "rate/tend/",
                       "the numbers with rate on")
    rows = [[c.strip() for c in ln.split("|")[1:-1]] for ln in lines if ln.startswith("| ")]
    assert rows[0][:6] == ["tendency", "GW", "GW margin", "rate on", "rate on margin",
                           "the numbers with rate on"]
    body = {r[0]: r for r in rows[1:]}
    assert list(body) == [t.claim for t in base]
    assert body["μ falls with fn (Fig. 4)"][1] == "**holds**"
    assert body["μ falls with fn (Fig. 4)"][3] == "**fails**"
    assert body["Normal stress falls toward the edge (Fig. 13)"][3] == "**holds**"
    assert lines[-2] == ("Under rate effects 7 of the paper's 7 tendencies were evaluated (the "
                         "runs `make paper` writes into rate/tend/): 5 hold, 0 within error, "
                         "2 fail.")
