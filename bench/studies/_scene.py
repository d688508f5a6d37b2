"""Shared set-up of the accuracy studies: configs, NFT campaigns at the default asperity
density, the fit of a campaign and its cached subloading law.  Not a test."""

from __future__ import annotations

import math

import numpy as np

from bench import harness
from meso_macro.config import resolve

BASE_N = 100           # the default lattice side n (density n^2 / L^2 = 1e4 / mm^2)
LEVELS_SHOW = (0.01, 0.05, 0.25)


def scaled_surface(n):
    """Surface overrides keeping the default asperity density: side = n / 100 mm."""
    return {"n": int(n), "side": n / BASE_N}


def campaign(n, K, n_u=None, side=None, fn=None, method="exact"):
    """A campaign (``stages.nft``) on an n x n lattice at the default density (or a side
    ``side`` mm): ``(cfg, CampaignResult)``."""
    from meso_macro.stages.nft import campaign_from_config as run_campaign
    s = scaled_surface(n) if side is None else {"n": int(n), "side": float(side)}
    nft = {"realizations": int(K), "method": method}
    if n_u is not None:
        nft["n_u"] = int(n_u)
    if fn is not None:
        nft["fn"] = list(fn)
    cfg = config({"surface": s, "nft": nft})
    return cfg, run_campaign(cfg)

def config(overrides=None):
    """The resolved configuration of the schema defaults under ``overrides``."""
    return resolve(overrides or {})


FIT_KEYS = ("alpha_n", "alpha_t", "r", "b")


def identify(r, substeps=20, fn_ref=0.25):
    """The subloading fit of a campaign's level means."""
    from meso_macro.config import resolve
    from meso_macro.fit import FitOptions, LevelData, identify
    opts = FitOptions.from_section(resolve({"fit": {"fn_ref": fn_ref,
                                                     "substeps": substeps}})["fit"])
    return identify(LevelData(r.fn, r.u, r.ft_mean, r.kn.mean(axis=1), r.kt.mean(axis=1),
                              r.params.tau), opts)


def params(f):
    """The fitted parameters that the fit studies follow."""
    return {k: float(getattr(f, k)) for k in FIT_KEYS}


def moves(rows, ref):
    """Each row's relative parameter change against ``ref`` (and the worst parameter)."""
    for row in rows:
        row["move"] = {k: (row["params"][k] - ref[k]) / ref[k] for k in FIT_KEYS}
        row["move_max"] = float(max(abs(v) for v in row["move"].values()))
        row["worst"] = max(row["move"], key=lambda k: abs(row["move"][k]))


def extrapolated(rows):
    """First-order Richardson limit from the last two rows (the knob doubles between them)."""
    a, b = rows[-2]["params"], rows[-1]["params"]
    ext = {k: 2 * b[k] - a[k] for k in FIT_KEYS}
    for row in rows:
        row["move_ext"] = {k: (row["params"][k] - ext[k]) / ext[k] for k in FIT_KEYS}
    return ext


def fit_orders(knob, rows, xkey, expected, why, ekey="move"):
    return [harness.order(f"fitted {k} against {knob}", [r[xkey] for r in rows],
                          [abs(r[ekey][k]) for r in rows], expected, why, knob)
            for k in ("alpha_t", "r")]


_FIT_LAW = {}


def fitted_law():
    """The subloading law fitted on the default NFT (N = 1e4, K = 10, rz 20 um), cached."""
    if "law" not in _FIT_LAW:
        from meso_macro.friction.laws import make_law
        _, r = campaign(BASE_N, 10)
        f = identify(r)
        _FIT_LAW["law"] = make_law("subloading", **f.params)
        _FIT_LAW["params"] = f.params
    return _FIT_LAW["law"]


class GW:
    """Greenwood–Williamson continuum over the Gaussian heights (docs/model.md §1, density eta).

    With ``phi`` the Normal(0, sigma^2) density and ``I_p(d) = int_d^inf (z - d)^p phi dz``::

        fn = eta (4/3) E* sqrt(beta) I_1.5    Sr = eta pi beta I_1
        kn = eta 2 E* sqrt(beta) I_0.5         kt = eta 8 G* sqrt(beta) I_0.5

    and the friction curve of the exact path, asperities with ``delta < delta_c(u) =
    (8 G* u / (pi tau))^2 / beta`` sliding::

        ft(u) = eta [tau pi beta int_d^{d+delta_c} (z-d) phi dz
                     + 8 G* sqrt(beta) u int_{d+delta_c}^inf (z-d)^0.5 phi dz]

    The same integrals as tests/test_meso_continuum.py (scipy ``quad``), in the standardised
    variable ``s = z / sigma``.
    """

    def __init__(self, cfg):
        from meso_macro.meso.asperities import AsperityParams
        self.p = AsperityParams.from_config(cfg)
        s = cfg["surface"]
        self.sigma = s["rz"] / 6.0
        self.eta = s["n"] ** 2 / s["side"] ** 2
        self._d = {}

    def _mom(self, pw, d, upto=None):
        from scipy import integrate
        sg = self.sigma
        t = d / sg
        hi = t + 40.0 if upto is None else min(upto / sg + t, t + 40.0)
        if hi <= t:
            return 0.0
        f = lambda s: (s - t) ** pw * math.exp(-0.5 * s * s)
        v, _ = integrate.quad(f, t, hi, epsabs=0.0, epsrel=1e-12, limit=400)
        return sg ** pw * v / math.sqrt(2.0 * math.pi)

    def fn_of_d(self, d):
        p = self.p
        return self.eta * 4.0 / 3.0 * p.E_star * math.sqrt(p.beta) * self._mom(1.5, d)

    def d(self, fn):
        from scipy import optimize
        if fn not in self._d:
            sg = self.sigma
            self._d[fn] = optimize.brentq(lambda d: self.fn_of_d(d) - fn, -12 * sg, 12 * sg,
                                          xtol=1e-16, rtol=1e-15, maxiter=500)
        return self._d[fn]

    def totals(self, fn):
        p, d = self.p, self.d(fn)
        i05 = self._mom(0.5, d)
        sb = math.sqrt(p.beta)
        return {"d": d, "sr": self.eta * math.pi * p.beta * self._mom(1.0, d),
                "kn": self.eta * 2 * p.E_star * sb * i05, "kt": self.eta * 8 * p.G_star * sb * i05}

    def ft(self, fn, u):
        p, d = self.p, self.d(fn)
        out = []
        for uu in np.atleast_1d(u):
            dc = (8 * p.G_star * uu / (math.pi * p.tau)) ** 2 / p.beta
            slide = self._mom(1.0, d, upto=dc)
            stick = self._mom(0.5, d) - self._mom(0.5, d, upto=dc)
            out.append(self.eta * (p.tau * math.pi * p.beta * slide
                                   + 8 * p.G_star * math.sqrt(p.beta) * uu * stick))
        return np.asarray(out)
