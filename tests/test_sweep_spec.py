"""The sweep file and its plan: variants, names, which artifacts are shared, up-front checks.

No job runs here: these are the pure parts of `mmc sweep` (and the CLI's bad-input paths).
"""
import json
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.errors import InputError
from meso_macro.sweep.plan import build_plan
from meso_macro.sweep.spec import (first_stage, key_labels, load_sweep, stage_values,
                                   subset_name, value_label)

ROOT = Path(__file__).resolve().parents[1]


def sweep_file(tmp_path, doc, scene=None):
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene or {"surface": {"n": 20}}))
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False) if isinstance(doc, dict) else doc)
    return p


def test_the_grid_product_plus_the_explicit_variants_gives_every_variant_once(tmp_path):
    """2 x 3 grid = 6 variants in product order; an explicit variant is appended, and one equal
    to a grid variant is not repeated."""
    p = sweep_file(tmp_path, {"scene": "scene.yaml",
                              "grid": {"surface.rz": [0.02, 0.03], "fem.press": [0.2, 0.25, 0.3]},
                              "variants": [{"surface.rz": 0.02, "fem.press": 0.2},
                                           {"fem.press": 0.45, "localize.all_nodes": True}]})
    s = load_sweep(p)
    assert s.keys == ["surface.rz", "fem.press", "localize.all_nodes"]
    assert [v.name for v in s.variants] == [
        "rz-0.02_press-0.2", "rz-0.02_press-0.25", "rz-0.02_press-0.3", "rz-0.03_press-0.2",
        "rz-0.03_press-0.25", "rz-0.03_press-0.3", "press-0.45_all_nodes-true"]
    assert s.scene == (tmp_path / "scene.yaml").resolve()


def test_names_are_readable_stable_and_tell_point_sets_apart():
    """Numbers as their shortest text, booleans as YAML, lists joined by ',', point sets by
    their names plus 6 hex digits of their content; labels collide only with a full key."""
    assert value_label(0.0565) == "0.0565" and value_label(1e-5) == "1e-05"
    assert value_label(True) == "true" and value_label(None) == "null"
    assert value_label([0.1, 0.25]) == "0.1,0.25"
    a = value_label({"c": [0.0, 0.0]})
    b = value_label({"c": [1.0, 0.0]})
    assert a.startswith("c~") and b.startswith("c~") and a != b
    assert a == value_label({"c": [0.0, 0.0]})
    assert value_label("a b/c") == "a~b~c"
    labels = key_labels(["fem.law.mu", "fem.press", "other.mu"])
    assert labels == {"fem.law.mu": "fem.law.mu", "fem.press": "press", "other.mu": "other.mu"}
    assert subset_name({}, labels) == "base"


def test_each_stage_depends_on_its_sections_and_on_those_of_its_upstream():
    """nft: surface, material, nft, preset; fit: + fit; fem: + fem; localize: + localize.
    A key of a section no stage lists (a future one) is read from the NFT on (safe)."""
    assert [first_stage(k) for k in ("surface.rz", "material.E", "preset", "nft.n_u",
                                     "fit.evolution", "fem.press", "fem.mesh.h_far",
                                     "localize.points", "newsection.k")] == [
        "nft", "nft", "nft", "nft", "fit", "fem", "fem", "localize", "nft"]
    v = {"surface.rz": 0.02, "fit.evolution": "log", "fem.press": 0.3, "localize.subsample": 2}
    assert stage_values(v, "nft") == {"surface.rz": 0.02}
    assert stage_values(v, "fit") == {"surface.rz": 0.02, "fit.evolution": "log"}
    assert stage_values(v, "localize") == v


def test_the_plan_shares_the_nft_and_fit_of_every_press_and_names_them_by_their_subset(
        tmp_path):
    """rz x press x evolution (2 x 2 x 2): 2 NFTs (by rz), 4 fits (rz, evolution), 8 FE runs;
    every job's --set lines are the overrides of its subset as JSON (YAML) values."""
    p = sweep_file(tmp_path, {"scene": "scene.yaml", "grid": {
        "surface.rz": [0.02, 0.03], "fem.press": [0.2, 0.3], "fit.evolution": ["cot", "log"]}})
    plan = build_plan(load_sweep(p), "mmc", tmp_path / "out")
    assert sorted(plan["jobs"]["nft"]) == ["rz-0.02", "rz-0.03"]
    assert sorted(plan["jobs"]["fit"]) == ["rz-0.02_evolution-cot", "rz-0.02_evolution-log",
                                           "rz-0.03_evolution-cot", "rz-0.03_evolution-log"]
    assert len(plan["jobs"]["fem"]) == 8 and len(plan["jobs"]["localize"]) == 8
    fem = plan["jobs"]["fem"]["rz-0.03_press-0.3_evolution-log"]
    assert fem["sets"] == ["surface.rz=0.03", "fem.press=0.3", 'fit.evolution="log"']
    assert fem["upstream"] == {"fit": "fit/rz-0.03_evolution-log.h5"}
    loc = plan["jobs"]["localize"]["rz-0.03_press-0.3_evolution-log"]
    assert loc["upstream"] == {"fem": "fem/rz-0.03_press-0.3_evolution-log.h5",
                               "nft": "nft/rz-0.03.h5"}
    assert plan["scene"] == "../scene.yaml"      # relative to the sweep directory
    assert json.loads(json.dumps(plan)) == plan


def test_the_paper_sweep_file_expresses_the_paper_study():
    """configs/sweeps/paper.yaml: 2 NFTs, 2 fits, the 5 FE runs of `make paper`, 6
    localizations (the paper's 5 and the centre of Rz 56.5 um at 0.25 mm)."""
    plan = build_plan(load_sweep(ROOT / "configs" / "sweeps" / "paper.yaml"), "mmc", ROOT)
    assert sorted(plan["jobs"]["nft"]) == ["rz-0.02", "rz-0.0565"]
    assert sorted(plan["jobs"]["fem"]) == sorted(
        ["rz-0.02_press-0.25", "rz-0.02_press-0.35", "rz-0.02_press-0.45",
         "rz-0.0565_press-0.25", "rz-0.0565_press-0.35"])
    assert len(plan["jobs"]["localize"]) == 6


@pytest.mark.parametrize("doc, where", [
    ({"scene": "scene.yaml", "grid": {"fem.prss": [0.2]}}, "grid: 'fem.prss' is not a config "
     "key (did you mean 'fem.press'?)"),
    ({"scene": "scene.yaml", "grid": {"fem.mesh": [0.2]}}, "grid: 'fem.mesh' is a section"),
    ({"scene": "scene.yaml", "grid": {"fem.press": 0.2}}, "grid: fem.press: must be a "
     "non-empty list"),
    ({"scene": "scene.yaml", "variants": [{"surface.zz": 1}]}, "variants[0]: 'surface.zz' "
     "is not a config key"),
    ({"scene": "nope.yaml", "grid": {}}, "scene: 'nope.yaml': no such config file"),
    ({"scene": "scene.yaml", "grids": {}}, "grids: unknown key; valid: scene, grid, variants"),
    ("scene: [unclosed\n", "malformed YAML"),
])
def test_a_bad_sweep_file_is_one_line_naming_the_file_and_key(tmp_path, doc, where):
    """Checked up front against the config schema, before any job: exit 2, one line, the
    sweep file's path and the key, nothing written to the sweep directory."""
    p = sweep_file(tmp_path, doc)
    with pytest.raises(InputError) as e:
        load_sweep(p)
    assert str(e.value).startswith(str(p.resolve())) and where in str(e.value)
    r = CliRunner().invoke(main, ["sweep", str(p), "-d", str(tmp_path / "out")])
    assert r.exit_code == 2
    assert r.output.count("\n") == 1 and r.output.startswith("mmc: error: ")
    assert "Traceback" not in r.output and not (tmp_path / "out").exists()


def test_a_bad_scene_in_a_sweep_file_names_the_scene_and_its_key(tmp_path):
    """The scene config is loaded once up front: its own errors are the stages' messages."""
    p = sweep_file(tmp_path, {"scene": "scene.yaml", "grid": {"fem.press": [0.2]}},
                   scene={"surface": {"rz": -1}})
    r = CliRunner().invoke(main, ["sweep", str(p), "-d", str(tmp_path / "out")])
    assert r.exit_code == 2 and "scene.yaml: surface.rz:" in r.output


def test_an_unknown_profile_and_a_folder_without_a_plan_are_one_line_errors(tmp_path):
    """`--profile nope` names where it looked; `mmc report` of a non-sweep folder says so."""
    p = sweep_file(tmp_path, {"scene": "scene.yaml", "grid": {"fem.press": [0.2]}})
    r = CliRunner().invoke(main, ["sweep", str(p), "-d", str(tmp_path / "o"), "-n",
                                  "--profile", "nope"])
    assert r.exit_code == 2 and "--profile: no profile 'nope'" in r.output
    r = CliRunner().invoke(main, ["report", str(tmp_path)])
    assert r.exit_code == 2 and "not a sweep directory" in r.output


def test_a_job_stopped_by_an_interrupt_is_missing_and_a_job_that_reported_an_error_failed(
        tmp_path):
    """summary.csv's status of a variant whose artifact is absent: ``failed`` only when the
    job's log ends in an mmc error; an interrupted job (mmc's ``interrupted; ...``, a
    KeyboardInterrupt before mmc's handler, or a job killed before it wrote a line) is
    ``missing``: the rerun makes it."""
    from meso_macro.sweep.collect import _status

    logs = tmp_path / "logs" / "nft"
    logs.mkdir(parents=True)
    variant = {"artifacts": {"nft": "nft/a.h5"}}
    cases = {"mmc: error: interrupted; no artifact written": "missing",
             "Traceback (most recent call last):\nKeyboardInterrupt": "missing",
             "": "missing",
             "mmc: error: --set: nft.n_u: 0 is out of range: must be >= 2": "failed"}
    for text, want in cases.items():
        (logs / "a.log").write_text(text)
        _, st = _status(tmp_path, variant)
        assert (st["status"], st["failed_stage"]) == (want, "nft"), text
    (logs / "a.log").unlink()
    assert _status(tmp_path, variant)[1]["status"] == "missing"
