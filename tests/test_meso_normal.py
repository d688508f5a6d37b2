"""The normal solve: fn(d) = target to 1e-10 relative, from one asperity to 10^5."""

import math

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.meso.asperities import AsperityParams, totals
from meso_macro.meso.normal import normal_stress, solve_d, solve_d_path
from meso_macro.meso.surface import heights

P = AsperityParams.from_material(1.5, 0.49, 0.010, 0.4, 1.0)
RZ = 0.020


def full_contact_load(z):
    """A normal stress at which every asperity touches: fn at d = min z - sigma, times 2."""
    return 2.0 * normal_stress(z, z.min() - RZ / 6, P)


@pytest.mark.parametrize("n", [1, 3, 10, 100, 316])
def test_normal_solve_hits_the_target_to_1e_10_for_every_size_and_load(n):
    """fn(d) = (4/3) E* sqrt(beta) sum (z_i - d)_+^1.5 / Aa equals the target to 1e-10
    relative for fn from 1e-6 MPa to a load where all N = n^2 asperities touch."""
    z = heights(RZ, n, 7, 0)
    f_all = full_contact_load(z)
    loads = [1e-6, 1e-4, 1e-2, 0.1, 0.25, 1.0, f_all]
    for fn in loads:
        d = solve_d(z, fn, P)
        t = totals(z, d, P)
        assert abs(t.fn - fn) <= 1e-10 * fn, (n, fn, t.fn)
    assert totals(z, solve_d(z, f_all, P), P).n_contact == z.size


def test_single_asperity_solution_is_the_inverted_hertz_law():
    """N = 1: d = z - (fn Aa / ((4/3) E* sqrt(beta)))^(2/3)."""
    z = np.array([0.0123])
    for fn in (1e-6, 0.01, 0.3):
        d = solve_d(z, fn, P)
        want = z[0] - (fn / (4 / 3 * P.E_star * math.sqrt(P.beta)))**(2 / 3)
        assert d == pytest.approx(want, rel=1e-13, abs=1e-16)


@pytest.mark.parametrize("fn", [0.0, -0.1])
def test_zero_or_tensile_normal_stress_gives_no_contact(fn):
    """fn <= 0: d = max z, every delta_i = z_i - d <= 0, so fn = Sr = kt = 0."""
    z = heights(RZ, 30, 0, 1)
    d = solve_d(z, fn, P)
    assert d == z.max()
    t = totals(z, d, P)
    assert (t.fn, t.sr, t.kn, t.kt, t.n_contact) == (0.0, 0.0, 0.0, 0.0, 0)


def test_nonfinite_target_or_heights_are_input_errors():
    """NaN or inf normal stress, NaN heights or empty surfaces raise InputError."""
    z = heights(RZ, 5, 0, 0)
    for bad in (float("nan"), float("inf")):
        with pytest.raises(InputError):
            solve_d(z, bad, P)
    with pytest.raises(InputError):
        solve_d(np.array([0.0, np.nan]), 0.1, P)
    with pytest.raises(InputError):
        solve_d(np.array([]), 0.1, P)


def test_flat_moves_down_monotonically_as_the_load_grows():
    """fn(d) is decreasing, so d(fn) decreases with fn."""
    z = heights(RZ, 50, 3, 0)
    fns = np.geomspace(1e-5, 2.0, 25)
    d = np.array([solve_d(z, f, P) for f in fns])
    assert np.all(np.diff(d) < 0)


def test_warm_started_path_solve_equals_independent_solves():
    """solve_d_path (warm starts, one loop) gives the same d as solve_d per step, including
    steps with fn <= 0 (d = max z), and hits each target to 1e-10."""
    z = heights(RZ, 100, 0, 2)
    fn = np.concatenate([np.linspace(0.0, 0.3, 7), [0.3, 0.1, -1.0, 0.2, 1e-6]])
    d = solve_d_path(z, fn, P)
    for f, di in zip(fn, d):
        if f <= 0:
            assert di == z.max()
        else:
            assert abs(normal_stress(z, di, P) - f) <= 1e-10 * f
            assert di == pytest.approx(solve_d(z, f, P), rel=1e-10, abs=1e-15)
