"""Cattaneo–Mindlin: Coulomb friction at constant pressing, the plate sliding from rest.

Closed forms (tangential load Q growing from 0 at constant normal load P, elastic sphere on a
rigid flat, G* = G/(2 − ν), G = E/(2(1 + ν)); with ν = 0.49 the normal–tangential coupling
(1 − 2ν)/(2(1 − ν)) = 0.01 is negligible):

* stick-zone radius ``c = a (1 − Q/(μP))^(1/3)``;
* tangential displacement of distant points
  ``δ_CM = 3 μ P / (16 G* a) [1 − (1 − Q/(μP))^(2/3)]``;
* gross sliding ``Q = μ P``.

The FE plate displacement X also includes the hemisphere's own shear and bending compliance
(clamped 11 mm above the contact) and the penalty's, all linear in Q: ``(X − δ_CM)/Q`` is a
constant spring.  Mesh: hex edge 0.3 mm at the pole; a from the second moment of the pressure,
c and the contact radius for the comparison from the areas of the stick and touching nodes.
"""

import numpy as np
import pytest

from meso_macro.fem.analysis import Schedule, build_model, run
from meso_macro.fem.contact import auto_contact_radius
from meso_macro.fem.mesh import hemisphere_mesh
from meso_macro.friction.laws import make_law

E, NU, R, MU, H, PRESS = 1.5, 0.49, 11.0, 0.5, 0.3, 0.25
G_STAR = E / (2 * (1 + NU)) / (2 - NU)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def sliding():
    mesh = hemisphere_mesh(R, H, 3.0, 1.5)
    model = build_model(mesh, E, NU, auto_contact_radius(R, PRESS, H))
    law = make_law("coulomb", mu=MU, alpha_n=100 * E / H, alpha_t=100 * E / H)
    sch = Schedule(press=PRESS, n_press=5, t_press=1.0, velocity=0.1, slide=0.45, dt=0.1,
                   dt_min=1e-6, dt_max=0.1)
    hist = run(model, law, sch).arrays()
    F = hist["force"]
    ratio = np.divide(F[:, 0], MU * F[:, 2], out=np.zeros(len(F)), where=F[:, 2] > 0)
    return {"hist": hist, "cs": model.contact, "ratio": ratio, "P": F[:, 2], "Q": F[:, 0]}


def _radii(s, k):
    """Contact radius and stick radius (mm) at step k from the node areas (half model ×2)."""
    h, cs = s["hist"], s["cs"]
    touching = h["fn"][k] > 0
    stick = touching & (h["R"][k] < 1.0 - 1e-9)
    return (np.sqrt(2 * cs.area[touching].sum() / np.pi),
            np.sqrt(2 * cs.area[stick].sum() / np.pi))


@pytest.mark.parametrize("level", [0.3, 0.6])
def test_stick_zone_radius_follows_c_equals_a_cuberoot_1_minus_Q_over_muP(sliding, level):
    """|c_FE − a (1 − Q/μP)^(1/3)| < 1.5 h_contact at the step nearest to Q/μP = level."""
    k = int(np.argmin(np.abs(sliding["ratio"] - level)))
    q = sliding["ratio"][k]
    a, c = _radii(sliding, k)
    c_cm = a * (1 - q) ** (1 / 3)
    print(f"Q/μP = {q:.3f}: a = {a:.3f} mm, c_FE = {c:.3f} mm, c_CM = {c_cm:.3f} mm, "
          f"error {(c - c_cm) / H:+.2f} elements")
    assert abs(q - level) < 0.05
    assert abs(c - c_cm) < 1.5 * H


def test_plate_displacement_minus_mindlin_is_a_linear_spring(sliding):
    """(X − δ_CM(Q))/Q at Q/μP = 0.3 and 0.6 (interpolated in the history) agree within 10 %."""
    h, cs = sliding["hist"], sliding["cs"]
    slide = h["plate_x"] > 0
    springs = []
    for level in (0.3, 0.6):
        X = np.interp(level, sliding["ratio"][slide], h["plate_x"][slide])
        P = np.interp(level, sliding["ratio"][slide], sliding["P"][slide])
        k = int(np.argmin(np.abs(sliding["ratio"] - level)))
        fn = h["fn"][k]
        a = np.sqrt(2.5 * np.sum(fn * cs.area * cs.r ** 2) / np.sum(fn * cs.area))
        d_cm = 3 * MU * P / (16 * G_STAR * a) * (1 - (1 - level) ** (2 / 3))
        springs.append((X - d_cm) / (level * MU * P))
        print(f"Q/μP = {level}: X = {X:.4f} mm, δ_CM = {d_cm:.4f} mm, "
              f"(X − δ_CM)/Q = {springs[-1]:.4f} mm/N")
    assert springs[0] > 0
    assert abs(springs[1] / springs[0] - 1) < 0.10


def test_gross_sliding_gives_Q_equal_to_mu_P_within_half_a_percent(sliding):
    """After 0.45 mm of sliding every touching node slips and Q/P = μ to 0.5 %."""
    h = sliding["hist"]
    assert h["n_stick"][-1] == 0 and h["n_slip"][-1] == h["n_contact"][-1] > 0
    assert sliding["Q"][-1] / sliding["P"][-1] == pytest.approx(MU, rel=5e-3)


def test_friction_rises_monotonically_from_stick_to_gross_sliding(sliding):
    """Q/μP grows monotonically over the sliding phase and the stick count falls to zero."""
    r = sliding["ratio"][sliding["hist"]["plate_x"] > 0]
    assert np.all(np.diff(r) > -1e-3)
    assert r[0] < 0.2 and r[-1] > 0.99
