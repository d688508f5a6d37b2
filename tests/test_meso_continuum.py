"""Continuum limit: the lattice agrees with the Greenwood-Williamson integrals.

With asperity density eta = N/Aa and the height density phi = Normal(0, sigma^2)::

    fn(d) = eta (4/3) E* sqrt(beta) I_1.5(d)       Sr(d) = eta pi beta I_1(d)
    kn(d) = eta 2 E* sqrt(beta) I_0.5(d)            kt(d) = eta 8 G* sqrt(beta) I_0.5(d)
    I_p(d) = int_d^inf (z - d)^p phi(z) dz
"""

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from meso_macro.meso.asperities import AsperityParams, totals
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import heights

RZ, N_SIDE, K = 0.020, 200, 16
P = AsperityParams.from_material(1.5, 0.49, 0.010, 0.4, 1.0)
SIGMA = RZ / 6
ETA = N_SIDE**2 / P.area


def moment(p, d):
    """I_p(d) = int_d^inf (z - d)^p phi(z) dz for the Gaussian phi of standard deviation sigma."""
    phi = lambda z: math.exp(-0.5 * (z / SIGMA) ** 2) / (SIGMA * math.sqrt(2 * math.pi))
    val, _ = integrate.quad(lambda z: (z - d) ** p * phi(z), d, d + 12 * SIGMA + abs(d),
                            epsabs=0, epsrel=1e-12, limit=200)
    return val


def gw(fn):
    """Continuum (d, Sr, kn, kt) at normal stress fn: d from brentq on fn(d)."""
    sb = math.sqrt(P.beta)
    f = lambda d: ETA * 4 / 3 * P.E_star * sb * moment(1.5, d) - fn
    d = optimize.brentq(f, -8 * SIGMA, 8 * SIGMA, xtol=1e-15, rtol=1e-14)
    i05 = moment(0.5, d)
    return {"d": d, "sr": ETA * math.pi * P.beta * moment(1.0, d),
            "kn": ETA * 2 * P.E_star * sb * i05, "kt": ETA * 8 * P.G_star * sb * i05}


@pytest.fixture(scope="module")
def surfaces():
    return [heights(RZ, N_SIDE, 11, k) for k in range(K)]


@pytest.mark.parametrize("fn", [0.05, 0.25])
def test_lattice_mean_matches_greenwood_williamson_within_three_standard_errors(fn, surfaces):
    """Realization means of d, Sr, kn, kt at fixed fn (N = 4e4, K = 16) agree with the GW
    integrals within 3 standard errors std/sqrt(K) of the realization spread."""
    ref = gw(fn)
    vals = {k: [] for k in ref}
    for z in surfaces:
        d = solve_d(z, fn, P)
        t = totals(z, d, P)
        for name, v in (("d", d), ("sr", t.sr), ("kn", t.kn), ("kt", t.kt)):
            vals[name].append(v)
    for name, v in vals.items():
        v = np.asarray(v)
        se = v.std(ddof=1) / math.sqrt(K)
        assert abs(v.mean() - ref[name]) <= 3 * se, (name, v.mean(), ref[name], se)
        # and the spread is a genuine sampling spread, small against the value itself
        assert se <= 0.02 * abs(ref[name]) + 1e-12, (name, se)


def test_continuum_ratio_kt_over_kn_is_four_g_star_over_e_star(surfaces):
    """kt/kn = 8G*/(2E*) = 4G*/E* for every realization and load (both are sums of a_i)."""
    z = surfaces[0]
    t = totals(z, solve_d(z, 0.1, P), P)
    assert t.kt / t.kn == pytest.approx(4 * P.G_star / P.E_star, rel=1e-13)
