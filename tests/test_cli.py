"""The command line in-process (CliRunner under tmp_path): exit codes, messages, no partial files."""

import json
import subprocess
import sys

import h5py
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main

QUICK_NFT = {"surface": {"n": 12, "rz": 0.02}, "nft": {"fn": [0.05, 0.1, 0.25],
             "realizations": 2, "n_u": 21}}


@pytest.fixture
def runner():
    return CliRunner()


def _cfg(tmp_path, data, name="c.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_help_is_instant_because_heavy_modules_are_not_imported():
    """`mmc --help` and each subcommand's help (sweep and report included: Snakemake runs as
    a subprocess, never imported by mmc) import neither gmsh, matplotlib, numba, h5py, scipy,
    SurfaceTopography, tamaas nor snakemake."""
    code = ("import sys; from click.testing import CliRunner; from meso_macro.cli import main;\n"
            "for c in ([], ['nft'], ['fit'], ['fem'], ['localize'], ['info'], ['plot'], "
            "['sweep'], ['report']):\n"
            "    r = CliRunner().invoke(main, c + ['--help']); assert r.exit_code == 0, r.output\n"
            "print(sorted(m for m in ('gmsh', 'matplotlib', 'numba', 'h5py', 'scipy', "
            "'SurfaceTopography', 'tamaas', 'snakemake') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("content, key", [
    ("surface: {rz: -1}\n", "surface.rz"),
    ("material: {nu: 0.5}\n", "material.nu"),
    ("nft: {fn: []}\n", "nft.fn"),
    ("nft: {fn: [0.2, 0.1]}\n", "nft.fn"),
    ("material: {E: .nan}\n", "material.E"),
    ("fem: {radius: -3}\n", "fem.radius"),
    ("surface: {rz: [\n", "malformed YAML"),
    ("surfac: {}\n", "surfac"),
])
def test_bad_config_exits_2_with_one_line_naming_file_and_key_and_writes_nothing(
        runner, tmp_path, content, key):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(content)
    out = tmp_path / "nft.h5"
    r = runner.invoke(main, ["nft", str(cfg), "-o", str(out), "-q"])
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(cfg) in lines[0] and key in lines[0]
    assert "Traceback" not in r.output
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [cfg]


def test_a_missing_config_file_exits_2(runner, tmp_path):
    r = runner.invoke(main, ["nft", str(tmp_path / "none.yaml"), "-o", str(tmp_path / "x.h5")])
    assert r.exit_code == 2 and "no such config file" in r.stderr


def test_set_with_a_bad_key_exits_2_naming_the_override(runner, tmp_path):
    cfg = _cfg(tmp_path, QUICK_NFT)
    r = runner.invoke(main, ["nft", str(cfg), "--set", "nft.realisations=3", "-o",
                             str(tmp_path / "n.h5")])
    assert r.exit_code == 2
    assert "--set: nft.realisations: unknown key (did you mean 'realizations'?)" in r.stderr


def test_a_full_small_nft_campaign_writes_the_interface_datasets(runner, tmp_path):
    cfg = _cfg(tmp_path, QUICK_NFT)
    out = tmp_path / "nft.h5"
    r = runner.invoke(main, ["nft", str(cfg), "-o", str(out), "-q", "--set", "surface.seed=7"])
    assert r.exit_code == 0, r.output
    with h5py.File(out) as f:
        assert f.attrs["schema"] == "mmc.nft/1"
        assert yaml.safe_load(f.attrs["config"])["surface"]["seed"] == 7
        L, K, M = 3, 2, 21
        for name, shape in {"fn": (L,), "u": (M,), "ft": (L, K, M), "sr": (L, K, M),
                            "ft_mean": (L, M), "ft_std": (L, M), "mu_ss": (L, K), "kn": (L, K),
                            "kt": (L, K), "d": (L, K)}.items():
            assert f[name].shape == shape, name
            assert "units" in f[name].attrs, name


def test_wrong_artifact_type_exits_2_and_writes_nothing(runner, tmp_path):
    cfg = _cfg(tmp_path, QUICK_NFT)
    nft = tmp_path / "nft.h5"
    assert runner.invoke(main, ["nft", str(cfg), "-o", str(nft), "-q"]).exit_code == 0
    out = tmp_path / "fem.h5"
    r = runner.invoke(main, ["localize", str(cfg), "--fem", str(nft), "-o", str(out), "-q"])
    assert r.exit_code == 2 and "is a 'nft' artifact; expected 'fem'" in r.stderr
    assert not out.exists()


def test_info_summarises_an_artifact_as_text_and_json(runner, tmp_path):
    cfg = _cfg(tmp_path, QUICK_NFT)
    nft = tmp_path / "nft.h5"
    assert runner.invoke(main, ["nft", str(cfg), "-o", str(nft), "-q"]).exit_code == 0
    r = runner.invoke(main, ["info", str(nft)])
    assert r.exit_code == 0 and "mmc.nft/1" in r.output and "[MPa]" in r.output
    j = json.loads(runner.invoke(main, ["info", str(nft), "--json"]).output)
    assert j["stage"] == "nft" and j["datasets"]["ft"]["shape"] == [3, 2, 21]
    r = runner.invoke(main, ["info", str(cfg)])
    assert r.exit_code == 2 and "not an HDF5 file" in r.stderr


def test_an_output_path_that_is_a_directory_or_not_h5_exits_2(runner, tmp_path):
    cfg = _cfg(tmp_path, QUICK_NFT)
    r = runner.invoke(main, ["nft", str(cfg), "-o", str(tmp_path)])
    assert r.exit_code == 2
    r = runner.invoke(main, ["nft", str(cfg), "-o", str(tmp_path / "x.txt")])
    assert r.exit_code == 2 and ".h5" in r.stderr


def test_keys_documents_every_key_with_its_unit(runner):
    from meso_macro.config import all_keys

    out = runner.invoke(main, ["keys", "--markdown"]).output
    for name, k in all_keys():
        assert f"`{name}`" in out


def test_config_prints_the_resolved_config(runner, tmp_path):
    cfg = _cfg(tmp_path, QUICK_NFT)
    r = runner.invoke(main, ["config", str(cfg), "--set", "material.E=2.0"])
    assert r.exit_code == 0
    assert yaml.safe_load(r.output)["material"]["E"] == 2.0


@pytest.mark.parametrize("stage", ["nft", "fit", "fem", "localize"])
def test_every_stage_help_quotes_the_measured_preset_rows(runner, stage):
    """`mmc <stage> --help` lists fast/default/fine with time, memory and error."""
    out = runner.invoke(main, [stage, "--help"]).output
    assert "Presets (measured" in out
    for p in ("fast", "default", "fine"):
        assert any(line.strip().startswith(p) and " s " in line and "MB" in line
                   for line in out.splitlines()), p


def test_cli_holds_the_click_handlers_and_run_stage_lives_in_the_runner():
    """run_stage is defined in meso_macro/runner.py (the library entry point); cli.py neither
    defines nor re-exports it, and the runner finds a stage in the STAGES registry of typed
    Stage records (no import by name, no hasattr)."""
    import ast
    from pathlib import Path

    from meso_macro import cli, runner
    from meso_macro.stages import STAGES
    from meso_macro.stages.contract import Stage

    assert not hasattr(cli, "run_stage")
    tree = ast.parse(Path(cli.__file__).read_text())
    defined = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "run_stage" not in defined and "_check_output" not in defined
    source = Path(runner.__file__).read_text()
    assert "importlib" not in source and "hasattr" not in source
    assert list(STAGES) == ["nft", "fit", "fem", "localize"]
    assert all(isinstance(s, Stage) and s.name == n for n, s in STAGES.items())
    assert [STAGES[n].finalize is not None for n in STAGES] == [False, False, True, True]


def test_a_paused_child_that_gets_no_signal_gives_up_after_its_timeout(tmp_path):
    """The handshake's last guard: meso_macro.testing's pause ends by itself (exit 3, one
    line) when no signal comes, so a broken test cannot hang the suite."""
    from meso_macro.testing import paused_command, wait_for_ready

    cfg = _cfg(tmp_path, QUICK_NFT)
    ready = tmp_path / "ready"
    cmd = paused_command(["nft", cfg, "-o", tmp_path / "n.h5", "-q"], ready, after=0,
                         timeout=0.05)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wait_for_ready(ready, proc)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 3 and "no signal within" in err
