"""mmc's tangential BEM against an independent solve of the same Tresca problem
(docs/model.md §6.3).

The reference is plain numpy, sharing nothing with ``meso_macro.meso.bem`` but the contact
set: it builds the periodic half-space's tangential compliance ``C`` from Cerruti's point-load
solution ``u_x = Q / (2 pi G) ((1 - nu) / r + nu x^2 / r^3)`` (and its rotations), whose
2-D Fourier transform (``FT[1/r] = 2 pi / k``, ``FT[x_i x_j / r^3] = 2 pi / k (delta_ij -
k_i k_j / k^2)``) is the symbol ``C^(k) = (delta_ij - nu k_i k_j / k^2) / (G k)``, sampled at
the grid's wave vectors with the mean (``k = 0``) term zero, applied by complex FFTs; and
minimises the complementary energy

    1/2 q . C q - s . q     over    |q_i| <= tau on the contact set I,  q = 0 off it

by accelerated projected gradient (FISTA with O'Donoghue-Candes gradient restart, step
``1 / L``, ``L`` the largest eigenvalue of ``C``).  From rest every contact point enters
sticking at ``rel_0 = 0``, so one increment of ``meso.bem.tangential.step`` to ``s`` solves
exactly this problem.  The grids are odd (65^2), with no Nyquist line, and even (64^2): on
a Nyquist line the sign of the cross term ``k_x k_y`` is undefined, and both mmc's symbol and
the reference's set it to zero on both lines.
"""

import numpy as np
import pytest

from meso_macro.meso.bem import BemSurface, initial_state, step

E, NU, TAU = 1.5, 0.49, 0.4
G = E / (2 * (1 + NU))
N, FN = 65, 0.01
#: The flat's slides (mm), along 30 degrees from x: partial slip to nearly full slip.
SLIDES = (0.003, 0.01, 0.03)
ANGLE = np.radians(30.0)


def _rough(n=N, seed=3):
    """A band-limited random height map (wavelengths L/12 to L/2, 1 um rms), side 1 mm."""
    rng = np.random.default_rng(seed)
    k = np.fft.fftfreq(n) * n
    kk = np.hypot(*np.meshgrid(k, k))
    amp = np.where((kk >= 2) & (kk <= 12), np.maximum(kk, 1) ** -2.0, 0.0)
    h = np.real(np.fft.ifft2(amp * (rng.normal(size=(n, n)) + 1j * rng.normal(size=(n, n)))))
    return h * 1e-3 / h.std()


def cerruti_symbol(n, dx):
    """``(c_xx, c_yy, c_xy)`` (n, n): the tangential compliance's Fourier symbol, mm/MPa."""
    kx = 2 * np.pi * np.fft.fftfreq(n, dx)[None, :]
    ky = 2 * np.pi * np.fft.fftfreq(n, dx)[:, None]
    k2 = kx ** 2 + ky ** 2
    k2[0, 0] = 1.0
    g = 1.0 / (G * np.sqrt(k2))
    g[0, 0] = 0.0
    cxy = -g * NU * kx * ky / k2
    if n % 2 == 0:      # the sign of k on a Nyquist line is undefined: the odd term is zero
        cxy[n // 2, :] = 0.0
        cxy[:, n // 2] = 0.0
    return g * (1 - NU * kx * kx / k2), g * (1 - NU * ky * ky / k2), cxy


def compliance(c, q):
    """``C q`` (2, n, n) mm of tractions ``q`` (2, n, n) MPa."""
    cxx, cyy, cxy = c
    fx, fy = np.fft.fft2(q[0]), np.fft.fft2(q[1])
    return np.stack([np.fft.ifft2(cxx * fx + cxy * fy).real,
                     np.fft.ifft2(cxy * fx + cyy * fy).real])


def project(y, on, tau):
    """``y`` onto the discs ``|y_i| <= tau`` on ``on``, zero off it."""
    n = np.hypot(y[0], y[1])
    return y * np.where(on, np.minimum(1.0, tau / np.maximum(n, 1e-300)), 0.0)


def tresca_reference(c, on, s, tau, step_tol=1e-13, max_iter=100_000):
    """The minimiser ``q`` of ``1/2 q . C q - s . q`` over the discs on ``on`` (FISTA with
    restart), iterated until a step moves ``q`` by less than ``step_tol tau sqrt(|I|)``;
    returns ``(q, iterations)``."""
    lip = float(np.max(np.hypot(np.abs(c[0] - c[1]), 2 * np.abs(c[2])) / 2
                       + np.abs(c[0] + c[1]) / 2))     # the largest eigenvalue of C^(k)
    b = np.stack([s[0] * on, s[1] * on])
    q = np.zeros_like(b)
    y, t = q.copy(), 1.0
    for it in range(1, max_iter + 1):
        q_new = project(y - (compliance(c, y) - b) / lip, on, tau)
        t_new = 0.5 * (1 + np.sqrt(1 + 4 * t * t))
        if np.sum((y - q_new) * (q_new - q)) > 0:      # going uphill: restart the momentum
            y, t_new = q_new.copy(), 1.0
        else:
            y = q_new + (t - 1) / t_new * (q_new - q)
        moved = float(np.sqrt(np.sum((q_new - q) ** 2)))
        q, t = q_new, t_new
        if it > 10 and moved < step_tol * tau * np.sqrt(on.sum()):
            return q, it
    raise AssertionError(f"the reference did not converge in {max_iter} iterations")


@pytest.fixture(scope="module", params=[N, 64], ids=["odd", "even"])
def pressed(request):
    """The rough map pressed to FN (mmc's normal solve): ``(surface, contact set)``."""
    n = request.param
    h = _rough(n)
    s = BemSurface(h, 1.0 / n, 1.0 / n, E, NU, TAU)
    res, _ = step(s, initial_state(s), FN, 0.0, 0.0, 1e-10)
    return s, res.pressure > 0


@pytest.mark.parametrize("slide", SLIDES)
def test_the_tangential_step_equals_an_independent_projected_gradient_solve(pressed, slide):
    """One increment from rest to ``s`` (30 degrees from x) on the rough map (Sr 0.47):
    mmc's ``tangential.step`` (tol 1e-10) and the independent FISTA solve (steps below
    1e-13 tau sqrt(|I|)) give the same traction field, max |dq| <= 1e-7 tau, the same mean
    traction to 1e-8 relative, and the same stick set (|q| < tau) except at points the
    reference puts within 1e-6 tau of their circle.  mmc's tolerance bounds its KKT residual
    ``|q - P(q + c r)|`` by 1e-10 c |b_I| (``c = 1 / C_ii``, ``|b_I| = |s| sqrt(|I|)``), i.e.
    1e-10 c |s| = 0.6e-10 to 6e-10 tau per point at these slides; the reference's is far
    below.  A residual becomes a traction error amplified by about the condition number of
    ``C`` (k_max / k_min ~ 45 on this grid, times 1 / (1 - nu) ~ 2 between the symbol's two
    eigenvalues), ~1e-8 tau, so 1e-7 tau leaves a factor 10.  The slides span partial to
    nearly full slip: ft / (tau Sr) is 0.2-0.4, 0.6-0.85 and above 0.98 in the reference,
    with both stick and slip points at the first two (the even map slides fully at the
    third)."""
    surf, on = pressed
    s = slide * np.array([np.cos(ANGLE), np.sin(ANGLE)])
    res, _ = step(surf, initial_state(surf), FN, s[0], s[1], 1e-10)
    assert np.array_equal(res.pressure > 0, on)
    n = on.shape[0]
    q_ref, _ = tresca_reference(cerruti_symbol(n, 1.0 / n), on, s, TAU)
    f_ref = np.array([q_ref[0].mean(), q_ref[1].mean()])
    regime = float(np.hypot(*f_ref)) / (TAU * on.mean())
    lo, hi = {SLIDES[0]: (0.2, 0.4), SLIDES[1]: (0.6, 0.85), SLIDES[2]: (0.98, 1.0)}[slide]
    assert lo <= regime <= hi
    assert float(np.abs(res.q - q_ref).max()) <= 1e-7 * TAU
    np.testing.assert_allclose([res.ftx, res.fty], f_ref, rtol=1e-8)
    n_ref = np.hypot(q_ref[0], q_ref[1])
    stick_ref = on & (n_ref < TAU * (1 - 1e-9))
    edge = on & (np.abs(n_ref - TAU) <= 1e-6 * TAU) & (n_ref < TAU * (1 - 1e-12))
    assert np.all((res.stick == stick_ref) | edge)
    assert (on & ~stick_ref).any()                                # slip at every slide,
    assert stick_ref.any() or slide == SLIDES[-1]                 # stick below full slip


@pytest.mark.parametrize("n", [64, 65])
def test_the_tangential_compliance_is_symmetric_under_swapping_x_and_y(n):
    """The half-space is isotropic: mirroring a traction field in the diagonal (q_x(x, y),
    q_y(x, y)) -> (q_y(y, x), q_x(y, x)) mirrors its displacement the same way, on even
    grids too (the odd cross term is zero on both Nyquist lines), to round-off."""
    from meso_macro.meso.bem.influence import Influence

    rng = np.random.default_rng(7)
    q = rng.normal(size=(2, n, n))
    K = Influence((n, n), 1.0 / n, 1.0 / n, E, NU)
    u = K.tangential_stack(q)
    u_m = K.tangential_stack(np.stack([q[1].T, q[0].T]))
    np.testing.assert_allclose(u_m, np.stack([u[1].T, u[0].T]), atol=1e-12 * np.abs(u).max())
