"""The time protocols on the BEM surface of a campaign: a viscoelastic rubber, Tresca or
rate-and-state junctions (docs/model.md §8.7, §8.8, docs/protocols.md).

With rate effects (``material.viscoelastic`` or ``material.junction: rate_state``) and
``nft.model: bem`` (or ``auto`` choosing it) the BEM campaign runs GW's time protocols
(:mod:`meso_macro.meso.protocols_time`: ``velocity_step``, ``slide_hold_slide`` and the
steady speeds of ``rate/``) on the campaign grid's surface of the first
``nft.protocol_realizations`` realizations.  Each history presses the surface to ``fn_l`` at
``t = 0`` (glassy) and holds it; with Prony terms the normal step carries their internal
fields over its ``Δt`` (:func:`meso_macro.meso.bem.viscoelastic.step_normal`), without them
one elastic solve serves the history.  The tangential increment runs on the contact of the
moment, on the step's hereditary compliance with Prony terms: Tresca's
(:func:`meso_macro.meso.bem.viscoelastic.slide_hereditary`, ``slide_on`` without them) or,
with ``rate_state``, every contact point a junction at its own slip rate and age
(:func:`meso_macro.meso.bem.rate_state.slide_junction`); the histories are carried by
:class:`meso_macro.meso.bem.clock.SurfaceClock`.  The monotone campaign itself
stays the elastic Tresca solve at the relaxed modulus ``material.E`` (as GW's monotone test,
§8.8).

Carried as the rate-free protocols are (:func:`meso_macro.stages._bem_protocols
.carry_factors`): the grid is driven along ``c u(t)``, its ``ft`` scaled by ``a`` and ``sr``
by ``b``, the factors of the level; a rate-and-state junction's ``D_c`` and ``v0`` are
scaled by ``c`` with it (:func:`drive_time`'s ``scale``).  A part or merge with rate effects exits 2
(:func:`check`).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, NumericalError


def check(cfg: dict, part=None) -> None:
    """Refuse what the BEM in time does not run (InputError, exit 2): a part or merge of a
    BEM campaign (``part`` given) with rate effects (a viscoelastic rubber or a rate-and-state
    junction: its time protocols run in one process)."""
    from ..meso.kernel_time import rate_on

    if part and rate_on(cfg):
        raise InputError("a part of a BEM campaign with rate effects (material.viscoelastic "
                         "or junction rate_state): its time protocols run in one process; "
                         "run mmc nft without --part", key="--part")


def drive_time(bs, mat, fn: float, u, time, tol: float, cap: float, scale: float = 1.0):
    """One time history on the BEM surface ``bs``: ``fn`` held from ``t = 0``.

    Parameters
    ----------
    bs : meso_macro.meso.bem.BemSurface
        The campaign grid's surface (modulus ``E_inf``).
    mat : meso_macro.meso.kernel_time.TimeMaterial
        Its Prony series (None: elastic, one normal solve) and junction (``rate_state``
        None: Tresca's ``bs.tau``).
    fn : float
        MPa.
    u : (T, 2) mm
        The flat's slide at each point (``u[0] = 0`` at ``t = 0``).
    time : (T,) s
        Non-decreasing, ``time[0] = 0``.
    tol : float
        ``nft.bem.tol``.
    cap : float
        The largest slide of one tangential increment, mm: a longer increment of ``u`` slides
        the grid by ``cap`` along it (Notes).  An increment whose solve fails is split into
        halves (the normal solution of the moment kept, :func:`meso_macro.meso.bem.history
        .slide_cut`).
    scale : float
        The carry's ``c`` the slide ``u`` was multiplied by: a rate-and-state junction's
        ``D_c`` and ``v0`` are scaled with it (:meth:`~meso_macro.meso.bem.clock.SurfaceClock
        .step`), so that its strength, a function of ``v/v0`` and ``v0 θ/D_c``, is the one of
        the physical slide.

    Returns
    -------
    ft : (T, 2) MPa    sr : (T,) -

    Raises
    ------
    NumericalError
        A step's solve failed: its index, time and slide named.

    Notes
    -----
    The legs of the time protocols slide millimetres in increments growing to millimetres,
    hundreds of times the distance ``u_max`` over which the surface reaches full sliding.
    Past it the Tresca state does not depend on how far the flat went (every point of the
    contact slides at ``τ`` along the increment), while the solver's error is relative to
    the increment: an increment of 10 mm would meet the tolerance with the points that
    entered the contact still unloaded.  So each increment slides the grid by at most
    ``cap`` (:func:`run`: four of the NFT's increments ``u_max/(n_u − 1)``, times the carry's
    ``c``), in its direction; shorter ones exactly.  With a rate-and-state junction the
    capped slide runs over the share ``cap/|Δu|`` of the step, at the flat's speed, and the
    contact points age over the rest of the step at the slip rate they had
    (:func:`meso_macro.meso.bem.history.slide_cut`): in full sliding, the ageing law
    over the whole slide.
    """
    from ..meso.bem.clock import SurfaceClock
    from ..meso.bem.tangential import initial_state as tangential_initial

    T = len(time)
    ft, sr = np.zeros((T, 2)), np.zeros(T)
    clock, ts = SurfaceClock(bs, mat), tangential_initial(bs)
    s = np.zeros(2)
    for i in range(T):
        dt = float(time[i] - time[i - 1]) if i else 0.0
        du = np.asarray(u[i], float) - (np.asarray(u[i - 1], float) if i else 0.0)
        n = float(np.hypot(du[0], du[1]))
        share = 1.0 if n <= cap else cap / n
        s = s + du * share
        try:
            res, ts = clock.step(ts, float(fn), s, dt, tol, share, scale)
        except NumericalError as e:
            raise NumericalError(f"step {i} of {T} (t = {time[i]:.4g} s, u = "
                                 f"{u[i, 0]:.4g} mm): {e}") from e
        ft[i] = (res.ftx, res.fty)
        sr[i] = res.sr
    return ft, sr


def run(cfg: dict, r, extra: dict, mat, Kp: int, progress=None):
    """The time protocols on the first ``Kp`` realizations of the BEM campaign ``r`` (module
    docstring); ``progress`` called with 3 after each (realization, level).

    Returns
    -------
    protocols : dict
        ``name -> TimeProtocolResult`` of :data:`meso_macro.meso.protocols_time
        .TIME_PROTOCOLS`, ``ft`` (L, Kp, T, 2), ``sr`` (L, Kp, T).
    rates : meso_macro.meso.protocols_time.SteadyRates
    """
    from ..meso.protocols_time import layout
    from ._bem_protocols import _surfaces, carry_factors
    from ._nft_time import velocity

    c = cfg["nft"]
    tol, v = float(c["bem"]["tol"]), velocity(cfg)
    fn = np.asarray(r.fn, float)
    L = fn.size
    out, steady, rates = layout(fn, Kp, v, c["u_max"], c["n_u"], mat)
    f = carry_factors(r, extra)
    for j, bs in enumerate(_surfaces(cfg, extra, range(Kp))):
        for i in range(L):
            a, b, cu = f["a"][i, j], f["b"][i, j], f["c"][i, j]
            try:
                cap = cu * 4.0 * float(c["u_max"]) / (int(c["n_u"]) - 1)
                for res in out.values():
                    ft, sr = drive_time(bs, mat, fn[i], cu * res.u, res.time, tol, cap, cu)
                    res.ft[i, j], res.sr[i, j] = a * ft, b * sr
                ft, _ = drive_time(bs, mat, fn[i], cu * steady.u, steady.time, tol, cap, cu)
            except NumericalError as e:
                raise NumericalError(f"BEM time protocol failed at level {i} (fn = "
                                     f"{fn[i]:g} MPa), realization {j}, {e}") from e
            rates.ft[i, j] = a * ft[steady.ends]
            if progress is not None:
                progress(len(out) + 1)
        del bs
    return out, rates


def on_campaign(cfg: dict, r, extra: dict, levels=None, realizations=None,
                progress=None) -> None:
    """The protocols on the BEM campaign ``r`` of ``cfg``, in place: with ``nft.protocols``
    the history protocols (:func:`meso_macro.stages._bem_protocols.run`) into
    ``r.info["protocols"]``, on its first ``nft.protocol_realizations`` (a part of a later
    realization runs none); with rate effects (a viscoelastic rubber, a rate-and-state
    junction) the time protocols (:func:`run`; a whole campaign only) into
    ``r.info["time"]``."""
    from ..meso.protocols import protocol_count
    from ._bem_protocols import run as run_protocols
    from ._nft_time import time_material

    c = cfg["nft"]
    kp = protocol_count(c)
    mat = time_material(cfg)
    if mat is not None and levels is None:
        ks = list(range(kp)) if realizations is None else [int(k) for k in realizations]
        r.info["time"] = run(cfg, r, extra, mat, len(ks), progress)
    if not c.get("protocols"):
        return
    if realizations is None:
        realizations = list(range(kp))
    elif not all(int(k) < kp for k in realizations):
        return                      # a part beyond the protocols' realizations runs none
    r.info["protocols"] = run_protocols(cfg, r, extra, levels, realizations, progress)
