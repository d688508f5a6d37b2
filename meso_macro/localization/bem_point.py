"""Point localization on the boundary-element surface (docs/model.md §5, §6).

One contact node's FE history ``fn(t)`` and, step by step, either its ``u(t)`` (2-D) or its
``ft(t)`` (2-D) drives the whole BEM surface through the incremental Tresca solver
(:func:`meso_macro.meso.bem.step`): each step starts from the last one's tangential state,
stuck points follow the flat, slipped points keep their slip, and the contact area follows
``fn(t)``.  A *displacement* step moves the flat by the node's increment of ``u``; a
*traction* step (where the interface is rigid for the FE, docs/model.md §6.8) finds the
flat's slide that carries the node's ``ft`` (:func:`meso_macro.meso.bem.traction.step_traction`),
and the displacement steps after it continue from the flat's position it found (relative
offsets).  Where the node is out of contact (``fn <= 0``) the surface is unloaded and its
tangential memory cleared; when it touches again the slide is counted from where the flat is
then (the same rule as GW's kernel, whose freshly touching asperities start unloaded).  An
increment whose solve fails is split into halves (linear in fn and the slide) up to
:data:`meso_macro.meso.bem.history.MAX_CUTS` times before the failure is raised
(:func:`meso_macro.meso.bem.history.step_cut`).  With a
:class:`~meso_macro.localization.bem_carry.Carry` (an extrapolated NFT, docs/model.md §6.8)
the drive's ``ft`` and ``Sr`` are carried to the NFT's zero-pixel values.  When the surface
has rate effects the drive runs in time on the FE's clock
(:class:`~meso_macro.meso.bem.clock.SurfaceClock`, docs/model.md §8.10): the viscoelastic
normal step of the moment and Tresca's or rate-and-state junctions.
Pure functions of arrays: :mod:`meso_macro.stages.localize` reads and writes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .history import node_steps

#: Snapshots of every kept step are kept in memory up to this size (bytes); beyond it the maps
#: at A, B, C come from a second drive up to C.
SNAPSHOT_BYTES = 200 * 2 ** 20


@dataclass
class BemDrive:
    """The drive's record at the kept steps (T of them).

    Attributes
    ----------
    ft : ndarray, shape (T, 2)
        Mean tangential traction (MPa), along the slide ``u`` as the NFT's ``ft`` and GW's
        :func:`meso_macro.meso.kernel.drive`.
    sr : ndarray, shape (T,)
        Contact fraction.
    gap : ndarray, shape (T,)
        Mean gap (mm), 0 out of contact.
    pressure : ndarray, shape (Q, ny, nx) or None
        float32 pressure at the map steps (or every kept step: ``snap_steps``), MPa.
    state : ndarray, shape (Q, ny, nx) or None
        int8: 0 open, 1 stick, 2 slip.
    traction : ndarray of bool, shape (T,) or None
        The step was traction-driven (else displacement-driven; out of contact: False).
    u_meso : ndarray, shape (T, 2) or None
        The flat's position in the node's frame, mm: the node's ``u`` at the first step of
        contact plus the slide since (carried: the grid's slide over ``carry_u``); out of
        contact the node's ``u``.
    capped : ndarray of bool, shape (T,) or None
        A traction step whose ``ft`` reached the capacity ``tau Sr`` (full slip, the
        smallest slide to it).
    carry_ft, carry_sr : ndarray, shape (T,) or None
        The ratios ``ft`` and ``sr`` were multiplied by (the zero-pixel values over the
        grid's at the step's ``fn``); None: not carried.
    carry_u : ndarray, shape (T,) or None
        The factor the grid's slide increments were multiplied by (the NFT's ``kt/ft_ss``
        over the grid's at the step's ``fn``); None: not carried.
    hold_pressure, hold_state : ndarray, shape (H, ny, nx) or None
        The maps at the static peaks after the holds (a drive in time whose ``pick`` named
        them after A, B, C); None: none asked.
    """

    ft: np.ndarray
    sr: np.ndarray
    gap: np.ndarray
    pressure: np.ndarray | None = None
    state: np.ndarray | None = None
    traction: np.ndarray | None = None
    u_meso: np.ndarray | None = None
    capped: np.ndarray | None = None
    carry_ft: np.ndarray | None = None
    carry_sr: np.ndarray | None = None
    carry_u: np.ndarray | None = None
    hold_pressure: np.ndarray | None = None
    hold_state: np.ndarray | None = None


@dataclass(frozen=True)
class NodeHistory:
    """One contact node's FE history, the drive's input.

    Attributes
    ----------
    fn : ndarray, shape (T_full,)
        The node's normal stress at every FE step, MPa.
    u : ndarray, shape (T_full, 2)
        Its tangential displacement (plate relative to the node), mm.
    idx : ndarray of int, shape (T,)
        The kept steps.
    ft : ndarray, shape (T_full, 2), optional
        Its friction stress at every FE step (MPa, the sign of ``ft_meso``): the target of
        the steps in ``rigid``.
    rigid : ndarray of bool, shape (T_full,), optional
        The FE steps to drive by ``ft`` (the interface rigid for the FE there); None (or
        ``ft`` None): every step displacement-driven.
    """

    fn: np.ndarray
    u: np.ndarray
    idx: np.ndarray
    ft: np.ndarray | None = None
    rigid: np.ndarray | None = None


def _snapshot(res, shape):
    p = np.asarray(res.pressure, dtype=np.float32).reshape(shape)
    c = p > 0
    st = np.where(c, np.where(np.asarray(res.stick).reshape(shape), 1, 2), 0).astype(np.int8)
    return p, st


@dataclass(frozen=True)
class _Targets:
    """What a drive follows besides ``fn`` and ``u``: the FE's ``ft`` (S, 2) at the steps where
    ``traction`` (S,) is True, and the slide's ``scale`` (S,) (None: unscaled)."""

    ft_fe: np.ndarray | None = None
    traction: np.ndarray | None = None
    scale: np.ndarray | None = None

    def upto(self, n: int) -> "_Targets":
        return _Targets(*(None if a is None else a[:n]
                          for a in (self.ft_fe, self.traction, self.scale)))


def _clock(surface, times, clock):
    """``(times, SurfaceClock)`` for a drive in time (a fresh clock per drive), or None."""
    if clock is None:
        return None
    from ..meso.bem.clock import SurfaceClock
    return times, SurfaceClock(surface, clock[1])


def _run(surface, fn, u, tol, keep, progress=None, targets: _Targets = _Targets(),
         clock=None):
    """Drive along ``fn`` (S,), ``u`` (S, 2), and the FE's ``ft`` at the traction steps of
    ``targets``; snapshots at the step positions ``keep``; ``progress(done, S)`` after every
    step.  With ``targets.scale`` (S,) a displacement step slides the grid by
    ``scale_i (u_i - u_{i-1})`` and ``u_meso`` advances by the grid's slide over ``scale_i``.
    With ``clock = (times (S,), SurfaceClock)`` every step is a step in time
    (:class:`~meso_macro.meso.bem.clock.SurfaceClock`, reset at each fresh contact).
    Returns ``ft, sr, gap, snaps, u_meso, capped``."""
    from ..meso import bem
    from ..meso.bem.history import step_cut
    from ..meso.bem.traction import step_traction

    S = fn.size
    ft_fe, scale = targets.ft_fe, targets.scale
    times, clock = (None, None) if clock is None else clock
    traction = np.zeros(S, bool) if targets.traction is None \
        else np.asarray(targets.traction, bool)
    ft, sr, gap = np.zeros((S, 2)), np.zeros(S), np.zeros(S)
    u_meso, capped = np.array(u, dtype=float), np.zeros(S, bool)
    shape = surface.heights.shape
    snaps = {}
    state, origin = None, None
    zero = (np.zeros(shape, np.float32), np.zeros(shape, np.int8))
    for i in range(S):
        if fn[i] <= 0.0:
            state, origin = None, None
            if i in keep:
                snaps[i] = zero
            continue
        fresh = state is None
        if fresh:
            state, origin = bem.initial_state(surface), u[i].copy()
            last, offset = (float(fn[i]), np.zeros(2)), np.zeros(2)
            if clock is not None:
                clock.reset()
        if traction[i]:
            t = step_traction(surface, state, last, float(fn[i]), ft_fe[i], tol)
            res, state, s, capped[i] = t.result, t.state, t.s, t.capped
            offset = s - (u[i] - origin)
        else:
            if scale is None:
                s = u[i] - origin + offset
            else:
                s = last[1] + (0.0 if fresh else scale[i]) * (u[i] - u[i - 1])
            if clock is None:
                res, state = step_cut(surface, state, last, (float(fn[i]), s), tol)
            else:
                dt = 0.0 if fresh else float(times[i] - times[i - 1])
                res, state = clock.step(state, float(fn[i]), s, dt, tol,
                                        scale=1.0 if scale is None else float(scale[i]))
        if scale is None:
            u_meso[i] = origin + s
        else:
            u_meso[i] = (u[i] if fresh else u_meso[i - 1]) + (s - last[1]) / scale[i]
        last = (float(fn[i]), s)
        ft[i] = (res.ftx, res.fty)
        sr[i], gap[i] = res.sr, res.gap_mean
        if i in keep:
            snaps[i] = _snapshot(res, shape)
        if progress is not None:
            progress(i + 1, S)
    return ft, sr, gap, snaps, u_meso, capped


def drive_bem(surface, node: NodeHistory, tol, map_at=None, pick=None, progress=None,
              carry=None, clock=None) -> tuple:
    """Drive the BEM surface by one node's history; record the maps at A, B, C.

    Parameters
    ----------
    surface : meso_macro.meso.bem.BemSurface
    node : NodeHistory
        The node's ``fn``, ``u`` at every FE step, the kept steps and, for a traction drive,
        its ``ft`` and the rigid steps.
    tol : float
        Solver tolerance (``nft.bem.tol``).
    map_at : sequence of 3 int, optional
        Positions among the kept steps of the maps, when known before the drive.
    pick : callable, optional
        ``pick(ft (T, 2)) -> (iA, iB, iC, ...)``: the map positions from the drive's own
        friction stress (characteristic times, carried), used when ``map_at`` is None; the
        positions after the first three (the static peaks after holds) are mapped into
        ``hold_pressure`` and ``hold_state``.
    progress : callable, optional
        ``progress(done, total)`` after every driving step (and again for a repeated drive).
    carry : meso_macro.localization.bem_carry.Carry, optional
        The level ratios of the zero-pixel values over the grid's; None: the grid's values.
    clock : tuple, optional
        ``(time, mat)``: the FE's time at every step (T_full,) s and the surface's
        :class:`~meso_macro.meso.kernel_time.TimeMaterial` (rate effects on): the drive in
        time (Notes); None: the elastic, rate-free drive.

    Returns
    -------
    drive : BemDrive
        ``pressure`` and ``state`` (3, ny, nx) at the map steps; ``traction``, ``u_meso``,
        ``capped`` (and with ``carry`` the ratios) at the kept steps.
    map_at : tuple of int
        The three positions among the kept steps.

    Notes
    -----
    The driving steps are :func:`~meso_macro.localization.history.node_steps` (the kept steps
    and both sides of every contact change).  With ``map_at`` unknown, every kept step is
    snapshotted if ``T ny nx`` float32 + int8 fit in :data:`SNAPSHOT_BYTES`, else the drive is
    repeated up to C with the three snapshots (the solver is deterministic: the same steps
    give the same states).  A step in ``node.rigid`` (and in contact) finds the slide whose
    mean traction is the node's ``ft`` (:func:`~meso_macro.meso.bem.traction.step_traction`);
    a displacement step after it moves the flat by the node's increment of ``u`` from there.

    Carried (docs/model.md §6.8): with ``r_ft``, ``r_sr``, ``r_u`` the carry's factors at each
    driving step's ``fn`` the drive reports ``r_ft ft_h`` and ``r_sr Sr_h`` of the grid's
    ``ft_h``, ``Sr_h``, and a displacement step slides the grid by ``r_u`` times the node's
    increment of ``u``, so that a monotone drive at a level reproduces the NFT's carried
    curve, its initial slope ``kt`` and its plateau (the protocols' carry,
    :mod:`meso_macro.stages._bem_protocols`).  A traction step drives the grid to
    ``ft / r_ft``, so that its reported ``ft`` is the node's again (and its capacity
    ``r_ft tau Sr_h``).  The pressure and stick maps and the gap are the grid's.

    In time (``clock``, docs/model.md §8.10) each driving step has its FE time: the normal
    step of the moment carries the Prony fields over its ``Δt`` (one elastic solve per
    ``fn`` without them) and the tangential increment runs on its contact set, Tresca's or
    every point a rate-and-state junction at its own slip rate and age; a fresh contact
    starts at rest, its junctions fresh.  Traction steps are not driven in time: a node with
    rigid steps raises InputError.
    """
    steps, pos = node_steps(node.fn, node.idx)
    fn, u = node.fn[steps], np.asarray(node.u[steps], dtype=float)
    r_ft = r_sr = r_u = None
    if carry is not None:
        r_ft, r_sr = carry.at(fn)
        r_u = carry.slide_at(fn)
    trac = ftf = None
    if node.ft is not None and node.rigid is not None:
        ftf = np.asarray(node.ft, dtype=float)[steps]
        if r_ft is not None:
            ftf = ftf / r_ft[:, None]
        trac = np.asarray(node.rigid, bool)[steps] & (fn > 0.0)
    ny, nx = surface.heights.shape
    if map_at is not None:
        keep = {int(pos[i]) for i in map_at}
    elif node.idx.size * ny * nx * 5 <= SNAPSHOT_BYTES:
        keep = {int(p) for p in pos}
    else:
        keep = set()
    targets = _Targets(ftf, trac, r_u)
    timed = None
    if clock is not None:
        if trac is not None and trac.any():
            from ..errors import InputError
            raise InputError(f"{int(trac.sum())} steps where the interface is rigid for the FE "
                             "would be driven by the node's traction, which the drive in time "
                             "does not do; localize a node off the rigid zone, or without rate "
                             "effects", key="localize.points")
        timed = np.asarray(clock[0], float)[steps]
    ft, sr, gap, snaps, u_meso, capped = _run(surface, fn, u, tol, keep, progress, targets,
                                              _clock(surface, timed, clock))
    if r_ft is not None:
        ft, sr = ft * r_ft[:, None], sr * r_sr
        r_ft, r_sr, r_u = r_ft[pos], r_sr[pos], r_u[pos]
    ft, sr, gap, u_meso, capped = ft[pos], sr[pos], gap[pos], u_meso[pos], capped[pos]
    traction = np.zeros(pos.size, bool) if trac is None else trac[pos]
    if map_at is None:
        map_at = tuple(int(i) for i in pick(ft))
    at = [int(pos[i]) for i in map_at]
    if not all(a in snaps for a in at):
        last = max(at) + 1
        _, _, _, snaps, _, _ = _run(surface, fn[:last], u[:last], tol, set(at), progress,
                                    targets.upto(last), _clock(surface, timed, clock))
    p = np.stack([snaps[a][0] for a in at])
    st = np.stack([snaps[a][1] for a in at])
    run = BemDrive(ft, sr, gap, p[:3], st[:3], traction, u_meso, capped, r_ft, r_sr, r_u)
    if len(at) > 3:
        run.hold_pressure, run.hold_state = p[3:], st[3:]
    return run, tuple(map_at[:3])
