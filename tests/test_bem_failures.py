"""A failed BEM solve is a numerical failure, never a rigid interface: ``normal_stiffness``
gives ``inf`` on full contact only, and every solve failure of an NFT campaign exits 1 with
one line naming the level, the realization and the solve (docs/model.md §6.5).

The failures are made by wrapping the solvers with an iteration limit of 1 in their options (a
test-only monkeypatch); the scene is the small lattice of tests/test_bem_loop.py.
"""

import re
from dataclasses import replace
from functools import wraps

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.errors import NumericalError
from meso_macro.meso import bem
from meso_macro.meso.bem import campaign, tangential
from meso_macro.meso.bem.normal import NormalSolution
from meso_macro.meso.bem.options import NormalOptions, TrescaOptions

#: tests/test_bem_loop.py's lattice (8 x 8 caps, 64^2 pixels), 6 sliding points.
SCENE = {
    "surface": {"n": 8, "side": 0.08, "rz": 0.02, "beta": 0.01},
    "nft": {"fn": [0.05, 0.15, 0.3], "realizations": 2, "u_max": 0.005, "n_u": 6,
            "model": "bem", "bem": {"pixels": 64, "tol": 1e-4}},
}


def _limited(solver, when=lambda *a, **k: True):
    """``solver`` with its options' ``max_iter = 1`` on the calls where
    ``when(*args, **kwargs)``."""
    default = TrescaOptions() if solver.__name__ == "solve_tresca" else NormalOptions()

    @wraps(solver)
    def wrapper(*args, **kwargs):
        if when(*args, **kwargs):
            kwargs["options"] = replace(kwargs.get("options") or default, max_iter=1)
        return solver(*args, **kwargs)

    return wrapper


def _nft(tmp_path, *extra):
    cfg = tmp_path / "scene.yaml"
    cfg.write_text(yaml.safe_dump(SCENE))
    out = tmp_path / "nft.h5"
    res = CliRunner().invoke(main, ["nft", str(cfg), "-o", str(out), "-q", *extra])
    return res, out


def _at_fn(value):
    return lambda surface, fn, *a, **k: float(fn) == value


CASES = {
    # the pressing normal solve of the second level
    "pressing": (tangential, "solve_normal", _at_fn(0.15),
                 "level 1 (fn = 0.15 MPa), realization 0, pressing: normal BEM solve: "),
    # kn's two normal solves of the third level
    "kn": (campaign, "solve_normal", lambda surface, fn, *a, **k: fn > 0.29,
           "level 2 (fn = 0.3 MPa), realization 0, kn: normal BEM solve: "),
    # the full-stick solve of kt (tau = inf)
    "kt": (tangential, "solve_tresca", lambda ops, b, on, tau, *a, **k: tau == np.inf,
           "level 0 (fn = 0.05 MPa), realization 0, kt: tangential BEM solve: "),
    # a Tresca increment of the slide (finite tau)
    "sliding": (tangential, "solve_tresca", lambda ops, b, on, tau, *a, **k: tau < np.inf,
                "level 0 (fn = 0.05 MPa), realization 0, sliding step "),
    # the companion grid's pressing (meso.bem.solve_normal is the companion's only)
    "companion": (bem, "solve_normal", lambda *a, **k: True,
                  "level 0 (fn = 0.05 MPa), realization 0, companion grid, pressing: "),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_failed_bem_solve_exits_1_with_one_line_naming_level_realization_and_solve(
        tmp_path, monkeypatch, case):
    """Each solve of the campaign with its iteration limit at 1: ``mmc nft`` exits 1, prints
    one line ``... BEM solve failed at level i (fn = ... MPa), realization k, <solve>:
    <the solver's message>`` without a traceback, and leaves no artifact."""
    module, name, when, expected = CASES[case]
    monkeypatch.setattr(module, name, _limited(getattr(module, name), when))
    res, out = _nft(tmp_path)
    assert res.exit_code == 1, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1, res.output
    assert lines[0].startswith("mmc: error: numerical failure: BEM solve failed at "), lines
    assert expected in lines[0], lines[0]
    assert re.search(r"> tol 0.0001 after \d+ iterations", lines[0]), lines[0]
    assert "Traceback" not in res.output
    if case == "sliding":
        assert "(u = " in lines[0] and " mm): tangential BEM solve: " in lines[0]
    assert not out.exists() and not list(tmp_path.glob("*.h5*"))


def test_a_failure_in_a_later_realization_names_it(tmp_path, monkeypatch):
    """The realization named is the one that failed: the second surface's pressing at its
    first level (the campaign presses realization 0's levels, then realization 1's)."""
    calls = []

    def second_surface(surface, fn, *a, **k):
        if not calls or calls[-1] is not surface:
            calls.append(surface)
        return len(calls) > 1 and float(fn) == 0.05

    monkeypatch.setattr(tangential, "solve_normal",
                        _limited(tangential.solve_normal, second_surface))
    res, out = _nft(tmp_path)
    assert res.exit_code == 1, res.output
    assert "level 0 (fn = 0.05 MPa), realization 1, pressing: " in res.output, res.output
    assert not out.exists()


def test_the_stages_error_keeps_the_solvers_as_its_cause(tmp_path, monkeypatch):
    """The campaign of the stage (stages/_bem.py) re-raises with the level's index in nft.fn
    and the realization prepended; its __cause__ is the normal solver's own error."""
    from meso_macro.config import load_config
    from meso_macro.stages import _bem

    cfg = tmp_path / "scene.yaml"
    cfg.write_text(yaml.safe_dump(SCENE))
    monkeypatch.setattr(tangential, "solve_normal",
                        _limited(tangential.solve_normal, _at_fn(0.3)))
    with pytest.raises(NumericalError) as info:
        _bem.campaign(load_config(cfg), levels=[2], realizations=[1])
    err = info.value
    assert str(err).startswith("BEM solve failed at level 2 (fn = 0.3 MPa), realization 1, "
                               "pressing: normal BEM solve: "), str(err)
    assert str(err.__cause__).startswith("normal BEM solve: error ")
    assert not isinstance(err.__cause__, campaign.SolveError)


def _wavy(n=32, lam=1.0, g=1e-3, E=1.5, nu=0.49, tau=0.4):
    """Westergaard's wavy surface ``h = g cos(2 pi x / lambda)`` on n x n pixels (as in
    tests/test_bem_normal.py) and its full-contact pressure ``p* = pi E* g / lambda``."""
    x = (np.arange(n) + 0.5) * lam / n
    h = np.tile(g * np.cos(2 * np.pi * x / lam), (n, 1))
    return bem.BemSurface(h, lam / n, lam / n, E, nu, tau), np.pi * E / (1 - nu ** 2) * g / lam


def test_the_solvers_error_is_the_cause_of_the_campaigns():
    """run_campaign raises a NumericalError naming its level and solve, with the solver's
    own error as its __cause__."""
    s, p_star = _wavy()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tangential, "solve_normal", _limited(tangential.solve_normal))
        with pytest.raises(NumericalError) as info:
            campaign.run_campaign(s, [0.5 * p_star], [0.0, 1e-5], 1e-6)
    err = info.value
    assert str(err).startswith(f"BEM solve failed at level 0 (fn = {0.5 * p_star:g} MPa), "
                               "pressing: normal BEM solve: ")
    assert isinstance(err.__cause__, NumericalError) and str(err.__cause__) == err.reason


def test_normal_stiffness_is_inf_on_full_contact_only():
    """Above Westergaard's p* every pixel carries pressure: no gap is left and kn = inf.
    Below it kn is finite and positive."""
    s, p_star = _wavy()
    full = bem.solve_normal(s, 1.2 * p_star, 1e-8)
    assert bool(np.all(full.pressure > 0.0))
    assert campaign.normal_stiffness(s, 1.2 * p_star, full.pressure, 1e-8) == np.inf
    part = bem.solve_normal(s, 0.5 * p_star, 1e-8)
    kn = campaign.normal_stiffness(s, 0.5 * p_star, part.pressure, 1e-8)
    assert np.isfinite(kn) and kn > 0.0


def test_a_mean_gap_that_does_not_close_without_full_contact_raises(monkeypatch):
    """Two normal solves returning the same mean gap on a partial contact: a numerical
    failure (NumericalError naming the normal stiffness), not a rigid interface."""
    s, p_star = _wavy()
    part = bem.solve_normal(s, 0.5 * p_star, 1e-8)
    assert not bool(np.all(part.pressure > 0.0))
    same = part._replace(gap_mean=1e-4)
    monkeypatch.setattr(campaign, "solve_normal", lambda *a, **k: same)
    assert isinstance(same, NormalSolution)
    with pytest.raises(NumericalError, match="normal stiffness: the mean gap does not close"):
        campaign.normal_stiffness(s, 0.5 * p_star, part.pressure, 1e-8)


def test_nft_model_auto_names_a_judged_pressure_that_is_not_a_level(tmp_path, monkeypatch):
    """``nft.model: auto`` judges at ``fit.fn_ref`` (0.25 MPa, between the levels): its
    failure names that pressure (no index in nft.fn) and realization 0."""
    monkeypatch.setattr(tangential, "solve_normal",
                        _limited(tangential.solve_normal, _at_fn(0.25)))
    res, out = _nft(tmp_path, "--set", "nft.model=auto")
    assert res.exit_code == 1, res.output
    assert res.output.strip().endswith("(fn = 0.25 MPa)"), res.output
    assert ("numerical failure: BEM solve failed at fn = 0.25 MPa, realization 0, pressing: "
            "normal BEM solve: ") in res.output, res.output
    assert not out.exists()
