"""The BEM surface driven along prescribed histories ``fn(t)``, ``u(t)`` (docs/model.md §6.3, §7).

A history is a sequence of points ``(fn_t, u_t)``: the mean pressure (MPa) and the flat's 2-D
tangential displacement (mm).  Each point is one increment of the incremental Tresca solver
(:func:`meso_macro.meso.bem.tangential.step`) warm-started from the last: stuck points
follow the flat, slipped points keep their slip, the contact area follows ``fn_t``.  An
increment whose solve fails is split into halves (linear in ``fn`` and ``u``) up to
:data:`MAX_CUTS` times (:func:`step_cut`, which ``mmc localize`` drives a node's history by
too; :func:`slide_cut` the same for a tangential increment on the normal solution of the
moment, the drives in time).

:func:`drive_histories` runs several histories on one surface.  Histories that begin with the
same points (the history protocols share their first leg, :mod:`meso_macro.meso.protocols`)
share those increments: the solver is a pure function of its state, so the state at the end
of the common prefix is the one every such history would reach, and it is solved once.
Arrays in, arrays out: the stage (:mod:`meso_macro.stages._bem_protocols`) reads the config.
"""

from __future__ import annotations

import numpy as np

from ...errors import NumericalError
from .surface import BemSurface
from .tangential import initial_state, prime, step, stick_response

#: Halvings of a driving increment whose tangential solve fails before giving up.
MAX_CUTS = 4
#: Two points of two histories are the same point when ``fn`` and ``u`` agree to this
#: fraction of the histories' largest ``fn`` and ``|u|``.
SAME_POINT = 1e-12


def step_cut(surface: BemSurface, state, prev, target, tol: float, cuts: int = MAX_CUTS):
    """One driving increment from ``prev = (fn, s)`` to ``target``, cut back on failure.

    Parameters
    ----------
    surface : BemSurface
    state : TangentialState
        The state at ``prev`` (not modified).
    prev, target : (float, (2,) array_like)
        The mean pressure (MPa) and the flat's displacement (mm) before and after.
    tol : float
        Solver tolerance.
    cuts : int
        Halvings left.

    Returns
    -------
    (StepResult, TangentialState)
        Of :func:`~.tangential.step` at ``target``.

    Raises
    ------
    NumericalError
        The increment still fails after ``cuts`` halvings.

    Notes
    -----
    If the solve fails the increment is split into two halves (linear in ``fn`` and ``s``),
    recursively; the state is pure, so a failed attempt leaves it untouched.
    """
    fn, s = target
    try:
        return step(surface, state, float(fn), float(s[0]), float(s[1]), tol)
    except NumericalError:
        if cuts <= 0:
            raise
    mid = (0.5 * (prev[0] + fn), 0.5 * (np.asarray(prev[1]) + np.asarray(s)))
    _, half = step_cut(surface, state, prev, mid, tol, cuts - 1)
    return step_cut(surface, half, mid, target, tol, cuts - 1)


def slide_cut(surface: BemSurface, state, normal, fn: float, s, tol: float, law=None,
              cuts: int = MAX_CUTS):
    """The tangential increment to the slide ``s`` (2,) on the contact set of ``normal`` (the
    normal solution of the moment at ``fn``), cut back on failure.

    Parameters
    ----------
    surface, state, normal, fn, s, tol
        As :func:`~.viscoelastic.slide_on`.
    law : optional
        None: Tresca's ``surface.tau`` on the surface's elastic compliance
        (:func:`~.viscoelastic.slide_on`); a :class:`~.viscoelastic.Compliance`: Tresca on
        the step's hereditary compliance (:func:`~.viscoelastic.slide_hereditary`); a
        :class:`~.rate_state.JunctionStep`: rate-and-state junctions with their ages, the
        step ``dt``, the ``rest`` of ageing after it and its compliance
        (:func:`~.rate_state.slide_junction`).
    cuts : int
        Halvings left.

    Returns
    -------
    (StepResult, TangentialState, theta)
        ``theta`` the junctions' ages at the step's end; None with Tresca.

    Notes
    -----
    A failing increment is split into halves from the last slide ``state.s`` (a junction's
    ``dt`` too, the ``rest`` after the second half; the normal solution and the compliance of
    the step kept), recursively; the state is pure.
    """
    from .rate_state import JunctionStep, slide_junction
    from .viscoelastic import slide_hereditary, slide_on

    try:
        if law is None:
            return (*slide_on(surface, state, normal, fn, float(s[0]), float(s[1]), tol),
                    None)
        if not isinstance(law, JunctionStep):
            return (*slide_hereditary(surface, state, normal, fn, s, law, tol), None)
        return slide_junction(surface, state, normal, fn, s, law, tol)
    except NumericalError:
        if cuts <= 0:
            raise
    mid = 0.5 * (np.asarray(state.s, float) + np.asarray(s, float))
    first = second = law
    if isinstance(law, JunctionStep):
        first = law._replace(dt=0.5 * law.dt, rest=0.0)
        second = law._replace(dt=0.5 * law.dt)
    _, half, theta = slide_cut(surface, state, normal, fn, mid, tol, first, cuts - 1)
    if isinstance(law, JunctionStep):
        second = second._replace(theta=theta)
    return slide_cut(surface, half, normal, fn, s, tol, second, cuts - 1)


def shared_prefixes(histories) -> list[tuple[int, int]]:
    """For each history, the earlier one it shares the longest prefix with.

    Parameters
    ----------
    histories : sequence of (fn (T,), u (T, 2))

    Returns
    -------
    list of (int, int)
        ``(parent, n)``: the first points ``0 .. n-1`` of history ``j`` are those of history
        ``parent < j`` (to :data:`SAME_POINT`); ``(-1, 0)`` when no earlier history starts
        at its first point.
    """
    hs = [(np.asarray(f, float).reshape(-1), np.asarray(u, float).reshape(-1, 2))
          for f, u in histories]
    f_scale = max((float(np.max(np.abs(f))) for f, _ in hs), default=0.0)
    u_scale = max((float(np.max(np.abs(u))) for _, u in hs), default=0.0)
    out = []
    for j, (fj, uj) in enumerate(hs):
        best = (-1, 0)
        for i in range(j):
            fi, ui = hs[i]
            m = min(fi.size, fj.size)
            same = (np.abs(fi[:m] - fj[:m]) <= SAME_POINT * f_scale) & np.all(
                np.abs(ui[:m] - uj[:m]) <= SAME_POINT * u_scale, axis=1)
            n = m if same.all() else int(np.argmin(same))
            if n > best[1]:
                best = (i, n)
        out.append(best)
    return out


def _press(surface, fn, u0, tol, warm):
    """The first point of a history from rest (no cut-back: there is nothing to split);
    from ``u0 = 0`` the state is primed with the full-stick response of the pressed contact
    (:func:`~.tangential.prime`), as :func:`~.campaign.run_campaign` does."""
    res, st = step(surface, initial_state(surface, warm), float(fn), float(u0[0]),
                   float(u0[1]), tol)
    if not np.any(u0):
        st = prime(st, stick_response(surface, res.pressure, tol)[1])
    return res, st


def drive_histories(surface: BemSurface, histories: dict, tol: float, warm=None,
                    progress=None):
    """Drive the surface from rest along each history.

    Parameters
    ----------
    surface : BemSurface
    histories : dict
        ``name -> (fn (T,), u (T, 2))``: the mean pressure (MPa, > 0) and the flat's
        tangential displacement (mm) at each point; every history starts from rest.
    tol : float
        Solver tolerance (``nft.bem.tol``).
    warm : ndarray (ny, nx), optional
        A pressure field warm-starting the first normal solve (e.g. another level's).
    progress : callable, optional
        Called with 1 after each history.

    Returns
    -------
    results : dict
        ``name -> (ft (T, 2) MPa, sr (T,))``: the mean tangential traction and the contact
        fraction at every point.
    pressure : ndarray (ny, nx) or None
        The pressure of the first history's first point (a warm start for another level).

    Raises
    ------
    NumericalError
        An increment that fails after :data:`MAX_CUTS` halvings: ``"{name} step i of T (fn
        = ... MPa, u = (ux, uy) mm): <the solver's message>"``.

    Notes
    -----
    Point 0 is pressed from rest (:func:`_press`), every later point is one
    :func:`step_cut` from the last.  A history sharing its first ``n`` points with an
    earlier one (:func:`shared_prefixes`) starts from that one's state after them, and its
    first ``n`` values are that one's.
    """
    names = list(histories)
    hs = [(np.asarray(f, float).reshape(-1), np.asarray(u, float).reshape(-1, 2))
          for f, u in histories.values()]
    parents = shared_prefixes(hs)
    saved, results, first = {}, {}, None
    for j, (name, (fn, u)) in enumerate(zip(names, hs)):
        p, n = parents[j]
        T = fn.size
        ft, sr = np.zeros((T, 2)), np.zeros(T)
        state = None
        if p >= 0:
            state = saved[(p, n)]
            ft[:n], sr[:n] = results[names[p]][0][:n], results[names[p]][1][:n]
        keep = {m for (q, m) in parents[j + 1:] if q == j}
        for i in range(n, T):
            try:
                if state is None:
                    res, state = _press(surface, fn[i], u[i], tol, warm)
                    first = res.pressure if first is None else first
                else:
                    res, state = step_cut(surface, state, (fn[i - 1], u[i - 1]),
                                          (fn[i], u[i]), tol)
            except NumericalError as e:
                raise NumericalError(f"{name} step {i} of {T} (fn = {fn[i]:g} MPa, u = "
                                     f"({u[i, 0]:g}, {u[i, 1]:g}) mm): {e}") from e
            ft[i], sr[i] = (res.ftx, res.fty), res.sr
            if i + 1 in keep:
                saved[(j, i + 1)] = state
        results[name] = (ft, sr)
        saved = {key: v for key, v in saved.items()
                 if any(q == key[0] and m == key[1] for q, m in parents[j + 1:])}
        if progress is not None:
            progress(1)
    return results, first
