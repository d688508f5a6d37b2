"""The BEM normal solve against Tamaas (an oracle only: skipped without it) on the same map
(docs/model.md §6)."""

import numpy as np
import pytest

from meso_macro.config import resolve
from meso_macro.meso import topography
from meso_macro.meso.bem import map_surface, solve_normal

tm = pytest.importorskip("tamaas")
E, NU = 1.5, 0.49


@pytest.mark.slow
def test_the_normal_solve_equals_tamaas_polonsky_keer_rey_on_a_self_affine_map():
    """Same 128^2 self-affine map, same E, nu, mean pressure: pressures agree to 1e-4 of
    their maximum, contact fractions to 1e-3 and mean gaps to 1e-4 relative (both solve the
    spectral periodic half-space to 1e-10)."""
    s = resolve({"surface": {"source": "self_affine", "n": 128, "side": 0.5, "rz": 0.012,
                             "short_cutoff": 8 * 0.5 / 128}})["surface"]
    hm = topography.synthesize(s, 0, 0)
    surf = map_surface(hm.h, hm.dx, hm.dy, E, NU, 0.4)
    fn = 0.05
    ns = solve_normal(surf, fn, 1e-12)
    tm.set_log_level(tm.LogLevel.error)
    lx, ly = hm.sizes
    m = tm.ModelFactory.createModel(tm.model_type.basic_2d, [ly, lx], list(hm.h.shape))
    m.E, m.nu = E, NU
    h = np.ascontiguousarray(surf.heights - surf.heights.max())
    tm.PolonskyKeerRey(m, h, 1e-12).solve(fn)
    p_tm = np.array(m.traction).reshape(hm.h.shape)
    gap_tm = float(np.mean(np.array(m.displacement).reshape(hm.h.shape) - h))
    assert np.abs(ns.pressure - p_tm).max() < 1e-4 * p_tm.max()
    assert ns.sr == pytest.approx(float((p_tm > 0).mean()), abs=1e-3)
    assert ns.gap_mean == pytest.approx(gap_tm, rel=1e-4)
