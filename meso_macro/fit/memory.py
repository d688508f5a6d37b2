"""The law's memory form (``fit.memory``): the fitted skeleton carried by slip elements.

``none`` keeps the paper's single subloading surface (``auto`` is resolved by the fit
stage, :func:`meso_macro.stages.fit.resolve_memory`: ``asperity`` for a GW NFT, ``curve``
for a BEM NFT).  ``asperity``
(:mod:`meso_macro.friction.asperity`, docs/model.md §7) carries the law by height groups of the
GW surface identified from the NFT's curves (:mod:`meso_macro.fit.asperity_fit`): their
capacities and stiffnesses follow the asperities' laws as ``fn`` changes.  ``iwan``
(:mod:`meso_macro.friction.iwan`, docs/model.md §7) takes the fitted law's monotone curve at each
level, ``T(fn_l) R(u)`` with ``αt(fn_l)`` and ``r``, as the skeleton and discretises it into
``M`` parallel elastic–perfectly-plastic elements (fractions ``w_l, f_l``), which gives the
law the Masing memory and the turning of the mesoscale's asperities.  ``curve`` is the same
element law (``make_law(memory="iwan")``) with the skeleton taken from the NFT's own mean
curve at each level and light level (:func:`meso_macro.friction.iwan.curve_fractions`): the
plastic part of the curve is the mesoscale's, not the fitted ``λ(R)/r`` shared by the levels,
and the initial stiffness is the NFT's ``kt`` (:func:`use_kt`).
The curves and residuals of the fit are recomputed with the element law.
"""

from __future__ import annotations

import numpy as np

from ..friction.iwan import N_ELEMENTS, curve_fractions, fractions
from ..friction.laws import make_law
from .asperity_fit import identify_heights
from .identify import macro_curves

#: The memory forms ``fit.memory`` accepts.
MEMORIES = ("asperity", "curve", "iwan", "none")


def memory_params(params: dict, fn, m: int = N_ELEMENTS) -> dict:
    """The ``make_law`` keywords adding the element form to the fitted ``params``.

    Parameters
    ----------
    params : dict
        The fitted law (no memory).
    fn : (L,) levels, MPa.
    m : int
        Elements.

    Returns
    -------
    dict
        ``memory="iwan"``, ``fn_levels`` (L), ``w_levels``, ``f_levels`` (L, m) as lists.
    """
    law = make_law("subloading", **params)
    fn = np.asarray(fn, dtype=np.float64)
    T, at = law.parameters.strength(fn), law.parameters.stiffness_at(fn)
    wf = [fractions(float(t), float(a), float(params["r"]), params.get("evolution", "cot"), m)
          for t, a in zip(T, at)]
    return {"memory": "iwan", "fn_levels": [float(x) for x in fn],
            "w_levels": [w.tolist() for w, _ in wf], "f_levels": [f.tolist() for _, f in wf]}


def curve_params(res, m: int = N_ELEMENTS) -> dict:
    """The ``make_law`` keywords of ``memory="curve"`` for the fit ``res``: the element law
    with the skeleton of each level from its NFT mean curve.

    Parameters
    ----------
    res : FitResult
        Its law (``params``: ``T``, ``αt`` at the knots, ``r``), ``u`` (M_u,), ``ft_meso``
        (L, M_u) and the ``light`` levels' ``ft`` (Ll, M_u), in the order of the knots.
    m : int
        Elements.

    Returns
    -------
    dict
        ``memory="iwan"``, ``fn_levels`` (Ll + L), ``w_levels``, ``f_levels`` (Ll + L, m)
        (:func:`meso_macro.friction.iwan.curve_fractions`).
    """
    p = {k: v for k, v in res.params.items()
         if k not in ("memory", "w_levels", "f_levels", "turn_levels")}
    fn = np.asarray(p.get("fn_levels", res.fn), dtype=np.float64)
    curves = np.asarray(res.ft_meso, dtype=np.float64)
    if res.light is not None and fn.size == res.light["ft"].shape[0] + curves.shape[0]:
        curves = np.vstack([res.light["ft"], curves])
    if curves.shape[0] != fn.size:
        raise ValueError(f"memory curve needs one NFT curve per knot: {curves.shape[0]} curves, "
                         f"{fn.size} knots")
    law = make_law("subloading", **p)
    T, at = law.parameters.strength(fn), law.parameters.stiffness_at(fn)
    wf = [curve_fractions(res.u, c, float(t), float(a), float(p["r"]),
                          p.get("evolution", "cot"), m) for t, a, c in zip(T, at, curves)]
    return {"memory": "iwan", "fn_levels": [float(x) for x in fn],
            "w_levels": [w.tolist() for w, _ in wf], "f_levels": [f.tolist() for _, f in wf]}


def use_kt(res):
    """``αt(fn)`` of the kt form set to the NFT's ``kt`` itself (in series with ``k_max``) at
    every level and light level, in place: the initial stiffness of ``memory: curve`` is the
    mesoscale's (docs/model.md §7), not the subloading fit's ``αt = c kt``, whose ``c``
    compensates the shape of one ``λ(R)/r`` for all levels.  The constant form is kept."""
    if res.stiffness != "kt":
        return
    res.alpha_t_levels = np.asarray(res.kt, dtype=np.float64).copy()
    res.alpha_t_scale = 1.0
    if res.light is not None:
        res.light = res.light | {"alpha_t": np.asarray(res.light["kt"], np.float64).copy()}
    law = make_law("subloading", **{k: v for k, v in res.params.items()
                                    if k not in ("memory", "w_levels", "f_levels",
                                                 "turn_levels")})
    res.alpha_t = float(law.parameters.stiffness_at(res.fn_ref))


def asperity_params(res, meso: dict) -> dict:
    """The ``make_law`` keywords of ``memory="asperity"`` for the fit ``res``.

    Parameters
    ----------
    res : FitResult
        Its ``fn`` (L,), ``u`` (M_u,) and ``ft_meso`` (L, M_u) (the NFT's mean curves), and
        its ``light`` levels (``fn``, ``ft``, ``d``, ``kt``), prepended to the levels: the
        groups are identified on both and the tables ``e``, ``kt`` have both as knots.
    meso : dict
        ``d`` (L,) mm the flat's mean position per level, ``z_top`` mm the highest asperity,
        ``gamma`` mm^½ (``πτ sqrt(β)/(8G*)``), ``fit_gamma`` (tip radii that differ: ``γ``
        from the curves).

    Returns
    -------
    dict
        ``memory``, ``fn_levels``, ``e_levels``, ``kt_levels`` (L, the NFT's ``kt``),
        ``h_elements``, ``c_elements`` (M),
        ``gamma`` (:func:`meso_macro.fit.asperity_fit.identify_heights`).
    """
    fn, ft, d, kt = res.fn, res.ft_meso, np.asarray(meso["d"], np.float64), res.kt
    if res.light is not None:
        lt = res.light
        fn, ft, d, kt = (np.r_[lt["fn"], fn], np.vstack([lt["ft"], ft]), np.r_[lt["d"], d],
                         np.r_[lt["kt"], kt])
    e, h, C, _, gamma = identify_heights(fn, res.u, ft, d, meso["z_top"], meso["gamma"],
                                         fit_gamma=meso.get("fit_gamma", False))
    return {"memory": "asperity", "fn_levels": [float(x) for x in fn],
            "e_levels": e.tolist(), "kt_levels": [float(x) for x in kt],
            "h_elements": h.tolist(), "c_elements": C.tolist(),
            "gamma": gamma}


#: Bounds of the turning factor ``φ`` the fit searches (docs/model.md §7).
TURN_MAX = 0.9
#: Tolerance of the search on ``φ``.
TURN_TOL = 1e-4


def turn_rms(params: dict, phi: float, fn: float, u, ft, substeps: int) -> float:
    """RMS of ``|ft_macro − ft|`` along one level's ``turn_90`` with the turning factor
    ``phi`` at every knot (the level sits at a knot, so ``φ(fn) = phi`` there), MPa.

    ``u`` (T, 2) mm, ``ft`` (T, 2) MPa the mesoscale's curve at the constant ``fn``."""
    from .protocols import macro_along

    p = params | {"turn_levels": [float(phi)] * len(params["fn_levels"])}
    T = np.asarray(u).shape[0]
    mac = macro_along(p, np.full((1, T), float(fn)), u, substeps)[0]
    return float(np.sqrt(np.mean(np.sum((mac - np.asarray(ft)) ** 2, axis=1))))


def turn_factors(params: dict, fn, turn, substeps: int) -> list:
    """The turning factors ``φ`` (one per knot of ``params["fn_levels"]``) of the element law
    ``params`` identified from the mesoscale's ``turn_90`` (docs/model.md §7).

    Parameters
    ----------
    params : dict
        The element law (``memory="iwan"``, knots ``fn_levels`` ⊇ ``fn``).
    fn : (L,) MPa, the NFT's levels (knots of ``params`` too).
    turn : mapping
        nft.h5 ``protocols/turn_90``: ``fn`` (L, T), ``u`` (T, 2), ``ft_mean`` (L, T, 2).
    substeps : int

    Returns
    -------
    list of float
        Per knot: at an NFT level the ``φ ∈ [0, TURN_MAX]`` minimising the level's
        :func:`turn_rms` (bounded Brent to :data:`TURN_TOL`); at a light level (below the
        NFT's, no protocol) the lowest level's.
    """
    from scipy.optimize import minimize_scalar

    u = np.asarray(turn["u"][()], np.float64)
    ft = np.asarray(turn["ft_mean"][()], np.float64)
    fnh = np.asarray(turn["fn"][()], np.float64)
    fn = np.asarray(fn, np.float64)
    phi = []
    for l in range(fn.size):
        sol = minimize_scalar(lambda x: turn_rms(params, x, fnh[l, 0], u, ft[l], substeps),
                              bounds=(0.0, TURN_MAX), method="bounded",
                              options={"xatol": TURN_TOL})
        phi.append(float(sol.x))
    knots = np.asarray(params["fn_levels"], np.float64)
    at = np.clip(np.searchsorted(fn, knots), 0, fn.size - 1)
    return [phi[i] for i in at]


def apply_memory(res, memory: str, m: int = N_ELEMENTS, meso: dict | None = None,
                 protocols=None):
    """Give the :class:`~meso_macro.fit.identify.FitResult` ``res`` the memory ``memory``
    (in place) and recompute its macro curves and residuals; returns ``res``.

    ``meso`` (:func:`asperity_params`) is needed by ``memory="asperity"``.  ``protocols``
    (nft.h5 ``protocols``, optional): with its ``turn_90``, ``memory="curve"`` is the element
    law with the release and the turning factors identified by :func:`turn_factors`
    (``turn_levels``, docs/model.md §7); without it the plain element law.
    """
    if memory == "none":
        return res
    if memory == "asperity":
        if meso is None:
            raise ValueError("memory asperity needs the NFT's d, z_top and gamma (meso)")
        res.memory_params = asperity_params(res, meso)
    elif memory == "curve":
        use_kt(res)
        res.memory_params = curve_params(res, m)
        if protocols is not None and "turn_90" in protocols:
            res.memory_params["turn_levels"] = turn_factors(res.params, res.fn,
                                                            protocols["turn_90"], res.substeps)
    else:
        res.memory_params = memory_params(res.params, res.params.get("fn_levels", res.fn), m)
    res.ft_macro, _ = macro_curves(res.params, res.fn, res.u, res.substeps)
    res.ft_macro_ref = macro_curves(res.params, [res.fn_ref], res.u, res.substeps)[0][0]
    res.rms = np.sqrt(np.mean((res.ft_macro - res.ft_meso) ** 2, axis=1))
    return res
