"""One contact node's history driven in time on GW's asperities (point mode, rate effects on).

When the NFT has rate effects (Prony terms ``material.viscoelastic`` or ``material.junction:
rate_state``, :func:`meso_macro.meso.kernel_time.rate_on`), the point localization drives the
surface with the node's ``fn(t)``, ``u(t)`` *and the FE's clock* ``time(t)`` through
:func:`meso_macro.meso.kernel_time.drive` (docs/model.md §5, §8.8): the junctions age in a
hold and the contact area creeps, so the localized friction stress has the static peak after
a hold that the FE's law has.  Without rate effects the stage keeps
:func:`meso_macro.localization.history.drive_node` (the elastic kernel, untouched).

Pure functions of arrays (no I/O); :mod:`meso_macro.stages.localize` reads and writes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..meso.kernel_time import TimeMaterial, drive, new_state
from .history import node_steps

#: An asperity slips in a step when its tangential force grows by less than this fraction
#: of its relaxed elastic increment ``8 G* a_i |Δu|`` (:func:`slip_state`).
SLIP_FRACTION = 0.5


@dataclass(frozen=True)
class TimeRun:
    """A node's drive in time at the kept steps.

    Attributes
    ----------
    ft : (T, 2) MPa    sr : (T,)    d : (T,) mm
    """

    ft: np.ndarray
    sr: np.ndarray
    d: np.ndarray


def drive_node_time(surface, params, mat: TimeMaterial, fn_full, u_full, time_full, idx):
    """Drive the whole surface in time by one node's FE history.

    Parameters
    ----------
    surface : meso_macro.meso.surface.Surface
    params : meso_macro.meso.asperities.AsperityParams
    mat : TimeMaterial
    fn_full : ndarray, shape (T_full,)
        The node's normal stress at every FE step, MPa.
    u_full : ndarray, shape (T_full, 2)
        Its tangential displacement, mm.
    time_full : ndarray, shape (T_full,)
        The FE's time of every step, s (fem.h5 ``time``: the pressing phase's pseudo-time,
        then the real time of sliding and holds).
    idx : ndarray of int, shape (T,)
        The kept steps.

    Returns
    -------
    TimeRun
        ``ft``, ``sr``, ``d`` at the kept steps.

    Notes
    -----
    The steps driven are :func:`meso_macro.localization.history.node_steps` (the kept steps
    and both sides of every contact change), each with its FE time, from a state at rest
    (:func:`meso_macro.meso.kernel_time.new_state`); the first step is instantaneous.  One
    flat position per step solves the viscoelastic ``fn(d) = fn_t``.  With neither Prony
    terms nor a rate-and-state junction :func:`~meso_macro.meso.kernel_time.drive` is the
    elastic kernel bit for bit.
    """
    steps, pos = node_steps(fn_full, idx)
    st = new_state(surface.z.size, mat)
    ft, sr, d = drive(st, surface.z, fn_full[steps], u_full[steps], time_full[steps], params,
                      mat)
    return TimeRun(ft[pos], sr[pos], d[pos])


def slip_state(q_before, q_after, du, delta, params) -> np.ndarray:
    """(N,) int8: 0 open, 1 stick, 2 slip of every asperity over one step.

    Parameters
    ----------
    q_before, q_after : ndarray, shape (N, 2)
        Tangential forces before and after the step, N.
    du : array_like, shape (2,)
        The step's displacement increment, mm.
    delta : ndarray, shape (N,)
        Indentations after the step, mm (``<= 0``: open).
    params : AsperityParams

    Notes
    -----
    A sticking asperity's force grows by its elastic increment ``k_e |Δu|`` with
    ``k_e ≥ k_i = 8 G* √(β_i δ_i)`` (the relaxed Mindlin stiffness; the glassy one is
    larger), a sliding one's by nothing: the asperity slips when
    ``|q_after - q_before| < SLIP_FRACTION k_i |Δu|``.  A step without displacement (a hold)
    leaves every closed asperity sticking.
    """
    delta = np.asarray(delta, float)
    state = np.where(delta > 0.0, 1, 0).astype(np.int8)
    step = float(np.hypot(*np.asarray(du, float)))
    if step == 0.0:
        return state
    beta = params.beta if params.betas is None else params.betas
    k = 8.0 * params.G_star * np.sqrt(np.maximum(beta * delta, 0.0))
    grew = np.linalg.norm(np.asarray(q_after) - np.asarray(q_before), axis=1)
    state[(delta > 0.0) & (grew < SLIP_FRACTION * k * step)] = 2
    return state


def map_states(surface, params, mat: TimeMaterial, fn_full, u_full, time_full, idx, at):
    """(M, N) int8 stick/slip states and (M, N) indentations at the kept steps ``at`` (M,).

    Notes
    -----
    The drive of :func:`drive_node_time` again, split at each map step: up to the step
    before, then the step alone, its states from :func:`slip_state` (the split only restarts
    the normal solve's warm start, within its tolerance).
    """
    steps, pos = node_steps(fn_full, idx)
    st = new_state(surface.z.size, mat)
    fn, u, tm = fn_full[steps], u_full[steps], time_full[steps]
    at = [int(pos[a]) for a in at]
    states = np.zeros((len(at), surface.z.size), dtype=np.int8)
    deltas = np.zeros((len(at), surface.z.size))
    done = 0
    for i in sorted(set(at)):
        if i > done:
            drive(st, surface.z, fn[done:i], u[done:i], tm[done:i], params, mat)
        q0, u0 = st.q.copy(), st.u.copy()
        _, _, d = drive(st, surface.z, fn[i:i + 1], u[i:i + 1], tm[i:i + 1], params, mat)
        done = i + 1
        delta = surface.z - float(d[0])
        s = slip_state(q0, st.q, u[i] - u0, delta, params)
        for m in (m for m, a in enumerate(at) if a == i):
            states[m], deltas[m] = s, delta
    return states, np.maximum(deltas, 0.0)


def hold_peaks(phase, ft_mag) -> np.ndarray:
    """(H,) the kept step of the static peak after each hold: the largest ``|ft|`` over the
    sliding phase that follows each run of hold steps (``phase`` 2; fem.h5 ``phase`` at the
    kept steps: 0 press, 1 slide, 2 hold)."""
    phase = np.asarray(phase)
    ends = np.flatnonzero((phase[:-1] == 2) & (phase[1:] != 2))
    out = []
    for e in ends:
        nxt = np.flatnonzero(phase[e + 1:] == 2)
        stop = e + 1 + (int(nxt[0]) if nxt.size else phase.size - e - 1)
        out.append(e + 1 + int(np.argmax(ft_mag[e + 1:stop])))
    return np.asarray(out, dtype=np.int64)


def steady_before_holds(phase, ft_mag) -> float:
    """``|ft|`` at the last step of the first sliding phase (steady sliding before the first
    hold; the last step if there is no hold)."""
    phase = np.asarray(phase)
    hold = np.flatnonzero(phase == 2)
    return float(ft_mag[int(hold[0]) - 1] if hold.size else ft_mag[-1])
