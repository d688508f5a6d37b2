"""The tabulated pressure-dependence forms of the subloading law: PCHIP tables, closed forms,
consistent tangent with the ∂/∂fn terms, and the registry/kernel structure.

``T(fn)`` and ``αt(fn)`` as monotone C¹ PCHIP tables with log–log tangent (power-law)
extrapolation (:mod:`meso_macro.friction.tables`); the tangent
``C = ∂(ft_x, ft_y, fn)/∂(Δu_x, Δu_y, p)`` gains
``∂ft/∂p = αn[(q n·v + R T'(1 − q) − q g a'/a) n + (m/s)(I − n nᵀ) v]`` with ``v = a' Δu``
(plastic) and ``αn a' Δu`` (elastic).
"""

import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from meso_macro.friction import subloading as sub
from meso_macro.friction import tables
from meso_macro.friction.driver import drive
from meso_macro.friction.laws import REGISTRY, make_law
from oracles import fd_tangent

LEVELS = np.array([0.02, 0.05, 0.1, 0.2, 0.3, 0.5])
T_LEV = 0.8 * (0.13 * LEVELS ** 0.93)                 # GW-like concave T(fn) (MPa)
AT_LEV = 210.0 * LEVELS ** 0.85                       # kt(fn)-like stiffness (MPa/mm)
AN = 60.0


def table_law(sliding="table", stiffness="table", evolution="cot", r=900.0):
    return make_law("subloading", alpha_n=AN, alpha_t=40.0, tau=0.8, b=2.0, r=r,
                    evolution=evolution, sliding=sliding, stiffness=stiffness,
                    fn_levels=LEVELS, T_levels=T_LEV, alpha_t_levels=AT_LEV)


def test_pchip_slopes_and_values_are_scipys_inside_and_the_power_law_outside():
    """Slopes at the knots and values between them equal scipy's PchipInterpolator to 1e-12;
    beyond the end knots the value is the log–log tangent y_e (x/x_e)^γ_e, γ_e = x_e d_e/y_e,
    and a power-law table is extrapolated exactly."""
    tab = tables.build_table(LEVELS, T_LEV)
    ref = PchipInterpolator(LEVELS, T_LEV)
    assert np.allclose(tab[:, 2], ref.derivative()(LEVELS), rtol=1e-12, atol=1e-14)
    xs = np.linspace(LEVELS[0], LEVELS[-1], 777)
    v, d = tables.evaluate(tab, 1, xs)
    assert np.allclose(v, ref(xs), rtol=1e-12, atol=1e-15)
    assert np.allclose(d, ref.derivative()(xs), rtol=1e-10, atol=1e-13)
    for xe, k in (([0.6, 1.0], -1), ([0.001, 0.015], 0)):
        xe = np.asarray(xe)
        g = LEVELS[k] * tab[k, 2] / T_LEV[k]
        ve, de = tables.evaluate(tab, 1, xe)
        assert np.allclose(ve, T_LEV[k] * (xe / LEVELS[k]) ** g, rtol=1e-13)
        assert np.allclose(de, g * ve / xe, rtol=1e-13)
    lev = np.array([0.1, 0.2, 0.4])       # y = x^0.9 sampled on a doubling grid
    tp = tables.build_table(lev, lev ** 0.9)
    v, _ = tables.evaluate(tp, 1, np.array([0.01, 2.0]))
    g = tp[:, 2] * lev / lev ** 0.9
    assert np.allclose(v, [0.1 ** 0.9 * 0.1 ** g[0], 0.4 ** 0.9 * 5.0 ** g[-1]], rtol=1e-13)
    assert abs(v[0] / 0.01 ** 0.9 - 1) < 0.05 and abs(v[1] / 2.0 ** 0.9 - 1) < 0.05


def test_the_tables_are_monotone_and_continuously_differentiable_at_the_knots():
    """Monotone data give a monotone table (no overshoot) whose slope is continuous across
    every knot: |y'(x_k − ε) − y'(x_k + ε)| → 0 with ε (C¹)."""
    tab = tables.build_table(LEVELS, T_LEV)
    xs = np.linspace(1e-6, 0.7, 5001)
    v, d = tables.evaluate(tab, 1, xs)
    assert np.all(np.diff(v) > 0) and np.all(d >= 0)
    assert np.all(v > 0) and v[0] < 1e-3 * T_LEV[0]          # → 0 as fn → 0
    for xk in LEVELS:          # interior knots and both ends (Hermite / power-law joins)
        eps = 1e-9 * xk
        _, dl = tables.evaluate(tab, 1, np.array([xk - eps]))
        _, dr = tables.evaluate(tab, 1, np.array([xk + eps]))
        assert abs(dl[0] - dr[0]) < 1e-6 * abs(dl[0]), xk


def test_table_law_follows_the_closed_form_at_constant_fn_between_and_beyond_the_levels():
    """Constant fn, monotone u from rest (cot): u(R) = T R/αt − (2/(π r)) ln cos(πR/2) with
    T = T(fn), αt = αt(fn) from the tables, to 1e-3 in R, at a level, between levels, below
    the first and above the last level (the extrapolations)."""
    law = table_law()
    for fn in (0.1, 0.137, 0.008, 0.7):
        T = float(law.strength(fn))
        at = float(law.parameters.stiffness_at(fn))
        u_end = float(sub.closed_form_u(0.99, fn, law.parameters))
        u = np.linspace(0.0, u_end, 401)
        R = drive(law, u, fn=fn, substeps=50).R
        R_exact = [brentq(lambda x: float(sub.closed_form_u(x, fn, law.parameters)) - ui,
                          0.0, 0.999999) if ui > 0 else 0.0 for ui in u]
        assert np.abs(R - R_exact).max() < 1e-3, fn
        assert T > 0 and at > 0


def test_a_dense_table_of_the_exp_form_reproduces_the_exp_law():
    """Tabulating T = τ(1 − exp(−b fn)) at 60 levels gives the same curves as the exp form to
    the PCHIP interpolation error (< 1e-5 relative), a check that both forms share one kernel."""
    lev = np.linspace(0.005, 0.6, 60)
    tau, b = 0.4, 4.0
    T = tau * -np.expm1(-b * lev)
    exp = make_law("subloading", alpha_n=AN, alpha_t=40.0, tau=tau, b=b, r=500.0)
    tab = make_law("subloading", alpha_n=AN, alpha_t=40.0, tau=tau, b=b, r=500.0,
                   sliding="table", fn_levels=lev, T_levels=T)
    u = np.linspace(0.0, 0.02, 201)
    fn = np.array([0.033, 0.21, 0.47])
    U = np.zeros((u.size, 3, 2))
    U[:, :, 0] = u[:, None]
    a = drive(exp, U, fn=fn[None, :], substeps=5).ft[..., 0]
    c = drive(tab, U, fn=fn[None, :], substeps=5).ft[..., 0]
    assert np.abs(a - c).max() < 1e-5 * np.abs(a).max()


def test_the_tabulated_stiffness_is_hypoelastic_like_the_asperities():
    """An elastic increment at a new fn uses the stiffness there: ft = ft_n + αt(fn) Δu."""
    law = table_law()
    st = np.array([[0.002, 0.0, 0.002 / float(law.strength(0.2))]])
    p = 0.3 / AN
    du = np.array([[-1e-5, 2e-6]])
    fn, ft, _, _ = law.update([p], du, st)
    at = float(law.parameters.stiffness_at(0.3))
    assert np.allclose(ft[0], st[0, :2] + at * du[0], rtol=1e-14)


# ----------------------------------------------------------------------------- tangent


#: normal stresses of the regimes: between levels, on a knot, below the first level, above
#: the last (both extrapolations)
FN_REGIMES = {"between levels": 0.137, "on a knot": 0.2, "below the first level": 0.007,
              "above the last level": 0.8}


def cases(fn, law):
    T = float(law.strength(fn))
    on = T / float(law.parameters.stiffness_at(fn))          # elastic slip scale (mm)

    def st(R, d=(1.0, 0.0)):
        d = np.asarray(d, float) / np.linalg.norm(d)
        return [R * T * d[0], R * T * d[1], R]

    return on, [
        ("elastic (inside the surface)", (-0.2 * on, 0.05 * on), st(0.6)),
        ("plastic along ft", (0.05 * on, 0.0), st(0.5)),
        ("plastic oblique to ft", (0.1 * on, -0.07 * on), st(0.4, (1, 1))),
        ("plastic from the virgin state", (0.3 * on, 0.1 * on), [0, 0, 0]),
        ("near R = 1", (0.01 * on, 0.002 * on), st(0.999)),
        ("on R = 1", (0.2 * on, 0.05 * on), st(1.0)),
        ("reversal", (-3.0 * on, 0.2 * on), st(1.0)),
    ]


@pytest.mark.parametrize("forms", [("table", "table"), ("table", "constant"),
                                   ("exp", "table")], ids=lambda f: "-".join(f))
@pytest.mark.parametrize("evolution", ["cot", "log"])
@pytest.mark.parametrize("regime", list(FN_REGIMES))
def test_table_law_tangent_matches_central_differences_in_every_regime(forms, evolution,
                                                                       regime):
    """Closed-form tangent incl. the ∂T/∂fn and ∂αt/∂fn terms = central FD to 2e-6 (relative
    to max|C|), elastic/plastic/virgin/steady/reversal, at and between the knots and in both
    extrapolation ranges."""
    law = table_law(*forms, evolution=evolution)
    fn = FN_REGIMES[regime]
    p = fn / AN
    on, cs = cases(fn, law)
    for name, du, state in cs:
        _, _, C, _ = law.update([p], [du], [state])
        Cfd = fd_tangent(law, p, du, state, 1e-3 * on)
        err = np.abs(C[0] - Cfd).max() / np.abs(C[0]).max()
        assert err < 2e-6, (regime, name, err, C[0], Cfd)


def test_the_dfn_terms_matter_a_tangent_without_them_fails_the_check():
    """With αt(fn) tabulated an elastic step has ∂ft/∂p = αn a' Δu ≠ 0, where the
    constant-stiffness tangent has 0: the FD column is well above round-off (> 1e-3 max|C|)
    and the closed form matches it to 1e-6."""
    law = table_law()
    fn = 0.137
    p = fn / AN
    on, cs = cases(fn, law)
    name, du, state = cs[0]
    _, _, C, _ = law.update([p], [du], [state])
    Cfd = fd_tangent(law, p, du, state, 1e-3 * on)
    assert np.abs(Cfd[:2, 2]).max() > 1e-3 * np.abs(Cfd).max()
    assert np.allclose(C[0][:2, 2], Cfd[:2, 2], rtol=1e-6, atol=0)


# ----------------------------------------------------------------------------- structure
def test_one_kernel_per_law_with_the_tangent_compiled_in_or_out():
    """kernel(True) and kernel(False) of each registered law agree on fn, ft, state; without
    the tangent C has no rows; the registry lists both laws."""
    assert set(REGISTRY) == {"subloading", "coulomb"}
    laws = [table_law(), make_law("coulomb", mu=0.5, alpha_n=AN, alpha_t=40.0)]
    p = np.array([0.1, 0.2, -0.1]) / AN
    du = np.array([[1e-4, 0.0], [3e-3, 1e-3], [1e-3, 0.0]])
    st = np.zeros((3, 3))
    for law in laws:
        with_t, without_t, args = law.kernels()
        a = with_t(p, du, st, *args)
        b = without_t(p, du, st, *args)
        assert a[2].shape == (3, 3, 3) and b[2].shape == (0, 3, 3)
        for x, y in zip((a[0], a[1], a[3]), (b[0], b[1], b[3])):
            assert np.array_equal(x, y)


def test_table_parameters_are_checked():
    """A table form without its levels, or with a non-positive value, is refused."""
    with pytest.raises(ValueError, match="fn_levels"):
        make_law("subloading", alpha_n=1, alpha_t=1, tau=1, b=1, r=1, sliding="table")
    with pytest.raises(ValueError, match="T_levels"):
        make_law("subloading", alpha_n=1, alpha_t=1, tau=1, b=1, r=1, sliding="table",
                 fn_levels=[0.1, 0.2], T_levels=[0.1, 0.0])
    with pytest.raises(ValueError, match="sliding"):
        make_law("subloading", alpha_n=1, alpha_t=1, tau=1, b=1, r=1, sliding="power")
    law = table_law()
    assert law.fn_range == (0.02, 0.5)
    assert make_law("subloading", **law.params).params == law.params
    assert math.isclose(float(law.strength(0.2)), T_LEV[3], rel_tol=1e-14)
