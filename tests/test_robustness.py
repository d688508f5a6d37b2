"""Interrupted and paused runs: Ctrl-C or kill leaves no partial artifact, a rerun completes,
and a stage paused at a progress update continues to the uninterrupted artifact.

A real signal to a real ``mmc`` process, at a known point: the child runs through
``python -m meso_macro.testing``, whose progress-bar factory pauses the stage at a chosen
update (the temporary artifact is open) and creates a ready file; the test waits for that
file, then signals, or creates the go file and the stage continues.  No sleep decides the
outcome, so a loaded machine only makes it slower.
"""

import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest
import yaml

from meso_macro.testing import TIMEOUT, paused_command, wait_for_ready

SMALL = {"surface": {"n": 20}, "nft": {"realizations": 2, "n_u": 11}}


def _start_paused(tmp_path, out):
    """``mmc nft`` paused after its first realization; returns (config, process, ready)."""
    cfg = tmp_path / "small.yaml"
    cfg.write_text(yaml.safe_dump(SMALL))
    ready = tmp_path / "ready"
    cmd = paused_command(["nft", cfg, "-o", out, "-q"], ready, after=1)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wait_for_ready(ready, proc), proc.communicate()
    ready.unlink()
    return cfg, proc


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_stage_leaves_no_partial_artifact_and_keeps_the_old_one(tmp_path, sig):
    """While the stage runs its temporary artifact exists beside the output; the signal makes
    mmc exit 130 with one line and no traceback, the temporary file is gone and the older
    artifact at the output path is untouched."""
    out = tmp_path / "nft.h5"
    out.write_bytes(b"previous result")          # an older artifact must survive
    cfg, proc = _start_paused(tmp_path, out)
    assert any(p.name.endswith(".tmp") for p in tmp_path.iterdir())
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    assert out.read_bytes() == b"previous result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nft.h5", "small.yaml"]


def test_a_rerun_after_an_interrupt_completes(tmp_path):
    """Ctrl-C mid-run leaves nothing; the same command rerun writes the whole artifact."""
    out = tmp_path / "nft.h5"
    cfg, proc = _start_paused(tmp_path, out)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130 and not out.exists()
    r = subprocess.run([sys.executable, "-m", "meso_macro.cli", "nft", str(cfg), "-o", str(out),
                        "-q"], capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        assert f.attrs["schema"] == "mmc.nft/1" and f["ft"].shape[1:] == (2, 11)


def test_a_kill_cannot_fall_between_creating_the_temporary_file_and_guarding_it(tmp_path,
                                                                               monkeypatch):
    """No race between the kill and the temporary file: SIGTERM's KeyboardInterrupt handler
    is installed before the temporary artifact is created (a kill in between would leave the
    file), and signals are held while it is created."""
    import tempfile

    from meso_macro import artifacts

    seen = []
    real = tempfile.mkstemp

    def spy(*a, **k):
        seen.append((signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)))
        return real(*a, **k)

    monkeypatch.setattr(tempfile, "mkstemp", spy)
    with artifacts.atomic_path(tmp_path / "x.h5") as tmp:
        assert tmp.exists()
    term, intr = seen[0]
    assert term is not signal.SIG_DFL and term is not signal.default_int_handler
    assert intr is not signal.default_int_handler          # held: delivered after creation
    assert signal.getsignal(signal.SIGTERM) is not term    # restored afterwards


# ------------------------------------------------ the pause harness on every stage
#: One small scene for the whole loop: GW NFT (protocols and light levels on), its fit, a
#: Coulomb FE run (3 pressing and 8 sliding steps) and two localized points.
LOOP = {"surface": {"n": 10, "side": 0.1},
        "nft": {"fn": [0.05, 0.1, 0.25], "realizations": 2, "n_u": 41, "u_max": 0.01},
        "fem": {"press": 0.25, "slide": 0.4, "dt": 0.05, "dt_max": 0.1, "n_press": 3,
                "field_every": 0, "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0},
                "law": {"type": "coulomb", "mu": 0.5}},
        "localize": {"points": {"center": [0.0, 0.0], "edge": [1.0, 0.0]}}}
#: nft.model auto on four sparse caps (it keeps GW after judging both levels on the BEM).
AUTO = {"surface": {"n": 2, "side": 0.08, "rz": 0.0},
        "nft": {"model": "auto", "fn": [0.01, 0.02], "model_tol": 0.05, "n_u": 5,
                "u_max": 0.01, "bem": {"pixels": 64, "tol": 1e-4}}}
#: stage -> (scene, the upstream options, progress updates before the pause); the pause is
#: never at a stage's last update, so it always falls inside the run.
PAUSES = {"nft": ("loop", (), 0), "nft-auto": ("auto", (), 0), "fit": ("loop", ("nft",), 0),
          "fem": ("loop", (), 3), "localize": ("loop", ("fem", "nft"), 0)}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The artifacts of uninterrupted runs of every entry of PAUSES, in process: the folder."""
    from meso_macro.runner import run_stage
    from meso_macro.progress import QUIET

    d = tmp_path_factory.mktemp("uninterrupted")
    for name, data in (("loop", LOOP), ("auto", AUTO)):
        (d / f"{name}.yaml").write_text(yaml.safe_dump(data))
    loop = d / "loop.yaml"
    run_stage("nft", loop, d / "nft.h5", bars=QUIET)
    run_stage("nft", d / "auto.yaml", d / "nft-auto.h5", bars=QUIET)
    run_stage("fit", loop, d / "fit.h5", bars=QUIET, upstream={"nft": d / "nft.h5"})
    run_stage("fem", loop, d / "fem.h5", bars=QUIET, options={"output": d / "fem.h5"})
    run_stage("localize", loop, d / "localize.h5", bars=QUIET,
              upstream={"fem": d / "fem.h5", "nft": d / "nft.h5"})
    return d


def _paused(ref, stage, out, ready, go=None):
    """``mmc <stage>`` of PAUSES paused at its update; returns the running process."""
    scene, ups, after = PAUSES[stage]
    args = [stage.split("-")[0], ref / f"{scene}.yaml", "-o", out, "-q"]
    for u in ups:
        args += [f"--{u}", ref / f"{u}.h5"]
    proc = subprocess.Popen(paused_command(args, ready, after=after, go=go),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert wait_for_ready(ready, proc), proc.communicate()
    return proc


def _datasets(path) -> dict:
    """Every dataset of an artifact but the FE's per-step wall times."""
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, o: out.__setitem__(n, o[()])
                     if isinstance(o, h5py.Dataset) and n != "newton/wall" else None)
    return out


@pytest.mark.parametrize("stage", list(PAUSES))
def test_every_stage_signalled_at_a_paused_progress_update_exits_130_and_writes_nothing(
        tmp_path, uninterrupted, stage):
    """The harness's bars reach every stage (nft on GW and on nft.model auto, fit, fem,
    localize): the child pauses inside the run, with its temporary artifact open, and SIGINT
    there ends it with exit 130, one message without a traceback, and no artifact or
    temporary file left."""
    out, ready = tmp_path / "out.h5", tmp_path / "ready"
    proc = _paused(uninterrupted, stage, out, ready)
    assert any(p.name.endswith(".tmp") for p in tmp_path.iterdir())
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert not out.exists() and not any(p.name.endswith(".tmp") for p in tmp_path.iterdir())


@pytest.mark.parametrize("stage", list(PAUSES))
def test_every_stage_paused_at_a_progress_update_continues_to_the_uninterrupted_artifact(
        tmp_path, uninterrupted, stage):
    """Paused inside the run, then let go through the go file: the child exits 0 and its
    artifact holds exactly the datasets of the uninterrupted run, bit for bit (the FE's
    per-step wall times aside)."""
    out, ready, go = tmp_path / "out.h5", tmp_path / "ready", tmp_path / "go"
    proc = _paused(uninterrupted, stage, out, ready, go)
    go.touch()
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 0, err
    want, got = _datasets(uninterrupted / f"{stage}.h5"), _datasets(out)
    assert sorted(got) == sorted(want) and len(want) > 10
    for name, data in want.items():
        np.testing.assert_array_equal(got[name], data, err_msg=name)


@pytest.mark.parametrize("scene", ["loop", "auto"])
def test_every_nft_bar_ends_exactly_at_its_total(tmp_path, scene):
    """Through the injected factory (meso_macro.testing.Tally): every bar of a GW NFT with
    its five protocols on Kp = 1 of K = 2 realizations, and of nft.model auto, has updates
    adding up to its total.  GW: one bar ``nft`` of L K + P L Kp = 3*2 + 5*3*1 = 21 tests.
    auto: its bar over the judged levels comes first, then the campaign's ``nft`` bar."""
    from meso_macro.meso.protocols import PROTOCOLS
    from meso_macro.runner import run_stage
    from meso_macro.progress import QUIET
    from meso_macro.testing import Tally

    cfg = tmp_path / "c.yaml"
    cfg.write_text(yaml.safe_dump(LOOP if scene == "loop" else AUTO))
    tally = Tally()
    run_stage("nft", cfg, tmp_path / "nft.h5", bars=tally)
    assert [b.n for b in tally.bars] == [b.total for b in tally.bars]
    assert all(b.updates > 0 for b in tally.bars)
    descs = [b.desc for b in tally.bars]
    if scene == "loop":
        assert descs == ["nft"] and tally.bars[0].total == 3 * 2 + len(PROTOCOLS) * 3 * 1
    else:
        assert descs == ["nft auto (GW and BEM at the judged levels)", "nft"]
