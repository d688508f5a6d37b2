"""The rate-and-state junction on the BEM surface (docs/model.md §8.8): every contact point a
Dieterich junction at its own slip rate and age, solved by accelerated proximal gradients
(meso_macro/meso/bem/rate_state.py), and the BEM NFT's time protocols with it."""

from dataclasses import replace

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.errors import NumericalError
from meso_macro.friction.rate_state import RateState, age, junction_strength
from meso_macro.meso.bem import BemSurface, solve_normal
from meso_macro.meso.bem import rate_state as bem_rs
from meso_macro.meso.bem.options import JunctionOptions
from meso_macro.meso.bem.tangential import initial_state
from test_bem_protocols import SPARSE
from test_bem_viscoelastic import _self_affine

RS = {"tau0": 0.4, "a": 0.012, "b": 0.006, "v0": 0.1, "dc": 0.001}
P = RateState(**RS)


def _pressed(n=64, side=0.064, fn=0.1):
    """A self-affine map (H 0.8, 1 um rms) pressed to ``fn``: (surface, normal solution)."""
    s = BemSurface(_self_affine(n, side), side / n, side / n, 1.5, 0.49, 0.4)
    return s, solve_normal(s, fn, 1e-10)


@pytest.mark.parametrize("visco", [False, True], ids=["elastic", "hereditary"])
def test_each_contact_point_carries_the_strength_of_its_own_slip_rate_and_age(visco):
    """The discrete equations, checked independently of the solver on a rough map slid from
    partial to gross slip.  After each increment the slip increment ds_i = b_i - u_i is
    recomputed from q: u = K_t q, or with a viscoelastic rubber (tests/test_bem_viscoelastic
    .py's Prony terms) the step's hereditary displacement u = K_t q/rho + shift
    (meso_macro.meso.bem.viscoelastic.shear_step); theta_i is the ageing law at the constant
    rate |ds_i|/dt (numpy's closed forms, meso_macro.friction.rate_state).

    The first increment slips 14 % of the points (elastic) and 69 % (hereditary: the glassy
    step is stiffer); from the third on, all of them.

    - Points that slip (|ds_i| > 1 % of the flat's increment): ds_i is parallel to q_i and
      |q_i| = a asinh(|ds_i|/(2 v0 dt) exp(psi/a)), psi = tau0 + b ln(v0 theta_i/D_c),
      within 1e-5 tau0 (measured 3.0e-7 at tol 1e-7).
    - Every point, creeping ones included, in displacement form: the slip that |q_i| implies,
      s*_i = 2 v0 dt exp(-psi/a) sinh(|q_i|/a) along q_i, equals ds_i to 1e-6 of |b| (9.6e-8; rms
      over the contact; the creeping points' slip is known to the solver's tolerance only,
      so their strength, logarithmic in it, is not tested pointwise); q = 0 off the
      contact."""
    from meso_macro.meso.bem import viscoelastic as ve
    from test_bem_viscoelastic import prony

    s, ns = _pressed()
    on = ns.pressure > 0.0
    ts = replace(initial_state(s), normal=ns, fn=0.1)
    theta = np.full(s.shape, P.dc / P.v0)
    V, worst, shares = 0.1, [], []
    pr = prony() if visco else None
    sh = ve.shear_initial(s, pr) if visco else None
    for k, x in enumerate((0.0005, 0.001, 0.002, 0.004, 0.008)):
        dt = (x - ts.s[0]) / V
        keep = on & ts.contact
        rel0 = np.where(keep, ts.rel, 0.0) + np.where(on & ~ts.contact, ts.s[:, None, None]
                                                      - ts.u, 0.0)
        b = np.where(on, x * np.array([1.0, 0.0])[:, None, None] - rel0, 0.0)
        th0 = np.where(keep, theta, P.dc / P.v0)
        comp = ve.shear_step(s, pr, sh, dt) if visco else None
        res, ts, theta = bem_rs.slide_junction(s, ts, ns, 0.1, (x, 0.0),
                                               bem_rs.JunctionStep(P, theta, dt, 0.0, comp),
                                               1e-7)
        q = ts.q
        if visco:
            sh = ve.shear_advance(sh, ts.u, comp)
            u = s.ops.tangential_stack(q / comp.rho, False) + comp.shift
        else:
            u = s.ops.tangential_stack(q, False)
        ds = np.where(on, b - u, 0.0)
        m = np.hypot(ds[0], ds[1])
        qn = np.hypot(q[0], q[1])
        th = age(P, th0, m / dt, dt)
        assert not q[:, ~on].any()
        np.testing.assert_allclose(theta[on], th[on], rtol=1e-6)
        slip = on & (m > 1e-2 * (x - (0.0 if k == 0 else x / 2)))
        tau = junction_strength(P, m[slip] / dt, th[slip])
        cross = (q[0] * ds[1] - q[1] * ds[0])[slip] / (qn * m)[slip]
        worst.append(float(np.max(np.abs(qn[slip] - tau))) / P.tau0)
        assert np.max(np.abs(cross)) < 1e-4
        psi = P.tau0 + P.b * np.log(P.v0 * th / P.dc)
        implied = 2 * P.v0 * dt * np.exp(-psi / P.a) * np.sinh(qn / P.a)
        e = np.where(qn > 0, q / np.maximum(qn, 1e-300), 0.0)
        miss = float(np.sqrt(np.sum((ds - implied * e)[:, on] ** 2)
                             / np.sum(b[:, on] ** 2)))
        shares.append(float(slip.sum() / on.sum()))
        print(f"step {k}: slipping share {shares[-1]:.3f}, ft/Sr {res.ftx / res.sr:.5f}, "
              f"iterations {res.iterations}, worst |q| - tau {worst[-1]:.2e} tau0, "
              f"displacement-form miss {miss:.2e}")
        assert miss < 1e-6
    assert max(worst) < 1e-5
    assert shares[0] < 0.75 and shares[-1] > 0.99       # partial slip, then gross slip


def test_a_junction_solve_out_of_iterations_raises_instead_of_returning():
    """An iteration limit of 1 on a sliding increment raises NumericalError naming the error
    and the limit; it never returns a traction."""
    s, ns = _pressed(32, 0.032)
    on = ns.pressure > 0.0
    b = np.where(on, np.array([1e-3, 0.0])[:, None, None], 0.0)
    with pytest.raises(NumericalError, match="after 1 iterations"):
        bem_rs.solve_junction(s.ops, b, on, bem_rs.JunctionStep(P, np.full(s.shape, 0.01), 0.01),
                              tol=1e-8, options=JunctionOptions(max_iter=1))


def _nft(d, model, **nft):
    raw = yaml.safe_load(yaml.safe_dump(SPARSE))
    raw["material"] = {"junction": "rate_state", "rate_state": dict(RS)}
    raw["nft"].update(model=model, protocols=False, **nft)
    raw["nft"]["bem"]["pixels"] = 128
    cfg = d / f"{model}.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(d / f"{model}.h5"), "-q"])
    return res, d / f"{model}.h5", cfg


@pytest.fixture(scope="module")
def junction_caps(tmp_path_factory):
    """Four caps far apart (SPARSE at 128 pixels, 9.5 pixels per radius) with rate-and-state
    junctions: the BEM NFT and its GW twin, time protocols on."""
    d = tmp_path_factory.mktemp("rs_caps")
    out = {}
    for model in ("bem", "gw"):
        res, path, _ = _nft(d, model)
        assert res.exit_code == 0, res.output
        out[model] = path
    return out


def test_bem_junctions_on_caps_far_apart_follow_gws_asperities(junction_caps):
    """Caps far apart are GW's sparse limit.  The contact areas differ by the grid's pixel
    rings (Sr 1.0 % apart at 9.5 pixels per radius), so the junction is compared as the
    stress on the real contact, ft/Sr: along the velocity step v -> 10 v -> v past its first
    recorded point and at the steady speeds of rate/, the BEM's is GW's within 2e-4
    (measured 4.9e-5).  Where the caps are in partial slip it departs by a little more,
    because they slip from the edge in (Mindlin) while GW's asperities slip as one junction
    each: at the velocity step's first point the BEM is 0.20 % above (bound 0.5 %), and the
    static peaks after the holds of 1-1000 s are within 0.21 % (bound 0.3 %), the BEM's
    below after long holds (its edge has lost its age before the centre slips)."""
    import h5py

    with h5py.File(junction_caps["bem"]) as b, h5py.File(junction_caps["gw"]) as g:
        assert b.attrs["model"] == "bem"
        tau = {}
        for name, f in (("bem", b), ("gw", g)):
            vs = f["protocols/velocity_step"]
            sr = vs["sr_mean"][0]
            sh = f["protocols/slide_hold_slide"]
            tau[name] = (np.linalg.norm(vs["ft_mean"][0], axis=-1)[1:] / sr[1:],
                         f["protocols/slide_hold_slide/peak"][0] / sh["sr_mean"][0, -1],
                         f["rate/ft_ss"][0] / sr[-1])
        v = g["protocols/velocity_step/v"][()]
    assert v.max() == pytest.approx(10 * v[1])
    first = tau["bem"][0][0] / tau["gw"][0][0] - 1.0
    assert 0.0 < first < 5e-3                             # 0.20 %: the caps' partial slip
    tau = {k: (t[0][1:],) + t[1:] for k, t in tau.items()}
    for bem, gw, rtol in zip(tau["bem"], tau["gw"], (2e-4, 3e-3, 2e-4)):
        np.testing.assert_allclose(bem, gw, rtol=rtol)
    peaks = tau["bem"][1]
    assert np.all(np.diff(peaks) > 0)                     # the static peak grows with the hold


def test_in_steady_sliding_the_bem_junction_stress_is_the_closed_form(junction_caps):
    """Steady sliding at V: every contact point slides at V with the steady age D_c/V, so
    ft/Sr = a asinh(V/(2 v0) exp((tau0 + b ln(v0/V))/a)), which is tau0 + (a - b) ln(V/v0)
    to the regularization; the BEM's rate/ft_ss over Sr within 1e-4 at every speed of rate/v
    (three decades; measured 2.3e-8)."""
    import h5py

    with h5py.File(junction_caps["bem"]) as f:
        v = f["rate/v"][()]
        tau = f["rate/ft_ss"][0] / f["protocols/velocity_step/sr_mean"][0, -1]
    closed = junction_strength(P, v, P.dc / v)
    assert v.max() / v.min() >= 999.0
    np.testing.assert_allclose(tau, closed, rtol=1e-4)
    np.testing.assert_allclose(closed, P.steady(v), rtol=1e-6)


def test_a_bem_nft_whose_junction_solve_fails_exits_1_naming_the_level(tmp_path, monkeypatch):
    """A junction solve that cannot converge (an iteration limit of 1) stops mmc nft with exit
    1 and a message naming the level and the realization; no artifact is written."""
    solve = bem_rs.solve_junction

    def limited(*args, **kwargs):
        kwargs["options"] = JunctionOptions(max_iter=1)
        return solve(*args, **kwargs)

    monkeypatch.setattr(bem_rs, "solve_junction", limited)
    res, path, _ = _nft(tmp_path, "bem")
    assert res.exit_code == 1, res.output
    assert "level 0 (fn = 0.03 MPa), realization 0" in res.output and "after 1 iterations" in \
        res.output
    assert "Traceback" not in res.output and not path.exists()


@pytest.mark.parametrize("material", [{"junction": "rate_state", "rate_state": RS},
                                      {"viscoelastic": [[0.6, 0.01]]}])
def test_a_part_of_a_bem_campaign_with_rate_effects_exits_2_naming_part(tmp_path, material):
    """The time protocols of a BEM campaign run in one process: --part with rate effects
    (a rate-and-state junction or Prony terms) exits 2 naming --part; nothing is written."""
    raw = yaml.safe_load(yaml.safe_dump(SPARSE))
    raw["material"] = material
    cfg = tmp_path / "scene.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(tmp_path / "nft.h5"), "-q",
                                    "--part", "0,0"])
    assert res.exit_code == 2 and "--part" in res.output, res.output
    assert "Traceback" not in res.output and not (tmp_path / "nft.h5").exists()


def _localize_shs(d, nft, n_slide=30):
    """Localize one node pressed to the NFT's level at once and slid at 0.1 mm/s with holds
    of 1 and 100 s (tests/test_localize_time.py's slide-hold-slide of legs of ``n_slide``
    steps, conftest.synthetic_fem) on ``nft``; returns ``points/c``'s datasets and the
    phases."""
    import h5py
    from conftest import synthetic_fem
    from test_localize_time import _shs_history

    from meso_macro.config import load_config

    cfg = nft.with_suffix(".yaml")
    raw = yaml.safe_load(cfg.read_text())
    raw["localize"] = {"points": {"c": [0.0, 0.0]}}
    loc_cfg = d / f"loc_{nft.stem}.yaml"
    loc_cfg.write_text(yaml.safe_dump(raw))
    fn, u, t, ph, x = _shs_history(fn=SPARSE["nft"]["fn"][0], n_slide=n_slide)
    fem = d / f"fem_{nft.stem}.h5"
    synthetic_fem(fem, fn, u, nodes_xy=np.zeros((1, 2)), plate_x=x, time=t,
                  cfg=load_config(loc_cfg))
    with h5py.File(fem, "r+") as f:
        f.create_dataset("phase", data=ph)
    out = d / f"loc_{nft.stem}.h5"
    res = CliRunner().invoke(main, ["localize", str(loc_cfg), "--fem", str(fem), "--nft",
                                    str(nft), "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        return {k: f["points/c"][k][()] for k in f["points/c"]}, ph


def test_a_bem_node_localized_in_time_follows_gws_under_a_slide_hold_slide(junction_caps,
                                                                         tmp_path):
    """The BEM localization in time (docs/model.md §8.10) against GW's (§8.9) on the caps far
    apart, one node at the NFT's level slid at 0.1 mm/s with holds of 1 and 100 s.  On the
    real contact (ft/Sr): at the end of each sliding leg within 1e-4 (steady sliding at the
    plate's speed); the static peaks after the holds within 0.5 % (measured 0.12 %, the
    BEM's below: its caps slip from the edge in) and above the steady value by the ageing of
    the hold; along the holds, where the junctions creep and the traction relaxes, within 2 %
    (measured 1.2 %, the BEM's caps relaxing as a continuum, GW's asperities as one spring
    each).  The BEM records the hold peaks as GW does, its stick map at C and its pressure
    and stick maps at the peaks, where every contact point slips."""
    b, ph = _localize_shs(tmp_path, junction_caps["bem"])
    g, _ = _localize_shs(tmp_path, junction_caps["gw"])
    tau = {k: np.linalg.norm(r["ft_meso"], axis=1) / np.maximum(r["sr"], 1e-300)
           for k, r in (("bem", b), ("gw", g))}
    idx = np.unique(np.r_[np.arange(0, ph.size), ph.size - 1])
    ph = ph[idx]
    ends = np.flatnonzero((ph[:-1] == 1) & (ph[1:] != 1))
    np.testing.assert_allclose(tau["bem"][ends], tau["gw"][ends], rtol=1e-4)
    np.testing.assert_array_equal(b["hold_steps"], g["hold_steps"])
    pb, pg = (r["peak_meso"] / r["sr"][r["hold_steps"]] for r in (b, g))
    np.testing.assert_allclose(pb, pg, rtol=5e-3)
    assert np.all(pb > tau["bem"][ends[0]]) and pb[1] > pb[0]
    hold = ph == 2
    np.testing.assert_allclose(tau["bem"][hold], tau["gw"][hold], rtol=2e-2)
    assert b["state"].shape[0] == 3 and np.any(b["state"][2] == 2)
    # the maps at the peaks: the surface slides there (every contact point slipping)
    hs, hp = b["hold_state"], b["hold_pressure"]
    assert hs.shape == (2,) + b["state"].shape[1:] and hp.shape == hs.shape
    on = hp > 0
    assert np.array_equal(on, hs > 0) and np.all(hs[on] == 2)
