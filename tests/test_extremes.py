"""Every stage at its extremes: sane results, clear errors or graceful degradation.

Each test runs one stage (or its library function) at an extreme of a knob and checks a closed
form, an invariant or a clear refusal:

* mesoscale: one asperity (Hertz + Mindlin + slip at tau A); identical asperities (Rz = 0);
  every asperity in contact; Rz at its allowed maximum; tau = 0; nu = 0 and 0.4999; fn from
  1e-6 to 10 MPa (where Sr > 1 is flagged: outside Greenwood-Williamson);
* friction law: r and alpha_t very large (Coulomb limit) and very small, tau = 0, mu = 0,
  fn at 1e-6 and 10 MPa;
* fit: tau = 0 (refused: nothing is identifiable), tau -> 0, identical asperities (the
  Coulomb limit), seven decades of fn (misfit reported, not hidden);
* localize: fn jumping between 1e-6 MPa, 10 MPa and no contact; contact lost mid-slide;
* fem: zero and very deep pressing (half the hemisphere touches), mu = 0, nu = 0 and 0.4999,
  the plate retracted mid-slide, steps of 1e-6 s and 10 s (cut-back), extreme law parameters,
  and a failure that survives cut-back (exit 1, saying where).

Sizes are the smallest that exercise each extreme (FE: h_contact 0.8 mm, h_far 4 mm).
Units: mm, N, s, MPa.
"""

import dataclasses
import math

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.config import resolve
from meso_macro.friction.driver import drive as drive_law
from meso_macro.friction.laws import make_law
from meso_macro.friction.subloading import closed_form_u
from meso_macro.meso.asperities import AsperityParams, effective_moduli, totals
from meso_macro.meso.exact import exact_path
from meso_macro.meso.kernel import drive as drive_meso
from meso_macro.meso.kernel import new_state
from meso_macro.meso.nft import friction_curve
from meso_macro.meso.normal import normal_stress, solve_d
from meso_macro.meso.surface import heights
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET

from conftest import synthetic_fem

E, NU, BETA, TAU = 1.5, 0.49, 0.010, 0.4
FN_EXTREMES = (1e-6, 0.25, 10.0)


def params(nu=NU, tau=TAU, side=1.0):
    return AsperityParams.from_material(E, nu, BETA, tau, side)


def write_cfg(tmp_path, data, name="cfg.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def hertz_delta(fn, n_asp, p):
    """Compression of each of ``n_asp`` identical asperities carrying ``fn`` (MPa) over Aa:
    ``fn Aa = n (4/3) E* sqrt(beta) delta^1.5``."""
    return (fn * p.area / (n_asp * 4.0 / 3.0 * p.E_star * math.sqrt(p.beta))) ** (2.0 / 3.0)


def json_value(v):
    """``v`` as a one-line YAML value for ``--set``."""
    return yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip()


def nonfinite_datasets(path):
    """Names of the float datasets of an HDF5 file holding a NaN or inf (should be none),
    but for the estimated errors the output table allows to be NaN (not estimated)."""
    from meso_macro.outputs import FIT, NFT

    may_be_nan = {o.name for o in NFT + FIT if o.dtype == "nan"}
    bad = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f" \
                and name not in may_be_nan and not np.all(np.isfinite(obj[()])):
            bad.append(name)

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return bad


# ============================================================================ mesoscale
@pytest.mark.parametrize("fn", FN_EXTREMES)
def test_one_asperity_carries_the_load_by_hertz_and_slides_at_tau_a(fn):
    """N = 1: delta = (fn Aa / ((4/3) E* sqrt(beta)))^(2/3) whatever its height; Sr = pi beta
    delta/Aa, kn = 2 E* a/Aa, kt = 8 G* a/Aa (a = sqrt(beta delta)); the friction curve is
    ft(u) = min(kt u, tau Sr), breaking at u* = pi tau a/(8 G*), exactly, by both the exact
    path and the incremental kernel."""
    p = params()
    for z0 in (-0.3, 0.0, 0.7):                       # the height does not matter
        z = np.array([z0])
        d = solve_d(z, fn, p)
        delta = hertz_delta(fn, 1, p)
        assert z0 - d == pytest.approx(delta, rel=1e-12)
        t = totals(z, d, p)
        a = math.sqrt(BETA * delta)
        assert t.fn == pytest.approx(fn, rel=1e-12)
        assert t.sr == pytest.approx(math.pi * BETA * delta / p.area, rel=1e-12)
        assert t.kn == pytest.approx(2 * p.E_star * a / p.area, rel=1e-12)
        assert t.kt == pytest.approx(8 * p.G_star * a / p.area, rel=1e-12)
        ustar = math.pi * TAU * a / (8 * p.G_star)
        u = np.sort(np.r_[np.linspace(0.0, 3 * ustar, 13), ustar])
        want = np.minimum(t.kt * u, TAU * t.sr)
        ep = exact_path(z, d, u, p)
        np.testing.assert_allclose(ep.ft, want, rtol=1e-13, atol=0)
        inc, _ = friction_curve(z, d, u, p, "incremental")
        np.testing.assert_allclose(inc, want, rtol=1e-12, atol=0)
        assert ep.ft_slide == pytest.approx(TAU * t.sr, rel=1e-14)


@pytest.mark.parametrize("fn", FN_EXTREMES)
def test_identical_asperities_share_the_load_equally_so_fn_and_sr_are_closed_forms(fn):
    """Rz = 0 (all heights 0): every asperity carries fn Aa/N, so delta = hertz(fn/N),
    Sr = N pi beta delta/Aa, kt = N 8 G* sqrt(beta delta)/Aa, and all slip at once:
    ft(u) = min(kt u, tau Sr) (a bilinear curve, the Coulomb-like limit of the rough one)."""
    n = 20
    p = params()
    z = heights(0.0, n, 0, 0)
    assert np.all(z == 0.0)
    d = solve_d(z, fn, p)
    delta = hertz_delta(fn, n * n, p)
    assert -d == pytest.approx(delta, rel=1e-12)
    t = totals(z, d, p)
    assert t.n_contact == n * n
    assert t.fn == pytest.approx(fn, rel=1e-12)
    assert t.sr == pytest.approx(n * n * math.pi * BETA * delta / p.area, rel=1e-12)
    assert t.kt == pytest.approx(n * n * 8 * p.G_star * math.sqrt(BETA * delta) / p.area,
                                 rel=1e-12)
    u = np.linspace(0.0, 0.02, 41)
    np.testing.assert_allclose(exact_path(z, d, u, p).ft, np.minimum(t.kt * u, TAU * t.sr),
                               rtol=1e-12, atol=0)


@pytest.mark.parametrize("fn", [10.0, 1e3])
def test_when_every_asperity_touches_sr_is_linear_in_the_flat_position(fn):
    """All N in contact (d below the lowest height): Sr = pi beta N (mean z - d)/Aa exactly,
    fn(d) hits the target, and full sliding gives ft = tau Sr (exact path = kernel)."""
    p = params()
    z = heights(0.02, 20, 3, 0)
    d = solve_d(z, fn, p)
    assert d < z.min()
    t = totals(z, d, p)
    assert t.n_contact == z.size
    assert t.fn == pytest.approx(fn, rel=1e-12)
    assert t.sr == pytest.approx(math.pi * BETA * z.size * (z.mean() - d) / p.area, rel=1e-12)
    u = np.linspace(0.0, 1.0, 21)                     # far past every slip onset
    ep = exact_path(z, d, u, p)
    inc, _ = friction_curve(z, d, u, p, "incremental")
    assert ep.ft[-1] == pytest.approx(TAU * t.sr, rel=1e-13)
    np.testing.assert_allclose(inc, ep.ft, rtol=1e-12, atol=1e-15 * ep.ft_slide)


def test_the_roughest_allowed_surface_rests_on_its_highest_asperity_at_tiny_load():
    """Rz = 10 mm (the config maximum), fn = 1e-6 MPa: only the highest asperity touches and
    it carries everything (d = max z - hertz(fn)); up to 10 MPa the solve still hits fn."""
    p = params()
    z = heights(10.0, 20, 0, 0)
    d = solve_d(z, 1e-6, p)
    t = totals(z, d, p)
    assert t.n_contact == 1
    assert z.max() - d == pytest.approx(hertz_delta(1e-6, 1, p), rel=1e-12)
    for fn in (1e-3, 0.25, 10.0):
        d = solve_d(z, fn, p)
        assert normal_stress(z, d, p) == pytest.approx(fn, rel=1e-12)
        assert np.isfinite(totals(z, d, p).sr)


def test_frictionless_asperities_carry_exactly_no_friction():
    """tau = 0: c_i = tau A_i = 0, so ft = 0 exactly (exact path, kernel, 2-D sliding) while
    the normal problem (d, Sr) is that of tau = 0.4."""
    p0, p = params(tau=0.0), params()
    z = heights(0.02, 20, 0, 0)
    d = solve_d(z, 0.1, p0)
    assert d == solve_d(z, 0.1, p)
    u = np.linspace(0.0, 0.02, 11)
    ep = exact_path(z, d, u, p0)
    assert np.all(ep.ft == 0.0) and ep.ft_slide == 0.0
    assert ep.sr == exact_path(z, d, u, p).sr > 0
    uu = np.c_[np.sin(np.linspace(0, 6, 30)), np.cos(np.linspace(0, 4, 30))] * 0.01
    ft, sr, _ = drive_meso(new_state(z.size), z, np.linspace(1e-6, 10.0, 30), uu, p0)
    assert np.all(ft == 0.0) and np.all(sr > 0)


@pytest.mark.parametrize("nu", [0.0, 0.4999])
def test_poisson_extremes_give_the_hertz_and_mindlin_moduli(nu):
    """E* = E/(1 - nu^2), G* = E/(2(1 + nu)(2 - nu)); on any surface kt/kn = 4 G*/E* =
    2(1 - nu)/(2 - nu) (1 at nu = 0, 2/3 as nu -> 1/2) and u* = pi tau a/(8 G*)."""
    es, g, gs = effective_moduli(E, nu)
    assert es == pytest.approx(E / (1 - nu * nu), rel=1e-15)
    assert gs == pytest.approx(E / (2 * (1 + nu) * (2 - nu)), rel=1e-15)
    p = params(nu=nu)
    z = heights(0.02, 20, 1, 0)
    t = totals(z, solve_d(z, 0.25, p), p)
    assert t.kt / t.kn == pytest.approx(2 * (1 - nu) / (2 - nu), rel=1e-13)
    z1 = np.array([0.0])
    d = solve_d(z1, 0.25, p)
    a = math.sqrt(BETA * -d)
    ustar = math.pi * TAU * a / (8 * gs)
    ft = exact_path(z1, d, [0.5 * ustar, ustar, 2 * ustar], p).ft
    c = TAU * math.pi * BETA * -d / p.area
    np.testing.assert_allclose(ft, [0.5 * c, c, c], rtol=1e-12)


def test_the_kernel_survives_a_history_jumping_between_1e_6_mpa_10_mpa_and_no_contact():
    """fn(t) in {1e-6, 10, 0} with 2-D sliding: every step hits fn (solve_d), no contact
    releases every asperity (ft = Sr = 0), and after a long slide at 10 MPa |ft| = tau Sr."""
    p = params()
    z = heights(0.02, 20, 0, 0)
    fn = np.r_[np.full(5, 1e-6), np.full(5, 10.0), np.zeros(3), np.full(20, 10.0),
               np.full(5, 1e-6)]
    t = np.arange(fn.size)
    u = np.c_[0.05 * t, 0.02 * t]                     # 0.054 mm per step: gross sliding
    ft, sr, d = drive_meso(new_state(z.size), z, fn, u, p)
    assert np.all(np.isfinite(ft)) and np.all(np.isfinite(sr)) and np.all(np.isfinite(d))
    on = fn > 0
    got = np.array([normal_stress(z, x, p) for x in d])
    np.testing.assert_allclose(got[on], fn[on], rtol=1e-10)
    assert np.all(ft[~on] == 0.0) and np.all(sr[~on] == 0.0)
    mag = np.hypot(ft[:, 0], ft[:, 1])
    for k in (9, 32, 37):                              # last step of each sliding phase
        assert mag[k] == pytest.approx(TAU * sr[k], rel=1e-12)
        assert ft[k, 1] / ft[k, 0] == pytest.approx(0.4, rel=1e-9)


# ============================================================================ nft stage
def test_nft_stage_with_one_asperity_has_identical_realizations_and_the_hertz_mu(tmp_path):
    """n = 1: a lone asperity carries fn Aa whatever its height, so every realization gives
    the same curve (ft_std = 0 up to the round-off of delta = z - d: 1e-9 of the mean) and
    mu_ss = min(kt u_max, tau Sr)/fn (closed form)."""
    fn = [1e-6, 0.25, 10.0]
    cfg = write_cfg(tmp_path, {"surface": {"n": 1, "side": 0.01},
                               "nft": {"fn": fn, "realizations": 3, "n_u": 21}})
    out = tmp_path / "nft.h5"
    run_stage("nft", cfg, out, bars=QUIET)
    assert nonfinite_datasets(out) == []
    p = params(side=0.01)
    with h5py.File(out) as f:
        assert np.all(f["ft_std"][()] <= 1e-9 * f["ft_mean"][()].max(axis=1, keepdims=True))
        assert np.all(f["n_contact"][()] == 1)
        mu = f["mu_ss"][()]
    for l, x in enumerate(fn):
        delta = hertz_delta(x, 1, p)
        a = math.sqrt(BETA * delta)
        kt, sr = 8 * p.G_star * a / p.area, math.pi * BETA * delta / p.area
        np.testing.assert_allclose(mu[l], min(kt * 0.02, TAU * sr) / x, rtol=1e-9)


def test_nft_stage_on_a_flat_surface_matches_the_identical_asperity_closed_forms(tmp_path):
    """Rz = 0: all realizations identical (std 0); Sr = N pi beta delta/Aa and mu_ss =
    tau Sr/fn at every level (u_max is past the common slip onset)."""
    fn = [0.01, 0.1, 0.3]
    cfg = write_cfg(tmp_path, {"surface": {"n": 10, "rz": 0.0, "side": 0.1},
                               "nft": {"fn": fn, "realizations": 2, "n_u": 21}})
    out = tmp_path / "nft.h5"
    run_stage("nft", cfg, out, bars=QUIET)
    p = params(side=0.1)
    with h5py.File(out) as f:
        assert np.all(f["ft_std"][()] == 0.0) and np.all(f["sr_std"][()] == 0.0)
        sr, mu = f["sr_mean"][:, -1], f["mu_ss_mean"][()]
    want = np.array([100 * math.pi * BETA * hertz_delta(x, 100, p) / p.area for x in fn])
    np.testing.assert_allclose(sr, want, rtol=1e-12)
    np.testing.assert_allclose(mu, TAU * want / np.array(fn), rtol=1e-12)


def test_nft_at_10_mpa_hits_the_load_and_flags_sr_above_one(tmp_path):
    """fn from 1e-6 to 10 MPa on the paper's asperity density: every level is solved to
    1e-10 (fn(d) recomputed from the recorded d), nothing is NaN, and the artifact and the
    summary say where Sr > 1 takes the surface outside Greenwood-Williamson."""
    fn = [1e-6, 0.25, 10.0]
    cfg = write_cfg(tmp_path, {"surface": {"n": 20, "side": 0.2},
                               "nft": {"fn": fn, "realizations": 2, "n_u": 11}})
    out = tmp_path / "nft.h5"
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert "Sr = " in res.stdout and "> 1 from fn = 10 MPa" in res.stdout
    assert nonfinite_datasets(out) == []
    p = params(side=0.2)
    with h5py.File(out) as f:
        d = f["d"][()]
        v = dict(f["validity"].attrs)
        n_contact = f["n_contact"][()]
    assert v["sr_limit_fn"] == 10.0 and v["sr_max"] > 1.0
    assert np.all(n_contact[0] <= 2) and np.all(n_contact[2] == 400)
    for k in range(2):
        z = heights(0.02, 20, 0, k)
        for l, x in enumerate(fn):
            assert normal_stress(z, d[l, k], p) == pytest.approx(x, rel=1e-10)


def test_nft_within_the_model_records_validity_without_a_warning(tmp_path):
    """At the quick scene's loads Sr < 1: no warning, sr_limit_fn = -1."""
    cfg = write_cfg(tmp_path, {"surface": {"n": 10, "side": 0.1},
                               "nft": {"fn": [0.05, 0.3], "realizations": 1, "n_u": 5}})
    s = run_stage("nft", cfg, tmp_path / "nft.h5", bars=QUIET)
    assert "warnings" not in s
    with h5py.File(tmp_path / "nft.h5") as f:
        assert f["validity"].attrs["sr_limit_fn"] == -1.0
        assert 0 < f["validity"].attrs["sr_max"] < 1


def test_nft_short_of_full_sliding_names_the_levels_and_records_the_ratio(tmp_path):
    """Without rate effects every junction's strength is τ A_i, so full sliding is
    ft = τ Sr exactly.  Slid 0.1 µm only (each asperity's force min(kt_i u, τ A_i) far
    below τ A_i), the summary names both levels and validity records
    min_l ft(u_max)/(τ Sr) as the artifact's own curves give it; at the quick scene's
    u_max both levels reach τ Sr to rounding."""
    base = {"surface": {"n": 10, "side": 0.1}, "nft": {"fn": [0.05, 0.3], "n_u": 5,
                                                         "realizations": 1}}
    short = base | {"nft": base["nft"] | {"u_max": 1e-4}}
    for name, c in (("short", short), ("full", base)):
        d = tmp_path / name
        d.mkdir()
        s = run_stage("nft", write_cfg(d, c), d / "nft.h5", bars=QUIET)
        with h5py.File(d / "nft.h5") as f:
            got = f["validity"].attrs["full_sliding_min"]
            ratio = f["ft"][:, :, -1].mean(axis=1) / (TAU * f["sr"][:, :, -1].mean(axis=1))
        assert got == pytest.approx(ratio.min(), rel=1e-12)
        if name == "short":
            assert ratio.max() < 0.5
            line = [w for w in s["warnings"] if "short of full sliding" in w]
            assert len(line) == 1 and "fn = 0.05, 0.3 MPa" in line[0]
            assert "nft.u_max" in line[0]
        else:
            assert ratio.min() == pytest.approx(1.0, abs=1e-12)
            assert "warnings" not in s


@pytest.mark.parametrize("key,value", [("surface.rz", 11.0), ("surface.n", 0),
                                       ("material.nu", 0.5), ("material.tau", -1e-9),
                                       ("nft.fn", [0.0, 0.1]), ("fem.dt", 0.0)])
def test_values_beyond_the_allowed_extremes_exit_2_naming_the_key(tmp_path, key, value):
    """One step past each documented limit: exit code 2, one line naming the key, no file."""
    cfg = write_cfg(tmp_path, {"surface": {"n": 4}})
    out = tmp_path / "nft.h5"
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(out), "-q", "--set",
                                    f"{key}={json_value(value)}"])
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in res.output
    assert not out.exists()


# ============================================================================ friction law
@pytest.mark.parametrize("big", [1e9, 1e12])
def test_huge_r_and_alpha_t_reach_the_sliding_surface_in_one_step(big):
    """r = alpha_t = 1e9 .. 1e12 (rigid-plastic limit), one step of 1e-3 mm from rest, fn =
    1e-6 .. 10 MPa: backward Euler's h(R) = 0 is cot(pi R/2) = R alpha_t/(r (s - R T)),
    s = alpha_t du, so 1 - R ~ 2/(pi r du) (6e-7 and 6e-10 here): |ft| = R T(fn) -> T, with a
    finite tangent."""
    du = 1e-3
    law = make_law("subloading", alpha_n=10.0, alpha_t=big, tau=TAU, b=6.0, r=big)
    fn = np.array(FN_EXTREMES)
    out = law.update(fn / 10.0, np.tile([du, 0.0], (3, 1)), law.initial_state(3))
    for x in out:
        assert np.all(np.isfinite(x))
    R, T = out.state[:, 2], law.strength(fn)
    s = big * du
    np.testing.assert_allclose(1.0 / np.tan(0.5 * math.pi * R), R * big / (big * (s - R * T)),
                               rtol=1e-6)
    np.testing.assert_allclose(1.0 - R, 2.0 / (math.pi * big * du), rtol=1e-5)
    np.testing.assert_allclose(out.ft[:, 0], R * T, rtol=1e-15)
    assert np.all(out.ft[:, 1] == 0.0)


def test_subloading_reaches_coulomb_when_r_grows_and_b_shrinks_with_tau_b_mu():
    """r -> inf, b -> 0, tau b = mu: the subloading curve tends to Coulomb's at the rate
    r^(-1/2).  Along u = 0 .. 0.01 mm in steps du = mu fn/alpha_t (the Coulomb corner u* is the
    first step), the largest difference is at u*: one backward-Euler step from rest with trial
    s = alpha_t du = T solves cot(pi R/2) = R alpha_t/(r T (1 - R)); with eps = 1 - R,
    tan(pi eps/2) ~ pi eps/2 gives

        max |ft_sub - ft_coulomb|/(mu fn) = eps ~ eps0 = sqrt(2 alpha_t/(pi r mu fn)),

    to a relative O(eps0) (the next terms of tan and of R = 1 - eps).  Asserted at r = 1e6,
    1e9, 1e12 (b = 1e-3, 1e-6, 1e-9): the value against eps0, the place (u*), and the observed
    order of decay -d ln(diff)/d ln(r) = 1/2 to 0.01."""
    mu, fn, at = 0.5, 0.2, 1e3
    cou = make_law("coulomb", mu=mu, alpha_n=10.0, alpha_t=at)
    u = np.linspace(0.0, 0.01, 101)
    assert u[1] == pytest.approx(mu * fn / at, rel=1e-12)
    rs, diffs = [1e6, 1e9, 1e12], []
    for r, b in zip(rs, [1e-3, 1e-6, 1e-9]):
        sub = make_law("subloading", alpha_n=10.0, alpha_t=at, tau=mu / b, b=b, r=r)
        d = np.abs(drive_law(sub, u, fn=fn).ft[:, 0] - drive_law(cou, u, fn=fn).ft[:, 0])
        eps0 = math.sqrt(2 * at / (math.pi * r * mu * fn))
        assert int(np.argmax(d)) == 1
        assert d.max() / (mu * fn) == pytest.approx(eps0, rel=eps0)
        diffs.append(d.max())
    order = -np.diff(np.log(diffs)) / np.diff(np.log(rs))
    np.testing.assert_allclose(order, 0.5, atol=0.01)


@pytest.mark.parametrize("alpha_t,r", [(1e-6, 400.0), (40.0, 1e-9), (1e-6, 1e-9)])
def test_tiny_r_or_alpha_t_follow_the_closed_form_u_of_R(alpha_t, r):
    """Constant fn, monotone u: u(R) = T R/alpha_t - (2/(pi r)) ln cos(pi R/2).  With a tiny
    alpha_t the curve is the elastic line ft = alpha_t u; with a tiny r it is R ~
    sqrt(4 r u/pi).  Either way R stays tiny, |ft| = R T, and the end point obeys u(R)
    (backward Euler, 400 steps: within 2 %)."""
    law = make_law("subloading", alpha_n=10.0, alpha_t=alpha_t, tau=TAU, b=6.0, r=r)
    fn = 0.2
    u = np.linspace(0.0, 0.02, 21)
    res = drive_law(law, u, fn=fn, substeps=20)
    R = res.R
    assert np.all(np.isfinite(res.ft)) and np.all((R >= 0) & (R < 1e-4))
    T = float(law.strength(fn))
    np.testing.assert_allclose(np.hypot(*res.ft.T), R * T, rtol=1e-14)   # (by construction)
    assert closed_form_u(R[-1], fn, law.parameters) == pytest.approx(u[-1], rel=0.02)
    if alpha_t < 1e-3:               # elastic line: lambda(R) ~ pi R^2/(4 r) << T R/alpha_t
        # relative lag lambda/(T R/alpha_t) = pi R alpha_t/(4 r T): 1e-14 and 2e-4 here
        lag = math.pi * R[-1] * alpha_t / (4 * r * T)
        np.testing.assert_allclose(res.ft[1:, 0], alpha_t * u[1:], rtol=2 * lag + 1e-12)
    else:                            # T R/alpha_t << u: u ~ pi R^2/(4 r)
        # backward Euler lags the sqrt(u) start: 3.4 % at the first point, 0.3 % at the end
        np.testing.assert_allclose(R[1:], np.sqrt(4 * r * u[1:] / math.pi), rtol=0.04)
        assert R[-1] == pytest.approx(math.sqrt(4 * r * u[-1] / math.pi), rel=0.005)


def test_backward_euler_on_a_tiny_r_law_converges_at_first_order_to_u_of_r():
    """alpha_t = 40 MPa/mm, r = 1e-9 /mm, 20 points to 0.02 mm: the end point's error
    |u(R_end) - u_end| against the closed form u(R) halves as the substeps double (backward
    Euler is first order; the sqrt(u) start leaves an observed order 0.9 at 40..160)."""
    law = make_law("subloading", alpha_n=10.0, alpha_t=40.0, tau=TAU, b=6.0, r=1e-9)
    u = np.linspace(0.0, 0.02, 21)
    subs = np.array([40, 80, 160])
    err = [abs(closed_form_u(drive_law(law, u, fn=0.2, substeps=int(m)).R[-1], 0.2,
                             law.parameters) - u[-1]) for m in subs]
    order = -np.diff(np.log(err)) / np.diff(np.log(subs))
    assert np.all((order > 0.8) & (order < 1.2)), order


def test_frictionless_laws_give_zero_friction_at_every_load_and_slip():
    """tau = 0 (subloading) and mu = 0 (Coulomb): ft = 0 exactly for fn 1e-6..10 MPa and
    slips from 0 to 1 mm, fn = alpha_n p still, and the tangent is finite; once slipping
    (du > 0) its ft rows vanish (at du = 0 Coulomb's one-sided stick tangent alpha_t I is
    kept: |ft*| = 0 = mu fn is on the stick side)."""
    laws = [make_law("subloading", alpha_n=10.0, alpha_t=40.0, tau=0.0, b=6.0, r=400.0),
            make_law("coulomb", mu=0.0, alpha_n=10.0, alpha_t=40.0)]
    fn = np.repeat(FN_EXTREMES, 3)
    du = np.c_[np.tile([0.0, 1e-6, 1.0], 3), np.zeros(9)]
    for law in laws:
        out = law.update(fn / 10.0, du, law.initial_state(9))
        assert np.all(out.ft == 0.0) and np.all(np.isfinite(out.C))
        assert np.all(out.C[du[:, 0] > 0, :2, :] == 0.0)
        np.testing.assert_allclose(out.fn, fn, rtol=1e-15)


@pytest.mark.parametrize("fn", [1e-6, 10.0])
def test_the_law_at_1e_6_and_10_mpa_slides_at_its_strength(fn):
    """T(fn) = tau (1 - exp(-b fn)): at 1e-6 MPa it is tau b fn (1 - b fn/2) to round-off
    (expm1, no cancellation), at 10 MPa it is tau (1 - e^-60); a long slide ends at |ft| = T,
    R = 1."""
    b = 6.0
    law = make_law("subloading", alpha_n=10.0, alpha_t=40.0, tau=TAU, b=b, r=400.0)
    T = float(law.strength(fn))
    if fn < 1e-3:
        assert T == pytest.approx(TAU * b * fn * (1 - b * fn / 2), rel=1e-11)
    else:
        assert T == pytest.approx(TAU, rel=1e-15)
    res = drive_law(law, np.linspace(0.0, 0.1, 201), fn=fn)
    assert res.R[-1] == pytest.approx(1.0, abs=1e-12)
    assert res.ft[-1, 0] == pytest.approx(T, rel=1e-12)


# ============================================================================ fit stage
def nft_then_fit(tmp_path, data, tag="x"):
    cfg = write_cfg(tmp_path, data, f"{tag}.yaml")
    nft, fit = tmp_path / f"{tag}_nft.h5", tmp_path / f"{tag}_fit.h5"
    run_stage("nft", cfg, nft, bars=QUIET)
    return cfg, nft, fit


def test_fit_refuses_a_frictionless_nft_naming_material_tau(tmp_path):
    """tau = 0: ft = 0 at every level for any b, alpha_t, r, so nothing is identifiable; the
    fit exits 2 with one line naming the nft file and material.tau, writes nothing, and
    points to the frictionless FE (Coulomb, mu = 0)."""
    cfg, nft, fit = nft_then_fit(tmp_path, {"surface": {"n": 10, "side": 0.1},
                                            "material": {"tau": 0.0},
                                            "nft": {"fn": [0.05, 0.1, 0.25], "n_u": 11,
                                                    "realizations": 1}})
    res = CliRunner().invoke(main, ["fit", str(cfg), "--nft", str(nft), "-o", str(fit), "-q"])
    assert res.exit_code == 2
    line = res.stderr.strip()
    assert "\n" not in line and str(nft) in line and "material.tau" in line
    assert "frictionless" in line and "fem.law.mu=0" in line
    assert not fit.exists()


def test_fit_at_vanishing_tau_keeps_b_and_refuses_the_unresolvable_rise(tmp_path):
    """tau = 1e-9 MPa: the steady stress is tau Sr(fn) and Sr does not depend on tau, so b
    equals that at tau = 0.4; the slip onset tau A/k is far below the first sliding point, so
    alpha_t and r are not identifiable and the stage refuses (exit 2, naming nft.n_u)."""
    import h5py

    from meso_macro.errors import InputError
    from meso_macro.fit.identify import fit_b, steady_mask

    base = {"surface": {"n": 10, "side": 0.1},
            "nft": {"fn": [0.05, 0.1, 0.25, 0.3], "n_u": 41, "realizations": 2}}
    bs = {}
    for tau in (0.4, 1e-9):
        data = dict(base, material={"tau": tau})
        cfg, nft, fit = nft_then_fit(tmp_path, data, f"t{tau:g}")
        with h5py.File(nft) as f:
            u, ft = f["u"][()], f["ft_mean"][()]
            bs[tau] = fit_b(f["fn"][()], ft[:, steady_mask(u, 0.1)].mean(axis=1), tau)[0]
        if tau == 0.4:
            run_stage("fit", cfg, fit, bars=QUIET, upstream={"nft": nft})
            assert nonfinite_datasets(fit) == []
        else:
            with pytest.raises(InputError, match="nft.n_u"):
                run_stage("fit", cfg, fit, bars=QUIET, upstream={"nft": nft})
            assert not fit.exists()
    assert bs[1e-9] == pytest.approx(bs[0.4], rel=1e-6)


def test_fit_of_identical_asperities_lands_on_the_coulomb_limit(tmp_path):
    """Rz = 0: the meso curve is bilinear (all asperities slip at once), which the
    subloading law matches only as r -> inf: the fitted r makes the plastic transition
    1/r far shorter than the elastic slip (r u* > 100) and the curve at fn_ref fits
    within 5 % (measured 2.1 %, most of it the b fit's plateau misfit); nothing is NaN."""
    cfg, nft, fit = nft_then_fit(tmp_path, {"surface": {"n": 10, "rz": 0.0, "side": 0.1},
                                            "nft": {"fn": [0.05, 0.1, 0.25, 0.3],
                                                    "n_u": 41, "realizations": 1}})
    s = run_stage("fit", cfg, fit, bars=QUIET, upstream={"nft": nft})
    assert nonfinite_datasets(fit) == []
    prm = s["params"]
    T = prm["tau"] * -math.expm1(-prm["b"] * 0.25)
    assert prm["r"] * T / prm["alpha_t"] > 100
    assert s["residuals"]["rms_ref_rel"] < 0.05


def test_fit_of_the_roughest_allowed_surface_completes_with_finite_parameters(tmp_path):
    """Rz = 10 mm: a handful of asperities carry each level (few contacts, ragged curves);
    the fit still completes, every output is finite and the parameters positive."""
    cfg, nft, fit = nft_then_fit(tmp_path, {"surface": {"n": 10, "rz": 10.0, "side": 0.1},
                                            "nft": {"fn": [0.05, 0.1, 0.25, 0.3], "n_u": 21,
                                                    "realizations": 2}})
    s = run_stage("fit", cfg, fit, bars=QUIET, upstream={"nft": nft})
    assert nonfinite_datasets(fit) == []
    assert all(s["params"][k] > 0 for k in ("alpha_n", "alpha_t", "r", "b"))


def test_fit_over_seven_decades_of_fn_reports_its_misfit_instead_of_hiding_it(tmp_path):
    """One asperity, fn = 1e-6 .. 10 MPa: Sr ~ fn^(2/3) is far from 1 - exp(-b fn) over that
    range.  The fit of the exp form (fit.sliding=exp) completes (all outputs finite) and its
    residuals say so (steady misfit > 10 %, recorded in /residuals), rather than failing or
    pretending; the table form fitted beside it (forms/table-kt) follows T = tau Sr at the
    levels exactly."""
    cfg, nft, fit = nft_then_fit(tmp_path, {"surface": {"n": 1, "side": 0.01},
                                            "nft": {"fn": [1e-6, 0.25, 10.0], "n_u": 41,
                                                    "realizations": 1},
                                            "fit": {"sliding": "exp", "stiffness": "constant"}})
    s = run_stage("fit", cfg, fit, bars=QUIET, upstream={"nft": nft})
    assert nonfinite_datasets(fit) == []
    assert s["residuals"]["rms_ss_rel"] > 0.1
    with h5py.File(fit) as f:
        assert f["residuals"].attrs["rms_ss_rel"] == pytest.approx(s["residuals"]["rms_ss_rel"])
        assert "alpha_t_r.at_bound" in f["optimizer"].attrs
        table = f["forms/table-kt/ft_ss_macro"][()]
        assert np.allclose(table, f["ft_ss_meso"][()], rtol=1e-9)


# ============================================================================ localize
LOC_SCENE = {"surface": {"n": 12, "rz": 0.02, "side": 0.12}}


def test_localize_through_contact_lost_mid_slide_releases_everything_and_closes_at_zero(
        tmp_path):
    """Press to 0.2 MPa at rest, slide, then the node leaves contact (fn -> 0) for the rest of
    the slide: ft_meso = Sr = 0 from then on, the steady-sliding maps are empty, and the
    closure (meso vs macro, both 0 in that window) is 0 -- not NaN."""
    n_p, n_s, n_off = 5, 15, 10
    fn = np.r_[np.linspace(0.04, 0.2, n_p), np.full(n_s, 0.2), np.zeros(n_off)][:, None]
    T = fn.shape[0]
    x = np.r_[np.zeros(n_p), np.linspace(0.002, 0.05, n_s + n_off)]
    u = np.zeros((T, 1, 2))
    u[:, 0, 0] = x
    ftm = np.zeros((T, 1, 2))
    ftm[n_p:n_p + n_s, 0, 0] = 0.05                   # a macro friction stress while in contact
    cfg = write_cfg(tmp_path, dict(LOC_SCENE, localize={"points": {"c": [0.0, 0.0]}}))
    fem = synthetic_fem(tmp_path / "fem.h5", fn, u, ft=ftm, plate_x=x, cfg=resolve(LOC_SCENE))
    out = tmp_path / "loc.h5"
    run_stage("localize", cfg, out, upstream={"fem": fem}, bars=QUIET)
    assert nonfinite_datasets(out) == []
    with h5py.File(out) as f:
        g = f["points/c"]
        ft, sr, maps = g["ft_meso"][()], g["sr"][()], g["maps"][()]
        steps = g["map_steps"][()]
        clo, clo_h = g.attrs["closure"], g.attrs["closure_history"]
    off = slice(n_p + n_s, T)
    assert np.all(ft[off] == 0.0) and np.all(sr[off] == 0.0)
    assert np.all(sr[:n_p + n_s] > 0)
    assert steps[2] >= n_p + n_s and np.all(maps[2] == 0.0)
    assert clo == 0.0 and np.isfinite(clo_h) and clo_h > 0


def test_closure_is_never_nan_when_the_macro_friction_vanishes():
    """0/0 (both stresses zero: exact agreement) is 0; meso != 0 against macro = 0 is inf."""
    from meso_macro.stages.localize import closure

    z = np.zeros((4, 2))
    one = np.tile([0.1, 0.0], (4, 1))
    assert closure(z, z, 2) == (0.0, 0.0)
    assert closure(one, z, 2) == (math.inf, math.inf)
    assert closure(one, one, 0) == (0.0, 0.0)


def test_localize_at_1e_6_and_10_mpa_slides_at_tau_sr_at_both_nodes(tmp_path):
    """Two nodes pressed to 1e-6 and 10 MPa and slid 0.5 mm: the mesoscale friction stress
    ends at tau Sr(fn) at both (Sr > 1 at 10 MPa is the model's, not a NaN)."""
    n_p, n_s = 4, 20
    fn = np.c_[np.r_[np.linspace(2.5e-7, 1e-6, n_p), np.full(n_s, 1e-6)],
               np.r_[np.linspace(2.5, 10.0, n_p), np.full(n_s, 10.0)]]
    x = np.r_[np.zeros(n_p), np.linspace(0.025, 0.5, n_s)]
    u = np.zeros((n_p + n_s, 2, 2))
    u[:, :, 0] = x[:, None]
    pts = {"a": [0.0, 0.0], "b": [1.0, 0.0]}
    cfg = write_cfg(tmp_path, dict(LOC_SCENE, localize={"points": pts}))
    fem = synthetic_fem(tmp_path / "fem.h5", fn, u, plate_x=x, cfg=resolve(LOC_SCENE))
    out = tmp_path / "loc.h5"
    run_stage("localize", cfg, out, upstream={"fem": fem}, bars=QUIET)
    with h5py.File(out) as f:
        for name in pts:
            g = f[f"points/{name}"]
            ft, sr = g["ft_meso"][-1], g["sr"][-1]
            assert np.all(np.isfinite(g["ft_meso"][()]))
            assert np.hypot(*ft) == pytest.approx(TAU * sr, rel=1e-12)
        assert f["points/b/sr"][-1] > 1.0 > f["points/a/sr"][-1] > 0.0


# ============================================================================ fem
FEM_BASE = {"press": 0.25, "slide": 0.1, "dt": 0.25, "n_press": 3, "field_every": 0,
            "xdmf": False, "mesh": {"h_contact": 0.8, "r_refine": 2.0, "h_far": 4.0},
            "law": {"type": "coulomb", "mu": 0.5}}


def fem_cfg(material=None, **fem):
    data = {**FEM_BASE, **fem}
    data["mesh"] = {**FEM_BASE["mesh"], **fem.get("mesh", {})}
    data["law"] = {**FEM_BASE["law"], **fem.get("law", {})}
    return {"fem": data, **({"material": material} if material else {})}


def run_fem(tmp_path, data, name="fem.h5"):
    cfg = write_cfg(tmp_path, data, name.replace(".h5", ".yaml"))
    out = tmp_path / name
    summary = run_stage("fem", cfg, out, bars=QUIET)
    with h5py.File(out) as f:
        h = {k: f[k][()] for k in ("time", "press", "plate_x", "force", "contact/fn",
                                   "contact/ft", "contact/R", "contact/n_contact",
                                   "newton/cutbacks", "mesh/contact_area")}
    return summary, h, out


def assert_sane_fem(h, mu=None):
    """No NaN; fn >= 0; 0 <= R <= 1; Coulomb: |ft| <= mu fn at every node and step."""
    for k, v in h.items():
        assert np.all(np.isfinite(v)), k
    assert np.all(h["contact/fn"] >= 0.0)
    assert np.all((h["contact/R"] >= 0.0) & (h["contact/R"] <= 1.0))
    if mu is not None:
        mag = np.hypot(h["contact/ft"][..., 0], h["contact/ft"][..., 1])
        assert np.all(mag <= mu * h["contact/fn"] * (1 + 1e-12) + 1e-300)


@pytest.fixture(scope="module")
def fem_reference(tmp_path_factory):
    """The coarse reference scene: press 0.25 mm, slide 0.1 mm, Coulomb mu = 0.5, nu = 0.49."""
    return run_fem(tmp_path_factory.mktemp("femref"), fem_cfg())


def test_fem_without_pressing_has_no_contact_and_no_force(tmp_path):
    """press = 0: the plate only grazes the pole; force, fn, ft are zero at every step."""
    _, h, _ = run_fem(tmp_path, fem_cfg(press=0.0))
    assert_sane_fem(h)
    assert np.all(h["force"] == 0.0) and np.all(h["contact/n_contact"] == 0)


def test_a_press_so_deep_that_half_the_hemisphere_touches_stays_in_equilibrium(tmp_path):
    """press = 4.5 mm (41 % of R) in a single step: the contact covers over half of pi R^2 and
    most candidates.  Equilibrium of the stored field: K u at every free DOF equals the recorded
    contact force A (ft, fn) (zero away from the contact) to 1e-9 |F|, and the top face's
    reaction equals the plate force (x and z, whole body) to 1e-9 Fz."""
    from meso_macro.fem.hex8 import stiffness

    s, h, out = run_fem(tmp_path, fem_cfg(press=4.5, n_press=1, slide=0.05, dt=0.5,
                                         field_every=10**6))
    assert_sane_fem(h, mu=0.5)
    with h5py.File(out) as f:
        nodes, cells = f["mesh/nodes"][()], f["mesh/cells"][()]
        u = f["displacement"][-1]
        cn, top, sym = f["mesh/contact_nodes"][()], f["mesh/top"][()], f["mesh/symmetry"][()]
        area = f["contact/area"][-1]
    fn, ft, A = h["contact/fn"][-1], h["contact/ft"][-1], h["mesh/contact_area"]
    F = h["force"][-1]
    assert area > 0.5 * math.pi * 11.0 ** 2
    assert np.count_nonzero(fn) > 0.7 * fn.size
    fint = (stiffness(nodes, cells, E, NU) @ u.ravel()).reshape(-1, 3)
    ext = np.zeros_like(fint)
    ext[cn] = A[:, None] * np.c_[ft, fn]
    free = np.ones(fint.shape, bool)
    free[top] = False
    free[sym, 1] = False
    assert np.max(np.abs(fint - ext)[free]) <= 1e-9 * F[2]
    reaction = -2.0 * fint[top].sum(axis=0)                   # half model: whole body
    np.testing.assert_allclose(reaction[[0, 2]], F[[0, 2]], rtol=0, atol=1e-9 * F[2])


def test_frictionless_fem_has_exactly_zero_friction(tmp_path):
    """Coulomb mu = 0: ft = 0 at every node and step, so the friction force Fx = 0 exactly,
    and sliding a frictionless plate changes nothing: Fz stays constant during the slide."""
    _, h, _ = run_fem(tmp_path, fem_cfg(law={"mu": 0.0}))
    assert_sane_fem(h, mu=0.0)
    assert np.all(h["contact/ft"] == 0.0) and np.all(h["force"][:, 0] == 0.0)
    slide = h["plate_x"] > 0
    np.testing.assert_allclose(h["force"][slide, 2], h["force"][slide, 2][0], rtol=1e-8)


@pytest.mark.parametrize("nu,tol", [(0.0, 0.02), (0.4999, 0.01)])
def test_poisson_extremes_scale_the_pressing_force_like_e_star(tmp_path, fem_reference, nu,
                                                              tol):
    """nu = 0 and 0.4999 (B-bar: no locking): the pressing force scales nearly like Hertz's
    E* = E/(1 - nu^2) against nu = 0.49 at the end of pressing (measured: +0.5 % at nu = 0,
    +0.24 % at 0.4999; the clamped hemisphere's own compliance is not exactly E*'s)."""
    _, h, _ = run_fem(tmp_path, fem_cfg(material={"nu": nu}, slide=0.0))
    assert_sane_fem(h, mu=0.5)
    _, ref, _ = fem_reference
    at_press = ref["plate_x"] == 0
    ratio = h["force"][-1, 2] / ref["force"][at_press][-1, 2]
    assert ratio == pytest.approx((1 - NU ** 2) / (1 - nu ** 2), rel=tol)


def test_a_time_step_of_1e_6_s_gives_the_single_step_answer_in_stick(tmp_path):
    """dt = 1e-6 s (100 steps of 1e-7 mm) against one step of 1e-4 s: in stick the response
    is linear and path independent, so both end at the same forces up to the Newton tolerance
    (fem.newton.tol = 1e-8 of the reaction per step: 1e-7 of Fz over the 100 steps)."""
    fine = fem_cfg(dt=1e-6, slide=1e-5)
    one = fem_cfg(dt=1e-4, slide=1e-5)
    _, hf, _ = run_fem(tmp_path, fine, "fine.h5")
    _, h1, _ = run_fem(tmp_path, one, "one.h5")
    assert_sane_fem(hf, mu=0.5)
    assert hf["time"].size - h1["time"].size == 99
    np.testing.assert_allclose(hf["force"][-1], h1["force"][-1], rtol=0.0,
                               atol=1e-7 * abs(h1["force"][-1, 2]))
    assert 0 < hf["force"][-1, 0] < 0.5 * hf["force"][-1, 2]


def test_a_tiny_first_step_grows_to_dt_max(tmp_path, fem_reference):
    """dt = 1e-6 s with dt_max = 0.25 s: every easy step doubles it, dt_k = 1e-6 2^k s for
    k < ceil(log2(0.25/1e-6)) = 18, then dt_max (no cut-back), and the run ends on the
    reference run's forces (1e-3 relative)."""
    _, h, _ = run_fem(tmp_path, fem_cfg(dt=1e-6, dt_max=0.25))
    assert_sane_fem(h, mu=0.5)
    assert h["time"].size < 60
    dt = np.diff(h["time"][h["plate_x"] > 0][:-1], prepend=h["time"][FEM_BASE["n_press"]])
    k = int(math.ceil(math.log2(0.25 / 1e-6)))      # 18 doublings reach dt_max
    np.testing.assert_allclose(dt[:k], 1e-6 * 2.0 ** np.arange(k), rtol=1e-9)
    np.testing.assert_allclose(dt[k:], 0.25, rtol=1e-9)
    assert h["newton/cutbacks"].sum() == 0
    np.testing.assert_allclose(h["force"][-1], fem_reference[1]["force"][-1], rtol=1e-3,
                               atol=1e-9)


def test_a_10_s_step_is_rescued_by_cut_back_and_ends_in_gross_sliding(tmp_path):
    """dt = 10 s slides the whole 1 mm in one step; with max_iter = 4 Newton cannot do it,
    cut-back halves the step until it can; the run ends sliding, Fx/Fz = mu to 0.5 %."""
    _, h, _ = run_fem(tmp_path, fem_cfg(dt=10.0, slide=1.0, newton={"max_iter": 4}))
    assert_sane_fem(h, mu=0.5)
    assert h["newton/cutbacks"].sum() > 0
    assert h["force"][-1, 0] / h["force"][-1, 2] == pytest.approx(0.5, rel=5e-3)


def test_a_failure_that_survives_cut_back_exits_1_saying_where(tmp_path):
    """max_iter = 1 with dt_min = dt: the first sliding step cannot converge and cannot be cut
    back: exit code 1, one line naming the step, time and fem.dt_min, no artifact."""
    cfg = write_cfg(tmp_path, fem_cfg(n_press=1, dt=0.25, dt_min=0.25,
                                      newton={"max_iter": 1}))
    out = tmp_path / "fem.h5"
    res = CliRunner().invoke(main, ["fem", str(cfg), "--law", "coulomb", "-o", str(out), "-q"])
    assert res.exit_code == 1, res.output
    line = res.stderr.strip()
    assert "\n" not in line and "numerical failure" in line and "fem.dt_min" in line
    assert "t = " in line and "Traceback" not in res.output
    assert not out.exists()


# ---------------------------------------------------------------- fem through the library
@pytest.fixture(scope="module")
def fem_model():
    """Mesh and model of the coarse scene, built once for the library-level runs."""
    from meso_macro.stages.fem import build

    cfg = resolve(fem_cfg(slide=0.2))
    _, model, _, _ = build(cfg)
    return cfg, model


def run_library(fem_model, law, schedule=None):
    from meso_macro.fem.analysis import Schedule, run

    cfg, model = fem_model
    schedule = schedule or Schedule.from_config(cfg["fem"])
    return run(model, law, schedule, tol=1e-8, max_iter=25).arrays()


def test_a_plate_retracted_mid_slide_loses_contact_without_nan(fem_model):
    """The top face is pressed 0.25 mm, then lifted by 0.4 mm while the plate slides: the
    normal force falls monotonically to exactly 0, every node opens (fn = ft = 0, R = 0) and
    stays open; nothing is NaN."""
    from meso_macro.fem.analysis import Schedule

    @dataclasses.dataclass(frozen=True)
    class Retract(Schedule):
        lift: float = 0.4

        def at(self, t):
            if t <= self.t_press:
                return self.press * t / self.t_press, 0.0
            x = min(self.velocity * (t - self.t_press), self.slide)
            return self.press - self.lift * x / self.slide, x

    cfg, _ = fem_model
    law = make_law("coulomb", mu=0.5, alpha_n=187.5, alpha_t=187.5)
    base = Schedule.from_config(cfg["fem"])
    h = run_library(fem_model, law, Retract(**dataclasses.asdict(base)))
    for k in ("force", "fn", "ft", "R", "u", "p"):
        assert np.all(np.isfinite(h[k])), k
    sliding = h["plate_x"] > 0
    Fz = h["force"][:, 2]
    assert np.all(np.diff(Fz[sliding]) <= 0)
    gone = h["press"] < 0.0
    assert gone.sum() >= 2
    assert np.all(h["force"][gone] == 0.0) and np.all(h["n_contact"][gone] == 0)
    assert np.all(h["ft"][gone] == 0.0) and np.all(h["R"][gone] == 0.0)


def test_one_10_s_subloading_step_lands_on_the_40_step_history(fem_model):
    """The fitted-like subloading law (quick scene's values), 1 mm of sliding in one 10 s step
    against 40 steps of 0.25 s: the final forces agree to 1e-4 (measured 1.1e-5)."""
    from meso_macro.fem.analysis import Schedule

    law = make_law("subloading", alpha_n=8.35, alpha_t=5.67, tau=TAU, b=0.61, r=13683.0)
    base = Schedule.from_config(fem_model[0]["fem"])
    ref = run_library(fem_model, law, dataclasses.replace(base, slide=1.0, dt=0.25,
                                                          dt_max=0.25))
    one = run_library(fem_model, law, dataclasses.replace(base, slide=1.0, dt=10.0,
                                                          dt_max=10.0))
    assert one["time"].size == base.n_press + 2 and ref["time"].size == base.n_press + 41
    np.testing.assert_allclose(one["force"][-1], ref["force"][-1], rtol=1e-4, atol=1e-12)


@pytest.mark.parametrize("big", [True, False])
def test_fem_with_extreme_subloading_parameters_stays_sane(fem_model, big):
    """r = alpha_t = 1e9 (rigid-plastic) needs cut-backs: Newton cannot take a 0.25 s step
    through the stick-to-slide switch, so some steps are halved, and nodes reach R = 1;
    Fx <= 2 sum A T(fn) (every node at most on its limit surface).  r = alpha_t = 1e-3: friction
    never builds up.  The interface is then far more compliant than the rubber, so every
    touching node slips with the plate and sits on the elastic line, |ft| ~ alpha_t x_plate,
    giving Fx = 2 alpha_t x_plate sum_touch A (to 3 %; measured 1 %), below 0.2 % of Fz.  In
    both, nothing is NaN (|ft| = R T(fn) and 0 <= R <= 1 hold by construction: sanity only)."""
    k = 1e9 if big else 1e-3
    law = make_law("subloading", alpha_n=187.5, alpha_t=k, tau=TAU, b=6.0, r=k)
    h = run_library(fem_model, law)
    for key in ("force", "fn", "ft", "R"):
        assert np.all(np.isfinite(h[key])), key
    mag = np.hypot(h["ft"][..., 0], h["ft"][..., 1])
    T = law.strength(h["fn"])
    touch = h["fn"] > 0
    np.testing.assert_allclose(mag[touch], (h["R"] * T)[touch], rtol=1e-13)
    assert np.all(mag[~touch] == 0.0)
    assert np.all((h["R"] >= 0) & (h["R"] <= 1))
    F = h["force"][-1]
    A = fem_model[1].contact.area
    if big:
        assert h["cutbacks"].sum() > 0
        assert np.any(h["R"][-1][touch[-1]] == 1.0)
        assert 0 < F[0] <= 2 * np.sum(T[-1] * A)
    else:
        assert h["cutbacks"].sum() == 0 and h["R"].max() < 0.01
        assert F[0] == pytest.approx(2 * k * h["plate_x"][-1] * A[touch[-1]].sum(), rel=0.03)
        assert 0 < F[0] < 2e-3 * F[2]
