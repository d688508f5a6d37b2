"""The numerical friction test (NFT) campaign: levels x realizations (docs/model.md §1.7).

For each surface realization ``k`` (:func:`meso_macro.meso.surface.surface_from_config`:
the lattice heights from ``(seed, k)`` or the summits of a height map, shared by all levels so
that the levels differ only in ``fn``) and each normal-stress level ``fn_l``: solve ``d``, slide
``u`` from 0 to ``u_max`` along +x at constant ``fn`` and record ``ft(u)`` and ``Sr(u)``, the
contact stiffnesses and ``mu_ss = ft(u_max) / fn``.  Realization statistics are the mean and
the sample standard deviation (``ddof = 1``; 0 for a single realization).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numba import njit

from ..errors import InputError
from .asperities import AsperityParams, Contacts, contacts, totals
from .exact import exact_path
from .kernel import new_state, path
from .normal import solve_d
from .surface import Surface

METHODS = ("exact", "incremental")


@dataclass
class NFTResult:
    """Campaign results; L levels, K realizations, M sliding points.

    Attributes
    ----------
    fn : (L,) MPa          u : (M,) mm
    ft, sr : (L, K, M)     friction stress (MPa) and real contact ratio (-)
    mu_ss, kn, kt, d : (L, K)   -, MPa/mm, MPa/mm, mm
    n_contact : (L, K)     touching asperities
    seeds : (K, 2)         the ``(seed, k)`` key of each realization
    n_asperities : (K,)    asperities (lattice points or summits) of each realization
    surface : Surface      realization 0 (its summits and height map go to ``surface/``)
    delta_max : (L, K)     compression of the highest asperity ``max z - d``, mm (validity:
                           Hertz needs ``delta << beta``; ``delta > beta`` would make the
                           contact radius ``sqrt(beta delta)`` exceed the tip radius)
    """

    fn: np.ndarray
    u: np.ndarray
    ft: np.ndarray
    sr: np.ndarray
    mu_ss: np.ndarray
    kn: np.ndarray
    kt: np.ndarray
    d: np.ndarray
    n_contact: np.ndarray
    seeds: np.ndarray
    method: str
    params: AsperityParams
    n: int
    info: dict = field(default_factory=dict)
    delta_max: np.ndarray | None = None
    delta_over_beta: np.ndarray | None = None
    n_asperities: np.ndarray | None = None
    surface: Surface | None = None

    @staticmethod
    def _std(a, axis):
        return a.std(axis=axis, ddof=1) if a.shape[axis] > 1 else np.zeros(
            np.delete(a.shape, axis))

    @property
    def ft_mean(self) -> np.ndarray:
        """(L, M) realization mean of ``ft``, MPa."""
        return self.ft.mean(axis=1)

    @property
    def ft_std(self) -> np.ndarray:
        """(L, M) realization standard deviation (ddof 1) of ``ft``, MPa."""
        return self._std(self.ft, 1)

    def mean_std(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Realization mean and standard deviation of attribute ``name`` (axis 1)."""
        a = getattr(self, name)
        return a.mean(axis=1), self._std(a, 1)


def sliding_points(u_max: float, n_u: int) -> np.ndarray:
    """``u = linspace(0, u_max, n_u)``, mm (M,)."""
    if not (u_max > 0.0 and np.isfinite(u_max)) or int(n_u) < 2:
        raise InputError(f"u_max={u_max!r} must be > 0 and n_u={n_u!r} >= 2", key="nft")
    return np.linspace(0.0, float(u_max), int(n_u))


def friction_curve(z, d: float, u, p: AsperityParams, method: str = "exact",
                   cs: Contacts | None = None):
    """``ft(u)`` (M,) and ``Sr(u)`` (M,) of one surface at fixed ``d``, sliding along +x
    (``cs``: the contact set at ``d`` if already built; used by ``exact``).

    Notes
    -----
    ``exact``: ``ft(u) = sum_i min(k_i u, tau A_i) / Aa`` (:func:`exact_path`), ``Sr``
    constant.  ``incremental``: from rest ``q = 0``, increments ``du_j = (u_j - u_{j-1}, 0)``
    (``u_{-1} = 0``) through the stick/slip kernel at ``d`` (:func:`meso_macro.meso.kernel.path`);
    the two agree to round-off (tests/test_meso_kernel.py).
    """
    if method == "exact":
        ep = exact_path(z, d, u, p, cs)
        return ep.ft, np.full(len(u), ep.sr)
    if method == "incremental":
        u = np.asarray(u, dtype=float)
        du = np.zeros((u.size, 2))
        du[:, 0] = np.diff(u, prepend=0.0)
        ft, sr = path(new_state(len(z)), z, np.full(u.size, d), du, p)
        return ft[:, 0], sr
    raise InputError(f"{method!r} is not allowed: choose one of {', '.join(METHODS)}",
                     key="nft.method")


@njit(cache=True)
def _max_ratio(z, d, betas):
    """``max_i (z_i - d) / beta_i`` over ``z, betas`` (N,): ``np.max((z - d) / betas)`` in one
    pass without temporaries (the same IEEE operations, so the same value)."""
    m = -np.inf
    for i in range(z.shape[0]):
        r = (z[i] - d) / betas[i]
        if r > m:
            m = r
    return m


def _max_ratio_of(cs: Contacts, z, d: float, betas) -> float:
    """``max_i (z_i - d) / beta_i``: over the touching asperities ``cs`` when there are any
    (the others have a ratio <= 0 < theirs, so the maximum is the same value), else over all
    ``z`` (N,)."""
    if cs.delta.size:
        return float(np.max(cs.delta / cs.beta))
    return _max_ratio(z, d, betas)


def run_realization(z, fn, u, p: AsperityParams, method: str = "exact"):
    """All levels of one realization.

    Parameters
    ----------
    z : (N,) heights, mm.   fn : (L,) MPa.   u : (M,) mm.

    Returns
    -------
    dict of arrays: ``ft, sr`` (L, M); ``d, kn, kt, n_contact, delta_max,
    delta_over_beta`` (L,) (the largest ``delta_i / beta_i``).

    Notes
    -----
    Per level: ``d`` from :func:`solve_d` (warm started from the previous level's ``d``:
    levels are increasing, so it lies on the unloaded side and one Newton step overshoots
    onto the loaded side), the contact set (:func:`contacts`, built once and shared),
    :func:`totals` for ``kn, kt, N_c``, then :func:`friction_curve`.
    """
    L, M = len(fn), len(u)
    out = {"ft": np.empty((L, M)), "sr": np.empty((L, M)), "d": np.empty(L),
           "kn": np.empty(L), "kt": np.empty(L), "n_contact": np.empty(L, dtype=np.int64),
           "delta_max": np.empty(L), "delta_over_beta": np.empty(L)}
    zmax = float(np.max(z))
    d_prev = None
    for l, f in enumerate(fn):
        d = solve_d(z, f, p, d0=d_prev)
        d_prev = d
        cs = contacts(z, d, p)
        t = totals(z, d, p, cs)
        out["ft"][l], out["sr"][l] = friction_curve(z, d, u, p, method, cs)
        out["d"][l], out["kn"][l], out["kt"][l], out["n_contact"][l] = d, t.kn, t.kt, t.n_contact
        out["delta_max"][l] = zmax - d
        out["delta_over_beta"][l] = ((zmax - d) / p.beta if p.betas is None
                                     else _max_ratio_of(cs, z, d, p.betas))
    return out


#: A realization source: ``k -> (surface, its asperity parameters)``.
Realize = Callable[[int], "tuple[Surface, AsperityParams]"]


def check_levels(fn) -> np.ndarray:
    """The normal stress levels as an array, checked: non-empty, finite, > 0, strictly
    increasing (``nft.fn``)."""
    arr = np.asarray(fn, dtype=float)
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0) \
            or np.any(np.diff(arr) <= 0.0):
        raise InputError(f"{fn!r} must be a non-empty, strictly increasing list of "
                         "normal stresses > 0 (MPa)", key="nft.fn")
    return arr


def campaign(realize: Realize, K: int, fn, u, method: str = "exact",
             progress: Callable[[int], object] | None = None) -> NFTResult:
    """Run the NFT: ``K`` surface realizations, each pressed to every level and slid.

    Parameters
    ----------
    realize : callable
        ``realize(k) -> (surface, params)``: realization ``k`` (a
        :class:`~meso_macro.meso.surface.Surface`) and its asperity parameters (its own tip
        radii and area).  Called once per realization, in order; each is used at every level.
    K : int
        Number of realizations (>= 1).
    fn : array_like, shape (L,)
        Normal stress levels, MPa, strictly increasing.
    u : ndarray, shape (M,)
        Sliding points, mm (:func:`sliding_points`).
    method : {"exact", "incremental"}
    progress : callable, optional
        Called with the number of (level, realization) pairs just finished.

    Returns
    -------
    NFTResult

    Notes
    -----
    Per realization :func:`run_realization`; ``mu_ss[l, k] = ft[l, k, M-1] / fn[l]``.  The
    library knows no config: :func:`meso_macro.stages.nft.campaign_from_config` builds
    ``realize`` from ``surface_from_config`` and ``AsperityParams.for_surface``.
    """
    fn = check_levels(fn)
    if method not in METHODS:
        raise InputError(f"{method!r} is not allowed: choose one of {', '.join(METHODS)}",
                         key="nft.method")
    u = np.asarray(u, dtype=float)
    K, L, M = int(K), fn.size, u.size
    res = {k: np.empty((L, K, M)) for k in ("ft", "sr")}
    res.update({k: np.empty((L, K)) for k in ("d", "kn", "kt", "delta_max", "delta_over_beta")})
    res["n_contact"] = np.empty((L, K), dtype=np.int64)
    counts = np.empty(K, dtype=np.int64)
    seeds = np.empty((K, 2), dtype=np.int64)
    first = None
    for k in range(K):
        surf, p = realize(k)
        first = (surf, p) if k == 0 else first
        counts[k] = surf.z.size
        seeds[k] = (surf.seed, surf.realization)
        r = run_realization(surf.z, fn, u, p, method)
        for name, arr in r.items():
            res[name][:, k] = arr
        if progress is not None:
            progress(L)
    mu = res["ft"][:, :, -1] / fn[:, None]
    return NFTResult(fn=fn, u=u, mu_ss=mu, seeds=seeds, method=method, params=first[1],
                     n=int(first[0].n), n_asperities=counts, surface=first[0], **res)
