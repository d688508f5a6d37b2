"""Why memory: curve turns (docs/model.md §7, "The curve law's turning and release"): a
sliding BEM surface is softer across its slip only through the half-space's Poisson
coupling, and the fit recovers the turning factors a law was driven with."""

from pathlib import Path

import numpy as np
import pytest

from meso_macro.config.load import load_config
from meso_macro.fit.memory import TURN_MAX, turn_factors, turn_rms
from meso_macro.fit.protocols import macro_along
from meso_macro.friction.iwan import fractions
from meso_macro.friction.laws import make_law
from meso_macro.meso.bem.history import drive_histories
from meso_macro.meso.bem.tangential import stick_stiffness
from meso_macro.meso.protocols import history
from meso_macro.stages._bem import bem_surface
ROOT = Path(__file__).resolve().parents[1]

#: The self-affine scene of docs/accuracy.md (H 0.8) on 64² pixels of 15.6 µm, pressed to
#: 0.01 MPa (Sr 0.13-0.16).
SELF_AFFINE = ["surface.source=self_affine", "surface.n=64", "surface.side=1.0",
               "surface.hurst=0.8", "surface.short_cutoff=0.03125", "nft.bem.pixels=64"]


def _tangent_across_the_slip(nu: float):
    """``(ft_x/(τ Sr), (Δft_y/Δu_y)/kt)``: slid 30 µm along x at 0.01 MPa, then 1 nm along y."""
    cfg = load_config(ROOT / "configs" / "paper-rz20-bem.yaml",
                      SELF_AFFINE + [f"material.nu={nu}"])
    bs, _ = bem_surface(cfg, 0)
    ux = np.linspace(0.0, 0.03, 61)
    u = np.c_[np.r_[ux, 0.03], np.r_[np.zeros(61), 1e-6]]
    res, pressure = drive_histories(bs, {"turn": (np.full(62, 0.01), u)}, 1e-6)
    ft, sr = res["turn"]
    kt = stick_stiffness(bs, pressure)
    return ft[60, 0] / (bs.tau * sr[60]), (ft[61, 1] - ft[60, 1]) / 1e-6 / kt


def test_a_sliding_surface_is_as_stiff_across_its_slip_as_stuck_without_poisson_coupling():
    """With ν = 0 the tangential kernel is isotropic and uncoupled: a pixel sliding along x
    stays stuck across it to first order (its slip is parallel to its traction), so a 1 nm
    step across the slip meets the full-stick kt.  With ν = 0.49 the Cerruti cross term
    ν k_x k_y/|k|² turns that step into displacements along x, which the sliding pixels
    release by slip: the tangent falls below kt (0.95 kt on this map; 0.67 kt on the 256²
    scene's heaviest level, docs/accuracy.md)."""
    full0, k0 = _tangent_across_the_slip(0.0)
    full, k = _tangent_across_the_slip(0.49)
    assert full0 > 0.99 and full > 0.99
    assert k0 == pytest.approx(1.0, abs=0.005)
    assert k < 0.97


def _element_law(phi):
    """An element law on three levels with the turning factors ``phi``."""
    base = dict(alpha_n=50.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)
    plain = make_law("subloading", **base)
    levels = [0.05, 0.1, 0.3]
    W, F = zip(*(fractions(float(plain.strength(f)), float(plain.parameters.stiffness_at(f)),
                           base["r"], "cot", 16) for f in levels))
    return base | dict(fn_levels=levels, memory="iwan", w_levels=[list(w) for w in W],
                       f_levels=[list(f) for f in F]), levels, phi


def test_the_fit_recovers_the_turning_factors_a_law_turned_with():
    """turn_90 of an element law with φ = (0.12, 0.3, 0.55) at its three levels, given to
    turn_factors as the mesoscale: each level's φ comes back to 1e-3, and each is the
    minimum of its RMS (the RMS at φ ± 0.05 is larger)."""
    params, levels, phi = _element_law([0.12, 0.3, 0.55])
    s, u = history("turn_90", 0.02, 41)
    fnh = np.asarray(levels)[:, None] * s[None, :]
    meso = macro_along(params | {"turn_levels": phi}, fnh, u, 10)
    got = turn_factors(params, levels, {"fn": fnh, "u": u, "ft_mean": meso}, 10)
    np.testing.assert_allclose(got, phi, atol=1e-3)
    for l, x in enumerate(got):
        here = turn_rms(params, x, levels[l], u, meso[l], 10)
        for dx in (-0.05, 0.05):
            assert turn_rms(params, min(max(x + dx, 0.0), TURN_MAX), levels[l], u, meso[l],
                            10) > here
