"""The paper's tendencies decided from a study folder (meso_macro.tendencies)."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from meso_macro.tendencies import COUNT, evaluate, gross_sliding_time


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
    assert all(x.holds for x in t)


def test_a_tendency_the_numbers_contradict_does_not_hold(tmp_path):
    """μ of the rough surface rising with fn breaks 'μ falls with fn' and (above the smooth
    one's) 'smoother has the larger μ'; Sr rising toward the edge breaks Fig. 14 only."""
    t = {x.claim: x.holds for x in evaluate(_study(tmp_path, mu56=(0.6, 0.7, 0.8),
                                                    sr_pts=(0.3, 0.45, 0.5)))}
    assert not t["μ falls with fn (Fig. 4)"]
    assert not t["The smoother surface has the larger μ (Fig. 4)"]
    assert not t["The real contact area is larger at the centre (Fig. 14)"]
    assert t["Normal stress falls toward the edge (Fig. 13)"]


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
