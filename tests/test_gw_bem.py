"""The BEM (Tamaas, an oracle only: skipped without it) as the judge of the GW summit model on
the same height map: agreement at light load, GW's known under-estimate of the contact area as
the asperities start to interact.  The judge is first checked against Hertz beside mmc's own
BEM (``meso_macro.meso.bem.solve_normal``) on the same paraboloid."""

import numpy as np
import pytest

from meso_macro.config import resolve
from meso_macro.meso import topography
from meso_macro.meso.asperities import AsperityParams, totals
from meso_macro.meso.bem import BemSurface, solve_normal
from meso_macro.meso.normal import solve_d
from meso_macro.meso.surface import surface_from_map

tm = pytest.importorskip("tamaas")
E, NU = 1.5, 0.49


def _bem(h, lx, ly, fns):
    tm.set_log_level(tm.LogLevel.error)
    ny, nx = h.shape
    m = tm.ModelFactory.createModel(tm.model_type.basic_2d, [ly, lx], [ny, nx])
    m.E, m.nu = E, NU
    hh = np.ascontiguousarray(h - h.max())
    s = tm.PolonskyKeerRey(m, hh, 1e-10)
    out = []
    for f in fns:
        s.solve(float(f))
        out.append((float((np.array(m.traction) > 0).mean()),
                    float(np.mean(np.array(m.displacement) - hh))))
    return out


def test_mmcs_bem_gives_hertz_for_a_paraboloid_on_the_oracles_contact_pixels():
    """mmc's normal solve and Tamaas on z = -r^2/(2R) at mean pressure P on 128^2 pixels:
    mmc's contact radius by pixel counting, a = sqrt(Sr L^2 / pi), is Hertz's
    a = (3 F R / (4 E*))^(1/3) (F = P L^2; 15.9 px) within 3 % (half a pixel of the radius,
    the resolution of pixel counting), and mmc's contact set has the oracle's pixel count to
    one pixel (both solve the same periodic discrete problem, to 1e-10), so the oracle's
    contact fractions can judge GW."""
    n, L, R, P = 128, 1.0, 5.0, 1e-3
    x = (np.arange(n) + 0.5) / n * L - L / 2
    X, Y = np.meshgrid(x, x)
    h = -(X ** 2 + Y ** 2) / (2 * R)
    (frac, _), = _bem(h, L, L, [P])
    ns = solve_normal(BemSurface(h, L / n, L / n, E, NU, 0.4), P, 1e-10)
    a = np.sqrt(ns.sr * L * L / np.pi)
    a_h = (3 * P * L * L * R / (4 * E / (1 - NU ** 2))) ** (1 / 3)
    assert a == pytest.approx(a_h, rel=0.03)
    assert abs(ns.sr - frac) * n * n <= 1.0


def test_gw_agrees_with_the_bem_at_light_load_and_underestimates_interacting_contact():
    """Same 128^2 self-affine map (cutoff 8 px): at Sr ~ 0.3 % GW's contact fraction is
    0.6-1.1 x the BEM's and its mean gap d within 3 % of the BEM's mean(u - h); at Sr ~ 20 %
    GW has lost at least 25 % of the BEM's contact area (no elastic interaction)."""
    s = resolve({"surface": {"source": "self_affine", "n": 128, "side": 0.5, "rz": 0.012,
                             "short_cutoff": 8 * 0.5 / 128}})["surface"]
    hm = topography.synthesize(s, 0, 0)
    surf = surface_from_map(hm, s, 0, 0)
    p = AsperityParams.for_surface(resolve({"material": {"E": E, "nu": NU}}), surf)
    fns = []
    for target in (0.003, 0.2):
        lo, hi = 1e-8, 10.0
        for _ in range(60):
            mid = np.sqrt(lo * hi)
            lo, hi = (mid, hi) if totals(surf.z, solve_d(surf.z, mid, p), p).sr < target \
                else (lo, mid)
        fns.append(np.sqrt(lo * hi))
    gw = [(totals(surf.z, solve_d(surf.z, f, p), p).sr, solve_d(surf.z, f, p)) for f in fns]
    bem = _bem(hm.h, *hm.sizes, fns)
    assert 0.6 <= gw[0][0] / bem[0][0] <= 1.1
    assert gw[0][1] == pytest.approx(bem[0][1], rel=0.03)
    assert gw[1][0] / bem[1][0] < 0.75
