"""The incremental tangential contact with memory: one sliding increment (docs/model.md §6).

Pure-function style: ``step(surface, state, fn, sx, sy, tol) -> (StepResult, new_state)``;
the old state is never modified, so a caller may retry an increment.  The state stores, per
contact point, the relative displacement of the flat and the surface ``rel = s - u`` (the
slip memory: it changes only where the point slips), the traction ``q`` and ``u = K_t q``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import partial
from typing import NamedTuple

import numpy as np

from ...errors import NumericalError
from .normal import NormalSolution, solve_normal
from .options import BemOptions
from .surface import BemSurface
from .tresca import TrescaSolution, solve_tresca


@dataclass(frozen=True, eq=False)
class TangentialState:
    """The contact's memory after an increment; all arrays (ny, nx) or (2, ny, nx).

    Attributes
    ----------
    s : ndarray (2,)
        Flat's tangential displacement ``(s_x, s_y)``, mm (from the mean plane of the
        surface's tangential displacement).
    q : ndarray (2, ny, nx)
        Tangential traction on the rubber, MPa.
    u : ndarray (2, ny, nx)
        Surface tangential displacement ``K_t q`` (plus the pressure's coupling term), mm.
    rel : ndarray (2, ny, nx)
        ``s - u`` on the contact set (the accumulated slip plus the stick offset at entry),
        zero elsewhere, mm.
    contact : ndarray (ny, nx) of bool
    normal : NormalSolution or None
        The normal solution of the last increment (None: never pressed).
    fn : float
        Its mean pressure (NaN: never pressed), MPa.
    dq, du : ndarray (2, ny, nx) or None
        The last moving increment's change of ``q`` and ``u`` (the predictor of the next
        one's warm start; not memory; an increment without motion keeps them), or the
        full-stick response to ``ds`` (:func:`prime`).
    ds : ndarray (2,) or None
        That increment of ``s``, mm.
    norm : float or None
        The largest eigenvalue of ``K_t`` on the contact set as the last rate-and-state solve
        found it (mm/MPa; :func:`~.rate_state.solve_junction`'s first estimate for the next
        increment on the same set; not memory).
    """

    s: np.ndarray
    q: np.ndarray
    u: np.ndarray
    rel: np.ndarray
    contact: np.ndarray
    normal: NormalSolution | None
    fn: float
    dq: np.ndarray | None = None
    du: np.ndarray | None = None
    ds: np.ndarray | None = None
    norm: float | None = None


class StepResult(NamedTuple):
    """One increment.  ftx, fty : mean tangential traction, MPa; sr : contact fraction;
    gap_mean : mm; pressure (ny, nx) MPa; q (2, ny, nx) MPa; stick (ny, nx) bool (contact
    points with ``|q| < tau``); iterations (tangential), error, applies (tangential
    applications of the influence and of the preconditioner, 4 real FFTs each),
    normal_iterations (0: reused)."""

    ftx: float
    fty: float
    sr: float
    gap_mean: float
    pressure: np.ndarray
    q: np.ndarray
    stick: np.ndarray
    iterations: int
    error: float
    applies: int
    normal_iterations: int


def initial_state(surface: BemSurface, pressure=None) -> TangentialState:
    """No contact, no traction, no slip; ``pressure`` (ny, nx): a warm start for the first
    normal solve only (e.g. the previous level's field)."""
    ny, nx = surface.shape
    z2 = np.zeros((2, ny, nx))
    warm = None
    if pressure is not None:
        p = np.asarray(pressure, dtype=np.float64)
        warm = NormalSolution(p, np.nan, np.nan, 0, np.zeros((ny, nx)), np.nan, np.nan)
    return TangentialState(np.zeros(2), z2, z2.copy(), z2.copy(), np.zeros((ny, nx), bool),
                           warm, np.nan)


def _memory(state: TangentialState, on):
    """``rel_0`` on the new contact set ``on``: kept where the point was in contact, the
    point's relative position ``s - u`` at entry (it enters sticking) elsewhere."""
    keep = on & state.contact
    enter = on & ~state.contact
    rel0 = np.where(keep, state.rel, 0.0)
    rel0 += np.where(enter, state.s[:, None, None] - state.u, 0.0)
    return rel0


def _warm(state: TangentialState, on, s, q_w, coupled: bool):
    """Warm start ``(q0, u0)`` of the tangential solve: the last traction plus the last
    increment scaled by the projection of this one on it (a secant predictor), when the
    contact set is unchanged; ``u0 = None`` when it must be recomputed."""
    q0 = np.where(on, q_w, 0.0)
    if coupled or not np.array_equal(on, state.contact):
        return q0, None
    u0 = state.u
    ds_new = s - state.s
    if state.dq is not None and state.ds is not None:
        n2 = float(state.ds @ state.ds)
        if n2 > 0.0:
            c = float(ds_new @ state.ds) / n2
            return q0 + c * state.dq, u0 + c * state.du
    return q0, u0


def step(surface: BemSurface, state: TangentialState, fn: float, sx: float, sy: float,
         tol: float = 1e-8, coupled: bool = False, options: BemOptions | None = None):
    """Move the flat to ``s = (sx, sy)`` at mean pressure ``fn``: one increment with memory.

    Parameters
    ----------
    surface : BemSurface
    state : TangentialState
        The previous increment's state (not modified).
    fn : float
        Mean pressure of this increment, MPa.
    sx, sy : float
        The flat's total tangential displacement, mm.
    tol : float
        Tolerance of the tangential and the normal solve.
    coupled : bool
        False (default): the normal and tangential problems are solved independently
        (the coupling ``(1 - 2 nu) / (2 (1 - nu))`` is 0.0196 at nu = 0.49).  True: the
        pressure's tangential displacement and the traction's normal displacement are
        included and the two solves alternate to a fixed point, accepted also when the
        contact set returns to an earlier round's (on a grid the alternation can cycle
        between sets a few edge pixels apart; docs/model.md §6.4); none after
        ``options.coupled_max_rounds`` rounds raises NumericalError.  The coupling's effect
        along a friction test: ``python -m bench.bem`` (section ``coupling``).
    options : BemOptions, optional
        The solvers' tuning (None: the defaults).

    Returns
    -------
    (StepResult, TangentialState)

    Notes
    -----
    1. Normal: ``solve_normal`` at ``fn`` warm-started from the last pressure (reused as is
       when ``fn`` is unchanged and the solve is uncoupled).  Contact set ``I = {p > 0}``.
    2. Memory: points of ``I`` that were in contact keep ``rel_0``; points entering contact
       stick where they are (``rel_0 = s_old - u_old``); points leaving release ``q``.
    3. Tangential: :func:`~.tresca.solve_tresca` with ``b = s - rel_0 [- u_p]`` warm-started
       from the old ``q``; ``rel = s - u`` on ``I`` afterwards.
    Coupled: ``u_p = K_tp p`` (pressure's tangential displacement), the normal solve sees
    ``w_extra = K_nt q``; rounds until the relative change of ``p`` and ``q`` is below
    ``tol`` (at most ``options.coupled_max_rounds``).
    """
    opt = BemOptions() if options is None else options
    normal = partial(solve_normal, surface, fn, tol, options=opt.normal)
    tresca = partial(solve_tresca, surface.ops, tol=tol, options=opt.tresca)
    s = np.array([float(sx), float(sy)])
    ops = surface.ops
    prev = state.normal
    q_w = state.q
    if (not coupled and prev is not None and np.isfinite(state.fn)
            and float(fn) == state.fn):
        ns, n_it = prev, 0
    else:
        ns = normal(None if prev is None else prev.pressure,
                    w_extra=ops.normal_from_shear(q_w[0], q_w[1]) if coupled else None)
        n_it = ns.iterations
    on_w, seen = state.contact, set()
    for _ in range(opt.coupled_max_rounds if coupled else 1):
        on = ns.pressure > 0.0
        up = np.stack(ops.shear_from_pressure(ns.pressure)) if coupled else 0.0
        b = s[:, None, None] - _memory(state, on) - up
        q0, u0 = _warm(state, on, s, q_w, coupled)
        ts = tresca(b, on, surface.tau, q0, u0)
        if not coupled:
            break
        common = on & on_w                          # the points of both rounds' sets
        dq = float(np.linalg.norm((ts.q - q_w)[:, common])) / max(
            float(np.linalg.norm(ts.q[:, common])), surface.tau * 1e-12)
        q_w, on_w = ts.q, on
        ns_new = normal(ns.pressure, w_extra=ops.normal_from_shear(q_w[0], q_w[1]))
        n_it += ns_new.iterations
        dp = float(np.linalg.norm(ns_new.pressure - ns.pressure)) / float(
            np.linalg.norm(ns.pressure))
        ns = ns_new
        changed = int(np.count_nonzero((ns.pressure > 0.0) != on))
        key = np.packbits(ns.pressure > 0.0).tobytes()
        cycle, seen = changed > 0 and key in seen, seen | {key}   # back to an earlier set
        if cycle or (max(dq, dp) < tol ** 0.5
                     and changed <= max(2, opt.coupled_edge_share * on.sum())):
            if changed:                             # the last pixels: q on the final set
                on = ns.pressure > 0.0
                up = np.stack(ops.shear_from_pressure(ns.pressure))
                b = s[:, None, None] - _memory(state, on) - up
                ts = tresca(b, on, surface.tau, np.where(on, ts.q, 0.0), None)
            break
    else:
        raise NumericalError(f"coupled BEM step: no fixed point after "
                             f"{opt.coupled_max_rounds} rounds (fn = {fn:g} MPa)")
    q = ts.q
    stick = on & (np.hypot(q[0], q[1]) < surface.tau * (1.0 - 1e-9))
    return commit(state, s, ns, float(fn), q, ts.u + up, stick,
                  (ts.iterations, ts.error, ts.applies, n_it))


def commit(state: TangentialState, s, ns: NormalSolution, fn: float, q, u, stick, counts):
    """The increment's ``(StepResult, TangentialState)`` from its solution: the flat at ``s``
    (2,), the normal solution ``ns`` at ``fn``, the traction ``q`` and displacement ``u``
    (2, ny, nx) on the contact set ``ns.pressure > 0``, the ``stick`` map and ``counts =
    (iterations, error, applies, normal_iterations)``; ``rel = s - u`` on the set, the
    predictor of the next warm start from the change since ``state``."""
    on = ns.pressure > 0.0
    rel = np.where(on, s[:, None, None] - u, 0.0)
    same = np.array_equal(on, state.contact)
    if same and not (s - state.s).any():            # no motion: the predictor carries on
        pred = (state.dq, state.du, state.ds)
    else:
        pred = (q - state.q, u - state.u, s - state.s) if same else (None, None, s - state.s)
    new = TangentialState(s, q, u, rel, on, ns, fn, *pred)
    res = StepResult(float(q[0].mean()), float(q[1].mean()), float(on.mean()), ns.gap_mean,
                     ns.pressure, q, stick, *counts)
    return res, new


def stick_stiffness(surface: BemSurface, pressure, tol: float = 1e-8,
                    options: BemOptions | None = None) -> float:
    """Initial tangential stiffness ``kt = d ft / d s_x`` at ``s = 0``, MPa/mm.

    Notes
    -----
    As ``s -> 0`` the slip zone vanishes: ``kt`` is the full-stick stiffness, ``mean(q_x)``
    of the solution of ``K_t q = (1, 0)`` on ``I = {p > 0}`` (no Tresca bound), the BEM's
    counterpart of GW's ``sum 8 G* a_i / Aa``.  On full contact (every pixel in ``I``) the
    uniform shear moves the flat without any mean-free displacement: ``kt = inf``.
    """
    return stick_response(surface, pressure, tol, options)[0]


def stick_response(surface: BemSurface, pressure, tol: float = 1e-8,
                   options: BemOptions | None = None):
    """``(kt, unit)``: :func:`stick_stiffness` and the full-stick traction field of a unit
    slide along x (a :class:`~.tresca.TrescaSolution`; None on full contact); ``options``
    (:class:`~.options.BemOptions`, None: the defaults) tune the solve."""
    on = np.asarray(pressure) > 0.0
    if bool(on.all()):
        return float("inf"), None
    ny, nx = surface.shape
    b = np.zeros((2, ny, nx))
    b[0] = 1.0
    ts = solve_tresca(surface.ops, b, on, np.inf, None, None, tol,
                      options=None if options is None else options.tresca)
    return float(ts.q[0].mean()), ts


def prime(state: TangentialState, unit: TrescaSolution | None) -> TangentialState:
    """``state`` (pressed, at rest) with the full-stick response ``unit`` to a unit slide
    along x as its predictor (:func:`stick_response`): the first increment then starts from
    ``s_x`` times the stick solution, projected onto the Tresca discs, instead of from
    ``q = 0``."""
    if unit is None or state.s.any() or state.q.any():
        return state
    return replace(state, dq=unit.q, du=unit.u, ds=np.array([1.0, 0.0]))
