"""A viscoelastic rubber (meso/viscoelastic.py): Prony series, creep compliance, Lee–Radok."""

import numpy as np
import pytest

from meso_macro.errors import InputError
from meso_macro.meso.viscoelastic import (Prony, hereditary_step, hertz_under_load,
                                          lee_radok_radius)

#: A PDMS-like three-term series about a relaxed modulus of 1.5 MPa (MPa, s).
TERMS = [[0.6, 0.01], [1.2, 1.0], [0.9, 100.0]]


def prony():
    return Prony.from_config(1.5, TERMS)


def test_the_creep_compliance_starts_glassy_and_ends_relaxed():
    """D(0) = 1/E0 with E0 = E_inf + sum E_k, and D(inf) = 1/E_inf."""
    p = prony()
    assert p.creep(0.0) == pytest.approx(1.0 / p.E0, rel=1e-12)
    assert p.creep(1e9) == pytest.approx(1.0 / p.E_inf, rel=1e-12)


def test_the_retardation_times_interlace_the_relaxation_times():
    """Each retardation time exceeds its relaxation time and precedes the next one
    (t_k < lambda_k < t_{k+1}): the roots of s E(s) lie between its poles."""
    lam, c = prony().retardation()
    t = np.asarray(TERMS)[:, 1]
    assert np.all(lam > t)
    assert np.all(lam[:-1] < t[1:])
    assert np.all(c > 0)


def test_the_creep_compliance_inverts_the_relaxation_modulus():
    """The convolution of E with dD is 1 at every time: int E(t - s) dD(s) = 1.

    Evaluated with the step-exact hereditary integral on a log-spaced grid of 4000 times over
    seven decades; second order in the step, so within 1e-5."""
    p = prony()
    t = np.r_[0.0, 0.0, np.geomspace(1e-5, 1e3, 4000)]
    D = p.creep(t)
    D[0] = 0.0                      # the load is applied at t = 0: D jumps from 0 to 1/E0
    h = np.zeros(p.E.size)
    sigma = []
    for n in range(1, t.size):
        h, _ = hereditary_step(p, h, D[n] - D[n - 1], t[n] - t[n - 1])
        sigma.append(p.E_inf * D[n] + p.E @ h)
    assert np.max(np.abs(np.asarray(sigma) - 1.0)) < 1e-5


def test_a_sphere_under_a_held_load_follows_lee_radok_over_four_decades():
    """a^3(t) = (3/4) F beta (1 - nu^2) D(t) (Lee & Radok 1960), within 0.5 % from 0.01 s to
    100 s, from the incremental force-controlled integration with 60 steps per decade."""
    p, F, beta, nu = prony(), 2e-3, 0.05, 0.49
    t = np.r_[0.0, 0.0, np.geomspace(1e-4, 1e2, 360)]
    load = np.r_[0.0, F, np.full(360, F)]
    a = hertz_under_load(p, beta, nu, t, load)
    keep = t >= 1e-2
    ref = lee_radok_radius(p, F, beta, nu, t[keep])
    assert np.max(np.abs(a[keep] / ref - 1.0)) < 5e-3
    # and the glassy jump is the elastic Hertz radius of E0
    a0 = np.cbrt(0.75 * F * beta * (1 - nu * nu) / p.E0)
    assert a[1] == pytest.approx(a0, rel=1e-12)


def test_without_terms_the_sphere_is_elastic_hertz():
    """No Prony terms: a^3 = 3 F beta (1 - nu^2) / (4 E) at every time."""
    p = Prony.from_config(1.5, [])
    t = np.r_[0.0, np.geomspace(1e-3, 1e3, 20)]
    a = hertz_under_load(p, 0.05, 0.3, t, np.full(t.size, 1e-3))
    assert np.allclose(a, np.cbrt(0.75 * 1e-3 * 0.05 * (1 - 0.09) / 1.5), rtol=1e-12)


@pytest.mark.parametrize("terms, word", [([[1.0]], "pairs"), ([[-1.0, 1.0]], "E_k > 0"),
                                         ([[1.0, 2.0], [1.0, 2.0]], "distinct")])
def test_a_bad_prony_series_is_refused_naming_the_key(terms, word):
    """Malformed, non-positive or repeated terms: InputError naming material.viscoelastic."""
    with pytest.raises(InputError, match=word) as e:
        Prony.from_config(1.5, terms)
    assert "material.viscoelastic" in str(e.value)
