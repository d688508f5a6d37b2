"""Per-asperity tip radii beta_i through the mesoscale kernels (normal solve, exact path,
incremental kernel, localize's drive): uniform radii reproduce the scalar code bit for bit,
non-uniform radii match the Hertz-Mindlin closed forms."""

import math

import numpy as np
import pytest

from meso_macro.config import resolve
from meso_macro.meso.asperities import AsperityParams, hertz, totals
from meso_macro.meso.exact import exact_path
from meso_macro.meso.kernel import drive, new_state
from meso_macro.meso.nft import run_realization, sliding_points
from meso_macro.stages.nft import campaign_from_config as campaign
from meso_macro.meso.normal import normal_stress, solve_d, solve_d_path
from meso_macro.meso.surface import Surface, heights

P = AsperityParams.from_material(1.5, 0.49, 0.010, 0.4, 0.3)
Z = heights(0.02, 30, 0, 0)
FN = np.array([0.05, 0.1, 0.25, 0.3])
U = sliding_points(0.02, 101)


def _varied(n, spread=0.5, seed=1):
    return 0.010 * (1.0 + spread * np.random.default_rng(seed).random(n))


@pytest.mark.parametrize("method", ["exact", "incremental"])
def test_uniform_radii_array_reproduces_the_scalar_nft_bit_for_bit(method):
    """beta_i = beta for all i: d, ft, sr, kn, kt of every level are identical (==) to the
    shared-beta run (the uniform record keeps the scalar arithmetic)."""
    pu = AsperityParams.for_surface(resolve({"surface": {"side": 0.3}}),
                                    Surface(Z, 30, 0.3, 0, 0, beta=np.full(Z.size, 0.010)))
    assert pu.betas is None and pu == P
    a = run_realization(Z, FN, U, P, method)
    b = run_realization(Z, FN, U, pu, method)
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_uniform_radii_drive_localize_path_bit_for_bit():
    """kernel.drive (what localize calls) with p.with_radii(full(N, beta)) gives identical
    ft, sr, d to the scalar parameters."""
    T = 60
    fn = np.linspace(0.0, 0.3, T)
    u = np.column_stack([np.linspace(0, 0.02, T), np.linspace(0, 0.004, T)])
    a = drive(new_state(Z.size), Z, fn, u, P)
    b = drive(new_state(Z.size), Z, fn, u, P.with_radii(np.full(Z.size, P.beta)))
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_campaign_of_the_default_lattice_is_unchanged_by_the_surface_dispatch():
    """The gaussian source through surface_from_config gives the heights of
    surface.heights(rz, n, seed, k) and the scalar parameters: mu_ss equals a hand-made
    run_realization loop exactly."""
    cfg = resolve({"surface": {"n": 12}, "nft": {"fn": [0.1, 0.25], "realizations": 2,
                                                "n_u": 11}})
    r = campaign(cfg)
    p = AsperityParams.from_config(cfg)
    u = sliding_points(cfg["nft"]["u_max"], 11)
    for k in range(2):
        ref = run_realization(heights(0.02, 12, 0, k), np.array([0.1, 0.25]), u, p)
        assert np.array_equal(r.ft[:, k], ref["ft"])


def test_normal_solve_with_varied_radii_meets_the_weighted_hertz_sum():
    """fn(d) = (4/3) E* sum sqrt(beta_i) (z_i - d)_+^1.5 / Aa = target to 1e-12."""
    p = P.with_radii(_varied(Z.size))
    assert p.betas is not None
    for f in (1e-4, 0.05, 0.3, 5.0):
        d = solve_d(Z, f, p)
        dl = np.maximum(Z - d, 0.0)
        ref = 4.0 / 3.0 * p.E_star * np.sum(np.sqrt(p.betas) * dl ** 1.5) / p.area
        assert ref == pytest.approx(f, rel=1e-12)
        assert normal_stress(Z, d, p) == pytest.approx(f, rel=1e-12)
    path = solve_d_path(Z, FN, p)
    assert np.allclose(path, [solve_d(Z, f, p) for f in FN], rtol=0, atol=1e-15)


def test_exact_path_with_varied_radii_is_the_sum_of_min_k_u_and_tau_a():
    """ft(u) = sum_i min(8 G* sqrt(beta_i delta_i) u, tau pi beta_i delta_i) / Aa, and
    Sr = pi sum beta_i delta_i / Aa (closed form, numpy, 1e-13)."""
    p = P.with_radii(_varied(Z.size))
    d = solve_d(Z, 0.25, p)
    dl = np.maximum(Z - d, 0.0)
    k = 8 * p.G_star * np.sqrt(p.betas * dl)
    c = p.tau * math.pi * p.betas * dl
    ref = np.minimum(k[None, :] * U[:, None], c[None, :]).sum(axis=1) / p.area
    ep = exact_path(Z, d, U, p)
    assert np.allclose(ep.ft, ref, rtol=1e-13, atol=1e-15)
    assert ep.sr == pytest.approx(math.pi * np.sum(p.betas * dl) / p.area, rel=1e-13)
    t = totals(Z, d, p)
    on = dl > 0
    assert t.kn == pytest.approx(2 * p.E_star * np.sum(np.sqrt(p.betas[on] * dl[on])) / p.area,
                                 rel=1e-13)


def test_incremental_kernel_with_varied_radii_equals_the_exact_path():
    """The time-stepped stick/slip kernel (sorted and unsorted segments, serial and parallel)
    reproduces the exact path for per-asperity radii to round-off."""
    p = P.with_radii(_varied(Z.size))
    a = run_realization(Z, FN, U, p, "exact")
    b = run_realization(Z, FN, U, p, "incremental")
    assert np.allclose(a["ft"], b["ft"], rtol=1e-12, atol=1e-15)
    assert np.allclose(a["sr"], b["sr"], rtol=1e-12)
    from meso_macro.meso.kernel import path
    d = np.full(5, solve_d(Z, 0.25, p))
    du = np.tile([[1e-4, 0.0]], (5, 1))
    f1, s1 = path(new_state(Z.size), Z, d, du, p, parallel=False)
    f2, s2 = path(new_state(Z.size), Z, d, du, p, parallel=True)
    assert np.array_equal(f1, f2) and np.array_equal(s1, s2)


def test_hertz_closed_forms_take_per_asperity_radii():
    """a = sqrt(beta_i delta), A = pi beta_i delta, w = (4/3) E* sqrt(beta_i) delta^1.5."""
    b = np.array([0.01, 0.04])
    h = hertz(np.array([1e-3, 1e-3]), P, b)
    assert np.allclose(h.a, np.sqrt(b * 1e-3), rtol=1e-15)
    assert np.allclose(h.w, 4 / 3 * P.E_star * np.sqrt(b) * 1e-3 ** 1.5, rtol=1e-15)
    assert h.a[1] == pytest.approx(2 * h.a[0], rel=1e-15)


def test_a_radius_count_that_does_not_match_the_heights_is_refused():
    """Kernels refuse beta_i of another length than z (InputError naming surface.beta)."""
    from meso_macro.errors import InputError
    p = P.with_radii(_varied(10))
    with pytest.raises(InputError, match="surface.beta"):
        solve_d(Z, 0.1, p)


def test_the_shared_contact_set_is_the_numpy_masks_bit_for_bit():
    """contacts(z, d, p) = ((z - d)[on], beta[on]) with on = z - d > 0, in index order, exactly
    (array_equal), for per-asperity and uniform radii; totals and the exact path give the same
    values with and without it; max delta_i/beta_i = np.max((z - d) / beta) exactly, also with
    no contact at all (d above every asperity)."""
    from meso_macro.meso.asperities import contacts
    from meso_macro.meso.nft import _max_ratio_of

    rng = np.random.default_rng(7)
    z = rng.standard_normal(5000) * 0.003
    b = 0.01 * np.exp(0.3 * rng.standard_normal(z.size))
    p0 = AsperityParams.from_material(1.5, 0.49, 0.010, 0.4, 1.0)
    u = np.linspace(0.0, 0.02, 11)
    for p in (p0, p0.with_radii(b)):
        for d in (-0.004, 0.0, 0.005, z.max(), z.max() + 1e-3):
            delta = z - d
            on = delta > 0.0
            cs = contacts(z, d, p)
            assert np.array_equal(cs.delta, delta[on])
            assert (cs.beta is None) if p.betas is None else np.array_equal(cs.beta, b[on])
            assert totals(z, d, p, cs) == totals(z, d, p)
            assert np.array_equal(exact_path(z, d, u, p, cs).ft, exact_path(z, d, u, p).ft)
            if p.betas is not None:
                assert _max_ratio_of(cs, z, d, b) == np.max(delta / b)
