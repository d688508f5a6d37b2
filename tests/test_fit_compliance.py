"""The NFT's stiffness and the rigid-interface stiffness ``fit.k_max`` in series
(docs/model.md §3.6): ``k = 1 / (1/k_NFT + 1/k_max)``, smooth through the cap."""

import numpy as np
import pytest

from meso_macro.fit import LevelData
from meso_macro.fit.identify import cap_stiffness, series_stiffness
from meso_macro.fit.result import law_forms
from meso_macro.friction.laws import make_law

K_MAX = 7500.0


def test_the_combined_stiffness_is_the_series_formula_and_k_max_on_full_contact():
    """Finite k: 1/(1/k + 1/k_max) to round-off; k = inf (BEM full contact): exactly k_max;
    k_max = inf (no cap): exactly k."""
    k = np.array([0.5, 12.0, 103.5, 890.0, 7500.0, 3.0e4, 1.0e9])
    np.testing.assert_allclose(series_stiffness(k, K_MAX), 1.0 / (1.0 / k + 1.0 / K_MAX),
                               rtol=1e-14)
    assert series_stiffness(np.inf, K_MAX) == K_MAX
    assert np.array_equal(series_stiffness([np.inf, 40.0], K_MAX)[:1], [K_MAX])
    assert np.array_equal(series_stiffness(k, np.inf), k)
    assert np.all(series_stiffness(k, K_MAX) < np.minimum(k, K_MAX))


@pytest.mark.parametrize("k", [0.1, 7.5, 75.0, 103.5])
def test_a_stiffness_far_below_the_cap_changes_by_its_ratio_to_it(k):
    """k << k_max: the combined stiffness is below k by k/k_max relative to first order,
    so within k/k_max of k (at 103.5 of 7500, the paper scene's alpha_n: 1.4 %)."""
    ratio = k / K_MAX
    c = float(series_stiffness(k, K_MAX))
    assert 0.0 < 1.0 - c / k <= ratio
    assert 1.0 - c / k == pytest.approx(ratio, rel=ratio * 1.01)


def _levels(kt):
    """Level data with the stiffnesses ``kt`` (kn the same) on dummy curves."""
    fn = np.linspace(0.1, 1.0, kt.size)
    u = np.linspace(0.0, 0.01, 5)
    return LevelData(fn, u, np.outer(0.3 * fn, u / u[-1]), kn=kt, kt=kt, tau=0.4)


def _alpha_t(data, fn):
    """The kt form's alpha_t(fn) (scale 1) of the law built on ``data``'s knots."""
    law = make_law("subloading", alpha_n=1.0, alpha_t=1.0, tau=0.4, b=2.0, r=1000.0,
                   **law_forms("exp", "kt", data.fn, None, data.kt))
    return law.parameters.stiffness_at(fn)


def test_alpha_t_of_fn_has_no_kink_where_a_level_reaches_the_cap():
    """kt(fn) = 1000 / (1 - fn) on levels 0.1, 0.12, ..., 1.0 (full contact, kt = inf, at
    the last): kt crosses k_max = 7500 between the levels 0.86 and 0.88.  In series with
    k_max the law's alpha_t(fn) follows the smooth k(fn) = 1 / ((1 - fn)/1000 + 1/k_max)
    through the level 0.88: its slopes at 0.88 -/+ h/2 are k' = k^2/1000 there within 2 %
    (17 % apart, the curve's own rise, no jump), and it reaches exactly k_max at full
    contact; clipped (min) the slope falls from over 10^4 MPa/mm/MPa to 0 at that level."""
    fn = np.linspace(0.1, 1.0, 46)
    kt = np.r_[1000.0 / (1.0 - fn[:-1]), np.inf]
    data = _levels(kt)
    h, at = fn[1] - fn[0], fn[39]
    assert at == pytest.approx(0.88) and kt[38] < K_MAX < kt[39]

    def slopes(d):
        eps = 1e-6
        a = _alpha_t(d, [at - h / 2 - eps, at - h / 2 + eps, at + h / 2 - eps,
                         at + h / 2 + eps])
        return (a[1] - a[0]) / (2 * eps), (a[3] - a[2]) / (2 * eps)

    left, right = slopes(cap_stiffness(data, K_MAX))
    x = np.array([at - h / 2, at + h / 2])
    smooth = 1.0 / ((1.0 - x) / 1000.0 + 1.0 / K_MAX) ** 2 / 1000.0
    np.testing.assert_allclose([left, right], smooth, rtol=0.02)
    assert _alpha_t(cap_stiffness(data, K_MAX), [1.0])[0] == pytest.approx(K_MAX, rel=1e-12)
    clipped = LevelData(data.fn, data.u, data.ft_meso, kn=np.minimum(kt, K_MAX),
                        kt=np.minimum(kt, K_MAX), tau=0.4)
    left_min, right_min = slopes(clipped)
    assert left_min > 1e4 and abs(right_min) < 1e-6 * left_min, (left_min, right_min)
