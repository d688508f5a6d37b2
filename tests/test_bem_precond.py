"""The preconditioner of the Tresca face CG and the primed first increment (docs/model.md §6.3):
the inverse symbol, the mean term, symmetry on the face, and that both change the iterations
but not the solution."""

import numpy as np
import pytest

from meso_macro.meso.bem import BemSurface, initial_state, solve_normal, step, tresca
from meso_macro.meso.bem.options import BemOptions, TrescaOptions
from meso_macro.meso.bem.tangential import prime, stick_response

E, NU, TAU = 1.5, 0.49, 0.4
#: Mean pressure of the near-full-contact tests (Sr 0.974 on the rough map), MPa.
FN = 0.05


def _rough(n=96, seed=3):
    """A band-limited random height map (wavelengths L/12 to L/2, 1 um rms) on an n^2 cell of
    side 1 mm."""
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n) * n
    kk = np.hypot(*np.meshgrid(k, k))
    amp = np.where((kk >= 2) & (kk <= 12), np.maximum(kk, 1) ** -2.0, 0.0)
    h = np.real(np.fft.ifft2(amp * (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))))
    h *= 1e-3 / h.std()
    return BemSurface(h, 1.0 / n, 1.0 / n, E, NU, TAU)


@pytest.fixture(scope="module")
def near_full():
    """The rough map pressed to FN, contact fraction 0.974: ``(surface, pressure)``."""
    s = _rough()
    ns = solve_normal(s, FN, 1e-10)
    assert 0.95 < ns.sr < 0.995
    return s, ns.pressure


def test_the_inverse_symbol_undoes_the_compliance_on_mean_free_fields():
    """C^-1 K_t q = q - mean(q) with m0 = 0 (the k = 0 term of K_t is zero), and a uniform
    field c comes back as m0 c."""
    s = _rough(32)
    rng = np.random.default_rng(1)
    q = rng.normal(size=(2, 32, 32))
    back = s.ops.tangential_inverse(s.ops.tangential_stack(q), (0.0, 0.0))
    np.testing.assert_allclose(back, q - q.mean(axis=(1, 2), keepdims=True), atol=1e-12)
    c = s.ops.tangential_inverse(np.stack([np.full((32, 32), 2.0), np.full((32, 32), -1.0)]),
                                 (3.0, 5.0))
    np.testing.assert_allclose(c[0], 6.0, rtol=1e-12)
    np.testing.assert_allclose(c[1], -5.0, rtol=1e-12)


def test_the_mean_compliance_of_a_mask_equals_its_energy_under_k_t():
    """1_M . K_xx 1_M (Parseval from one FFT) equals the sum over M of K_t applied to the
    uniform unit x-traction on M; the same for y; and 1_F . K 1_F = 1_F' . K 1_F' (a uniform
    traction on the whole grid costs nothing)."""
    s = _rough(48)
    mask = np.random.default_rng(2).random((48, 48)) < 0.3
    ex, ey = s.ops.mean_compliance(mask)
    z = np.zeros((48, 48))
    ux = s.ops.tangential_stack(np.stack([mask * 1.0, z]))[0]
    uy = s.ops.tangential_stack(np.stack([z, mask * 1.0]))[1]
    assert ex == pytest.approx(float(ux[mask].sum()), rel=1e-12)
    assert ey == pytest.approx(float(uy[mask].sum()), rel=1e-12)
    assert ex == pytest.approx(s.ops.mean_compliance(~mask)[0], rel=1e-10)


def test_the_preconditioner_is_symmetric_positive_definite_on_the_face(near_full):
    """For residuals r1, r2 reduced to a face (free points and sliding points on their
    circle), z = P C^-1 P r satisfies r1 . z2 = r2 . z1 and r . z > 0."""
    s, p = near_full
    on = p > 0
    rng = np.random.default_rng(4)
    slide = on & (rng.random(on.shape) < 0.3)
    free = on & ~slide
    ang = rng.uniform(0, 2 * np.pi, on.shape)
    q = np.where(slide, TAU, 0.5 * TAU) * np.stack([np.cos(ang), np.sin(ang)]) * on
    pc = tresca.Precond(s.ops, on, single=False)
    r = [tresca.face.direction(rng.normal(size=q.shape), 0.0, q, q, free, slide, q)[0]
         for _ in range(2)]
    z = [pc(ri, q, free, slide)[0] for ri in r]
    a, b = float(np.sum(r[0] * z[1])), float(np.sum(r[1] * z[0]))
    assert a == pytest.approx(b, rel=1e-10)
    for ri, zi in zip(r, z):
        assert float(np.sum(ri * zi)) > 0.0


def test_preconditioning_leaves_the_solution_and_cuts_the_near_full_contact_iterations(
        near_full):
    """Full stick near full contact (Sr 0.974), where the uniform mode on the contact set is
    stiff (1_I . K 1_I = 1_I' . K 1_I' over the few holes): kt = mean q_x of K_t q = (1, 0) on
    I is the same with and without the preconditioner (to 1e-8) and a partial-slip increment
    gives the same traction field (max |dq| < 1e-6 tau; measured 3e-11); plain CG needs at
    least 3 times the iterations on the full-stick solve (measured 220 against 27, and 538
    against 100 on the partial-slip increment)."""
    s, p = near_full
    out = {}
    for flag in (False, True):
        opt = BemOptions(tresca=TrescaOptions(precondition=flag))
        kt, unit = stick_response(s, p, 1e-10, opt)
        _, st = step(s, initial_state(s, p), FN, 0.0, 0.0, 1e-10, options=opt)
        r, _ = step(s, st, FN, 2e-4, 0.0, 1e-10, options=opt)
        out[flag] = kt, unit.iterations, r
    (kt0, it0, r0), (kt1, it1, r1) = out[False], out[True]
    assert kt1 == pytest.approx(kt0, rel=1e-8)
    assert 0.0 < r0.ftx < TAU * r0.sr and r0.stick.any()          # partial slip
    assert float(np.max(np.abs(r1.q - r0.q))) < 1e-6 * TAU
    assert it0 >= 3 * it1


def test_a_primed_first_increment_in_full_stick_is_kt_times_s_at_once(near_full):
    """Full stick is linear: an increment small enough that no point reaches tau gives
    ft = kt s_x.  Primed with the stick solution (s_x times it is the answer) the increment
    is solved in at most one iteration (measured 0); unprimed it needs the CG (27)."""
    s, p = near_full
    kt, unit = stick_response(s, p, 1e-10)
    _, st = step(s, initial_state(s, p), FN, 0.0, 0.0, 1e-10)
    sx = 0.05 * TAU / float(np.max(np.hypot(unit.q[0], unit.q[1])))
    r_cold, _ = step(s, st, FN, sx, 0.0, 1e-10)
    r_warm, _ = step(s, prime(st, unit), FN, sx, 0.0, 1e-10)
    assert r_cold.stick.sum() == r_cold.sr * p.size              # all stick
    assert r_warm.ftx == pytest.approx(kt * sx, rel=1e-8)
    assert r_cold.ftx == pytest.approx(kt * sx, rel=1e-8)
    assert r_warm.iterations <= 1 < r_cold.iterations


def test_priming_survives_the_increment_at_rest_and_matches_the_unprimed_path(near_full):
    """The campaign's path starts at u = 0: an increment without motion keeps the
    predictor, so the first moving increment still starts from the stick solution; along
    three increments into partial slip the primed and unprimed paths agree to the solver's
    tolerance."""
    s, p = near_full
    _, unit = stick_response(s, p, 1e-10)
    _, st0 = step(s, initial_state(s, p), FN, 0.0, 0.0, 1e-10)
    runs = []
    for st in (st0, prime(st0, unit)):
        fts = []
        for sx in (0.0, 1e-4, 2e-4, 4e-4):
            r, st = step(s, st, FN, sx, 0.0, 1e-10)
            fts.append(r.ftx)
        runs.append(np.array(fts))
    np.testing.assert_allclose(runs[1], runs[0], rtol=1e-7, atol=1e-12)
    _, moved = step(s, prime(st0, unit), FN, 0.0, 0.0, 1e-10)
    assert moved.dq is unit.q and moved.ds[0] == 1.0


def test_a_turn_in_full_sliding_falls_back_to_plain_cg_and_gives_its_traction(monkeypatch):
    """One Hertz cap (a = 8 px) slid along +x past full sliding, then the flat moved along
    +y: every point slides and the whole contact turns.  There a preconditioned step raises
    the energy (the retraction onto the circles outgrows its first-order model); the round
    stops and the solve goes on with plain CG, reaching the same traction field as plain CG
    throughout (max |dq| < 1e-6 tau at tol 1e-9)."""
    n, R = 64, 5.0
    x = (np.arange(n) - n // 2) / n
    X, Y = np.meshgrid(x, x)
    s = BemSurface(-(X ** 2 + Y ** 2) / (2 * R), 1.0 / n, 1.0 / n, E, NU, TAU)
    a = 8.0 / n
    fn = 4 * E / (1 - NU ** 2) * a ** 3 / (3 * R) / s.area
    us = np.pi * TAU * a / (8 * E / (2 * (1 + NU)) / (2 - NU))
    calls, cg = [], tresca._cg

    def counted(*args):
        out = cg(*args)
        calls.append(out[4] is None)
        return out

    monkeypatch.setattr(tresca, "_cg", counted)
    ends = {}
    for flag in (False, True):
        opt = BemOptions(tresca=TrescaOptions(precondition=flag))
        calls.clear()
        _, st = step(s, initial_state(s), fn, 0.0, 0.0, 1e-9, options=opt)
        for ux in np.linspace(0, 3 * us, 7)[1:]:
            r, st = step(s, st, fn, ux, 0.0, 1e-9, options=opt)
        assert not r.stick.any()
        r, st = step(s, st, fn, 3 * us, 0.5 * us, 1e-9, options=opt)
        ends[flag] = r, any(calls)
    (r0, fell0), (r1, fell1) = ends[False], ends[True]
    assert not fell0 and fell1
    assert float(np.max(np.abs(r1.q - r0.q))) < 1e-6 * TAU


def test_importing_the_package_makes_openmp_threads_sleep_unless_the_environment_says_so():
    """OMP_WAIT_POLICY is read once, when libgomp loads at the first parallel region of any
    kernel; the package sets PASSIVE at import (before any numba kernel can run) and leaves
    a value the user set alone."""
    import os
    import subprocess
    import sys

    code = "import meso_macro, os; print(os.environ['OMP_WAIT_POLICY'])"
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == "PASSIVE"
    env["OMP_WAIT_POLICY"] = "ACTIVE"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == "ACTIVE"
