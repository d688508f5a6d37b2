"""History protocols of the NFT (docs/model.md §7): closed forms of the mesoscale, the fit's table,
``localize.realization: all`` and the closure split."""

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET
from meso_macro.config import resolve
from meso_macro.fit.protocols import macro_along
from meso_macro.friction.driver import drive as law_drive
from meso_macro.friction.laws import make_law
from meso_macro.meso.asperities import AsperityParams
from meso_macro.meso.exact import exact_path
from meso_macro.meso.kernel import drive, new_state
from meso_macro.meso.protocols import DU, FN_RAMP, FN_STEP, PROTOCOLS, U1, UP, history
from meso_macro.meso.surface import surface_from_config

from conftest import synthetic_fem

SCENE = {"surface": {"n": 20, "rz": 0.02}}
U_MAX, N_U, FN = 0.04, 81, 0.1


def _surface():
    cfg = resolve(SCENE)
    s = surface_from_config(cfg, 0)
    return s, AsperityParams.for_surface(cfg, s)


def _run(name):
    s, p = _surface()
    sc, u = history(name, U_MAX, N_U)
    ft, sr, d = drive(new_state(s.z.size), s.z, FN * sc, u, p)
    return s, p, sc, u, ft, d


def test_the_ramp_protocol_slides_on_while_fn_falls_linearly_from_partial_slip():
    """fn_ramp_down_partial: u along +x, monotone, increments ≤ h; s = 1 up to UP u_max,
    linear in u down to 1 − FN_RAMP at U1 u_max, then constant to u_max."""
    s, u = history("fn_ramp_down_partial", U_MAX, N_U)
    ux = u[:, 0]
    assert np.all(u[:, 1] == 0) and np.all(np.diff(ux) > 0)
    assert np.diff(ux).max() <= U_MAX / (N_U - 1) * (1 + 1e-12) and ux[-1] == U_MAX
    ramp = np.clip((ux - UP * U_MAX) / ((U1 - UP) * U_MAX), 0.0, 1.0)
    np.testing.assert_allclose(s, 1.0 - FN_RAMP * ramp, rtol=0, atol=1e-12)


def test_unload_reload_follows_masing_with_memory_on_the_gw_surface():
    """Parallel Hertz–Mindlin asperities with Coulomb sliders (an Iwan system) at constant d,
    first slid past every slip onset (u1 > max_i τ A_i/k_i): unloading by Δ gives
    ft = F(u1) − 2 F(Δ/2) (Masing), reloading from u2 gives ft = ft2 + 2 F((u − u2)/2) up to
    the reversal point u1 (memory), then full sliding F(u1); F the virgin curve
    Σ min(k_i u, τ A_i)/Aa (exact_path)."""
    s, p, _, u, ft, d = _run("unload_reload")
    assert np.ptp(d) == 0.0
    ux = u[:, 0]
    u1, u2 = U1 * U_MAX, (U1 - DU) * U_MAX
    F = lambda x: exact_path(s.z, d[0], np.abs(np.atleast_1d(x)), p).ft  # noqa: E731
    ss = F(u1)[0]
    assert np.isclose(F(u1)[0], F(U_MAX)[0], rtol=1e-14)     # full sliding at u1
    i1 = int(np.argmin(np.abs(ux - u1)))
    i2 = i1 + int(np.argmin(np.abs(ux[i1:] - u2)))
    back = ft[i1:i2 + 1, 0]
    np.testing.assert_allclose(back, ss - 2 * F((u1 - ux[i1:i2 + 1]) / 2), atol=1e-12 * ss)
    fwd = slice(i2, len(ux))
    ref = np.where(ux[fwd] <= u1, ft[i2, 0] + 2 * F((ux[fwd] - u2) / 2), ss)
    np.testing.assert_allclose(ft[fwd, 0], ref, atol=1e-12 * ss)
    assert np.all(ft[:, 1] == 0.0)


@pytest.mark.parametrize("name", ["fn_step_up", "fn_step_down"])
def test_a_normal_step_in_full_sliding_follows_mindlin(name):
    """Mindlin–Deresiewicz for every asperity, in full sliding at fn: raising fn at fixed u
    keeps every tangential force (ft unchanged: the asperities stick, new contacts carry 0);
    lowering it clips each force to its smaller circle, ft = τ Sr(fn') at once; sliding on
    reaches τ Sr(fn') in both cases."""
    s, p, sc, u, ft, d = _run(name)
    i = int(np.flatnonzero(sc != 1.0)[0])             # the step, at rest
    assert np.all(u[i] == u[i - 1])
    fn2 = FN * (1 + FN_STEP if name == "fn_step_up" else 1 - FN_STEP)
    T2 = exact_path(s.z, d[i], np.array([U_MAX]), p).ft[0]      # τ Sr(fn')
    if name == "fn_step_up":
        assert ft[i, 0] == pytest.approx(ft[i - 1, 0], rel=1e-12)
        assert ft[i, 0] < T2
    else:
        assert ft[i, 0] == pytest.approx(T2, rel=1e-12)
    assert ft[-1, 0] == pytest.approx(T2, rel=1e-12)
    assert fn2 == pytest.approx(FN * sc[-1])


def test_a_90_degree_turn_rotates_the_force_to_the_new_direction_at_the_same_magnitude():
    """Full sliding along x, then along y: every asperity keeps |q_i| = τ A_i (radial return
    on its circle), so |ft| stays τ Sr while ft turns towards +y (ft_y → τ Sr, ft_x → 0)."""
    s, p, _, u, ft, d = _run("turn_90")
    i1 = int(np.argmin(np.abs(u[:, 0] - U1 * U_MAX)) + 1)
    mag = np.linalg.norm(ft, axis=1)
    ss = mag[i1 - 1]
    assert np.all(np.abs(mag[i1:] - ss) <= 0.1 * ss)
    assert ft[-1, 1] > 0.95 * ss and abs(ft[-1, 0]) < 0.2 * ss
    assert np.all(np.diff(ft[i1:, 1]) >= -1e-14)


def test_the_macro_protocol_driver_is_the_point_driver_level_by_level():
    """macro_along drives every level at once; each level equals the one-point driver."""
    law = dict(alpha_n=50.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
    sc, u = history("fn_step_up", U_MAX, N_U)
    fn = np.array([0.05, 0.2])[:, None] * sc[None, :]
    ft = macro_along(law, fn, u, substeps=3)
    one = law_drive(make_law("subloading", **law), u, fn=fn[1], substeps=3).ft
    np.testing.assert_allclose(ft[1], one, rtol=0, atol=1e-15)


def test_mmc_nft_and_fit_write_the_protocols_and_the_fit_prints_one_line_each(tmp_path):
    """nft.h5 protocols/{name}/ft_mean (L, T, 2); fit.h5 protocols/{name}/rms_rel (L,) ≥ 0,
    and mmc fit prints one 'protocol' line per protocol; with fit.memory=iwan the law carries
    the element state (3 + 2·16) and misses the unload-reload and the turn by less than the
    paper's single surface at every level; with fit.memory auto (asperity for this GW NFT:
    height groups) every protocol error is below 2 % at every level,
    and an NFT without the GW datasets it reads is refused (exit 2, naming fit.memory), while
    auto resolves to none on it (as on a BEM NFT)."""
    cfgp = tmp_path / "s.yaml"
    cfgp.write_text(yaml.safe_dump({**SCENE, "nft": {"fn": [0.05, 0.1, 0.25],
                                                     "realizations": 2, "n_u": 41}}))
    r = CliRunner()
    res = r.invoke(main, ["nft", str(cfgp), "-o", str(tmp_path / "nft.h5"), "-q"])
    assert res.exit_code == 0, res.output
    res = r.invoke(main, ["fit", str(cfgp), "--nft", str(tmp_path / "nft.h5"), "-o",
                          str(tmp_path / "fit.h5"), "-q", "--set", "fit.memory=none"])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.output.splitlines() if "protocol " in ln]
    assert [ln.split("protocol ")[1].split()[0] for ln in lines] == list(PROTOCOLS)
    with h5py.File(tmp_path / "nft.h5") as n, h5py.File(tmp_path / "fit.h5") as f:
        for name in PROTOCOLS:
            assert n[f"protocols/{name}/ft_mean"].shape[0] == 3
            rr = f[f"protocols/{name}/rms_rel"][()]
            assert rr.shape == (3,) and np.all(np.isfinite(rr)) and np.all(rr >= 0)
            np.testing.assert_allclose(f[f"protocols/{name}/ft_meso"][()],
                                       n[f"protocols/{name}/ft_mean"][()])
    res = r.invoke(main, ["fit", str(cfgp), "--nft", str(tmp_path / "nft.h5"), "-o",
                          str(tmp_path / "fit-iwan.h5"), "-q", "--set", "fit.memory=iwan"])
    assert res.exit_code == 0, res.output
    from meso_macro.stages.law import law_from_fit

    assert law_from_fit(tmp_path / "fit-iwan.h5").initial_state(1).shape == (1, 3 + 2 * 16)
    with h5py.File(tmp_path / "fit.h5") as a, h5py.File(tmp_path / "fit-iwan.h5") as b:
        assert b["params"].attrs["memory"] == "iwan"
        for name in ("unload_reload", "turn_90"):   # Masing memory and the turning rates
            assert np.all(b[f"protocols/{name}/rms_rel"][()] < a[f"protocols/{name}/rms_rel"][()])
    res = r.invoke(main, ["fit", str(cfgp), "--nft", str(tmp_path / "nft.h5"), "-o",
                          str(tmp_path / "fit-asp.h5"), "-q", "--set", "fit.memory=auto"])
    assert res.exit_code == 0, res.output
    with h5py.File(tmp_path / "fit-asp.h5") as c:
        m = c["params"].attrs["h_elements"].size
        assert c["params"].attrs["memory"] == "asperity" and m >= 3
        for name in PROTOCOLS:                      # the asperities' own laws: every history
            rr = c[f"protocols/{name}/rms_rel"][()]
            assert np.all(rr < 0.02)                # (the light levels cover the ramp's fn)
    assert law_from_fit(tmp_path / "fit-asp.h5").initial_state(1).shape == (1, 3 + 2 * m)
    import shutil

    shutil.copy(tmp_path / "nft.h5", tmp_path / "nft-nod.h5")
    with h5py.File(tmp_path / "nft-nod.h5", "a") as n:   # not a GW NFT's datasets
        del n["delta_max"]
    res = r.invoke(main, ["fit", str(cfgp), "--nft", str(tmp_path / "nft-nod.h5"), "-o",
                          str(tmp_path / "fit-bad.h5"), "-q", "--set", "fit.memory=asperity"])
    assert res.exit_code == 2 and "fit.memory" in res.output and "delta_max" in res.output
    assert not (tmp_path / "fit-bad.h5").exists()
    res = r.invoke(main, ["fit", str(cfgp), "--nft", str(tmp_path / "nft-nod.h5"), "-o",
                          str(tmp_path / "fit-auto.h5"), "-q", "--set", "fit.memory=auto"])
    assert res.exit_code == 0, res.output
    with h5py.File(tmp_path / "fit-auto.h5") as c:
        assert c["params"].attrs["memory"] == "none" and "h_elements" not in c["params"].attrs


def test_localize_realization_all_reports_the_mean_its_std_and_the_closure_split(tmp_path):
    """With localize.realization: all, ft_meso is the mean over the K realizations (each
    driven alone with realization: k), ft_meso_std their std (ddof 1), field/closure the
    mean's closure and field/closure_spread the std of the signed per-realization closures."""
    K, T = 3, 40
    data = {**SCENE, "nft": {"realizations": K},
            "localize": {"points": {"c": [0.0, 0.0]}, "all_nodes": True}}
    cfgp = tmp_path / "l.yaml"
    cfgp.write_text(yaml.safe_dump(data))
    u = np.zeros((T, 2, 2))
    u[:, :, 0] = np.linspace(0.0, 0.03, T)[:, None]
    ft_fe = np.zeros((T, 2, 2))
    ft_fe[:, :, 0] = 0.03
    fem = synthetic_fem(tmp_path / "fem.h5", np.full((T, 2), 0.1), u, ft=ft_fe,
                        plate_x=np.linspace(0.0, 1.0, T), cfg=resolve(data))
    outs = []
    for k in (*range(K), "all"):
        out = tmp_path / f"loc{k}.h5"
        run_stage("localize", cfgp, out, [f"localize.realization={k}"],
                  upstream={"fem": fem}, bars=QUIET)
        outs.append(h5py.File(out))
    per = np.stack([o["points/c/ft_meso"][()] for o in outs[:K]])
    a = outs[K]
    np.testing.assert_allclose(a["points/c/ft_meso"][()], per.mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(a["points/c/ft_meso_std"][()], per.std(axis=0, ddof=1),
                               rtol=1e-10, atol=1e-15)
    fper = np.stack([o["field/ft_meso"][()] for o in outs[:K]])
    np.testing.assert_allclose(a["field/ft_meso"][()], fper.mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(a["field/ft_meso_std"][()], fper.std(axis=0, ddof=1),
                               rtol=1e-10, atol=1e-15)
    i_w = int(np.argmax(np.linspace(0.0, 1.0, T) >= 0.8))
    m = np.linalg.norm(a["field/ft_meso"][()][i_w:], axis=2).mean(axis=0)
    signed = np.stack([np.linalg.norm(f[i_w:], axis=2).mean(axis=0) for f in fper]) / 0.03 - 1
    np.testing.assert_allclose(a["field/closure"][()], np.abs(m / 0.03 - 1), rtol=1e-10)
    np.testing.assert_allclose(a["field/closure_spread"][()], signed.std(axis=0, ddof=1),
                               rtol=1e-10)
    for o in outs:
        o.close()


def test_a_node_history_is_named_by_the_protocol_it_resembles():
    """Over the window: an increment against the mean direction is an unload-reload, R < 0.95
    partial sliding (also unload_reload), fn changing by > 5 % an fn step (up or down by the
    sign of end − start), a turn of the increments by > 30° a turn, else monotone."""
    from meso_macro.localization.resemble import resemble

    t = np.linspace(0.0, 1.0, 21)
    x = np.c_[t, 0 * t]
    fn = np.full(21, 0.1)
    assert resemble(fn, x) == "monotone"
    assert resemble(fn, x, R=np.full(21, 0.6)) == "unload_reload"
    back = x.copy()
    back[10:, 0] = 2 * t[10] - t[10:]
    assert resemble(fn, back) == "unload_reload"
    assert resemble(np.linspace(0.1, 0.12, 21), x) == "fn_step_up"
    assert resemble(np.linspace(0.12, 0.1, 21), x) == "fn_step_down"
    turn = x.copy()
    turn[10:] = np.c_[np.full(11, t[10]), t[10:] - t[10]]
    assert resemble(fn, turn) == "turn_90"


def test_the_paper_report_tabulates_the_node_closure_and_names_the_worst_nodes(tmp_path):
    """report._closure_section: one row per loc artifact with a field (p50, p95, worst of
    field/closure; the sampling part's p95) and a line naming the worst nodes with the
    protocol their FE history over the window resembles (here a uniform slide: monotone)."""
    from meso_macro.paper.report import Study, _closure_section

    T = 30
    data = {**SCENE, "nft": {"realizations": 2},
            "localize": {"points": {"c": [0.0, 0.0]}, "all_nodes": True, "realization": "all"}}
    cfgp = tmp_path / "l.yaml"
    cfgp.write_text(yaml.safe_dump(data))
    u = np.zeros((T, 3, 2))
    u[:, :, 0] = np.linspace(0.0, 0.03, T)[:, None]
    ft_fe = np.zeros((T, 3, 2))
    ft_fe[:, :, 0] = [0.02, 0.03, 0.04]
    fem = synthetic_fem(tmp_path / "fem.h5", np.full((T, 3), 0.1), u, ft=ft_fe,
                        plate_x=np.linspace(0.0, 1.0, T), cfg=resolve(data))
    with h5py.File(fem, "r+") as f:
        f["contact/R"][...] = 1.0                       # full sliding in the FE
    run_stage("localize", cfgp, tmp_path / "loc-x.h5", upstream={"fem": fem}, bars=QUIET)
    lines = []
    _closure_section(Study(tmp_path), lines)
    with h5py.File(tmp_path / "loc-x.h5") as f:
        c, s = f["field/closure"][()], f["field/closure_spread"][()]
    row = next(ln for ln in lines if ln.startswith("| loc-x |")).split("|")
    assert row[2].strip() == "all" and int(row[3]) == 3
    assert [x.strip() for x in row[4:8]] == [f"{np.percentile(c, 50):.2%}",
                                             f"{np.percentile(c, 95):.2%}", f"{c.max():.2%}",
                                             f"{np.percentile(s, 95):.2%}"]
    worst = next(ln for ln in lines if ln.startswith("Worst nodes of loc-x"))
    assert f"{c.max():.2%}" in worst and worst.count("monotone") == 3
