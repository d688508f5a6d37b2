"""Interrupted runs: Ctrl-C or kill leaves no partial artifact, and a rerun completes.

A real signal to a real ``mmc nft`` process, at a known point: the child runs through
``python -m meso_macro.testing``, which pauses the stage after its first progress update (the
temporary artifact is open) and creates a ready file; the test waits for that file, then
signals.  No sleep decides the outcome, so a loaded machine only makes it slower.
"""

import signal
import subprocess
import sys

import h5py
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
    """The race behind the old flaky interrupt test: SIGTERM's KeyboardInterrupt handler is
    installed before the temporary artifact is created (a kill in between would have left
    the file), and signals are held while it is created."""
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
