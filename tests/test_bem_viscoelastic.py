"""The viscoelastic BEM normal solve (meso/bem/viscoelastic.py, docs/model.md §8.7): elastic
limit, relaxation in full contact, Lee–Radok on one cap, and Tamaas's MaxwellViscoelastic on a
rough map."""

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.meso.bem import BemSurface, solve_normal
from meso_macro.meso.bem.influence import LATTICE_C
from meso_macro.meso.bem.viscoelastic import effective_modulus, initial_state, step_normal
from meso_macro.meso.viscoelastic import Prony, lee_radok_radius

#: The PDMS-like series of tests/test_viscoelastic.py (MPa, s) about E_inf = 1.5 MPa.
TERMS = [[0.6, 0.01], [1.2, 1.0], [0.9, 100.0]]
NU, TAU, BETA = 0.49, 0.4, 5.0


def prony():
    return Prony.from_config(1.5, TERMS)


def _self_affine(n, side, hurst=0.8, rms=1e-3, cutoff_px=8, seed=0):
    """A periodic self-affine map (n x n, mm): random phases, |h(q)| ~ q^(-1-H) up to the
    wave number of ``cutoff_px`` pixels, scaled to ``rms``."""
    rng = np.random.default_rng(seed)
    q = 2 * np.pi * np.fft.fftfreq(n, side / n)
    Q = np.hypot(q[:, None], q[None, :])
    Q[0, 0] = np.inf
    amp = np.where(Q > 2 * np.pi / (cutoff_px * side / n), 0.0, Q ** (-1.0 - hurst))
    z = np.fft.ifft2(amp * (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))).real
    return z * rms / z.std()


def _wavy(n=32, g=1e-3):
    x = (np.arange(n) + 0.5) / n
    return BemSurface(np.tile(g * np.cos(2 * np.pi * x), (n, 1)), 1.0 / n, 1.0 / n, 1.5, NU,
                      TAU)


def test_without_prony_terms_a_step_is_the_elastic_solve_bit_for_bit():
    """No terms: E_eff = E_inf, no history shift, so each step is solve_normal exactly."""
    s = BemSurface(_self_affine(64, 0.5), 0.5 / 64, 0.5 / 64, 1.5, NU, TAU)
    elastic = Prony.from_config(1.5, [])
    st = initial_state(s, elastic)
    ns, st = step_normal(s, elastic, st, 0.02, 0.0, 1e-10)
    ref = solve_normal(s, 0.02, 1e-10)
    np.testing.assert_array_equal(ns.pressure, ref.pressure)
    np.testing.assert_array_equal(ns.displacement, ref.displacement)
    assert ns.sr == ref.sr and ns.d == ref.d


def test_the_surface_modulus_only_scales_the_influence_coefficients():
    """The moduli are the Prony series': the same map built with E = 1.5 or 7 MPa gives the
    same pressures over a held step load (the solve runs on p E_s/E_eff), to 1e-9 of p max."""
    h = _self_affine(64, 0.5)
    p = prony()
    runs = []
    for E_s in (1.5, 7.0):
        s = BemSurface(h, 0.5 / 64, 0.5 / 64, E_s, NU, TAU)
        st, out = initial_state(s, p), []
        for dt in (0.0, 0.1, 10.0):
            ns, st = step_normal(s, p, st, 0.02, dt, 1e-12)
            out.append(ns.pressure)
        runs.append(np.array(out))
    assert np.abs(runs[0] - runs[1]).max() < 1e-9 * runs[0].max()


def test_the_step_modulus_falls_from_glassy_to_relaxed():
    """E_eff(0) = E_inf + sum E_k (both schemes), E_eff(dt) -> E_inf as dt -> inf, and the
    backward-Euler weights are t_k/(t_k + dt) exactly."""
    p = prony()
    for scheme in ("backward_euler", "exponential"):
        assert effective_modulus(p, 0.0, scheme) == pytest.approx(p.E0, rel=1e-12)
        assert effective_modulus(p, 1e12, scheme) == pytest.approx(p.E_inf, rel=1e-9)
    be = p.E_inf + np.sum(p.E * p.t / (p.t + 0.5))
    assert effective_modulus(p, 0.5, "backward_euler") == pytest.approx(be, rel=1e-14)


@pytest.mark.parametrize("scheme", ["backward_euler", "exponential"])
def test_in_full_contact_the_pressure_wave_relaxes_with_the_relaxation_modulus(scheme):
    """A wavy surface h = g cos(2 pi x) pressed into full contact at t = 0 and held: its
    displacement stays w = d - h, so the pressure's wave relaxes as the discrete E(t):
    amplitude pi g E(t)/(1 - nu^2) with E(t) = E_inf + sum E_k e^{-t/t_k} (exponential
    scheme: exact) or E_inf + sum E_k prod_n t_k/(t_k + dt_n) (backward Euler), to the
    solver's tolerance (1e-8 of the glassy amplitude)."""
    p = prony()
    s = _wavy()
    amp_unit = np.pi * 1e-3 / (1 - NU ** 2) * np.cos(np.pi / 32)   # sampled at half pixels
    fn = 20 * amp_unit * p.E0
    t = np.r_[0.0, np.geomspace(1e-3, 1e3, 13)]
    st = initial_state(s, p)
    be = np.ones(p.E.size)
    for n in range(t.size):
        dt = t[n] - (t[n - 1] if n else 0.0)
        ns, st = step_normal(s, p, st, fn, dt, 1e-12, scheme=scheme)
        be = be * p.t / (p.t + dt)
        E_t = p.E_inf + (p.E @ be if scheme == "backward_euler" else p.E @ np.exp(-t[n] / p.t))
        amp = 0.5 * (ns.pressure.max() - ns.pressure.min())
        assert ns.sr == 1.0
        assert amp == pytest.approx(E_t * amp_unit, abs=1e-8 * p.E0 * amp_unit)


def test_an_unknown_scheme_is_refused_naming_it():
    """A scheme outside SCHEMES is an InputError naming the key and both allowed values."""
    s = _wavy()
    with pytest.raises(InputError, match="scheme.*backward_euler, exponential"):
        step_normal(s, prony(), initial_state(s, prony()), 1.0, 0.1, scheme="implicit")


def _fit_radius(p, r2):
    """The contact radius as the zero of a fit of p^2 linear in r^2 over the contact."""
    on = p > 0
    c = np.linalg.lstsq(np.vstack([np.ones(on.sum()), r2[on]]).T, p[on] ** 2, rcond=None)[0]
    return float(np.sqrt(-c[0] / c[1]))


@pytest.mark.slow
def test_one_cap_under_a_held_load_follows_lee_radok_over_four_decades():
    """Lee & Radok (1960), a step load F held on a paraboloid of tip radius beta:
    a^3(t) = (3/4) F beta (1 - nu^2) D(t) and the approach delta(t) = a^2/beta plus the
    periodic cell's F (1 - nu^2) D(t) C/(pi L) (C = LATTICE_C, tests/test_bem_normal.py).

    One cap on a 256^2 cell, 16 pixels per radius at the glassy jump (22.5 at the end),
    exponential scheme at 10 steps per decade, from 0.01 s to 100 s: a^3 within 0.5 % and
    delta within 0.2 %.  The radius is that of the pseudo-elastic pressure
    p_e = int D(t - s) dp(s) (the creep transform of the computed pressure history, exact
    for p linear in each step), which in Lee–Radok's solution is Hertz's
    p_e ~ sqrt(a(t)^2 - r^2): the zero of a fit of p_e^2 linear in r^2 as in the elastic
    Hertz test.  That fit carries no first-order edge error (0.14 % in a^3 at the glassy
    step); counting contact pixels would (+1.6 % at the glassy step, up to 4.5 % later),
    and p itself is not a Hertz profile under creep (3.3 % off)."""
    p = prony()
    n, L = 256, 1.0
    dx = L / n
    x = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, x)
    r2 = X ** 2 + Y ** 2
    s = BemSurface(-r2 / (2 * BETA), dx, dx, p.E_inf, NU, TAU)
    F = 4 * p.E0 / (1 - NU ** 2) * (16 * dx) ** 3 / (3 * BETA)
    t = np.r_[0.0, np.geomspace(1e-3, 1e2, 51)]
    a_ref = lee_radok_radius(p, F, BETA, NU, t)
    D = p.creep(t)
    lam, c = p.retardation()
    m = np.zeros((c.size, n, n))
    p_old = np.zeros((n, n))
    st = initial_state(s, p)
    err_a, err_d, err_count, err_p = [], [], [], []
    for k in range(t.size):
        dt = t[k] - (t[k - 1] if k else 0.0)
        ns, st = step_normal(s, p, st, F / s.area, dt, 1e-10, scheme="exponential")
        x_ = dt / lam
        w = np.where(x_ > 1e-8, -np.expm1(-x_) / np.where(x_ > 1e-8, x_, 1.0), 1.0)
        m = np.exp(-x_)[:, None, None] * m + w[:, None, None] * (ns.pressure - p_old)
        p_old = ns.pressure
        p_e = ns.pressure / p.E_inf - np.tensordot(c, m, axes=1)
        if k == 0 or t[k] >= 1e-2 * (1 - 1e-12):
            err_a.append((_fit_radius(np.maximum(p_e, 0.0), r2) / a_ref[k]) ** 3 - 1)
            err_count.append((ns.sr * s.area / np.pi) ** 1.5 / a_ref[k] ** 3 - 1)
            err_p.append((_fit_radius(ns.pressure, r2) / a_ref[k]) ** 3 - 1)
            delta = a_ref[k] ** 2 / BETA + F * (1 - NU ** 2) * D[k] * LATTICE_C / (np.pi * L)
            err_d.append(-ns.d / delta - 1)
    worst = {n: float(np.max(np.abs(e))) for n, e in
             (("a3_p_e", err_a), ("approach", err_d), ("a3_pixels", err_count),
              ("a3_p", err_p))}
    print(f"\nLee-Radok on the BEM, largest relative errors: {worst}, "
          f"a3_p_e at the glassy step {err_a[0]:.2e}")
    assert worst["a3_p_e"] < 5e-3
    assert worst["approach"] < 2e-3


@pytest.mark.slow
def test_the_viscoelastic_solve_equals_tamaas_maxwell_viscoelastic_on_a_rough_map():
    """Tamaas's MaxwellViscoelastic (Bugnicourt et al. 2017) is backward Euler on the same
    spectral periodic half-space: a 128^2 self-affine map under a step load held, steps
    log-spaced from 1e-3 s to 1e3 s, the same E(t): the contact fractions agree within 1 % at
    5 times over the relaxation range (0.01, 0.1, 1, 10, 100 s), the pressures within 1e-8 of
    their maximum at all 13 (both solved to a tolerance 1e-12).

    Tamaas 2.9 relaxes to its model's modulus only in units of a unit shear modulus (with
    G = E/(2(1+nu)) != 1 its full-contact wave relaxes below the relaxed elastic amplitude),
    so its problem is posed in units of G_inf: model E = 2(1 + nu), shear_moduli
    E_k/E_inf, pressure fn/G_inf."""
    import tamaas as tm                     # a test dependency (pyproject.toml, extra "test")

    p = prony()
    n, side, fn = 128, 1.0, 0.01
    h = _self_affine(n, side, cutoff_px=16)
    s = BemSurface(h, side / n, side / n, p.E_inf, NU, TAU)
    G = p.E_inf / (2 * (1 + NU))
    tm.set_log_level(tm.LogLevel.error)
    model = tm.ModelFactory.createModel(tm.model_type.basic_2d, [side, side], [n, n])
    model.E, model.nu = 2 * (1 + NU), NU
    t = np.geomspace(1e-3, 1e3, 13)
    solver = tm.MaxwellViscoelastic(model, np.ascontiguousarray(h - h.max()), 1e-12,
                                    time_step=t[0], shear_moduli=list(p.E / p.E_inf),
                                    characteristic_times=list(p.t))
    st = initial_state(s, p)
    checked = 0
    for k in range(t.size):
        dt = t[k] - (t[k - 1] if k else 0.0)
        solver.time_step = dt
        solver.solve(fn / G)
        p_tm = np.array(model.traction).reshape(n, n) * G
        ns, st = step_normal(s, p, st, fn, dt, 1e-12, scheme="backward_euler")
        assert np.abs(ns.pressure - p_tm).max() < 1e-8 * p_tm.max()
        if k in (2, 4, 6, 8, 10):
            assert ns.sr == pytest.approx(float((p_tm > 0).mean()), rel=1e-2)
            checked += 1
    assert checked == 5


def test_sliding_while_the_contact_creeps_the_tresca_solve_takes_the_contact_of_the_moment():
    """A rough map pressed at t = 0 (glassy) and slid far along x in steps much longer than
    the stick length while the rubber creeps: every contact point slides, |q| = tau on the
    contact, so mean |q| = tau Sr(t) with Sr(t) the viscoelastic normal step's contact
    fraction (its pressure bit for bit: no other normal solve), which grows as the rubber
    relaxes; ft_x is within 1 % below it (the slip turns slightly off x through the
    compliance's Poisson term nu k_x k_y/|k|^2, 0.12 % here)."""
    from meso_macro.meso.bem.tangential import initial_state as tangential_initial
    from meso_macro.meso.bem.viscoelastic import slide_on

    p = prony()
    s = BemSurface(_self_affine(64, 0.5), 0.5 / 64, 0.5 / 64, p.E_inf, NU, TAU)
    t = np.r_[0.0, np.geomspace(1e-2, 1e3, 6)]
    st, ts = initial_state(s, p), tangential_initial(s)
    sr = []
    for k in range(t.size):
        dt = t[k] - (t[k - 1] if k else 0.0)
        ns, st = step_normal(s, p, st, 0.02, dt, 1e-10)
        res, ts = slide_on(s, ts, ns, 0.02, 0.05 * k, 0.0, 1e-10)
        assert res.sr == ns.sr and res.normal_iterations == ns.iterations
        np.testing.assert_array_equal(res.pressure, ns.pressure)
        if k:
            assert not res.stick.any()
            assert np.hypot(res.q[0], res.q[1]).mean() == pytest.approx(TAU * res.sr,
                                                                       rel=1e-9)
            assert 0.99 * TAU * res.sr < res.ftx <= TAU * res.sr
        sr.append(res.sr)
    assert np.all(np.diff(sr) > 0) and sr[-1] > 1.5 * sr[0]


@pytest.fixture(scope="module")
def creeping_caps(tmp_path_factory):
    """Four caps far apart (tests/test_bem_protocols.py's SPARSE, 256 pixels) with the
    module's Prony terms: the BEM NFT and its GW twin, both with the time protocols."""
    import yaml
    from click.testing import CliRunner

    from meso_macro.cli import main
    from test_bem_protocols import SPARSE

    d = tmp_path_factory.mktemp("creep")
    out = {}
    for model in ("bem", "gw"):
        raw = yaml.safe_load(yaml.safe_dump(SPARSE))
        raw["material"] = {"viscoelastic": TERMS}
        raw["nft"].update(model=model, protocols=False)
        cfg = d / f"{model}.yaml"
        cfg.write_text(yaml.safe_dump(raw))
        res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(d / f"{model}.h5"), "-q"])
        assert res.exit_code == 0, res.output
        out[model] = d / f"{model}.h5"
    return out


def test_the_bem_time_protocols_follow_gws_lee_radok_creep_on_caps_far_apart(creeping_caps):
    """Caps far apart, where GW (each asperity a Lee–Radok contact, docs/model.md §8.8) is the
    BEM's sparse limit: pressed at t = 0 (glassy) and slid in full sliding, the friction
    stress tau Sr(t) creeps with the contact area, by 1.77 x from the first increment to the
    end of the first leg; along velocity_step the BEM (the viscoelastic normal step and the
    Tresca solve on the contact of the moment) follows GW past the first increment within
    3.5 % at every point and 2 % on average (measured 3.1 % and 1.5 %: the grid's spots,
    19 pixels in radius, grow by whole pixel rings), its slide-hold-slide peaks and
    rate/mu_ss within 2 % (1.1 %)."""
    import h5py

    with h5py.File(creeping_caps["bem"]) as b, h5py.File(creeping_caps["gw"]) as g:
        assert b.attrs["model"] == "bem" and g.attrs["model"] == "gw"
        fb = np.linalg.norm(b["protocols/velocity_step/ft_mean"][0], axis=-1)
        fg = np.linalg.norm(g["protocols/velocity_step/ft_mean"][0], axis=-1)
        np.testing.assert_array_equal(b["protocols/velocity_step/time"][()],
                                      g["protocols/velocity_step/time"][()])
        peaks = (b["protocols/slide_hold_slide/peak"][()],
                 g["protocols/slide_hold_slide/peak"][()])
        mus = b["rate/mu_ss"][()], g["rate/mu_ss"][()]
        v = g["protocols/velocity_step/v"][()]
    end = int(np.flatnonzero(v > 3.0 * v[1])[0]) - 1          # the first leg's last point
    assert fg[end] / fg[1] > 1.7
    dev = fb[2:] / fg[2:] - 1.0
    assert np.abs(dev).max() <= 0.035 and np.abs(dev).mean() <= 0.02   # 3.1 %, 1.5 %
    np.testing.assert_allclose(*peaks, rtol=0.02)
    np.testing.assert_allclose(*mus, rtol=0.02)



def test_a_bem_node_localized_in_time_creeps_as_gws_on_caps_far_apart(creeping_caps,
                                                                     tmp_path):
    """The BEM localization in time with Prony terms and Tresca junctions (docs/model.md
    §8.10) against GW's Lee–Radok asperities (§8.9) on the caps far apart: one node pressed
    at once and slid at 0.1 mm/s with holds of 1 and 100 s.  The contact area creeps (GW's
    Sr grows 2.74 x along the history) and the BEM's Sr follows GW's within 3.5 % at every
    step in contact past the first (measured 2.8 %, 1.5 % on average: its spots grow by
    whole pixel rings, as in the NFT test above); in sliding ft = tau Sr on both."""
    from test_bem_rate_state import _localize_shs

    b, ph = _localize_shs(tmp_path, creeping_caps["bem"], n_slide=10)
    g, _ = _localize_shs(tmp_path, creeping_caps["gw"], n_slide=10)
    on = (b["fn"] > 0) & (g["sr"] > 0)
    on[np.flatnonzero(on)[0]] = False
    assert g["sr"][on][-1] > 2.5 * g["sr"][on][0]
    np.testing.assert_allclose(b["sr"][on], g["sr"][on], rtol=0.035)
    slide_end = np.flatnonzero((ph[:-1] == 1) & (ph[1:] != 1))
    for r in (b, g):
        np.testing.assert_allclose(np.linalg.norm(r["ft_meso"][slide_end], axis=1),
                                   TAU * r["sr"][slide_end], rtol=1e-6)


def test_a_held_stuck_slide_relaxes_the_traction_with_the_relaxation_modulus():
    """The hereditary tangential compliance (docs/model.md §8.7): a rough contact (a fixed
    contact set, every point stuck: tau very large) slid at once by s and held.  The
    displacement on the contact is then held, so by the correspondence principle the
    traction field keeps its glassy shape and relaxes as E(t)/E(0):
    q(t) = q(0+) E(t)/E(0), to 1e-8 at every point over five decades (the exponential
    scheme is exact for a displacement constant in each step)."""
    from dataclasses import replace

    from meso_macro.meso.bem.tangential import initial_state as tangential_initial
    from meso_macro.meso.bem.viscoelastic import (shear_advance, shear_initial, shear_step,
                                                  slide_hereditary)

    p = prony()
    n, side = 64, 0.064
    s = BemSurface(_self_affine(n, side), side / n, side / n, p.E_inf, NU, 1e6)
    ns = solve_normal(s, 0.1, 1e-10)
    ts = replace(tangential_initial(s), normal=ns, fn=0.1)
    sh = shear_initial(s, p)
    t = np.r_[0.0, np.geomspace(1e-3, 1e2, 26)]
    q0 = None
    worst = 0.0
    for k in range(t.size):
        comp = shear_step(s, p, sh, t[k] - (t[k - 1] if k else 0.0))
        res, ts = slide_hereditary(s, ts, ns, 0.1, (1e-3, 0.0), comp, 1e-12)
        sh = shear_advance(sh, ts.u, comp)
        if q0 is None:
            q0 = ts.q.copy()
            continue
        ratio = float(p.relaxation(t[k]) / p.relaxation(0.0))
        worst = max(worst, float(np.max(np.abs(ts.q - ratio * q0))) / float(np.abs(q0).max()))
        assert res.stick[ns.pressure > 0].all()
    print(f"\nheld stuck slide: worst |q - q0 E(t)/E(0)| / max|q0| = {worst:.2e}")
    assert worst < 1e-8
