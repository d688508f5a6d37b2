"""GW's asperities in time (meso_macro/meso/kernel_time.py, meso_macro/meso/protocols_time.py,
docs/model.md §8.4): viscoelastic Hertz, the rate-and-state junction, the time protocols and
their nft.h5 datasets."""

import math

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.friction.rate_state import RateState, velocity_step_strength
from meso_macro.meso import kernel
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.kernel_time import TimeMaterial, drive, new_state
from meso_macro.meso.protocols_time import HOLDS, history
from meso_macro.meso.viscoelastic import Prony, lee_radok_radius

PRONY = Prony.from_config(1.5, [[1.0, 0.01], [0.6, 1.0], [0.4, 100.0]])
RS = RateState(tau0=0.4, a=0.02, b=0.01, v0=0.1, dc=1e-3)
#: One asperity at z = 0 on a unit apparent area (fn in MPa is the force in N).
SOFT = AsperityParams.from_material(1.5, 0.49, 0.01, 0.4, 1.0)
#: A stiff asperity: its elastic slip under a strength change is far below D_c, so its slip
#: rate is the imposed one.
STIFF = AsperityParams.from_material(1e5, 0.3, 0.01, 0.4, 1.0)


def _one(p, mat, fn, u, time, state=None):
    st = new_state(1, mat) if state is None else state
    ft, sr, d = drive(st, np.zeros(1), fn, u, time, p, mat)
    return st, ft, sr, d


def _slide(s, v):
    return np.c_[s, np.zeros_like(s)], s / v


def test_one_asperity_under_a_step_load_follows_lee_radok_over_four_decades():
    """Lee & Radok 1960: under a load F applied at t = 0 and held, the contact radius of a
    viscoelastic sphere is a(t)^3 = (3/4) F beta (1 - nu^2) D(t), D the creep compliance of
    the Prony series.  Through drive (fn = F / Aa held, the first step instantaneous), at 30
    steps per decade from 1e-3 s to 1e3 s: within 0.5 % (measured 9e-6)."""
    F = 1e-3
    t = np.r_[0.0, np.geomspace(1e-3, 1e3, 6 * 30 + 1)]
    mat = TimeMaterial(PRONY)
    _, _, _, d = _one(SOFT, mat, np.full(t.size, F), np.zeros((t.size, 2)), t)
    a = np.sqrt(SOFT.beta * (0.0 - d))
    ref = lee_radok_radius(PRONY, F, SOFT.beta, 0.49, t)
    assert PRONY.creep(1e3) / PRONY.creep(1e-3) > 2.0          # the radius does creep
    assert np.max(np.abs(a / ref - 1.0)) < 5e-3


def test_the_receding_rule_stays_within_2_5_percent_of_tings_truncated_integral():
    """Ting 1966: while the radius recedes the force is the hereditary integral truncated at
    t1, the last time the radius had its present value: F/c = E_inf g + Σ E_k e^{-(t-t1)/t_k}
    h_k(t1).  The kernel takes h_k(t1) ≈ (g/m) h_k(t), m the largest g so far (exact if the
    radius rose at once).  A load raised at once or over 0.1, 1, 10 s (the Prony times
    0.01-100 s) and then lowered linearly to zero over 1 s, the kernel's force against
    Ting's for the kernel's own radius history: within 2.5 % of the peak force (measured
    0.04, 0.17, 1.3 and 1.9 %)."""
    mat = TimeMaterial(PRONY)
    c = 4.0 / 3.0 * SOFT.E_star * math.sqrt(SOFT.beta)        # F = c E(t)/E_inf * g
    r, tk = PRONY.E / PRONY.E_inf, PRONY.t

    def ting(t, g):
        """Ting's force for the history g(t) (rising to its peak, then falling; from rest)."""
        t, g = np.r_[t[0], t], np.r_[0.0, g]
        h = np.zeros((t.size, tk.size))
        for n in range(1, t.size):
            dt = t[n] - t[n - 1]
            w = tk * -np.expm1(-dt / tk) / dt if dt > 0 else np.ones_like(tk)
            h[n] = np.exp(-dt / tk) * h[n - 1] + w * (g[n] - g[n - 1])
        top = int(np.argmax(g))
        out = np.empty(t.size)
        for n in range(t.size):
            if n <= top:
                out[n] = c * (g[n] + r @ h[n])
                continue
            j = np.searchsorted(g[:top + 1], g[n])          # rising branch: g increasing
            j = min(max(j, 1), top)
            f = (g[n] - g[j - 1]) / (g[j] - g[j - 1])
            t1 = t[j - 1] + f * (t[j] - t[j - 1])
            h1 = h[j - 1] + f * (h[j] - h[j - 1])
            out[n] = c * (g[n] + r @ (np.exp(-(t[n] - t1) / tk) * h1))
        return out[1:]

    for t_load in (0.0, 0.1, 1.0, 10.0):
        t_up = np.linspace(0.0, t_load, 2001) if t_load else np.zeros(1)
        t = np.r_[t_up, t_up[-1] + np.linspace(1e-3, 1.0, 2000)]
        F_peak = 1e-3
        F = np.r_[F_peak * (t_up / t_load if t_load else np.ones(1)),
                  F_peak * (1.0 - np.linspace(1e-3, 1.0, 2000)) + 1e-12]
        _, _, _, d = _one(SOFT, mat, F, np.zeros((t.size, 2)), t)
        g = np.maximum(-d, 0.0) ** 1.5
        err = np.abs(ting(t, g) - F) / F_peak
        assert g[-1] < 0.5 * g.max()                     # the radius recedes
        assert err.max() < 0.025, err.max()


@pytest.mark.parametrize("v", [0.01, 0.1, 1.0])
def test_one_rate_state_asperity_sliding_steadily_carries_tau_ss_times_its_area(v):
    """Steady sliding of a rate-and-state junction at slip speed v: theta = D_c/v and
    q = tau_ss(v) A, tau_ss = tau0 + (a - b) ln(v/v0) (the arcsinh form departs from it by
    O((2 v0/v)^2 e^{-2 tau_ss/a}) ~ e^{-40}).  After 50 D_c: within 1e-6 relative."""
    mat = TimeMaterial(None, RS)
    u, t = _slide(np.linspace(0.0, 50 * RS.dc, 2001), v)
    st, ft, sr, _ = _one(STIFF, mat, np.full(t.size, 1e-3), u, t)
    tau = ft[-1, 0] / sr[-1]                                   # q / A with Aa = 1
    assert abs(tau / float(RS.steady(v)) - 1.0) < 1e-6
    assert abs(st.theta[0] / (RS.dc / v) - 1.0) < 1e-6


def test_a_small_velocity_step_on_a_stiff_asperity_follows_the_ageing_law_closed_form():
    """At an imposed slip speed the ageing law is linear in theta: after a step v1 -> v2,
    tau(s) = tau0 + a ln(v2/v0) + b ln(v0 theta/D_c), theta = D_c/v2 + (D_c/v1 - D_c/v2)
    e^{-s/D_c} (velocity_step_strength).  A stiff asperity slips at the imposed speed, so its
    q/A follows it: v -> 2 v, within 1e-3 of the jump a ln 2 (measured 3e-5) over 10 D_c."""
    mat = TimeMaterial(None, RS)
    v1, v2 = 0.1, 0.2
    u, t = _slide(np.linspace(0.0, 30 * RS.dc, 3001), v1)
    st, _, _, _ = _one(STIFF, mat, np.full(t.size, 1e-3), u, t)
    s = np.linspace(0.0, 10 * RS.dc, 2001)[1:]
    u2 = np.c_[u[-1, 0] + s, np.zeros_like(s)]
    t2 = t[-1] + s / v2
    _, ft, sr, _ = _one(STIFF, mat, np.full(s.size, 1e-3), u2, t2, state=st)
    ref = velocity_step_strength(RS, v1, v2, s)
    assert np.max(np.abs(ft[:, 0] / sr - ref)) < 1e-3 * RS.a * math.log(v2 / v1)


def test_the_slide_hold_slide_peak_grows_by_b_ln_10_per_decade_of_long_holds():
    """Ageing at rest: theta grows as the hold t_h, so the peak on resliding at v is
    tau0 + a ln(v/v0) + b ln(v0 (D_c/v + t_h)/D_c) less a relaxation; for t_h >> D_c/v its
    increase per decade of t_h tends to b ln 10 (times the area A).  On the slide_hold_slide
    history (holds 1 ... 1000 s, D_c/v = 0.01 s) through drive: the increase from 100 s to
    1000 s is within 2 % of b ln 10 A."""
    mat = TimeMaterial(None, RS)
    h = history("slide_hold_slide", 0.1, 0.02, 201, mat)
    _, ft, sr, _ = _one(STIFF, mat, np.full(h.time.size, 1e-3), h.u, h.time)
    peak = np.array([np.abs(ft[a:b, 0]).max() for a, b in h.reslide])
    A = sr[-1]
    assert tuple(h.t_hold) == HOLDS
    assert np.all(np.diff(peak) > 0)
    assert abs((peak[3] - peak[2]) / (RS.b * math.log(10.0) * A) - 1.0) < 0.02


def test_no_prony_terms_and_tresca_give_the_elastic_kernel_bit_for_bit():
    """Without Prony terms and with junction tresca the time kernel is the elastic kernel
    (meso/kernel.py drive): q, ft, Sr and d equal to the last bit on a multi-asperity drive
    with a normal-stress step and a 2-D displacement, whatever the clock."""
    p = AsperityParams.from_material(1.5, 0.49, 0.01, 0.4, 1.0)
    z = np.random.default_rng(1).normal(size=3000) * 0.02 / 6
    T = 300
    fn = np.full(T, 0.1)
    fn[150:] = 0.07
    u = np.zeros((T, 2))
    u[:, 0] = np.linspace(0.0, 0.02, T)
    u[200:, 1] = np.linspace(0.0, 0.005, 100)
    q = kernel.new_state(z.size)
    ft, sr, d = kernel.drive(q, z, fn, u, p)
    mat = TimeMaterial()
    st = new_state(z.size, mat)
    ft2, sr2, d2 = drive(st, z, fn, u, np.geomspace(1.0, 1e3, T), p, mat)
    for a, b in ((q, st.q), (ft, ft2), (sr, sr2), (d, d2)):
        np.testing.assert_array_equal(a, b)


TINY = {"surface": {"n": 8, "rz": 0.02},
        "material": {"viscoelastic": [[0.5, 0.1], [0.3, 1.0]], "junction": "rate_state",
                     "rate_state": {"tau0": 0.4, "a": 0.02, "b": 0.01, "v0": 0.1,
                                    "dc": 0.001}},
        "nft": {"fn": [0.05, 0.25], "realizations": 2, "n_u": 11, "light_contacts": 0,
                "velocity": 0.2}}


def _run(tmp_path, data, *extra):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "nft.h5"
    return CliRunner().invoke(main, ["nft", str(cfg), "-o", str(out), "-q", *extra]), out


def test_mmc_nft_with_rate_effects_writes_the_contracts_datasets_and_without_them_none(
        tmp_path):
    """The contract's names and shapes (docs/outputs.md): protocols/velocity_step/ and
    protocols/slide_hold_slide/ in the protocols' layout plus v, time, t_hold = (1, 10, 100,
    1000) s and peak (L, H); rate/v the 7 speeds v 10^{-1.5 .. 1.5} (v = nft.velocity, the
    root attribute velocity), rate/ft_ss (L, V), rate/mu_ss = ft_ss / fn.  The legs reach
    steady sliding: v -> 10 v -> v ends where its first leg ended (within 1e-3; measured
    8e-5) and the slide after the 1000 s hold where the slide before the first (5e-3; 1.2e-3);
    the peaks grow with the hold.  With viscoelastic [] and junction tresca none of them is
    written."""
    r, out = _run(tmp_path, TINY)
    assert r.exit_code == 0, r.output
    L, Kp = 2, 1
    with h5py.File(out) as f:
        assert f.attrs["velocity"] == 0.2
        for name in ("velocity_step", "slide_hold_slide"):
            g = f[f"protocols/{name}"]
            T = g["time"].shape[0]
            shapes = {"fn": (L, T), "u": (T, 2), "ft": (L, Kp, T, 2), "ft_mean": (L, T, 2),
                      "sr_mean": (L, T), "time": (T,)}
            assert {k: g[k].shape for k in shapes} == shapes
            assert np.all(np.diff(g["time"][()]) >= 0) and g["time"][0] == 0.0
        v = f["protocols/velocity_step/v"][()]
        assert set(np.unique(v)) == {0.0, 0.2, 2.0}
        m = np.linalg.norm(f["protocols/velocity_step/ft_mean"][()], axis=-1)
        up = np.flatnonzero(np.diff(v) > 0)[-1]          # the last point of the first leg
        assert np.abs(m[:, -1] / m[:, up] - 1.0).max() < 1e-3
        shs = f["protocols/slide_hold_slide"]
        assert tuple(shs["t_hold"][()]) == (1.0, 10.0, 100.0, 1000.0)
        assert shs["peak"].shape == (L, 4)
        assert np.all(np.diff(shs["peak"][()], axis=1) > 0)
        m = np.linalg.norm(shs["ft_mean"][()], axis=-1)
        before = np.flatnonzero(np.diff(shs["u"][:, 0]) == 0)[0]   # sliding, first hold next
        assert np.abs(m[:, -1] / m[:, before] - 1.0).max() < 5e-3
        np.testing.assert_allclose(f["rate/v"][()], 0.2 * 10.0 ** np.linspace(-1.5, 1.5, 7),
                                   rtol=1e-15)
        assert f["rate/ft_ss"].shape == (L, 7)
        np.testing.assert_allclose(f["rate/mu_ss"][()],
                                   f["rate/ft_ss"][()] / np.array([[0.05], [0.25]]),
                                   rtol=1e-15)
    off = {**TINY, "material": {"viscoelastic": [], "junction": "tresca"}}
    r, out = _run(tmp_path, off)
    assert r.exit_code == 0, r.output
    with h5py.File(out) as f:
        assert "rate" not in f and "velocity" not in f.attrs
        assert "velocity_step" not in f["protocols"]


@pytest.mark.parametrize("material, key", [
    ({"viscoelastic": [[1.0, -1.0]]}, "material.viscoelastic"),
    ({"viscoelastic": [[1.0, 2.0], [3.0, 2.0]]}, "material.viscoelastic"),
    ({"junction": "dieterich"}, "material.junction"),
    ({"junction": "rate_state", "rate_state": {"a": 0.01}}, "material.rate_state.tau0"),
    ({"rate_state": {"dc": 0.0}}, "material.rate_state.dc"),
])
def test_a_bad_rate_key_exits_2_with_one_line_naming_it(tmp_path, material, key):
    """Bad input is one line naming the file or the key and what is allowed (exit 2)."""
    r, out = _run(tmp_path, {**TINY, "material": material})
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0], lines
    assert not out.exists()
