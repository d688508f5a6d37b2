"""The tangential BEM solve near full contact: a contact that closes to a few isolated holes
converges and slides at the Tresca bound (docs/model.md §6.3, §6.5)."""

import numpy as np
import pytest

from meso_macro.meso.bem import BemSurface, initial_state, solve_normal, step

E, NU, TAU, TOL = 1.5, 0.49, 0.4, 1e-5


def _pitted(n=64, L=0.064, holes=3, depth=5e-4, radius=4):
    """A flat map with ``holes`` Gaussian pits ``radius`` pixels wide and ``depth`` mm deep."""
    rng = np.random.default_rng(3)
    dx = L / n
    x = np.arange(n)
    X, Y = np.meshgrid(x, x)
    h = np.zeros((n, n))
    for cx, cy in rng.uniform(8, n - 8, size=(holes, 2)):
        h -= depth * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2.0 * radius ** 2))
    return BemSurface(h - h.mean(), dx, dx, E, NU, TAU)


@pytest.mark.parametrize("fn", [0.05, 0.1, 0.15])
def test_a_contact_closing_to_isolated_holes_slides_at_the_tresca_bound(fn):
    """Three pits in a flat, 64 x 64 pixels: as fn rises the contact closes to isolated holes
    (Sr 0.926 with two holes, 0.973 with two, 0.9995 with one).  Pressing and eight sliding increments converge, every increment's
    mean traction stays below tau Sr, and past the slip distance the contact slides fully,
    ft = tau Sr to the tolerance."""
    s = _pitted()
    press = solve_normal(s, fn, TOL)
    assert 0.9 < press.sr < 1.0
    st = initial_state(s)
    res, st = step(s, st, fn, 0.0, 0.0, TOL)
    out = []
    for u in np.linspace(0.0, 4e-3, 9)[1:]:
        res, st = step(s, st, fn, u, 0.0, TOL)
        out.append((res.ftx, res.sr))
    ft, sr = np.array(out).T
    assert np.all(ft <= TAU * sr * (1 + 1e-6))
    assert ft[-1] == pytest.approx(TAU * sr[-1], rel=1e-4)
