r"""Height groups of ``memory: asperity`` from the NFT's monotone curves (docs/model.md §7).

At level ``l`` the flat sits at ``d_l`` (the NFT's realization mean) and an asperity of height
``z`` is compressed by ``δ = z − d_l``; it carries ``min(k u, c)`` with ``c = τπβ δ`` and
``k = c/(γ sqrt δ)``, ``γ = πτ sqrt(β)/(8G*)`` (§1.2, its slip onset ``γ sqrt δ``).  A group
``j`` of such asperities at depth ``h_j`` below the highest, ``z_top``, with capacity per
unit compression ``C_j`` therefore adds to the level's monotone curve

    F_l(u) = Σ_j C_j φ_j(l, u),     φ_j = min(sqrt(δ_jl) u/γ, δ_jl),    δ_jl = (e_l − h_j)₊,

``e_l = z_top − d_l``: linear in ``C_j ≥ 0``.  The candidate depths are, per level, ``n``
compressions ``δ = e_l (i/n)²`` (slip onsets evenly spaced up to the highest asperity's); the
``C_j`` solve the non-negative least squares of ``F_l(u_m)`` against the NFT's mean curves over
every level and sliding point, each level relative to its steady stress.  Groups with
``C_j = 0`` are dropped (at most ``L n`` groups remain).  The law rescales the groups'
capacities to the fitted ``T(fn)`` and their stiffnesses to the NFT's ``kt(fn)``
(:mod:`meso_macro.friction.asperity`).

Shapes: ``fn``, ``d``, ``e`` (L,); ``u`` (M_u,); ``ft`` (L, M_u); ``h``, ``C`` (M,).
"""

from __future__ import annotations

import numpy as np

#: Candidate compressions per level.
N_PER_LEVEL = 8
#: Factors of the physical ``γ`` scanned when the tip radii differ (``fit_gamma``).
GAMMA_SCAN = np.geomspace(0.5, 2.0, 25)


def basis(h, e, u, gamma) -> np.ndarray:
    """``φ_j(l, u_m)`` (L, M_u, J) of depths ``h`` (J,), compressions ``e`` (L,), mm."""
    dl = np.maximum(np.asarray(e)[:, None] - np.asarray(h)[None, :], 0.0)   # (L, J)
    return np.minimum(np.sqrt(dl)[:, None, :] * np.asarray(u)[None, :, None] / gamma,
                      dl[:, None, :])


def candidates(e, n: int = N_PER_LEVEL) -> np.ndarray:
    """Candidate depths (J,), mm, increasing from 0: ``e_l − e_l (i/n)²``, i = 1..n, every
    level (module Notes); duplicates within 1e-12 relative removed."""
    e = np.asarray(e, dtype=np.float64)
    t = (np.arange(1, n + 1) / n) ** 2
    h = np.sort(np.concatenate([el * (1.0 - t) for el in e]))
    h = np.maximum(h, 0.0)
    keep = np.r_[True, np.diff(h) > 1e-12 * e.max()]
    return h[keep]


def _nnls(e, u, ft, gamma, n):
    """``(h, C, rms_rel)`` of the NNLS at one ``γ`` (module Notes)."""
    from scipy.optimize import nnls

    h = candidates(e, n)
    B = basis(h, e, u, gamma)                                   # (L, M_u, J)
    scale = np.where(ft[:, -1] > 0, ft[:, -1], 1.0)[:, None]
    A = (B / scale[:, :, None]).reshape(-1, h.size)
    b = (ft / scale).reshape(-1)
    C, _ = nnls(A, b, maxiter=50 * h.size)
    keep = C > 1e-12 * C.max()
    h, C = h[keep], C[keep]
    fit = np.einsum("lmj,j->lm", basis(h, e, u, gamma), C)
    return h, C, np.sqrt(np.mean((fit - ft) ** 2, axis=1)) / scale[:, 0]


def identify_heights(fn, u, ft, d, z_top: float, gamma: float, n: int = N_PER_LEVEL,
                     fit_gamma: bool = False):
    """The height groups ``(e_levels, h, C, rms_rel, gamma)`` of the NFT's curves.

    Parameters
    ----------
    fn : (L,) MPa.   u : (M_u,) mm.   ft : (L, M_u) MPa, the realization-mean curves.
    d : (L,) mm, the flat's mean position at each level.
    z_top : float, mm: the highest asperity (over the realizations).
    gamma : float, mm^½: ``πτ sqrt(β)/(8G*)``.
    n : int, candidate compressions per level.
    fit_gamma : bool
        Tip radii that differ (summits of a map): ``γ`` is the factor of :data:`GAMMA_SCAN`
        times ``gamma`` with the smallest mean curve RMS (one ``γ`` stands for the spread of
        ``sqrt(β_i)``); otherwise ``gamma`` as given.

    Returns
    -------
    e_levels : (L,) mm, > 0: the highest kept group's compression at the levels.
    h : (M,) mm: depths below the highest kept group (``h[0] = 0``).
    C : (M,) MPa/mm, > 0.
    rms_rel : (L,) the NNLS curve RMS over each level's steady stress.
    gamma : float, the ``γ`` used, mm^½.

    Raises
    ------
    ValueError
        ``z_top`` not above every ``d_l``, or no group left in contact at the lightest level.
    """
    ft = np.asarray(ft, dtype=np.float64)
    e = float(z_top) - np.asarray(d, dtype=np.float64)
    if not np.all(e > 0):
        raise ValueError("the highest asperity must lie above the flat at every level")
    if fit_gamma:
        gamma = float(gamma) * min(GAMMA_SCAN,
                                   key=lambda f: float(np.mean(_nnls(e, u, ft, gamma * f,
                                                                     n)[2])))
    h, C, rms = _nnls(e, u, ft, gamma, n)
    top = h.min()
    if not np.all(e - top > 0):
        raise ValueError("no height group is in contact at the lightest level")
    return e - top, h - top, C, rms, float(gamma)
