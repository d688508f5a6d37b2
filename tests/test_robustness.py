"""Interrupted runs: Ctrl-C or kill leaves no partial artifact, and a rerun completes."""

import os
import signal
import subprocess
import sys
import time

import h5py
import pytest
import yaml

BIG = {"surface": {"n": 700}, "nft": {"realizations": 40, "n_u": 101}}


def _start(tmp_path, out):
    cfg = tmp_path / "big.yaml"
    cfg.write_text(yaml.safe_dump(BIG))
    cmd = [sys.executable, "-m", "meso_macro.cli", "nft", str(cfg), "-o", str(out), "-q"]
    return cfg, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_temp(tmp_path, proc, timeout=60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if any(p.name.endswith(".tmp") for p in tmp_path.iterdir()):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_stage_leaves_no_partial_artifact_and_keeps_the_old_one(tmp_path, sig):
    out = tmp_path / "nft.h5"
    out.write_bytes(b"previous result")          # an older artifact must survive
    cfg, proc = _start(tmp_path, out)
    assert _wait_for_temp(tmp_path, proc), proc.communicate()
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in err
    assert out.read_bytes() == b"previous result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.yaml", "nft.h5"]


def test_a_rerun_after_an_interrupt_completes(tmp_path):
    out = tmp_path / "nft.h5"
    cfg, proc = _start(tmp_path, out)
    assert _wait_for_temp(tmp_path, proc)
    os.kill(proc.pid, signal.SIGINT)
    proc.communicate(timeout=60)
    assert not out.exists()
    small = {"surface": {"n": 20}, "nft": {"realizations": 2, "n_u": 11}}
    cfg.write_text(yaml.safe_dump(small))
    r = subprocess.run([sys.executable, "-m", "meso_macro.cli", "nft", str(cfg), "-o", str(out),
                        "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        assert f.attrs["schema"] == "mmc.nft/1" and f["ft"].shape[1:] == (2, 11)
