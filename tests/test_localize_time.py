"""The point localization in time (meso_macro/localization/time_point.py): a surface with rate
effects is driven by the node's fn(t), u(t) and the FE's clock; without them the elastic
localization is unchanged."""

import h5py
import numpy as np
import pytest
import yaml

from meso_macro.config import resolve
from meso_macro.errors import InputError
from meso_macro.localization.history import drive_node
from meso_macro.localization.time_point import drive_node_time, hold_peaks, slip_state
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.kernel_time import TimeMaterial
from meso_macro.meso.surface import surface_from_config
from meso_macro.progress import QUIET
from meso_macro.runner import run_stage

from conftest import synthetic_fem

RATE = {"viscoelastic": [[0.3, 0.1], [0.15, 1.0]], "junction": "rate_state",
        "rate_state": {"tau0": 0.4, "a": 0.012, "b": 0.006, "v0": 0.1, "dc": 0.001}}
HOLDS = (1.0, 100.0)


def _scene(rate: bool):
    data = {"surface": {"n": 20, "rz": 0.02}, "localize": {"points": {"c": [0.0, 0.0]}}}
    if rate:
        data["material"] = RATE
    return data


def _shs_history(v=0.1, slide=0.03, n_slide=30, n_press=5, fn=0.15):
    """Press to fn in pseudo-time [0, 1] s, slide ``slide`` mm at v, then for each hold rest
    then slide again; returns fn (T, 1), u (T, 1, 2), time (T,), phase (T,)."""
    fns, xs, ts, ph = list(np.linspace(0.0, fn, n_press + 1)), [0.0] * (n_press + 1), \
        list(np.linspace(0.0, 1.0, n_press + 1)), [0] * (n_press + 1)

    def leg():
        for k in range(1, n_slide + 1):
            xs.append(xs[-1] + slide / n_slide)
            ts.append(ts[-1] + slide / n_slide / v)
            fns.append(fn)
            ph.append(1)

    leg()
    for th in HOLDS:
        for k in range(1, 9):
            xs.append(xs[-1])
            ts.append(ts[-1] + th / 8)
            fns.append(fn)
            ph.append(2)
        leg()
    u = np.zeros((len(xs), 1, 2))
    u[:, 0, 0] = xs
    return np.asarray(fns)[:, None], u, np.asarray(ts), np.asarray(ph, np.int8), \
        np.asarray(xs)


def _run(tmp_path, rate: bool, **loc):
    data = _scene(rate)
    data["localize"].update(loc)
    cfgp = tmp_path / "loc.yaml"
    cfgp.write_text(yaml.safe_dump(data))
    fn, u, t, ph, x = _shs_history()
    fem = synthetic_fem(tmp_path / "fem.h5", fn, u, plate_x=x, time=t, cfg=resolve(data))
    with h5py.File(fem, "r+") as f:                 # the FE's phases of a slide-hold-slide
        f.create_dataset("phase", data=ph)
    run_stage("localize", cfgp, tmp_path / "loc.h5", upstream={"fem": fem}, bars=QUIET)
    return resolve(data), fn[:, 0], u[:, 0], t, ph


def test_a_node_under_a_hold_shows_a_static_peak_that_exceeds_the_steady_value(tmp_path):
    """Rate and state with Prony terms: after a hold t_h the junctions have aged by t_h
    (θ from about D_c/v to about t_h) and the area has crept, so on resliding at v the peak
    of |ft_meso| exceeds the steady |ft_meso| before the first hold, and a 100 s hold's peak
    exceeds a 1 s hold's (the evolution term b ln(v0 θ/D_c) grows with θ); hold_steps are
    the peaks of the legs after the holds."""
    _run(tmp_path, True)
    with h5py.File(tmp_path / "loc.h5") as f:
        g = f["points/c"]
        ft = np.linalg.norm(g["ft_meso"][()], axis=1)
        peaks, steps = g["peak_meso"][()], g["hold_steps"][()]
        t = f["points/c/time"][()]
        assert g["map_state"].shape == (5, 20, 20) and g["hold_maps"].shape == (2, 20, 20)
    _, _, _, phase, _ = _shs_history()
    steady = ft[np.flatnonzero(phase == 2)[0] - 1]
    assert steps.tolist() == hold_peaks(phase, ft).tolist()
    assert np.all(phase[steps] == 1) and t.size == phase.size
    assert peaks[0] > steady and peaks[1] > peaks[0]
    assert peaks.tolist() == ft[steps].tolist()


def test_the_time_drive_with_rate_effects_off_is_the_elastic_node_drive_bit_for_bit():
    """TimeMaterial() (no Prony terms, Tresca): drive_node_time's ft, Sr, d equal
    drive_node's exactly, whatever the clock."""
    cfg = resolve(_scene(False))
    surf = surface_from_config(cfg, 0)
    p = AsperityParams.for_surface(cfg, surf)
    fn, u, t, _, _ = _shs_history()
    idx = np.arange(0, t.size, 2)
    ref = drive_node(surf, p, fn[:, 0], u[:, 0], idx)
    run = drive_node_time(surf, p, TimeMaterial(), fn[:, 0], u[:, 0], t, idx)
    for a, b in zip(ref, (run.ft, run.sr, run.d)):
        assert np.array_equal(a, b)


def test_with_rate_effects_off_the_stage_writes_todays_localization_bit_for_bit(tmp_path):
    """The rate-off scene: points/c/ft_meso, sr, d equal drive_node's exactly and no time
    dataset (hold_steps, map_state) is written."""
    cfg, fn, u, _, _ = _run(tmp_path, False)
    surf = surface_from_config(cfg, 0)
    p = AsperityParams.for_surface(cfg, surf)
    ft, sr, d = drive_node(surf, p, fn, u, np.arange(fn.size))
    with h5py.File(tmp_path / "loc.h5") as f:
        g = f["points/c"]
        assert np.array_equal(g["ft_meso"][()], ft) and np.array_equal(g["sr"][()], sr)
        assert np.array_equal(g["d"][()], d)
        assert "hold_steps" not in g and "map_state" not in g


def test_an_asperity_slips_when_its_force_grows_by_less_than_half_its_elastic_increment():
    """k_i = 8 G* sqrt(β δ_i): Δq = k_i Δu sticks (1), Δq = 0.4 k_i Δu slips (2), δ ≤ 0 is
    open (0), and a step without displacement leaves every closed asperity sticking."""
    cfg = resolve({})
    p = AsperityParams.from_config(cfg)
    delta = np.array([1e-4, 1e-4, -1e-5])
    k = 8.0 * p.G_star * np.sqrt(p.beta * 1e-4)
    du = np.array([1e-4, 0.0])
    q1 = np.array([[k * 1e-4, 0.0], [0.4 * k * 1e-4, 0.0], [0.0, 0.0]])
    assert slip_state(np.zeros((3, 2)), q1, du, delta, p).tolist() == [1, 2, 0]
    assert slip_state(q1, q1, np.zeros(2), delta, p).tolist() == [1, 1, 0]


def test_rate_effects_with_a_zone_localization_are_refused_naming_the_key(tmp_path):
    """localize.mode zone on a surface with rate effects: one-line InputError naming
    localize.mode (the zone drives the elastic kernel)."""
    with pytest.raises(InputError, match="localize.mode"):
        _run(tmp_path, True, mode="zone")
