"""The harmonic fill of missing points (meso/fill.py): SurfaceTopography's definition, solved
over the missing points only."""

import numpy as np
import pytest

from meso_macro.errors import NumericalError
from meso_macro.meso.fill import harmonic_fill


def _holes(ny, nx, seed=0):
    """1 % isolated points, a 7 x 8 block, a run along the first row touching a corner, a
    strip on the last column, and a single point next to the block."""
    f = np.zeros((ny, nx), dtype=bool)
    f.ravel()[np.random.default_rng(seed).choice(ny * nx, ny * nx // 100, replace=False)] = True
    f[5:12, 7:15] = True
    f[0, :4] = True
    f[-3:, -1] = True
    f[12, 20] = True
    return f


def _rough(ny, nx, seed=1):
    return 5.0 + np.random.default_rng(seed).standard_normal((ny, nx)).cumsum(0).cumsum(1) / 50


def _surface_topography_fill(h, filled):
    """SurfaceTopography's ``interpolate_undefined_data`` on the (nx, ny) transposed map."""
    st = pytest.importorskip("SurfaceTopography")
    ny, nx = h.shape
    t = st.Topography(np.ma.masked_array(h.T, mask=filled.T), (float(nx), float(ny)),
                      periodic=False)
    return np.asarray(t.interpolate_undefined_data().heights(), dtype=float).T


def test_the_fill_equals_surface_topography_harmonic_interpolation_to_round_off():
    """Same discrete Laplace system sum_{n in N(p)} (h_n - h_p) = 0 (legs leaving the map
    dropped), different assembly: |h_ours - h_ST| <= 1e-12 (max - min of h) at every point, on a
    non-square map with isolated holes, a block, and holes on edges and a corner."""
    h = _rough(37, 53)
    f = _holes(37, 53)
    ours = harmonic_fill(np.where(f, np.nan, h), f)
    ref = _surface_topography_fill(h, f)
    assert np.max(np.abs(ours - ref)) <= 1e-12 * np.ptp(h)


def test_valid_points_are_untouched_and_a_missing_point_is_never_zero():
    """Valid points keep their exact values (array_equal), the input is not modified, and by the
    discrete maximum principle every filled value lies within [min, max] of the valid heights
    (here 5 +- a few, so never 0 even though the missing values were 0 or NaN)."""
    h = _rough(40, 40, seed=3)
    f = _holes(40, 40, seed=3)
    for placeholder in (0.0, np.nan):
        g = np.where(f, placeholder, h)
        before = g.copy()
        out = harmonic_fill(g, f)
        np.testing.assert_array_equal(g, before)
        assert np.array_equal(out[~f], h[~f])
        assert np.all(np.isfinite(out)) and not np.any(out[f] == 0.0)
        assert h[~f].min() <= out[f].min() and out[f].max() <= h[~f].max()


def test_a_discrete_harmonic_map_is_reproduced_exactly_in_interior_holes():
    """h = 2 + 0.3 x - 0.1 y + 0.01 (x^2 - y^2) has a zero 5-point Laplacian, so holes that do not
    touch the edge are filled with h itself (to 1e-12)."""
    y, x = np.mgrid[0:30, 0:45].astype(float)
    h = 2 + 0.3 * x - 0.1 * y + 0.01 * (x * x - y * y)
    f = np.zeros(h.shape, dtype=bool)
    f[4:9, 6:20] = True
    f[20, 30] = f[21, 30] = f[25, 2] = True
    out = harmonic_fill(np.where(f, 0.0, h), f)
    assert np.max(np.abs(out - h)) <= 1e-12 * np.ptp(h)


def test_nothing_to_fill_returns_a_copy_and_a_region_without_valid_neighbours_is_refused():
    """No missing point: an equal copy.  Every point missing: the Laplace system is singular
    (no Dirichlet value), refused with a NumericalError rather than returned as zeros or NaN."""
    h = _rough(8, 9)
    out = harmonic_fill(h, np.zeros(h.shape, dtype=bool))
    assert np.array_equal(out, h) and out is not h
    with pytest.raises(NumericalError):
        harmonic_fill(h, np.ones(h.shape, dtype=bool))
