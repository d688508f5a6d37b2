"""One contact node's history: characteristic times, loop closure and driving steps.

Pure functions of arrays (no I/O); :mod:`meso_macro.stages.localize` reads the FE artifact and
writes the results.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: Tolerance for "steady": |ft(t)| within this fraction of its final value from then on.
STEADY_TOL = 0.02


def nearest_node(hist, xy, name):
    """Index ``j`` into the contact candidates nearest to ``xy`` (mm) and its distance.

    Raises
    ------
    InputError
        If the node nearest to the point is never in contact (the point lies outside the
        contact zone of the whole history).
    """
    cn = hist["contact_nodes"]
    pos = hist["nodes"][cn, :2]
    dist = np.hypot(pos[:, 0] - xy[0], pos[:, 1] - xy[1])
    in_contact = np.any(hist["fn"] > 0.0, axis=0)
    j = int(np.argmin(dist))
    if not in_contact[j]:
        reach = float(np.max(np.hypot(pos[in_contact, 0], pos[in_contact, 1]))) \
            if in_contact.any() else 0.0
        raise InputError(
            f"point {name} = ({xy[0]:g}, {xy[1]:g}) mm is outside the contact zone (nearest "
            f"contact node never touches; contact reaches r = {reach:.3g} mm)",
            key=f"localize.points.{name}")
    return j, float(dist[j])


def characteristic_times(time, plate_x, ft_mag):
    """Indices of the characteristic times A, B, C from one node's history.

    Parameters
    ----------
    time, plate_x : ndarray, shape (T,)
    ft_mag : ndarray, shape (T,)
        Magnitude of the node's (mesoscale) friction stress, MPa.

    Returns
    -------
    (iA, iB, iC) : tuple of int
    steady : bool
        Whether steady sliding was reached before the end of the history.

    Notes
    -----
    A: end of pressing, the last step with the plate at rest (``plate_x = 0``).
    Steady sliding starts at ``i_ss``, the first step after which ``|ft|`` stays within
    ``STEADY_TOL`` of its final value.  B, the stick-slip transient: the first step after A at
    which ``|ft|`` reaches half its final value (the middle of the stick-to-slip rise).
    C: half-way between ``i_ss`` and the last step (well inside steady sliding; the last step
    if steady sliding is never reached).
    """
    T = time.size
    at_rest = np.flatnonzero(np.abs(plate_x) <= 1e-12 * max(1.0, np.abs(plate_x).max()))
    iA = int(at_rest[-1]) if at_rest.size else 0
    final = ft_mag[-1]
    off = np.abs(ft_mag - final) > STEADY_TOL * max(final, 1e-300)
    off[: iA + 1] = True
    bad = np.flatnonzero(off)
    i_ss = int(bad[-1]) + 1 if bad.size else iA + 1
    steady = i_ss < T - 1
    rise = np.flatnonzero(ft_mag[iA + 1:] >= 0.5 * final)
    iB = iA + 1 + int(rise[0]) if rise.size else min(iA + 1, T - 1)
    iC = (i_ss + T - 1) // 2 if steady else T - 1
    iB = min(max(iB, iA), iC)
    return (iA, iB, iC), steady


def closure(ft_meso, ft_macro, i_from):
    """Loop-closure errors between the meso and macro friction stresses at one node.

    Returns
    -------
    steady : float
        ``mean |ft_meso - ft_macro| / mean |ft_macro|`` over steps ``i_from ..`` (steady
        sliding).
    history : float
        ``||ft_meso - ft_macro||_2 / ||ft_macro||_2`` over the whole history.

    Notes
    -----
    Where the macro friction stress vanishes over the window (a frictionless scene, or a node
    that lost contact before steady sliding) the ratio is 0/0 if the meso stress vanishes too:
    the two agree exactly and the error is 0; if only the macro stress vanishes it is ``inf``.
    Never NaN.
    """
    def ratio(num, den):
        if den > 0:
            return float(num / den)
        return 0.0 if num == 0 else float("inf")

    diff = np.linalg.norm(ft_meso - ft_macro, axis=1)
    mag = np.linalg.norm(ft_macro, axis=1)
    s = ratio(diff[i_from:].mean(), mag[i_from:].mean())
    h = ratio(np.sqrt((diff ** 2).sum()), np.sqrt((mag ** 2).sum()))
    return s, h


def node_steps(fn_full, idx):
    """The FE steps to drive one node with: the kept steps ``idx`` plus its contact changes.

    Parameters
    ----------
    fn_full : ndarray, shape (T_full,)
        The node's normal stress at every FE step.
    idx : ndarray of int, shape (T,)
        The sub-sampled steps (``localize.subsample``), sorted.

    Returns
    -------
    steps : ndarray of int
        Sorted union of ``idx`` and, at every change of the node's contact status, the steps
        on both sides of it.
    pos : ndarray of int, shape (T,)
        Where each of ``idx`` sits in ``steps``.

    Notes
    -----
    Sub-sampling across contact onset would otherwise apply the displacement a node made
    while still out of contact as slip of the freshly touching asperities (a spurious friction
    stress near the contact edge).  Keeping both sides of each change makes the driven history
    see contact start (and end) where the FE saw it.
    """
    touching = fn_full > 0.0
    change = np.flatnonzero(touching[1:] != touching[:-1])
    steps = np.unique(np.r_[idx, change, change + 1])
    return steps, np.searchsorted(steps, idx)


def drive_node(surface, params, fn_full, u_full, idx):
    """Drive the whole surface by one node's FE history (the paper's point localization).

    Parameters
    ----------
    surface : meso_macro.meso.surface.Surface
    params : meso_macro.meso.asperities.AsperityParams
    fn_full : ndarray, shape (T_full,)
        The node's normal stress at every FE step, MPa.
    u_full : ndarray, shape (T_full, 2)
        Its tangential displacement (plate relative to the node), mm.
    idx : ndarray of int, shape (T,)
        The kept steps.

    Returns
    -------
    ft, sr, d : ndarray, shapes (T, 2), (T,), (T,)
        As :func:`meso_macro.meso.kernel.drive` returns them: mesoscale friction stress
        (MPa), real contact ratio, flat position (mm) at the kept steps.

    Notes
    -----
    One ``d_t`` for the whole surface solves ``fn(d_t) = fn_t`` at the steps of
    :func:`node_steps`; :func:`meso_macro.meso.kernel.drive` applies ``Δu`` to every asperity.
    """
    from ..meso.kernel import drive, new_state

    steps, pos = node_steps(fn_full, idx)
    q = new_state(surface.z.size)
    ft, sr, d = drive(q, surface.z, fn_full[steps], u_full[steps], params)
    return ft[pos], sr[pos], d[pos]


#: Fraction of the sliding distance at its end over which ``field/closure`` is measured.
CLOSURE_WINDOW = 0.2


def window_start(plate_x, frac=CLOSURE_WINDOW) -> int:
    """First step of the last ``frac`` of the sliding distance (``plate_x ≥ (1 − frac) X``)."""
    px = np.asarray(plate_x, dtype=np.float64)
    return int(np.argmax(px >= (1.0 - frac) * px[-1])) if px[-1] > 0 else px.size - 1
