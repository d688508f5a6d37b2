"""The FE in time (fem/stepping.py, docs/model.md §8.5): the law's rate and state terms
integrated over the real time step, and the slide-hold-slide protocol."""

import dataclasses

import numpy as np
import pytest

from meso_macro.config import resolve
from meso_macro.fem.analysis import Schedule
from meso_macro.fem.analysis import run as run_analysis
from meso_macro.friction.laws import make_law
from meso_macro.stages.fem import build

SCENE = {"fem": {"press": 0.25, "slide": 0.3, "dt": 0.05, "dt_max": 0.1, "n_press": 3,
                 "field_every": 0, "protocol": "slide_hold_slide", "holds": [2.0, 200.0],
                 "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0},
                 "law": {"type": "coulomb", "mu": 0.5}}}
LAW = dict(alpha_n=60.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
RATE = dict(F_s=0.5, F_k=0.4, kappa=20.0, xi=0.005)


@pytest.fixture(scope="module")
def scene():
    cfg = resolve(SCENE)
    _, model, _, _ = build(cfg)
    return model, Schedule.from_config(cfg["fem"])


@pytest.fixture(scope="module")
def shs(scene):
    model, sch = scene
    law = make_law("subloading", **LAW, **RATE)
    return sch, run_analysis(model, law, sch).arrays()


def test_the_schedule_slides_holds_and_reslides_on_the_real_time_axis(scene):
    """slide_hold_slide: phases press, slide, (hold t_h, slide) per hold; the end time is
    t_press + 3 slide/v + sum(holds) exactly, and the plate does not move in a hold."""
    _, sch = scene
    names = [p[0] for p in sch.phases()]
    assert names == ["press", "slide", "hold", "slide", "hold", "slide"]
    assert sch.t_end == pytest.approx(1.0 + 3 * 0.3 / 0.1 + 202.0, rel=1e-15)
    t_hold0 = 1.0 + 3.0
    assert sch.at(t_hold0 + 1.0) == sch.at(t_hold0) == (0.25, 0.3)
    assert sch.at(sch.t_end)[1] == pytest.approx(0.9, rel=1e-14)


def test_hold_steps_carry_zero_slip_and_the_plate_stays(shs):
    """In every hold step the plate position and every node's u are those of the step before
    (du = 0 exactly: the law's F only grows at rest, so equilibrium is unchanged)."""
    sch, h = shs
    ph = sch.phase_codes(h["time"])
    hold = np.flatnonzero(ph == 2)
    assert hold.size >= 8                       # 4 nominal steps per hold
    assert np.all(h["plate_x"][hold] == h["plate_x"][hold - 1])
    assert np.max(np.abs(h["u"][hold] - h["u"][hold - 1])) == 0.0


def test_the_static_peak_after_a_hold_exceeds_the_steady_force_and_grows_with_hold_time(shs):
    """After each hold the friction force's peak exceeds the steady force before the hold
    (F recovered toward F_s at rest), and the peak after 200 s exceeds the one after 2 s:
    F(t_h) = F_s - (F_s - F_ss) exp(-xi t_h/F_s) grows with t_h."""
    sch, h = shs
    ph = sch.phase_codes(h["time"])
    fx = h["force"][:, 0]
    starts = [i for i in range(1, len(ph)) if ph[i] == 1 and ph[i - 1] == 2]
    steady = [fx[i - 1] for i in range(1, len(ph)) if ph[i] == 2 and ph[i - 1] == 1]
    assert len(starts) == 2 and len(steady) == 2
    ends = starts[1:] + [len(ph)]
    peaks = [fx[a:b].max() for a, b in zip(starts, ends)]
    for pk, ss in zip(peaks, steady):
        assert pk > ss * 1.001
    assert peaks[1] > peaks[0] * 1.01


def test_with_the_rate_terms_zero_the_fe_history_is_the_rate_off_one_bit_for_bit(scene):
    """kappa = xi = rate_c = 0 gives the rate-off law, and the slide history is the rate-off
    one exactly (every field except the wall times, array_equal)."""
    model, sch = scene
    sch = dataclasses.replace(sch, protocol="slide", holds=())
    off = run_analysis(model, make_law("subloading", **LAW), sch).arrays()
    zero = run_analysis(model, make_law("subloading", **LAW, F_s=1.0, F_k=1.0, kappa=0.0,
                                        xi=0.0, rate_c=0.0), sch).arrays()
    for k, v in off.items():
        if k not in ("wall", "residuals"):
            assert np.array_equal(v, zero[k]), k


def _hold_ends(sch, h):
    """Per hold: (|Fx| before it, |Fx| at its end, its steps)."""
    ph = sch.phase_codes(h["time"])
    fx = np.abs(h["force"][:, 0])
    a = [i for i in range(1, len(ph)) if ph[i] == 2 and ph[i - 1] == 1]
    b = [i for i in range(1, len(ph)) if ph[i] == 1 and ph[i - 1] == 2]
    return [(fx[i - 1], fx[j - 1], j - i) for i, j in zip(a, b)]


def test_the_relaxation_in_a_hold_under_the_direct_rate_term_is_resolved_from_its_start(scene):
    """With the direct term (c = 0.02, V_r = 1e-3 V_0) the friction force relaxes at rest by
    creep slip, logarithmically in time, until F's ageing takes over.  Holds of 2 and 2000 s:
    the force at each hold's end is that of a 100 x finer first step and 16 x more steps
    within 5 % of the relaxation (measured 0.3 % and 1.9 %), and the 2000 s hold relaxes more
    than the 2 s one.  Uniform steps of t_h/16 (the first step 125 s) stop the relaxation in
    the first step and miss 69 % of it on the long hold."""
    model, sch = scene
    sch = dataclasses.replace(sch, holds=(2.0, 2000.0))
    law = make_law("subloading", **LAW, **RATE, rate_c=0.02, rate_v0=0.1, rate_vreg=1e-4)
    fine = _hold_ends(sch, run_analysis(model, law, dataclasses.replace(
        sch, hold_steps=256, hold_first=sch.dt / 100)).arrays())
    ends = _hold_ends(sch, run_analysis(model, law, sch).arrays())
    uniform = _hold_ends(sch, run_analysis(model, law, dataclasses.replace(
        sch, hold_first=2000.0)).arrays())
    for (f0, f1, n), (g0, g1, _) in zip(ends, fine):
        assert f0 == pytest.approx(g0, rel=1e-6) and g1 < g0
        assert abs((f0 - f1) - (g0 - g1)) <= 0.05 * (g0 - g1)
        assert n <= 32
    assert (ends[1][0] - ends[1][1]) / ends[1][0] > (ends[0][0] - ends[0][1]) / ends[0][0]
    g0, g1, _ = fine[1]
    assert abs((uniform[1][0] - uniform[1][1]) - (g0 - g1)) > 0.5 * (g0 - g1)
