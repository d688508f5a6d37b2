"""The rate and state terms identified from time protocols (fit/rate_fit.py, docs/model.md
§8.6): the fit recovers the parameters of synthetic NFT-like data made by the law itself."""

import numpy as np
import pytest

from meso_macro.fit import rate_fit as rf
from meso_macro.friction.laws import make_law

BASE = dict(alpha_n=200.0, alpha_t=150.0, tau=0.6, b=3.0, r=400.0)
TRUE = dict(F_s=0.75, F_k=0.55, kappa=60.0, xi=0.5, rate_c=0.02, rate_v0=0.1,
            rate_vreg=1e-4)
FN = np.array([0.05, 0.1, 0.25])
V0 = 0.1


def _path(segments):
    """(u (T, 2), time (T,), v (T,)) of segments (slip mm, speed mm/s, points) and holds
    (0, t_hold, points)."""
    u, t, v = [0.0], [0.0], [V0]
    for slip, speed, n in segments:
        for _ in range(n):
            if slip == 0.0:
                u.append(u[-1])
                t.append(t[-1] + speed / n)
                v.append(0.0)
            else:
                u.append(u[-1] + slip / n)
                t.append(t[-1] + slip / n / speed)
                v.append(speed)
    return np.c_[u, np.zeros(len(u))], np.array(t), np.array(v)


def _synthetic(true=TRUE, n=240, fn_levels=FN, substeps=4):
    """Velocity step v -> 10 v -> v (0.06 mm each, n points), slide-hold-slide with holds
    1-1000 s, and the steady stress at 7 speeds over 3 decades, all made by the law of
    ``true``."""
    FN = np.asarray(fn_levels, float)
    law = make_law("subloading", **BASE, **true)
    u, t, v = _path([(0.06, V0, n), (0.06, 10 * V0, n), (0.06, V0, n)])
    fn = np.repeat(FN[:, None], len(t), axis=1)
    step = dict(fn=fn, u=u, time=t, v=v, ft=rf.drive(law, fn, u, t, substeps))
    holds = np.array([1.0, 10.0, 100.0, 1000.0])
    seg = [(0.06, V0, n)]
    for th in holds:
        seg += [(0.0, th, 1), (0.03, V0, n // 2)]
    u2, t2, _ = _path(seg)
    fn2 = np.repeat(FN[:, None], len(t2), axis=1)
    peak = rf.hold_peaks(rf.drive(law, fn2, u2, t2, substeps), u2, t2)
    shs = dict(fn=fn2, u=u2, time=t2, t_hold=holds, peak=peak)
    vv = V0 * np.logspace(-1.5, 1.5, 7)
    phi = law.strength(FN) / BASE["tau"]
    from meso_macro.friction.rate_subloading import steady_yield
    ft_ss = phi[:, None] * steady_yield(law.rprm, vv)[None, :]
    return rf.RateData(fn=FN, v0=V0, v=vv, ft_ss=ft_ss, step=step, shs=shs)


def test_the_measures_of_the_synthetic_protocols_show_a_step_peak_and_ageing():
    """The data have teeth: the step-up peak exceeds the stress before the step down, the
    decay length is finite and positive, and the peak after a hold grows with t_hold."""
    d = _synthetic()
    peak, length = rf.step_measures(d.step["ft"], d.step["u"], d.step["v"])
    down = int(np.flatnonzero(d.step["v"] > 3 * V0)[-1])
    assert np.all(peak > d.step["ft"][:, down] * 1.01)
    assert np.all((length > 0) & (length < 0.06))
    assert np.all(np.diff(d.shs["peak"], axis=1) > 0)


def _step_lengths(L, s_r, A):
    """Decay lengths of ``1 + A (1 − e^{−s/s_r}) e^{−s/L}`` after a step, sampled at spacings
    0.5 %, 2.5 % and 5 % of L, each grid shifted by 0, 1/4, 1/2, 3/4 of a spacing."""
    out = []
    for h in (0.005 * L, 0.025 * L, 0.05 * L):
        for shift in (0.0, 0.25, 0.5, 0.75):
            s = np.r_[0.0, np.arange(1.0 + shift, 1.0 + 40 * L / h) * h]
            u = np.c_[np.r_[-2 * h, -h, s], np.zeros(s.size + 2)]
            v = np.r_[1.0, 1.0, np.full(s.size, 10.0)]
            tail = 1.0 + A * (1.0 - np.exp(-s / s_r)) * np.exp(-s / L)
            out.append(rf.step_measures(np.r_[1.0, 1.0, tail][None, :], u, v)[1][0])
    return np.asarray(out)


def test_the_decay_length_does_not_jump_with_the_sample_that_holds_the_peak(monkeypatch):
    """A step response ``1 + A (1 − e^{−s/s_r}) e^{−s/L}`` (a rise over s_r = L/10, then the
    decay; a flat top) sampled at spacings up to 5 % of L on shifted grids (the NFT's first
    spacing after its step is 5 % of its decay length): with the peak's slip at the vertex of
    the parabola through the largest sample and its neighbours the measured length varies by
    at most 1 % of L (measured 0.53 %); with the largest sample's slip it varies by more than
    2 % (3.6 %), as much as a spacing."""
    L = 2e-3
    assert np.ptp(_step_lengths(L, 0.1 * L, 0.06)) <= 0.01 * L
    monkeypatch.setattr(rf, "_vertex", lambda x, y, j: float(x[j]))
    assert np.ptp(_step_lengths(L, 0.1 * L, 0.06)) > 0.02 * L


@pytest.mark.parametrize("start", ["data", "off"])
def test_the_fit_recovers_the_rate_parameters_of_data_made_by_the_law(start):
    """From the starts read off the data, or from starts off by factors 1.2-3 (F_s x 1.2,
    F_k / 1.2, kappa x 1.5, xi / 3, c / 2), least squares recovers F_s, F_k, kappa, xi and c
    of the generating law within 1e-3 relative, and every per-level error is below 1e-3."""
    d = _synthetic()
    x0 = None
    if start == "off":
        x0 = np.r_[np.log([TRUE["F_s"] * 1.2, TRUE["F_k"] / 1.2, TRUE["kappa"] * 1.5,
                           TRUE["xi"] / 3.0]), TRUE["rate_c"] / 2.0]
    fit = rf.fit_rate(dict(BASE), d, x0=x0)
    for k in ("F_s", "F_k", "kappa", "xi", "rate_c"):
        assert fit.params[k] == pytest.approx(TRUE[k], rel=1e-3), k
    for k in ("rate_mu_ss", "rate_peak", "rate_step"):
        assert np.nanmax(fit.errors[k]) < 1e-3, k


def test_one_recovery_exponential_cannot_follow_log_time_ageing_over_three_decades():
    """P(t) = P_0 (1 + beta ln(1 + 10 t)) at t = 1, 10, 100, 1000 s: the best
    P_s - (P_s - P_0) exp(-t/t_r) misses it by > 3 % at beta = 0.02 and > 6 % at beta = 0.05
    (equal steps per decade against one time scale), and by < 2 % at beta = 0.01."""
    assert rf.exponential_ageing_misfit(0.02) > 0.03
    assert rf.exponential_ageing_misfit(0.05) > 0.06
    assert rf.exponential_ageing_misfit(0.01) < 0.02


def test_a_bare_yaml_on_or_off_for_fit_rate_is_the_word():
    """YAML 1.1 reads `rate: on` as true: fit.rate True/False resolve to "on"/"off"."""
    from meso_macro.config import resolve

    assert resolve({"fit": {"rate": True}})["fit"]["rate"] == "on"
    assert resolve({"fit": {"rate": False}})["fit"]["rate"] == "off"
    assert resolve({})["fit"]["rate"] == "auto"


def test_with_ageing_modes_the_fit_recovers_their_amplitudes_too():
    """Data made by the law with one ageing mode per hold time (amplitudes 0.01-0.04 MPa,
    docs/model.md §8.6): fit.modes "ageing" recovers the five rate parameters and the four
    amplitudes within 1e-3 relative (one level, 80 points per segment, 2 substeps)."""
    amp = [0.01, 0.02, 0.03, 0.04]
    times = [1.0, 10.0, 100.0, 1000.0]
    true = dict(TRUE, rate_modes=rf.ageing_modes(amp, times, TRUE["F_k"], TRUE["kappa"]))
    d = _synthetic(true, n=80, fn_levels=[0.1], substeps=2)
    fit = rf.fit_rate(dict(BASE), d, substeps=2, modes="ageing")
    for k in ("F_s", "F_k", "kappa", "xi", "rate_c"):
        assert fit.params[k] == pytest.approx(TRUE[k], rel=1e-3), k
    got = np.asarray(fit.params["rate_modes"])
    assert np.allclose(got[:, 0], np.asarray(true["rate_modes"])[:, 0], rtol=1e-3)


def test_a_target_the_mesoscale_does_not_show_leaves_the_residuals_finite():
    """A velocity step without a peak (the mesoscale's decay length NaN, as on a Tresca BEM
    surface whose friction does not depend on the speed) contributes 0 to the residuals, a
    law that lacks a feature the mesoscale shows contributes 1 (over its tolerance): the
    least-squares start is finite (a non-finite residual stops scipy's least_squares)."""
    meso = {"step_peak": np.array([1.0, 1.0]), "step_length": np.array([np.nan, 2e-3])}
    macro = {"step_peak": np.array([1.0, 1.0]), "step_length": np.array([1e-3, np.nan])}
    r = rf._residuals(meso, macro)
    assert np.all(np.isfinite(r))
    np.testing.assert_allclose(r, [0.0, 0.0, 0.0, 1.0 / rf.TARGETS["step"]])
