"""Artifacts: root attributes, units, atomic publication, schema checks."""

import json
import os
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from meso_macro.artifacts import (atomic_artifact, open_artifact, put, schema_string,
                                  sha256_text, summary)
from meso_macro.errors import ArtifactError


def _write(path, stage="nft", cfg="a: 1\n", inputs=()):
    with atomic_artifact(path, stage, cfg, inputs) as f:
        put(f, "fn", np.array([0.1, 0.2]), "MPa")
    return path


def test_root_attributes_of_interface_md_are_written(tmp_path):
    up = _write(tmp_path / "up.h5")
    p = _write(tmp_path / "a.h5", stage="fit", inputs=[up])
    with h5py.File(p) as f:
        assert f.attrs["schema"] == "mmc.fit/1" == schema_string("fit")
        assert f.attrs["stage"] == "fit"
        assert f.attrs["config_sha256"] == sha256_text(f.attrs["config"])
        rec = json.loads(f.attrs["inputs"])
        assert rec[0]["schema"] == "mmc.nft/1" and len(rec[0]["sha256"]) == 64
        assert "T" in f.attrs["created"] and f.attrs["mmc_version"]
        assert f["fn"].attrs["units"] == "MPa"


def test_a_failing_writer_leaves_nothing_and_keeps_the_old_artifact(tmp_path):
    p = _write(tmp_path / "a.h5")
    before = p.read_bytes()
    with pytest.raises(RuntimeError):
        with atomic_artifact(p, "nft", "b: 2\n") as f:
            put(f, "x", np.zeros(3), "-")
            raise RuntimeError("boom")
    assert p.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["a.h5"]


def test_a_killed_writer_leaves_no_partial_artifact(tmp_path):
    """SIGTERM during the write removes the temporary file; the destination never appears."""
    script = textwrap.dedent(f"""
        import os, signal, numpy as np
        from meso_macro.artifacts import atomic_artifact, put
        with atomic_artifact({str(tmp_path / 'k.h5')!r}, "nft", "a: 1\\n") as f:
            put(f, "x", np.zeros(10), "-")
            os.kill(os.getpid(), signal.SIGTERM)
            put(f, "y", np.zeros(10), "-")
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True)
    assert r.returncode != 0
    assert os.listdir(tmp_path) == []


def test_readers_refuse_wrong_stage_wrong_major_and_foreign_files(tmp_path):
    p = _write(tmp_path / "a.h5")
    with pytest.raises(ArtifactError, match="is a 'nft' artifact; expected 'fem'"):
        open_artifact(p, "fem")
    with h5py.File(p, "a") as f:
        f.attrs["schema"] = "mmc.nft/2"
    with pytest.raises(ArtifactError, match="not readable by mmc"):
        open_artifact(p, "nft")
    q = tmp_path / "plain.h5"
    with h5py.File(q, "w") as f:
        f["x"] = 1
    with pytest.raises(ArtifactError, match="not an mmc artifact"):
        open_artifact(q)
    t = tmp_path / "t.h5"
    t.write_text("hello")
    with pytest.raises(ArtifactError, match="not an HDF5 file"):
        open_artifact(t)
    with pytest.raises(ArtifactError, match="no such file"):
        open_artifact(tmp_path / "none.h5")


def test_summary_lists_every_dataset_with_units(tmp_path):
    s = summary(_write(tmp_path / "a.h5"))
    assert s["datasets"]["fn"] == {"shape": [2], "dtype": "float64", "units": "MPa"}
    json.dumps(s)


def test_large_arrays_are_chunked_along_the_first_axis(tmp_path):
    with atomic_artifact(tmp_path / "c.h5", "fem", "a: 1\n") as f:
        put(f, "u", np.zeros((100, 2000, 3)), "mm")
    with h5py.File(tmp_path / "c.h5") as f:
        assert f["u"].chunks is not None and f["u"].chunks[1:] == (2000, 3)


def test_lineage_refuses_two_inputs_that_descend_from_different_ancestors(tmp_path):
    """localize --fem F --nft N: N must be the NFT that F's fit was identified from."""
    from meso_macro.artifacts import check_lineage

    nft_a = _write(tmp_path / "a.h5", cfg="a: 1\n")
    nft_b = _write(tmp_path / "b.h5", cfg="b: 2\n")
    fem = _write(tmp_path / "fem.h5", stage="fem")
    with h5py.File(fem, "a") as f:
        from meso_macro.artifacts import sha256_file
        f.attrs["lineage"] = json.dumps({"nft": sha256_file(nft_a), "fit": "0" * 64})
    files = {"fem": h5py.File(fem), "nft": h5py.File(nft_b)}
    try:
        with pytest.raises(ArtifactError, match="descends from another nft artifact"):
            check_lineage(files, {"fem": fem, "nft": nft_b})
        files["nft"].close()
        files["nft"] = h5py.File(nft_a)
        lin = check_lineage(files, {"fem": fem, "nft": nft_a})
        assert set(lin) == {"nft", "fit", "fem"}
    finally:
        for f in files.values():
            f.close()


def test_published_artifacts_have_ordinary_permissions(tmp_path):
    """Readable by the group/others per the umask, like any file the user writes."""
    old = os.umask(0o022)
    try:
        p = _write(tmp_path / "perm.h5")
    finally:
        os.umask(old)
    assert p.stat().st_mode & 0o777 == 0o644


def test_a_recorded_config_without_a_newer_key_reads_as_its_default(tmp_path):
    """An artifact made before a key existed computed what the key's default computes, so
    ``artifact_config`` fills every key the recorded config lacks with the schema's default
    (and keeps every recorded value)."""
    import h5py
    import yaml

    from meso_macro.artifacts import artifact_config
    from meso_macro.config.walk import default_config

    full = default_config()
    old = yaml.safe_load(yaml.safe_dump(full))
    del old["material"]["junction"]
    del old["material"]["rate_state"]
    old["material"]["E"] = 2.5
    with h5py.File(tmp_path / "a.h5", "w") as f:
        f.attrs["config"] = yaml.safe_dump(old)
        got = artifact_config(f)
    assert got["material"]["junction"] == full["material"]["junction"]
    assert got["material"]["rate_state"] == full["material"]["rate_state"]
    assert got["material"]["E"] == 2.5
    assert set(got) == set(full)
