"""The config loader: defaults, types, ranges, unknown keys, overrides, presets."""

import math

import pytest

from meso_macro.config import (PRESETS, SCHEMA, all_keys, default_config, dump_config,
                               load_config, resolve)
from meso_macro.errors import ConfigError


def test_every_key_has_a_unit_a_doc_and_a_default_that_passes_its_own_check():
    """The schema documents itself: every default is valid under its own Key."""
    from meso_macro.config import check_value

    for name, k in all_keys():
        assert k.unit and k.doc, name
        check_value(k.default, k, "schema", name)


def test_defaults_resolve_and_round_trip_through_yaml(tmp_path):
    """dump_config(resolve(x)) re-loads to the same dict."""
    cfg = resolve({})
    assert cfg == default_config() | {"preset": "default"}
    p = tmp_path / "c.yaml"
    p.write_text(dump_config(cfg))
    assert load_config(p) == cfg


@pytest.mark.parametrize("raw, key", [
    ({"surface": {"rzz": 0.02}}, "surface.rzz"),
    ({"surfce": {}}, "surfce"),
    ({"fem": {"mesh": {"h_contct": 0.2}}}, "fem.mesh.h_contct"),
])
def test_unknown_keys_are_rejected_with_the_nearest_valid_key(raw, key):
    with pytest.raises(ConfigError) as e:
        resolve(raw, where="scene.yaml")
    msg = str(e.value)
    assert msg.startswith(f"scene.yaml: {key}: unknown key (did you mean")
    assert "\n" not in msg


@pytest.mark.parametrize("raw, key, words", [
    ({"fem": {"radius": -1.0}}, "fem.radius", "out of range"),
    ({"material": {"nu": 0.5}}, "material.nu", "< 0.5"),
    ({"material": {"E": float("nan")}}, "material.E", "finite"),
    ({"nft": {"fn": []}}, "nft.fn", "at least 1"),
    ({"nft": {"fn": [0.2, 0.1]}}, "nft.fn", "strictly increasing"),
    ({"nft": {"fn": [0.1, -0.2]}}, "nft.fn[1]", "out of range"),
    ({"surface": {"n": 2.5}}, "surface.n", "integer"),
    ({"surface": {"n": "ten"}}, "surface.n", "not an integer"),
    ({"fem": {"half": "yes"}}, "fem.half", "true or false"),
    ({"fit": {"evolution": "exp"}}, "fit.evolution", "cot, log"),
    ({"fem": {"press": 20.0}}, "fem.press", "smaller than fem.radius"),
    ({"localize": {"times": [1.0, 0.5, 2.0]}}, "localize.times", "increasing"),
    ({"localize": {"points": {"c": [0.0]}}}, "localize.points", "[x, y]"),
    ({"material": 3}, "material", "mapping"),
])
def test_bad_values_name_the_key_and_what_is_allowed(raw, key, words):
    with pytest.raises(ConfigError) as e:
        resolve(raw, where="scene.yaml")
    msg = str(e.value)
    assert msg.startswith(f"scene.yaml: {key}: "), msg
    assert words in msg and "\n" not in msg


def test_set_overrides_are_yaml_parsed_and_applied_in_order():
    cfg = resolve({"nft": {"realizations": 5}},
                  ["nft.realizations=3", "nft.fn=[0.1, 0.2]", "fem.law.alpha_n=null",
                   "nft.realizations=4"])
    assert cfg["nft"]["realizations"] == 4
    assert cfg["nft"]["fn"] == [0.1, 0.2]
    assert cfg["fem"]["law"]["alpha_n"] is None


def test_a_bad_override_is_reported_against_set():
    with pytest.raises(ConfigError, match=r"^--set: nft.u_mx: unknown key \(did you mean 'u_max'"):
        resolve({}, ["nft.u_mx=1"])
    with pytest.raises(ConfigError, match="section.key=value"):
        resolve({}, ["nft.u_max"])


def test_presets_apply_under_the_files_own_values():
    cfg = resolve({"preset": "fast", "nft": {"realizations": 7}})
    assert cfg["preset"] == "fast"
    assert cfg["nft"]["realizations"] == 7                 # the file wins
    assert cfg["nft"]["n_u"] == PRESETS["fast"]["nft"]["n_u"]
    fine = resolve({}, ["preset=fine"])
    assert fine["nft"]["realizations"] == PRESETS["fine"]["nft"]["realizations"]


def test_an_explicit_preset_wins_over_the_files_knobs_but_not_over_set(tmp_path):
    """`--preset fine` on a scene file that spells out every knob still gives the fine knobs."""
    from pathlib import Path

    paper = Path(__file__).resolve().parents[1] / "configs" / "paper-rz20.yaml"
    fine = load_config(paper, preset="fine")
    assert fine["preset"] == "fine"
    assert fine["nft"]["realizations"] == PRESETS["fine"]["nft"]["realizations"]
    assert fine["fem"]["dt"] == PRESETS["fine"]["fem"]["dt"]
    assert fine["fem"]["press"] == load_config(paper)["fem"]["press"]      # physics untouched
    both = load_config(paper, ["nft.realizations=5"], preset="fine")
    assert both["nft"]["realizations"] == 5
    assert load_config(paper, ["preset=fast"])["nft"]["n_u"] == PRESETS["fast"]["nft"]["n_u"]


def test_integers_given_as_whole_floats_become_ints_and_floats_stay_floats():
    cfg = resolve({"surface": {"n": 40.0, "rz": 0}})
    assert cfg["surface"]["n"] == 40 and isinstance(cfg["surface"]["n"], int)
    assert isinstance(cfg["surface"]["rz"], float) and cfg["surface"]["rz"] == 0.0


def test_exponent_numbers_without_a_decimal_point_are_numbers(tmp_path):
    """PyYAML (YAML 1.1) reads ``1e-3`` as a string; a number key takes it as 0.001, in a
    file, in --set and in lists; a word stays an error."""
    p = tmp_path / "c.yaml"
    p.write_text("fem:\n  dt: 1e-3\n  dt_min: 5E-7\nnft:\n  fn: [1e-2, 2.5e-1]\n")
    cfg = load_config(p, ["fem.checkpoint_every=1e2", "surface.n=1e2"])
    assert cfg["fem"]["dt"] == 1e-3 and cfg["fem"]["dt_min"] == 5e-7
    assert cfg["nft"]["fn"] == [0.01, 0.25] and cfg["fem"]["checkpoint_every"] == 100.0
    assert cfg["surface"]["n"] == 100 and isinstance(cfg["surface"]["n"], int)
    with pytest.raises(ConfigError, match="fem.dt"):
        resolve({"fem": {"dt": "1e-3 s"}})


def test_missing_and_malformed_files_are_clear_one_line_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("surface: {rz: 0.02\n")
    with pytest.raises(ConfigError) as e:
        load_config(bad)
    assert str(e.value).startswith(f"{bad}: malformed YAML at line")
    lst = tmp_path / "list.yaml"
    lst.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="YAML mapping"):
        load_config(lst)


def test_schema_sections_include_the_interface_keys():
    """docs/config.md (Fixed names) lists these section and key names."""
    fixed = {"surface": ["rz", "beta", "n", "side", "seed"], "material": ["E", "nu", "tau"],
             "nft": ["fn", "realizations", "u_max", "n_u"], "fit": ["fn_ref", "evolution"],
             "fem": ["radius", "press", "velocity", "slide", "dt", "half", "mesh", "law",
                     "newton"],
             "localize": ["points", "times"]}
    for sec, keys in fixed.items():
        for k in keys:
            assert k in SCHEMA[sec], f"{sec}.{k}"
    assert set(SCHEMA["fem"]["mesh"]) >= {"h_contact", "r_refine", "h_far"}
    assert set(SCHEMA["fem"]["law"]) >= {"type", "mu", "alpha_n", "alpha_t"}
    assert set(SCHEMA["fem"]["newton"]) >= {"tol", "max_iter"}
    assert not math.isnan(default_config()["material"]["E"])


def test_every_kind_in_the_schema_has_a_checker_and_a_name():
    """Validation is a table kind -> checker: every key's kind is in it and named in words,
    and every checker returns a key's own default unchanged (the defaults are valid)."""
    from meso_macro.config import CHECKERS, check_value, type_name

    for name, k in all_keys():
        assert k.kind in CHECKERS, name
        assert type_name(k), name
        assert check_value(k.default, k, key=name) == k.default, name


CONFIGS = sorted((__import__("pathlib").Path(__file__).resolve().parents[1] / "configs")
                 .glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_every_shipped_config_resolves(path):
    """Each example in configs/ loads: its keys known, its values in range."""
    assert load_config(path)["nft"]["fn"]


@pytest.mark.parametrize("rz", ["rz20", "rz56"])
def test_the_paper_bem_configs_are_the_gw_ones_with_only_the_nft_model_changed(rz):
    """configs/paper-<rz>-bem.yaml is configs/paper-<rz>.yaml on the BEM: every section but
    nft identical (the same surface, rubber, law and FE), nft.model = bem."""
    root = CONFIGS[0].parent
    gw, bem = load_config(root / f"paper-{rz}.yaml"), load_config(root / f"paper-{rz}-bem.yaml")
    assert bem["nft"]["model"] == "bem" and gw["nft"]["model"] == "gw"
    for sec in gw:
        if sec not in ("nft", "localize"):
            assert bem[sec] == gw[sec], sec
    assert bem["nft"]["fn"] == gw["nft"]["fn"]
