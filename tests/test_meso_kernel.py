"""The incremental 2-D stick/slip kernel (docs/model.md §1.5).

Per asperity: q* = q + k du; stick if |q*| <= c = tau A, else q = c q*/|q*|; q = 0 out of
contact; ft = sum q / Aa.
"""

import math

import numpy as np
import pytest

from meso_macro.meso import kernel
from meso_macro.meso.asperities import AsperityParams, hertz, totals
from meso_macro.meso.exact import exact_path
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import heights

P = AsperityParams.from_material(1.5, 0.49, 0.010, 0.4, 1.0)
RZ = 0.020


@pytest.fixture(scope="module")
def surf():
    z = heights(RZ, 100, 5, 0)
    return z, solve_d(z, 0.1, P)


def monotone(u_end, m, direction=(1.0, 0.0)):
    """Increments du (m, 2) of a monotone slide 0 -> u_end along ``direction``."""
    u = np.linspace(0.0, u_end, m + 1)
    return u, np.outer(np.diff(u), direction)


@pytest.mark.parametrize("parallel", [False, True])
def test_incremental_kernel_reproduces_the_exact_path_to_round_off(surf, parallel):
    """At constant fn, stepping u from 0 to 20 um gives F(u) = sum min(k_i u, tau A_i) / Aa
    (the sorted slip-onset path) to 1e-12 of tau Sr, and Sr constant."""
    z, d = surf
    u, du = monotone(0.02, 400)
    q = kernel.new_state(z.size)
    ft, sr = kernel.path(q, z, np.full(400, d), du, P, parallel=parallel)
    ex = exact_path(z, d, u[1:], P)
    scale = ex.ft_slide
    assert np.max(np.abs(ft[:, 0] - ex.ft)) <= 1e-12 * scale
    assert np.all(ft[:, 1] == 0.0)
    np.testing.assert_allclose(sr, ex.sr, rtol=1e-13)
    assert ex.ft[-1] == pytest.approx(scale, rel=1e-13)   # the test reaches full sliding


def test_serial_and_parallel_paths_are_bit_identical_and_match_single_steps(surf):
    """The prange path sums the same per-block partial sums in the same order as the serial
    one: identical ft, Sr and q.  Single-step update() calls (unsorted blocks, another
    summation order) agree to round-off."""
    z, d = surf
    T = 300                                      # more than one segment of SEG steps
    _, du = monotone(0.006, T, (math.cos(0.3), math.sin(0.3)))
    dd = d + 1e-4 * np.sin(np.arange(T) / 7.0)   # the contact set changes along the way
    qs, qp, q1 = (kernel.new_state(z.size) for _ in range(3))
    fs, ss = kernel.path(qs, z, dd, du, P, parallel=False)
    fp, sp = kernel.path(qp, z, dd, du, P, parallel=True)
    np.testing.assert_array_equal(fp, fs)
    np.testing.assert_array_equal(sp, ss)
    np.testing.assert_array_equal(qp, qs)
    for t in range(T):
        f1, s1 = kernel.update(q1, z, dd[t], du[t], P, parallel=bool(t % 2))
        np.testing.assert_allclose(f1, fs[t], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(q1, qs, rtol=1e-13, atol=1e-20)


def test_unloading_and_reloading_close_a_masing_hysteresis_loop(surf):
    """Load 0 -> U (full sliding), unload U -> -U, reload -U -> U, twice.  The unloading
    branch is Masing's ft(u) = F(U) - 2 F((U - u)/2) of the virgin curve F; the reloading
    branch is its mirror image; the loop closes at (U, F(U)) and the second cycle repeats
    the first; the enclosed area (dissipation) is positive."""
    z, d = surf
    U, m = 0.012, 240
    q = kernel.new_state(z.size)
    _, du = monotone(U, m)
    kernel.path(q, z, np.full(m, d), du, P)
    s = np.linspace(0.0, 2 * U, 2 * m + 1)[1:]
    down = np.column_stack([-np.diff(np.r_[0.0, s]), np.zeros(2 * m)])
    up = -down
    cycles = []
    for _ in range(2):
        f_dn, _ = kernel.path(q, z, np.full(2 * m, d), down, P)
        f_up, _ = kernel.path(q, z, np.full(2 * m, d), up, P)
        cycles.append((f_dn[:, 0], f_up[:, 0]))
    FU = exact_path(z, d, [U], P).ft[0]
    Fhalf = exact_path(z, d, s / 2, P).ft
    masing = FU - 2 * Fhalf
    tol = 1e-12 * FU
    f_dn, f_up = cycles[0]
    assert np.max(np.abs(f_dn - masing)) <= tol
    assert np.max(np.abs(f_up + masing)) <= tol
    assert f_up[-1] == pytest.approx(FU, rel=1e-12)
    np.testing.assert_allclose(cycles[1][0], cycles[0][0], rtol=0, atol=tol)
    np.testing.assert_allclose(cycles[1][1], cycles[0][1], rtol=0, atol=tol)
    u_dn, u_up = U - s, -U + s
    area = np.trapezoid(f_up, u_up) - np.trapezoid(f_dn[::-1], u_dn[::-1])
    assert area > 0.1 * FU * U


@pytest.mark.parametrize("theta", [0.7, 2.5, -1.9])
def test_sliding_along_a_rotated_direction_gives_the_same_friction_magnitude(surf, theta):
    """The law is isotropic: along e = (cos t, sin t), ft = |ft_x-path| e to round-off."""
    z, d = surf
    e = np.array([math.cos(theta), math.sin(theta)])
    _, dux = monotone(0.008, 80)
    _, dur = monotone(0.008, 80, e)
    fx, _ = kernel.path(kernel.new_state(z.size), z, np.full(80, d), dux, P)
    fr, _ = kernel.path(kernel.new_state(z.size), z, np.full(80, d), dur, P)
    np.testing.assert_allclose(np.linalg.norm(fr, axis=1), fx[:, 0], rtol=1e-12)
    np.testing.assert_allclose(fr, np.outer(fx[:, 0], e), rtol=0, atol=1e-12 * fx[-1, 0])


def test_an_asperity_that_leaves_contact_releases_its_force():
    """One asperity sticks (q = k du); lifting the flat above it gives q = 0 exactly; on
    re-contact it starts from rest (q = k' du', no memory of the earlier force)."""
    z = np.array([0.003])
    q = kernel.new_state(1)
    du = np.array([1e-4, -5e-5])
    k = hertz(np.array([0.003]), P).k[0]
    ft, sr = kernel.update(q, z, 0.0, du, P)
    np.testing.assert_allclose(q[0], k * du, rtol=1e-15)
    ft, sr = kernel.update(q, z, 0.0031, du, P)
    assert np.all(q == 0.0) and np.all(ft == 0.0) and sr == 0.0
    k2 = hertz(np.array([0.001]), P).k[0]
    kernel.update(q, z, 0.002, du, P)
    np.testing.assert_allclose(q[0], k2 * du, rtol=1e-15)


def test_unloading_the_lattice_releases_exactly_the_asperities_that_lose_contact(surf):
    """After sliding at 0.1 MPa, dropping to 0.02 MPa zeroes q_i wherever z_i <= d_new and
    leaves every remaining asperity within its new limit |q_i| <= tau A_i."""
    z, d = surf
    q = kernel.new_state(z.size)
    _, du = monotone(0.003, 30)
    kernel.path(q, z, np.full(30, d), du, P)
    d2 = solve_d(z, 0.02, P)
    kernel.update(q, z, d2, np.zeros(2), P)
    off = z <= d2
    assert off.sum() > 0 and np.all(q[off] == 0.0)
    c = P.tau * hertz(z[~off] - d2, P).A
    assert np.all(np.linalg.norm(q[~off], axis=1) <= c * (1 + 1e-14))
    assert np.any(q[~off, 0] != 0.0)


def test_at_full_sliding_the_friction_stress_is_tau_times_sr(surf):
    """One huge increment makes every contact slide: ft = tau Sr e (to round-off), with
    Sr = pi beta sum delta_+ / Aa, in any direction."""
    z, d = surf
    sr_ref = totals(z, d, P).sr
    for e in (np.array([1.0, 0.0]), np.array([0.6, -0.8])):
        q = kernel.new_state(z.size)
        ft, sr = kernel.update(q, z, d, 10.0 * e, P)
        assert sr == pytest.approx(sr_ref, rel=1e-13)
        np.testing.assert_allclose(ft, P.tau * sr * e, rtol=1e-13, atol=1e-15)
        c = P.tau * hertz(z - d, P).A
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), c, rtol=1e-14)


def test_step_fn_and_drive_solve_the_normal_stress_of_each_step(surf):
    """step_fn(q, z, fn, du) = update at d = solve_d(fn); drive over a history with varying
    fn(t) and 2-D u(t) equals the step_fn loop."""
    z, _ = surf
    T = 25
    t = np.linspace(0.0, 1.0, T)
    fn = 0.02 + 0.2 * np.sin(math.pi * t)
    u = np.column_stack([0.004 * t, 0.001 * np.sin(3 * t)])
    q1 = kernel.new_state(z.size)
    ft1, sr1, d1 = kernel.drive(q1, z, fn, u, P)
    q2 = kernel.new_state(z.size)
    prev = np.zeros(2)
    for i in range(T):
        f, s, d = kernel.step_fn(q2, z, fn[i], u[i] - prev, P)
        prev = u[i]
        assert d == pytest.approx(d1[i], rel=1e-10, abs=1e-15)
        np.testing.assert_allclose(f, ft1[i], rtol=1e-9, atol=1e-14)
        assert s == pytest.approx(sr1[i], rel=1e-9)
    np.testing.assert_allclose(q2, q1, rtol=1e-8, atol=1e-16)
