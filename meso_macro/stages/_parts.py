"""A BEM campaign split into one job per (level, realization), and its merge (docs/bem.md).

``mmc nft CONFIG --part L,K -o part.h5`` runs level ``L`` (index into ``nft.fn``) of
realization ``K`` alone: an nft artifact with one level and one realization and the root
attributes ``part_level``, ``part_realization``.  ``mmc nft CONFIG --merge PART... -o nft.h5``
assembles the parts into the campaign's artifact: every (level, realization) exactly once,
every part made with this very config (``config_sha256``).  ``mmc sweep`` runs the parts as
jobs of their own (rule ``nft_part``) and the merge as the ``nft`` job.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..meso.bem.convergence import QUANTITIES

#: Per-part arrays (L=1, K=1 in a part) merged into (L, K, ...) of the campaign.
_LK = ("ft", "sr", "mu_ss", "kn", "kt", "d", "n_contact", "delta_max")


def parse_part(text: str) -> tuple[int, int]:
    """``"L,K"`` -> ``(L, K)`` (integers >= 0).

    Raises
    ------
    InputError
        Not two integers >= 0, naming ``--part``.
    """
    try:
        a, b = (int(x) for x in str(text).split(","))
    except ValueError:
        raise InputError(f"{text!r} must be LEVEL,REALIZATION (two integers >= 0)",
                         key="--part") from None
    if a < 0 or b < 0:
        raise InputError(f"{text!r} must be LEVEL,REALIZATION (two integers >= 0)",
                         key="--part")
    return a, b


def part_names(cfg: dict) -> list[tuple[int, int]]:
    """Every ``(level, realization)`` of the campaign of ``cfg``, levels fastest."""
    L, K = len(cfg["nft"]["fn"]), int(cfg["nft"]["realizations"])
    return [(l, k) for k in range(K) for l in range(L)]


def _read_part(path, sha):
    from ..artifacts import open_artifact

    with open_artifact(path, "nft") as f:
        if "part_level" not in f.attrs:
            raise InputError("is not a part of a BEM campaign (mmc nft --part)", path=path,
                             key="--merge")
        if str(f.attrs["config_sha256"]) != sha:
            raise InputError("was made with another config (config_sha256 differs); every part "
                             "must come from this config and --set", path=path, key="--merge")
        data = {n: f[n][()] for n in _LK + ("u",)}
        data["radius_px"], data["iterations"] = f["bem/radius_px"][()], f["bem/iterations"][()]
        data["full_contact"] = f["bem/full_contact"][()].astype(bool)
        for g in ("grid", "companion"):
            for q in QUANTITIES:
                data[f"{g}/{q}"] = f[f"bem/{g}/{q}"][()]
        data["companion_ratio"] = float(f["bem"].attrs["companion_ratio"])
        data["seeds"] = f["seeds"][()]
        h = f["surface/heights"]
        data["heights"] = (h[()], float(h.attrs["dx"]), float(h.attrs["dy"]))
        if "protocols" in f:
            data["protocols"] = {n: tuple(f[f"protocols/{n}/{d}"][()] for d in
                                          ("fn", "u", "ft", "sr_mean"))
                                 for n in f["protocols"]}
        lk = (int(f.attrs["part_level"]), int(f.attrs["part_realization"]))
    return lk, data


def merge_parts(cfg: dict, paths):
    """The campaign of ``cfg`` from its part artifacts ``paths``.

    Returns
    -------
    (result, extra)
        As :func:`meso_macro.stages._bem.campaign` returns them.

    Raises
    ------
    InputError
        A path that is not a part of this config's campaign, a (level, realization) missing
        or given twice.
    """
    from ..artifacts import sha256_text
    from ..config import dump_config
    from ..meso.asperities import AsperityParams
    from ..meso.nft import NFTResult, check_levels
    from ..meso.surface import surface_from_config

    part_cfg = dict(cfg)
    sha = sha256_text(dump_config(part_cfg))
    got = {}
    for p in paths:
        lk, data = _read_part(p, sha)
        if lk in got:
            raise InputError(f"level {lk[0]}, realization {lk[1]} is given twice", path=p,
                             key="--merge")
        got[lk] = data
    want = part_names(cfg)
    missing = [lk for lk in want if lk not in got]
    if missing or len(got) != len(want):
        raise InputError(f"the parts do not cover the campaign: missing (level, realization) "
                         f"{missing[:4]}{' ...' if len(missing) > 4 else ''}", key="--merge")
    fn = check_levels(cfg["nft"]["fn"])
    L, K = fn.size, int(cfg["nft"]["realizations"])
    u = got[(0, 0)]["u"]
    res = {n: np.empty((L, K) + got[(0, 0)][n].shape[2:], dtype=got[(0, 0)][n].dtype)
           for n in _LK + ("radius_px", "iterations", "full_contact")}
    for (l, k), data in got.items():
        for n in res:
            res[n][l, k] = data[n][0, 0]
    seeds = np.array([got[(0, k)]["seeds"][0] for k in range(K)], dtype=np.int64)
    surf = surface_from_config(cfg, 0)
    h, dx, dy = got[(0, 0)]["heights"]
    from ._bem import full_contact_warning, grid_of, pixel_warning
    from ._grid_error import level_estimates, spots
    warn = pixel_warning(float(np.min(res["radius_px"][0])), float(fn[0]))
    full = res.pop("full_contact")
    raw = {g: {q: np.empty((L, K)) for q in QUANTITIES} for g in ("grid", "companion")}
    for (l, k), data in got.items():
        for g in raw:
            for q in QUANTITIES:
                raw[g][q][l, k] = data[f"{g}/{q}"][0, 0]
    ratio = got[(0, 0)]["companion_ratio"]
    ext = bool(cfg["nft"]["bem"]["extrapolate"])
    conv = {**raw, "ratio": ratio, "extrapolate": ext,
            "estimates": level_estimates(raw["grid"], raw["companion"], ratio, ext,
                                         spots(res["n_contact"], res["radius_px"]))}
    extra = {"radius_px": res.pop("radius_px"), "iterations": res.pop("iterations"),
             "full_contact": full, "heights": h, "dx": dx, "dy": dy,
             "convergence": conv, "grid": grid_of(cfg),
             "warnings": ([warn] if warn else []) + full_contact_warning(fn, full)}
    r = NFTResult(fn=fn, u=u, seeds=seeds, method="bem",
                  params=AsperityParams.for_surface(cfg, surf), n=int(surf.n),
                  n_asperities=np.full(K, surf.z.size), surface=surf,
                  delta_over_beta=np.full((L, K), np.nan), **res)
    if cfg["nft"].get("protocols"):
        from ..meso.protocols import protocol_count

        kp = protocol_count(cfg["nft"])
        r.info["protocols"] = _merge_protocols({lk: d for lk, d in got.items() if lk[1] < kp},
                                               L, kp)
    return r, extra


def _merge_protocols(got: dict, L: int, K: int) -> dict:
    """The parts' history protocols (``protocols/{name}/`` of each, L = K = 1) assembled into
    the campaign's ``name -> ProtocolResult`` (:mod:`meso_macro.stages._bem_protocols`).

    Raises
    ------
    InputError
        A part without them (made before the BEM ran the protocols): naming ``--merge``.
    """
    from ..meso.protocols import PROTOCOLS, ProtocolResult

    lacking = [lk for lk, data in got.items() if "protocols" not in data]
    if lacking:
        raise InputError(f"the part of (level, realization) {lacking[0]} has no protocols/ "
                         "although nft.protocols is true: rerun its mmc nft --part",
                         key="--merge")
    out = {}
    for name in (n for n in PROTOCOLS if n in got[(0, 0)]["protocols"]):
        u = got[(0, 0)]["protocols"][name][1]
        T = u.shape[0]
        fn, ft, sr = np.empty((L, T)), np.empty((L, K, T, 2)), np.empty((L, K, T))
        for (l, k), data in got.items():
            f_p, _, ft_p, sr_p = data["protocols"][name]
            fn[l], ft[l, k], sr[l, k] = f_p[0], ft_p[0, 0], sr_p[0]
        out[name] = ProtocolResult(name, fn, u, ft, sr)
    return out
