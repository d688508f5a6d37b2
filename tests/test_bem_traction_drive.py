"""The BEM surface driven by a prescribed mean traction (meso_macro/meso/bem/traction.py) and
the point localization that drives it so where the interface is rigid for the FE
(docs/model.md §6.8).

The reference is Cattaneo–Mindlin's sphere under constant load with Tresca's bound ``tau``
(the BEM's friction): a stick disc of radius ``c`` inside the contact radius ``a``, the
annulus sliding at ``tau``.  Superposing Mindlin's flat-punch tractions (each of radius
``b`` moves its disc uniformly by ``(2 - nu) Q_b / (8 G b)``) gives, with
``xi = sqrt(1 - c^2/a^2)``,

    delta = xi tau a / (2 G*),     Q = 2 tau a^2 (arcsin xi + xi sqrt(1 - xi^2)),

``G* = G / (2 - nu)``: the initial slope is Mindlin's ``8 G* a`` and full slip (``xi = 1``)
carries ``pi a^2 tau``.  The periodic cell adds its mean-field compliance
``(2 - nu) C / (4 pi G L)`` in series (tests/test_bem_normal.py), and ``a`` is the grid's
contact radius ``sqrt(Sr Aa / pi)``.  Unloading and reloading follow Masing's rule.
"""

import h5py
import numpy as np
import pytest

from meso_macro.meso.bem import BemSurface, initial_state, step
from meso_macro.meso.bem.history import step_cut
from meso_macro.meso.bem.influence import LATTICE_C
from meso_macro.meso.bem.traction import step_traction

E, NU, TAU, R, TOL = 1.5, 0.49, 0.4, 5.0, 1e-9
G = E / (2 * (1 + NU))
G_STAR = G / (2 - NU)


@pytest.fixture(scope="module")
def cap():
    """One paraboloid cap (Hertz radius 8 px on a 64^2 cell of 1 mm) pressed to Hertz's load:
    ``(surface, fn, f, u_full)``: Tresca-Mindlin's virgin curve ``f(u)`` (MPa, the module's
    closed form with the grid's contact radius and the cell's compliance) and its slide to
    full slip."""
    n, L = 64, 1.0
    dx = L / n
    a = 8 * dx
    x = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, x)
    s = BemSurface(-(X ** 2 + Y ** 2) / (2 * R), dx, dx, E, NU, TAU)
    fn = 4 * E / (1 - NU ** 2) * a ** 3 / (3 * R) / s.area
    r0, _ = step(s, initial_state(s), fn, 0.0, 0.0, TOL)
    ag = np.sqrt(r0.sr * s.area / np.pi)
    xi = np.linspace(0.0, 1.0, 20001)
    Q = 2 * TAU * ag ** 2 * (np.arcsin(xi) + xi * np.sqrt(1 - xi ** 2))
    delta = xi * TAU * ag / (2 * G_STAR) + (2 - NU) * LATTICE_C / (4 * np.pi * G * L) * Q

    def f(u):
        return np.sign(u) * np.interp(np.abs(u), delta, Q / s.area)

    return s, fn, f, float(delta[-1])


def _masing_path(f, A, n=6):
    """Loading 0 -> A, unloading to -A, reloading to A: slides (3n,) and Masing's ft."""
    v = np.linspace(0.0, A, n + 1)[1:]
    u = np.r_[v, A - 2 * v, -A + 2 * v]
    ft = np.r_[f(v), f(A) - 2 * f(v), -f(A) + 2 * f(v)]
    return u, ft


def _displacement_drive(s, fn, u):
    st, last, ft, stick = initial_state(s), (fn, np.zeros(2)), [], []
    for ui in u:
        target = (fn, np.array([ui, 0.0]))
        r, st = step_cut(s, st, last, target, TOL)
        last = target
        ft.append(r.ftx)
        stick.append(r.stick)
    return np.array(ft), np.array(stick)


def _traction_drive(s, fn, ft):
    st, last, slide, stick, out = initial_state(s), (fn, np.zeros(2)), [], [], []
    for f in ft:
        t = step_traction(s, st, last, fn, (f, 0.0), TOL)
        st, last = t.state, (fn, t.s)
        slide.append(t.s)
        stick.append(t.result.stick)
        out.append(t)
    return np.array(slide), np.array(stick), out


def test_the_traction_drive_retraces_the_displacement_drives_masing_loop_on_a_hertz_cap(cap):
    """Along a Cattaneo-Mindlin loop (to 0.7 of the slide to full slip, back to -0.7 and
    again to 0.7) at constant fn, the traction drive prescribed the displacement drive's own
    ft finds its slide (x and y) within 1e-3 of the slide to full slip (the traction
    tolerance 1e-3 tau Sr over the tangent stiffness) and the same stick/slip map to the
    pixel."""
    s, fn, f, uf = cap
    u, _ = _masing_path(f, 0.7 * uf)
    ft, stick = _displacement_drive(s, fn, u)
    slide, stick_t, steps = _traction_drive(s, fn, ft)
    assert np.abs(slide - np.c_[u, 0 * u]).max() <= 1e-3 * uf
    assert not any(t.capped for t in steps)
    assert np.array_equal(stick_t, stick)


def test_both_drives_follow_tresca_mindlins_closed_form_and_masing_within_2_percent(cap):
    """The displacement drive's ft along the loop within 2 % of ft at the turning point of
    the module's closed form with Masing's rule, and the traction drive prescribed that
    closed form's ft finds slides within 2 % of the turning slide (the grid tolerance of the
    BEM's Mindlin tests, tests/test_bem_convergence.py; measured at 0.5: 1.0 % and 0.5 %
    of the slide to full slip)."""
    s, fn, f, uf = cap
    A = 0.7 * uf
    u, ref = _masing_path(f, A)
    ft, _ = _displacement_drive(s, fn, u)
    assert np.abs(ft - ref).max() <= 0.02 * f(A)
    slide, _, _ = _traction_drive(s, fn, ref)
    assert np.abs(slide[:, 0] - u).max() <= 0.02 * A


def test_a_traction_at_the_capacity_slides_the_cap_fully_by_the_smallest_slide(cap):
    """A target beyond tau Sr (Tresca's capacity) is capped: every point slides, the mean
    traction is tau Sr (to 2e-3: at the onset of full slip the slip directions still fan
    out, nu's cross term) along the target's direction (to 0.01 rad), and the slide, along
    the target, is the smallest one to full slip: 1 % less still leaves a stick disc; it
    lies within 2 % of the closed form's slide to full slip."""
    s, fn, _, uf = cap
    e = np.array([0.6, 0.8])
    t = step_traction(s, initial_state(s), (fn, np.zeros(2)), fn, 2 * TAU * e, TOL)
    assert t.capped and not t.result.stick.any()
    ft = np.array([t.result.ftx, t.result.fty])
    assert np.hypot(*ft) == pytest.approx(TAU * t.result.sr, rel=2e-3)
    assert abs(np.arctan2(ft[1], ft[0]) - np.arctan2(e[1], e[0])) < 1e-2
    lam = float(np.hypot(*t.s))
    np.testing.assert_allclose(t.s / lam, e, atol=1e-12)
    r, _ = step(s, initial_state(s), fn, *(0.99 * t.s), TOL)
    assert r.stick.any()
    assert lam == pytest.approx(uf, rel=0.02)


@pytest.fixture(scope="module")
def flat():
    """A flat surface pressed into full contact (every pixel, docs/model.md §6.5)."""
    n = 16
    s = BemSurface(np.zeros((n, n)), 1.0 / n, 1.0 / n, E, NU, TAU)
    return s, 0.1


def test_on_full_contact_a_traction_below_tau_is_carried_in_stick_without_a_slide(flat):
    """Full contact: a uniform traction costs no elastic energy, so the FE's traction below
    tau is carried exactly (to 1e-3 tau) with every point sticking and the flat where it was;
    a traction beyond tau slides every point, |ft| = tau."""
    s, fn = flat
    st = initial_state(s)
    t = step_traction(s, st, (fn, np.zeros(2)), fn, (0.25, -0.1), TOL)
    assert t.result.sr == 1.0 and t.result.stick.all() and not t.capped
    np.testing.assert_allclose([t.result.ftx, t.result.fty], [0.25, -0.1], atol=1e-3 * TAU)
    np.testing.assert_array_equal(t.s, [0.0, 0.0])
    t2 = step_traction(s, t.state, (fn, t.s), fn, (0.5, 0.0), TOL)
    assert t2.capped and not t2.result.stick.any()
    assert np.hypot(t2.result.ftx, t2.result.fty) == pytest.approx(TAU, rel=1e-3)
    assert t2.s[0] > 0.0


def test_rigid_steps_are_those_in_contact_where_kt_exceeds_the_law_ten_times():
    """kt_meso / alpha_t interpolated in fn through its inverse (alpha_t / kt, 0 on full
    contact): with ratios 0.5, 5, 20, inf at fn 0.005, 0.01, 0.02, 0.2 the compliance ratio
    1/10 is crossed where 1/5 + (1/20 - 1/5) w = 1/10, w = 2/3: fn = 0.01667; out of contact
    never rigid; without the ratio no step is."""
    from meso_macro.stages._rigid import RIGID_RATIO, rigid_steps

    lv = (np.array([0.005, 0.01, 0.02, 0.2]), np.array([0.5, 5.0, 2 * RIGID_RATIO, np.inf]))
    fn = np.array([0.0, 0.004, 0.0166, 0.0167, 0.1, 0.3])
    np.testing.assert_array_equal(rigid_steps(fn, lv), [False, False, False, True, True, True])
    assert not rigid_steps(fn, None).any()


def test_a_rigid_node_is_traction_driven_and_loc_h5_records_the_drive(tmp_path):
    """A one-node FE history on the 8 x 8 BEM lattice (tests/test_bem_loop.py) whose law's
    alpha_t is 1/100 of the NFT's kt (rigid for the FE): pressed, then a FE traction rising
    to 0.5 and 3 times the mesoscale's full-slip stress tau Sr.  points/center/drive is
    b'traction' at every step in contact, ft_meso equals the FE's ft where it is below
    tau Sr (to 1e-3 tau Sr) and is capped at tau Sr (to 2e-3) beyond, u_meso is the slide found (0
    while ft = 0, increasing along +x), the point's summary carries no warning; with the law
    as stiff as the mesoscale every step is displacement-driven and u_meso = u.  The
    all-nodes field drives the node alike: field/ft_meso, sr are the point's bit for bit."""
    from click.testing import CliRunner
    from conftest import synthetic_fem
    from test_bem_loop import scene

    from meso_macro.cli import main
    from meso_macro.config import load_config

    def ok(*args):
        res = CliRunner().invoke(main, [str(a) for a in args])
        assert res.exit_code == 0, res.output
        return res

    cfgp = scene(tmp_path)
    ok("nft", cfgp, "--set", "nft.fn=[0.1]", "-o", tmp_path / "nft.h5", "-q")
    with h5py.File(tmp_path / "nft.h5") as f:
        kt, sr = float(f["kt_mean"][0]), float(np.ravel(f["sr_mean"][0])[0])
    cap = TAU * sr
    fn = np.full(5, 0.1)
    ux = np.r_[0.0, 0.0, 1e-4, 2e-4, 3e-4]
    ftx = np.r_[0.0, 0.0, 0.2, 0.5, 3.0] * cap
    out = {}
    for name, alpha_t in (("rigid", kt / 100), ("soft", kt)):
        d = tmp_path / name
        d.mkdir()
        synthetic_fem(d / "fem.h5", fn[:, None], np.c_[ux, 0 * ux][:, None, :],
                      ft=np.c_[ftx, 0 * ftx][:, None, :], nodes_xy=np.zeros((1, 2)),
                      plate_x=np.r_[0.0, np.linspace(0, 1, 4)], cfg=load_config(cfgp))
        with h5py.File(d / "fem.h5", "a") as f:
            f.require_group("law").attrs["alpha_t"] = alpha_t
        res = ok("localize", cfgp, "--fem", d / "fem.h5", "--nft", tmp_path / "nft.h5",
                 "--set", "nft.fn=[0.1]", "--set", "localize.times=[0.0, 2.0, 4.0]", "-o",
                 d / "loc.h5", "--all-nodes")
        assert "warning" not in res.output
        with h5py.File(d / "loc.h5") as f:
            g = f["points/center"]
            out[name] = {k: g[k][()] for k in ("drive", "ft_meso", "u_meso", "u", "sr")}
            np.testing.assert_array_equal(f["field/ft_meso"][:, 0], out[name]["ft_meso"])
            np.testing.assert_array_equal(f["field/sr"][:, 0], out[name]["sr"])
    r = out["rigid"]
    assert list(r["drive"]) == [b"traction"] * 5
    np.testing.assert_allclose(r["ft_meso"][:4, 0], ftx[:4], atol=1e-3 * cap)
    assert r["ft_meso"][4, 0] == pytest.approx(TAU * r["sr"][4], rel=2e-3)
    assert np.all(r["u_meso"][:2] == 0.0) and np.all(np.diff(r["u_meso"][1:, 0]) > 0)
    s = out["soft"]
    assert list(s["drive"]) == [b"displacement"] * 5
    np.testing.assert_array_equal(s["u_meso"], s["u"])


def test_a_displacement_step_after_traction_steps_continues_from_the_flat_they_found(cap):
    """drive_bem with the middle steps rigid: those carry the node's ft (the FE's stress,
    here 0.9 of the displacement drive's) at slides of their own; the displacement steps
    after them move the flat by the node's increments of u from there: u_meso - u is
    constant after the last traction step (exactly), and equals 0 before the first.  The
    drive per step is recorded."""
    from meso_macro.localization.bem_point import NodeHistory, drive_bem

    s, fn, f, uf = cap
    u = np.c_[np.r_[0.0, 0.1, 0.2, 0.3, 0.35, 0.4] * uf, np.zeros(6)]
    ft = np.c_[0.9 * f(u[:, 0]), np.zeros(6)]
    rigid = np.array([False, False, True, True, False, False])
    run, _ = drive_bem(s, NodeHistory(np.full(6, fn), u, np.arange(6), ft, rigid), TOL,
                       map_at=(0, 2, 5))
    np.testing.assert_array_equal(run.traction, rigid)
    np.testing.assert_allclose(run.ft[2:4, 0], ft[2:4, 0], atol=1e-3 * TAU * run.sr[2])
    off = run.u_meso - u
    np.testing.assert_array_equal(off[:2], 0.0)
    assert off[3, 0] < -0.01 * uf                      # a lower traction: a smaller slide
    np.testing.assert_allclose(off[4:], off[[3, 3]], rtol=0, atol=1e-15)
