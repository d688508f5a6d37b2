"""A BEM friction test: press and slide at each level, arrays in, arrays out (docs/model.md §6)."""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ...errors import InputError, NumericalError
from .normal import solve_normal
from .options import BemOptions
from .surface import BemSurface
from .tangential import initial_state, prime, step, stick_response


class SolveError(NumericalError):
    """A BEM solve of a friction test failed, and where.

    Parameters
    ----------
    level : int or None
        The level's index (into the levels of the campaign or, from the stage, into
        ``nft.fn``; None: a pressure that is not one of them).
    fn : float
        Its mean pressure, MPa.
    where : str
        The solve: ``"pressing"``, ``"kn"``, ``"kt"`` or ``"sliding step j (u = ... mm)"``.
    reason : str
        The solver's message.
    context : tuple of str
        Further places between the level and the solve (``"realization 0"``,
        ``"companion grid"``).

    Notes
    -----
    ``str(err)`` is one line, ``BEM solve failed at level 3 (fn = 0.05 MPa), realization 0,
    sliding step 12 (u = 0.003 mm): <reason>``; the solver's own error is the
    ``__cause__``.
    """

    def __init__(self, level, fn: float, where: str, reason: str, context=()):
        self.level, self.fn, self.where, self.reason = level, float(fn), where, str(reason)
        self.context = tuple(context)
        at = f"fn = {self.fn:g} MPa" if level is None else \
            f"level {int(level)} (fn = {self.fn:g} MPa)"
        super().__init__(", ".join(("BEM solve failed at " + at,) + self.context
                                   + (where,)) + f": {self.reason}")

    def placed(self, level, *context: str) -> "SolveError":
        """The same failure at the level index ``level`` with ``context`` added (raise it
        ``from`` this error's ``__cause__``)."""
        return SolveError(level, self.fn, self.where, self.reason, self.context + context)


def sliding_step(j: int, u: float) -> str:
    """``"sliding step j (u = ... mm)"``: where a :class:`SolveError` of the slide is."""
    return f"sliding step {int(j)} (u = {float(u):g} mm)"


def normal_stiffness(surface: BemSurface, fn: float, pressure, tol: float,
                     options: BemOptions | None = None) -> float:
    """``kn = -d fn / d gap_mean`` at ``fn``, MPa/mm, by the central difference of two
    warm-started normal solves at ``fn (1 +- eps)``, ``eps = options.kn_eps`` (``options``
    a :class:`~.options.BemOptions`, None: the defaults).

    Returns
    -------
    float
        ``inf`` on full contact (every pixel of the lower solve carries pressure: no gap is
        left, the mean gap does not change; docs/model.md §6.5).

    Raises
    ------
    NumericalError
        A mean gap that does not close under the higher pressure without full contact (a
        failure of the two solves, not a rigid interface), or a failed normal solve.
    """
    opt = BemOptions() if options is None else options
    eps = opt.kn_eps
    lo = solve_normal(surface, fn * (1 - eps), tol, pressure, options=opt.normal)
    hi = solve_normal(surface, fn * (1 + eps), tol, lo.pressure, options=opt.normal)
    closing = lo.gap_mean - hi.gap_mean
    if bool(np.all(lo.pressure > 0.0)):
        return float("inf")
    if not closing > 0.0:
        raise NumericalError(
            f"normal stiffness: the mean gap does not close from fn = {fn * (1 - eps):g} "
            f"to {fn * (1 + eps):g} MPa ({lo.gap_mean:.6g} -> {hi.gap_mean:.6g} mm) "
            f"without full contact (Sr {float(np.mean(lo.pressure > 0.0)):.6g})")
    return 2.0 * eps * fn / closing


def run_campaign(surface: BemSurface, fn_levels, u, tol: float = 1e-8,
                 progress: Callable[[int, int], None] | None = None,
                 coupled: bool = False, first: dict | None = None,
                 options: BemOptions | None = None) -> dict:
    """Press to each level and slide monotonically along +x.

    Parameters
    ----------
    surface : BemSurface
    fn_levels : array_like (L,)
        Mean pressures, MPa (> 0).
    u : array_like (n_u,)
        The sliding path ``s_x``, mm, non-decreasing from ``u[0] >= 0``.
    tol : float
        Solver tolerance.
    progress : callable(level, step), optional
        Called after every increment.
    coupled : bool
        Normal-tangential coupling (see :func:`~.tangential.step`).
    first : dict, optional
        This function's output on the same surface, path and options for levels starting
        with ``fn_levels[0]`` (the first level starts cold either way): its first row is
        taken instead of solved again.
    options : BemOptions, optional
        The solvers' tuning (None: the defaults).

    Returns
    -------
    dict of arrays
        ``fn`` (L,), ``u`` (n_u,), ``ft`` (L, n_u) mean tangential traction MPa, ``sr``
        (L, n_u), ``kn`` (L,) MPa/mm, ``kt`` (L,) MPa/mm, ``d`` (L,) mean gap mm,
        ``mu_ss`` (L,) ``ft[:, -1] / fn``, ``pressure`` (L, ny, nx) MPa and ``stick``
        (L, ny, nx) bool at the end of each path, ``iterations`` (L, n_u) tangential
        iterations, ``applies`` (L, n_u) tangential applications of the influence (4 real
        FFTs each, as one normal iteration), ``normal_iterations`` (L,) of the pressing
        solve, ``full_contact`` (L,) bool (every pixel touches), ``time`` (L,) s.

    Raises
    ------
    InputError
        A decreasing path ``nft.u``.
    SolveError
        A solve failed (:class:`~meso_macro.errors.NumericalError` of the normal or the
        tangential solver, or of :func:`normal_stiffness`): one line naming the level (its
        index in ``fn_levels``), its ``fn`` and the solve (pressing, kn, kt or the sliding
        point and its ``u``); the solver's error is its ``__cause__``.

    Notes
    -----
    Per level: the pressing increment at ``s = 0`` (normal solve warm-started from the
    previous level's pressure), ``kn`` and ``kt`` (:func:`normal_stiffness`,
    :func:`~.tangential.stick_stiffness`), then one :func:`~.tangential.step` per point of
    ``u``, each warm-started from the last, the first from ``u`` times ``kt``'s full-stick
    traction field (:func:`~.tangential.prime`; uncoupled only).

    Full contact (every pixel touches, ``Sr = 1``) leaves no gap to close and no mean-free
    displacement to follow the flat: ``kn = kt = inf``, and since a uniform traction costs no
    elastic energy (``K_t q = 0``) the Tresca problem's unique solution for any ``s_x > 0``
    is ``q = tau`` everywhere along the slip, ``ft(u) = tau`` (docs/model.md §6.5).
    """
    fns = np.asarray(fn_levels, dtype=np.float64).reshape(-1)
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    if u.size == 0 or np.any(np.diff(u) < 0) or u[0] < 0:
        raise InputError("the sliding path must be non-decreasing from u[0] >= 0", key="nft.u")
    L, M = fns.size, u.size
    ny, nx = surface.shape
    out = {"fn": fns, "u": u, "ft": np.zeros((L, M)), "sr": np.zeros((L, M)),
           "kn": np.zeros(L), "kt": np.zeros(L), "d": np.zeros(L), "mu_ss": np.zeros(L),
           "pressure": np.zeros((L, ny, nx)), "stick": np.zeros((L, ny, nx), bool),
           "iterations": np.zeros((L, M), int), "applies": np.zeros((L, M), int),
           "normal_iterations": np.zeros(L, int), "full_contact": np.zeros(L, bool),
           "time": np.zeros(L)}
    warm = None
    for i, fn in enumerate(fns):
        if i == 0 and first is not None and _same_first(first, fn, u):
            for k, v in out.items():
                if k not in ("fn", "u"):
                    v[0] = first[k][0]
            warm = out["pressure"][0]
            if progress is not None:
                for j in range(M):
                    progress(0, j)
            continue
        t0 = time.perf_counter()
        where = "pressing"
        try:
            res, st = step(surface, initial_state(surface, warm), fn, 0.0, 0.0, tol,
                           coupled=coupled, options=options)
            p = res.pressure
            out["full_contact"][i] = bool(np.all(p > 0.0))
            warm = p
            out["normal_iterations"][i] = res.normal_iterations
            out["d"][i] = res.gap_mean
            where = "kn"
            out["kn"][i] = normal_stiffness(surface, fn, p, tol, options)
            where = "kt"
            out["kt"][i], unit = stick_response(surface, p, tol, options)
            if not coupled:
                st = prime(st, unit)
            for j, uj in enumerate(u):
                where = sliding_step(j, uj)
                res, st = step(surface, st, fn, uj, 0.0, tol, coupled=coupled,
                               options=options)
                out["ft"][i, j], out["sr"][i, j] = res.ftx, res.sr
                out["iterations"][i, j] = res.iterations
                out["applies"][i, j] = res.applies
                if progress is not None:
                    progress(i, j)
        except NumericalError as e:
            raise SolveError(i, fn, where, str(e)) from e
        out["pressure"][i] = res.pressure
        out["stick"][i] = res.stick
        out["mu_ss"][i] = out["ft"][i, -1] / fn
        out["time"][i] = time.perf_counter() - t0
    return out


def _same_first(first: dict, fn: float, u) -> bool:
    """Whether ``first`` (a :func:`run_campaign` output) starts with the level ``fn`` along
    the path ``u``."""
    return (float(np.asarray(first["fn"])[0]) == float(fn)
            and np.array_equal(np.asarray(first["u"]), u))
