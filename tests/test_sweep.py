"""`mmc sweep` end to end: a 2 x 2 sweep of the quick scene run by Snakemake with --cores 2.

The scene is configs/quick.yaml cut down (20 x 20 lattice, 1 realization, 0.3 mm of sliding, no
field output) so that the 13 jobs take seconds.  Snakemake's own completion is the handshake:
every check runs after `mmc sweep` returned; reruns are detected from Snakemake's job list and
from the artifacts' nanosecond mtimes, never from timing.
"""
import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main

pytest.importorskip("snakemake")

ROOT = Path(__file__).resolve().parents[1]
SCENE = {
    "surface": {"n": 20, "side": 0.2},
    "nft": {"fn": [0.1, 0.25, 0.3], "realizations": 1, "n_u": 41},
    "fem": {"slide": 0.3, "dt": 0.3, "n_press": 3, "field_every": 0, "xdmf": False},
    "localize": {"points": {"center": [0.0, 0.0]}},
}
GRID = {"surface.rz": [0.02, 0.03], "fem.press": [0.2, 0.25]}
VARIANTS = ["rz-0.02_press-0.2", "rz-0.02_press-0.25", "rz-0.03_press-0.2", "rz-0.03_press-0.25"]


def write_sweep(folder: Path, grid=None, variants=None, name="sweep.yaml") -> Path:
    """A sweep file next to a copy of the quick scene with the cuts of SCENE."""
    scene = yaml.safe_load((ROOT / "configs" / "quick.yaml").read_text())
    for sec, vals in SCENE.items():
        scene[sec].update(vals)
    text = yaml.safe_dump(scene)
    if not (folder / "scene.yaml").is_file() or (folder / "scene.yaml").read_text() != text:
        (folder / "scene.yaml").write_text(text)     # a touched scene would rerun everything
    doc = {"scene": "scene.yaml", "grid": grid if grid is not None else GRID}
    if variants:
        doc["variants"] = variants
    (folder / name).write_text(yaml.safe_dump(doc, sort_keys=False))
    return folder / name


def mmc_sweep(sweep, out, *args):
    """Run `mmc sweep` as a user would; returns the CompletedProcess (stdout + stderr)."""
    return subprocess.run([sys.executable, "-m", "meso_macro.cli", "sweep", str(sweep), "-d",
                           str(out), *args], capture_output=True, text=True)


def mtimes(folder: Path) -> dict:
    """``{stage/name.h5: mtime in ns}`` of the artifacts (not fem checkpoints)."""
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns
            for p in folder.glob("*/*.h5") if ".ckpt" not in p.name}


def summary(folder: Path) -> list[dict]:
    with open(folder / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def ran_jobs(output: str) -> list[str]:
    """The rules Snakemake started ("rule fem:" blocks of its log), without the `all` target."""
    return [ln.split()[1].rstrip(":") for ln in output.splitlines()
            if ln.startswith(("rule ", "localrule ")) and not ln.startswith("localrule all")]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The 2 x 2 sweep, run once with --cores 2: (folder, sweep file, out dir, process)."""
    folder = tmp_path_factory.mktemp("sweep")
    sweep = write_sweep(folder)
    out = folder / "out"
    proc = mmc_sweep(sweep, out, "--cores", "2")
    return folder, sweep, out, proc


def copy_of(swept, tmp_path):
    """A copy of the swept folder (mtimes kept) that a test may change."""
    folder = tmp_path / "copy"
    shutil.copytree(swept[0], folder, copy_function=shutil.copy2)
    return folder, folder / "sweep.yaml", folder / "out"


def test_a_2x2_sweep_makes_every_artifact_and_shares_the_nft_and_fit_across_presses(swept):
    """Two roughness levels x two presses: 2 NFTs and 2 fits (one per Rz, shared by both
    presses), 4 FE runs and 4 localizations; summary.csv has one ok row per variant with the
    swept keys as columns and the headline numbers after them."""
    _, _, out, proc = swept
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert sorted(mtimes(out)) == sorted(
        [f"nft/rz-{r}.h5" for r in ("0.02", "0.03")] + [f"fit/rz-{r}.h5" for r in ("0.02", "0.03")]
        + [f"fem/{v}.h5" for v in VARIANTS] + [f"loc/{v}.h5" for v in VARIANTS])
    assert sorted(ran_jobs(proc.stdout + proc.stderr)) == sorted(["nft"] * 2 + ["fit"] * 2 + ["fem"] * 4
                                                   + ["localize"] * 4)
    rows = summary(out)
    assert [r["variant"] for r in rows] == VARIANTS
    assert list(rows[0])[:4] == ["variant", "surface.rz", "fem.press", "status"]
    assert {r["status"] for r in rows} == {"ok"}
    by = {r["variant"]: r for r in rows}
    # the shared NFT gives both presses the same mu_ss and fit; the FE differs with the press
    a, b = by["rz-0.02_press-0.2"], by["rz-0.02_press-0.25"]
    assert a["mu_ss@fn=0.25"] == b["mu_ss@fn=0.25"] and a["alpha_t"] == b["alpha_t"]
    assert float(b["fem_fz_press_N"]) > float(a["fem_fz_press_N"]) > 0
    assert by["rz-0.03_press-0.2"]["alpha_n"] != a["alpha_n"]
    for r in rows:
        assert 0 < float(r["fem_mu"]) < 2 and float(r["closure@center"]) >= 0


def test_a_rerun_of_a_finished_sweep_runs_no_job_and_touches_no_artifact(swept):
    """Snakemake finds every artifact up to date: no job starts, every mtime is unchanged."""
    _, sweep, out, _ = swept
    before = mtimes(out)
    proc = mmc_sweep(sweep, out, "--cores", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Nothing to be done" in proc.stdout + proc.stderr
    assert ran_jobs(proc.stdout + proc.stderr) == [] and mtimes(out) == before


def test_changing_one_press_reruns_only_the_fe_and_localization_of_that_press(swept, tmp_path):
    """fem.press [0.2, 0.25] -> [0.2, 0.3]: the two new FE runs and their localizations run;
    the NFTs, fits and the press-0.2 artifacts are reused untouched."""
    folder, sweep, out = copy_of(swept, tmp_path)
    before = mtimes(out)
    write_sweep(folder, {"surface.rz": [0.02, 0.03], "fem.press": [0.2, 0.3]})
    proc = mmc_sweep(sweep, out, "--cores", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert sorted(ran_jobs(proc.stdout + proc.stderr)) == ["fem", "fem", "localize", "localize"]
    after = mtimes(out)
    kept = [k for k in before if "press-0.25" not in k]
    assert all(after[k] == before[k] for k in kept)
    assert {k for k in after if k not in before} == {
        f"{s}/rz-{r}_press-0.3.h5" for s in ("fem", "loc") for r in ("0.02", "0.03")}
    assert [r["variant"] for r in summary(out)] == [v.replace("0.25", "0.3") for v in VARIANTS]


def test_a_missing_artifact_after_an_interruption_is_the_only_job_rerun(swept, tmp_path):
    """An interrupted sweep leaves some artifacts missing (mmc writes atomically): the rerun
    makes exactly those and leaves the others alone."""
    _, sweep, out = copy_of(swept, tmp_path)
    (out / "loc" / "rz-0.03_press-0.25.h5").unlink()
    before = mtimes(out)
    proc = mmc_sweep(sweep, out, "--cores", "2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert ran_jobs(proc.stdout + proc.stderr) == ["localize"]
    after = mtimes(out)
    assert all(after[k] == before[k] for k in before)
    assert "loc/rz-0.03_press-0.25.h5" in after


def test_a_sweep_interrupted_by_ctrl_c_keeps_its_artifacts_and_the_rerun_makes_the_rest(
        tmp_path):
    """Ctrl-C (SIGINT to the process group) when Snakemake reports the first finished FE job
    (its log line is the hand-shake): exit 130 with mmc's one-line note; the rerun leaves
    every artifact that existed untouched and makes exactly the others; summary.csv lists the
    unfinished variants as missing."""
    import signal

    sweep = write_sweep(tmp_path, {"fem.press": [0.2, 0.25]})
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "meso_macro.cli", "sweep", str(sweep), "-d",
                             str(out), "--cores", "2"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    log = []
    for line in proc.stderr:            # Snakemake logs to stderr
        log.append(line)
        if line.startswith("Finished jobid:") and "(Rule: fem)" in line:
            os.killpg(proc.pid, signal.SIGINT)
            break
    log.append(proc.stderr.read())
    proc.wait(timeout=300)
    err = "".join(log)
    before = mtimes(out)
    assert any(k.startswith("fem/") for k in before), err
    if proc.returncode != 0:     # interrupted (it may have finished first on a fast machine)
        assert proc.returncode == 130, err
        assert ("mmc: error: interrupted; finished artifacts are kept; rerun mmc sweep to run "
                "only what is missing") in err
        assert [r["status"] in ("ok", "missing") for r in summary(out)] == [True, True]
    rerun = mmc_sweep(sweep, out, "--cores", "2")
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    after = mtimes(out)
    assert all(after[k] == before[k] for k in before)
    assert len(after) == 1 + 1 + 2 + 2
    assert len(ran_jobs(rerun.stdout + rerun.stderr)) == 6 - len(before)


def test_a_variant_with_an_invalid_value_fails_with_its_message_and_the_others_finish(
        swept, tmp_path):
    """localize.subsample [1, 2, 3, 0] on one (Rz, press): 0 is out of range (>= 1).  That
    job fails with the one-line mmc message in its log and in summary.csv; the other three
    localizations finish (--keep-going); mmc sweep exits 1 naming the failed variant."""
    folder, _, out = copy_of(swept, tmp_path)
    sweep = write_sweep(folder, {"surface.rz": [0.02], "fem.press": [0.2],
                                 "localize.subsample": [1, 2, 3, 0]}, name="bad.yaml")
    proc = mmc_sweep(sweep, out, "--cores", "2")
    assert proc.returncode == 1
    rows = {r["variant"]: r for r in summary(out)}
    bad = "rz-0.02_press-0.2_subsample-0"
    assert [rows[k]["status"] for k in sorted(rows)] == ["failed", "ok", "ok", "ok"]
    assert sorted(rows)[0] == bad and rows[bad]["failed_stage"] == "localize"
    assert "localize.subsample: 0 is out of range: must be >= 1" in rows[bad]["error"]
    log = (out / "logs" / "localize" / f"{bad}.log").read_text()
    assert log.startswith("mmc: error:") and "Traceback" not in log
    assert f"failed {bad}: localize: " in proc.stderr
    for k in ("1", "2", "3"):
        assert (out / "loc" / f"rz-0.02_press-0.2_subsample-{k}.h5").is_file()
    assert sorted(ran_jobs(proc.stdout + proc.stderr)) == ["localize"] * 4   # nft, fit, fem shared
    r = CliRunner().invoke(main, ["report", str(out)])
    assert r.exit_code == 0, r.output
    md = (out / "report.md").read_text()
    assert "3 of 4 variants finished" in md and "## Failed variants" in md
    assert f"| {bad} | failed | localize | --set: localize.subsample: 0 is out of range" in md


def test_the_slurm_profile_dry_run_lists_every_job_with_its_resources(tmp_path):
    """`-n --profile slurm` (snakemake-executor-plugin-slurm; no cluster needed): 13 jobs,
    each with mem_mb, runtime and the SLURM partition; the profile gives fem 2 threads and
    2400 MB, passed to BLAS/numba through the job's environment; nothing is run."""
    sweep = write_sweep(tmp_path)
    out = tmp_path / "out"
    proc = mmc_sweep(sweep, out, "-n", "--profile", "slurm")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    text = proc.stdout + proc.stderr
    blocks = [b for b in text.split("\nrule ")[1:] if not b.startswith("all:")]
    rules = [b.split(":", 1)[0] for b in blocks]
    assert sorted(rules) == sorted(["nft"] * 2 + ["fit"] * 2 + ["fem"] * 4 + ["localize"] * 4)
    for b in blocks:
        res = next(ln for ln in b.splitlines() if ln.strip().startswith("resources:"))
        assert "mem_mb=" in res and "runtime=" in res and "slurm_partition=" in res
    fem = [b for b in blocks if b.startswith("fem:")]
    assert all("threads: 2" in b and "mem_mb=2400" in b and "NUMBA_NUM_THREADS=2" in b
               and "--resume" in b for b in fem)
    assert not list(out.glob("*/*.h5"))


def test_mmc_report_tables_every_headline_number_and_draws_force_against_press(swept, tmp_path):
    """report.md: one table per stage (μ_ss per level, fitted law, FE forces and μ, closure,
    wall times) with a row per variant; figures: the steady friction force against the press
    with one line per roughness (and against Rz, one line per press); summary.csv rewritten
    with the same rows as `mmc sweep` wrote."""
    _, _, out = copy_of(swept, tmp_path)
    before = summary(out)
    r = CliRunner().invoke(main, ["report", str(out)])
    assert r.exit_code == 0, r.output
    assert summary(out) == before
    md = (out / "report.md").read_text()
    for title in ("## NFT: steady friction coefficient", "## Fit: identified law",
                  "## FE: force at the end of pressing", "## Localization: steady loop-closure",
                  "## Wall times", "## Trends"):
        assert title in md
    assert "Failed variants" not in md and "4 of 4 variants finished" in md
    assert md.count("| rz-0.03_press-0.25 |") == 6          # variants + 5 stage tables
    figs = {p.name for p in (out / "figures").glob("*.png")}
    assert {"fem_fx_steady_N-vs-press.png", "fem_fx_steady_N-vs-rz.png", "fem_mu-vs-press.png",
            "closure-center-vs-press.png"} <= figs
    assert all(f"figures/{f}" in md for f in figs)
