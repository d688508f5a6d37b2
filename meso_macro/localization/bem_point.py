"""Point localization on the boundary-element surface (docs/model.md §5, §6).

One contact node's FE history ``fn(t)``, ``u(t)`` (2-D) drives the whole BEM surface through
the incremental Tresca solver (:func:`meso_macro.meso.bem.step`): each step starts from the
last one's tangential state, stuck points follow the flat, slipped points keep their slip, and
the contact area follows ``fn(t)``.  Where the node is out of contact (``fn <= 0``) the
surface is unloaded and its tangential memory cleared; when it touches again the slide is
counted from where the flat is then (the same rule as GW's kernel, whose freshly touching
asperities start unloaded).  An increment whose solve fails is split into halves (linear in
fn and the slide) up to :data:`meso_macro.meso.bem.history.MAX_CUTS` times before the failure
is raised (:func:`meso_macro.meso.bem.history.step_cut`).  Pure functions of arrays:
:mod:`meso_macro.stages.localize` reads and writes.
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
    """

    ft: np.ndarray
    sr: np.ndarray
    gap: np.ndarray
    pressure: np.ndarray | None = None
    state: np.ndarray | None = None


def _snapshot(res, shape):
    p = np.asarray(res.pressure, dtype=np.float32).reshape(shape)
    c = p > 0
    st = np.where(c, np.where(np.asarray(res.stick).reshape(shape), 1, 2), 0).astype(np.int8)
    return p, st


def _run(surface, fn, u, tol, keep, progress=None):
    """Drive along ``fn`` (S,), ``u`` (S, 2); snapshots at the step positions ``keep``;
    ``progress(done, S)`` after every step."""
    from ..meso import bem
    from ..meso.bem.history import step_cut

    S = fn.size
    ft, sr, gap = np.zeros((S, 2)), np.zeros(S), np.zeros(S)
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
        if state is None:
            state, origin = bem.initial_state(surface), u[i].copy()
            last = (float(fn[i]), np.zeros(2))
        target = (float(fn[i]), u[i] - origin)
        res, state = step_cut(surface, state, last, target, tol)
        last = target
        ft[i] = (res.ftx, res.fty)
        sr[i], gap[i] = res.sr, res.gap_mean
        if i in keep:
            snaps[i] = _snapshot(res, shape)
        if progress is not None:
            progress(i + 1, S)
    return ft, sr, gap, snaps


def drive_bem(surface, fn_full, u_full, idx, tol, map_at=None, pick=None,
              progress=None) -> tuple:
    """Drive the BEM surface by one node's history; record the maps at A, B, C.

    Parameters
    ----------
    surface : meso_macro.meso.bem.BemSurface
    fn_full : ndarray, shape (T_full,)
        The node's normal stress at every FE step, MPa.
    u_full : ndarray, shape (T_full, 2)
        Its tangential displacement (plate relative to the node), mm.
    idx : ndarray of int, shape (T,)
        The kept steps.
    tol : float
        Solver tolerance (``nft.bem.tol``).
    map_at : sequence of 3 int, optional
        Positions among the kept steps of the maps, when known before the drive.
    pick : callable, optional
        ``pick(ft (T, 2)) -> (iA, iB, iC)``: the map positions from the drive's own friction
        stress (characteristic times), used when ``map_at`` is None.
    progress : callable, optional
        ``progress(done, total)`` after every driving step (and again for a repeated drive).

    Returns
    -------
    drive : BemDrive
        ``pressure`` and ``state`` (3, ny, nx) at the map steps.
    map_at : tuple of int
        The three positions among the kept steps.

    Notes
    -----
    The driving steps are :func:`~meso_macro.localization.history.node_steps` (the kept steps
    and both sides of every contact change).  With ``map_at`` unknown, every kept step is
    snapshotted if ``T ny nx`` float32 + int8 fit in :data:`SNAPSHOT_BYTES`, else the drive is
    repeated up to C with the three snapshots (the solver is deterministic: the same steps
    give the same states).
    """
    steps, pos = node_steps(fn_full, idx)
    fn, u = fn_full[steps], np.asarray(u_full[steps], dtype=float)
    ny, nx = surface.heights.shape
    if map_at is not None:
        keep = {int(pos[i]) for i in map_at}
    elif idx.size * ny * nx * 5 <= SNAPSHOT_BYTES:
        keep = {int(p) for p in pos}
    else:
        keep = set()
    ft, sr, gap, snaps = _run(surface, fn, u, tol, keep, progress)
    ft, sr, gap = ft[pos], sr[pos], gap[pos]
    if map_at is None:
        map_at = tuple(int(i) for i in pick(ft))
    at = [int(pos[i]) for i in map_at]
    if not all(a in snaps for a in at):
        last = max(at) + 1
        _, _, _, snaps = _run(surface, fn[:last], u[:last], tol, set(at), progress)
    p = np.stack([snaps[a][0] for a in at])
    st = np.stack([snaps[a][1] for a in at])
    return BemDrive(ft, sr, gap, p, st), tuple(map_at)
