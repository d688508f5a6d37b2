"""The BEM surface driven by a prescribed mean traction (docs/model.md §6.8).

:func:`step_traction` is one increment of the incremental Tresca problem with the flat's
tangential slide ``s`` (2,) as the unknown and the mean traction ``ft`` (2,) prescribed: it
finds the ``s`` whose :func:`~.tangential.step` (through :func:`~.history.step_cut`) carries
``mean q = ft``.  Every trial is a pure step from the same committed state, so the memory is
that of the displacement drive at the slide found.  :mod:`meso_macro.localization.bem_point`
drives a node's history by it where the interface is rigid for the FE.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ...errors import NumericalError
from .history import step_cut
from .surface import BemSurface
from .tangential import StepResult, TangentialState, stick_stiffness


@dataclass(frozen=True)
class TractionOptions:
    """Tuning of :func:`step_traction`.

    Attributes
    ----------
    rtol : float
        The mean traction is accepted within ``rtol tau Sr`` of the target (each component
        pair's norm); a target within that of the capacity ``tau Sr`` is capped (full slip).
    max_iter : int
        Trial steps of the quasi-Newton iteration before giving up.
    bisections : int
        Most halvings of the bracket of the smallest slide to full slip (capped targets);
        they stop when the bracket is within ``rtol`` of its upper end.
    """

    rtol: float = 1e-3
    max_iter: int = 40
    bisections: int = 20


class TractionStep(NamedTuple):
    """One traction-driven increment: the step's result and new state, the flat's slide
    ``s`` (2,) found (mm), ``capped`` (the target reached the capacity ``tau Sr``: full slip)
    and ``trials`` (steps solved)."""

    result: StepResult
    state: TangentialState
    s: np.ndarray
    capped: bool
    trials: int


def _mean(res: StepResult) -> np.ndarray:
    return np.array([res.ftx, res.fty])


def step_traction(surface: BemSurface, state: TangentialState, prev, fn: float, ft,
                  tol: float, options: TractionOptions | None = None) -> TractionStep:
    """One increment to mean pressure ``fn`` carrying the mean traction ``ft``.

    Parameters
    ----------
    surface : BemSurface
    state : TangentialState
        The committed state at ``prev`` (not modified).
    prev : (float, (2,) array_like)
        Its mean pressure (MPa) and the flat's slide (mm).
    fn : float
        Mean pressure of this increment, MPa (> 0).
    ft : (2,) array_like
        The prescribed mean tangential traction, MPa.
    tol : float
        Solver tolerance of every step.
    options : TractionOptions, optional

    Returns
    -------
    TractionStep

    Raises
    ------
    NumericalError
        A trial step fails after its cut-backs, or the iteration does not reach ``rtol`` in
        ``max_iter`` trials.

    Notes
    -----
    1. The step at the last slide, ``s_0 = prev[1]``, at ``fn``: the contact set ``I`` (it
       does not depend on ``s``: the normal and tangential solves are uncoupled) and the
       capacity ``tau Sr``, the largest mean traction of Tresca discs of radius ``tau`` on
       ``I``.
    2. ``|ft| < (1 - rtol) tau Sr``: quasi-Newton on ``g(s) = mean q(s) - ft``, Broyden's
       update of the 2 x 2 Jacobian from ``kt I``, ``kt`` the full-stick stiffness of ``I``
       (:func:`~.tangential.stick_stiffness`).  Slip only softens the response, so ``kt``
       is an upper bound of the tangent and the first trial does not overshoot.
    3. Capped, ``|ft| >= (1 - rtol) tau Sr``: full slip.  The slide is then not determined
       by the traction: it is taken along ``e = ft/|ft|`` from ``s_0``, the smallest
       ``lambda`` of ``s_0 + lambda e`` at which no point sticks: doubling from the stick
       response's ``|tau Sr e - mean q_0| / kt``, then halvings of the bracket to ``rtol``
       of its upper end, which is kept.
    4. Full contact (every pixel, docs/model.md §6.5): a uniform traction costs no energy,
       so at ``s = s_0`` the stick state is carried by ``q + c`` for any uniform ``c``: the
       traction is shifted uniformly to ``mean q = ft``, each point projected on its disc
       (those reaching ``|q| = tau`` are reported sliding), with no slide.  Capped, any
       slide slips every point: the slide is the smallest of step 3 from
       ``lambda = rtol dx``.
    """
    opt = options or TractionOptions()
    fn = float(fn)
    ft = np.asarray(ft, dtype=float).reshape(2)
    s0 = np.asarray(prev[1], dtype=float).reshape(2)
    res, st = step_cut(surface, state, prev, (fn, s0), tol)
    cap = surface.tau * res.sr
    atol = opt.rtol * cap
    g = _mean(res) - ft
    if float(np.hypot(*g)) <= atol:
        return TractionStep(res, st, s0, False, 1)
    capped = float(np.hypot(*ft)) >= cap - atol
    full = bool(st.contact.all())
    if capped:
        e = ft / np.hypot(*ft)
        lam0 = opt.rtol * surface.dx if full else max(
            float(np.hypot(*(cap * e - _mean(res)))) / stick_stiffness(surface, res.pressure,
                                                                      tol),
            opt.rtol * surface.dx)
        return _full_slip(surface, state, prev, (fn, s0, e), lam0, tol, opt)
    if full:
        return _uniform_shift(surface, res, st, s0, ft, atol)
    k = stick_stiffness(surface, res.pressure, tol)
    J = k * np.eye(2)
    s = s0
    for trial in range(2, opt.max_iter + 2):
        ds = -np.linalg.solve(J, g)
        s_new = s + ds
        res, st = step_cut(surface, state, prev, (fn, s_new), tol)
        g_new = _mean(res) - ft
        if float(np.hypot(*g_new)) <= atol:
            return TractionStep(res, st, s_new, False, trial)
        J = J + np.outer(g_new - g - J @ ds, ds) / float(ds @ ds)
        s, g = s_new, g_new
    raise NumericalError(f"traction-driven BEM step: |mean q - ft| = {np.hypot(*g):.3g} MPa "
                         f"after {opt.max_iter} trials (fn = {fn:g} MPa, ft = ({ft[0]:g}, "
                         f"{ft[1]:g}) MPa, tolerance {atol:.3g} MPa)")


def _full_slip(surface, state, prev, line, lam, tol, opt) -> TractionStep:
    """Step 3 of :func:`step_traction`: the smallest slide along ``e`` to full slip from
    ``s0``, ``line = (fn, s0, e)``, doubling from ``lam``."""
    fn, s0, e = line
    trials, lo, hit = 1, 0.0, None
    for _ in range(60):
        res, st = step_cut(surface, state, prev, (fn, s0 + lam * e), tol)
        trials += 1
        if not res.stick.any():
            hit = (lam, res, st)
            break
        lo, lam = lam, 2.0 * lam
    if hit is None:
        raise NumericalError(f"traction-driven BEM step: no full slip along ({e[0]:.3g}, "
                             f"{e[1]:.3g}) within {lam:.3g} mm (fn = {fn:g} MPa)")
    hi = hit[0]
    for _ in range(opt.bisections):
        if hi - lo <= opt.rtol * hi:
            break
        mid = 0.5 * (lo + hi)
        res, st = step_cut(surface, state, prev, (fn, s0 + mid * e), tol)
        trials += 1
        if res.stick.any():
            lo = mid
        else:
            hi, hit = mid, (mid, res, st)
    lam, res, st = hit
    return TractionStep(res, st, s0 + lam * e, True, trials)


def _uniform_shift(surface, res, st, s0, ft, atol) -> TractionStep:
    """Step 4 of :func:`step_traction`: ``q + c`` projected on the discs, ``mean = ft``."""
    tau = surface.tau
    q0 = res.q
    c = ft - _mean(res)
    for _ in range(200):
        q = q0 + c[:, None, None]
        m = np.hypot(q[0], q[1])
        over = m > tau
        q = np.where(over, q * (tau / np.where(over, m, 1.0)), q)
        g = ft - q.reshape(2, -1).mean(axis=1)
        if float(np.hypot(*g)) <= 0.1 * atol:
            break
        c = c + g / max(1.0 - float(over.mean()), 0.05)
    stick = np.hypot(q[0], q[1]) < tau * (1.0 - 1e-9)
    new = replace(st, q=q)
    out = res._replace(ftx=float(q[0].mean()), fty=float(q[1].mean()), q=q, stick=stick)
    return TractionStep(out, new, s0, False, 1)
