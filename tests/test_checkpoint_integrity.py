"""`mmc fem --resume` verifies a checkpoint like an artifact before resuming from it:
Fletcher32 checksums of every dataset, the shape of each against the rebuilt model, finite
values.  A damaged checkpoint exits 2 in one line naming the file and the dataset, and is
neither resumed from nor removed.
"""

import shutil

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.integrity import checksummed
from meso_macro.cli import main
from meso_macro.fem import checkpoint as ck

#: The checkpoint scene of tests/test_fem_checkpoint.py (coulomb, 3 pressing steps).
SCENE = {"fem": {"press": 0.25, "slide": 0.4, "dt": 0.05, "dt_max": 0.1, "n_press": 3,
                 "field_every": 0,
                 "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0},
                 "law": {"type": "coulomb", "mu": 0.5}}}


def _mmc(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _scene(d):
    p = d / "fem.yaml"
    p.write_text(yaml.safe_dump(SCENE))
    return p


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """The uninterrupted artifact and the checkpoint of the same run interrupted while its
    artifact is written (all steps checkpointed, ``previous`` included)."""
    d = tmp_path_factory.mktemp("made")
    r = _mmc("fem", _scene(d), "-o", d / "ref.h5", "-q")
    assert r.exit_code == 0, r.stderr

    def boom(*a, **k):
        raise KeyboardInterrupt
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("meso_macro.stages.fem._write_fields", boom)
        r = _mmc("fem", _scene(d), "-o", d / "fem.h5", "-q")
    assert r.exit_code == 130 and (d / "fem.ckpt.h5").exists(), r.stderr
    return d / "ref.h5", d / "fem.ckpt.h5"


@pytest.fixture
def copied(tmp_path, made):
    """A copy of the checkpoint beside a fresh config: ``(config, checkpoint)``."""
    shutil.copy(made[1], tmp_path / "fem.ckpt.h5")
    return _scene(tmp_path), tmp_path / "fem.ckpt.h5"


def _refused(cfg, ckpt, *words):
    """`--resume` on the (changed) checkpoint: exit 2, one line naming the file, each of
    ``words`` and the way out; the checkpoint is kept byte for byte and no artifact written."""
    before = ckpt.read_bytes()
    r = _mmc("fem", cfg, "-o", ckpt.parent / "fem.h5", "-q", "--resume")
    err = r.stderr.strip()
    assert r.exit_code == 2, r.stderr
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "fem.ckpt.h5" in err and "without --resume" in err, err
    for w in words:
        assert w in err, (w, err)
    assert ckpt.read_bytes() == before and not (ckpt.parent / "fem.h5").exists()
    return err


def _flip(path, name):
    """XOR 0xFF one byte in the middle of the first chunk of dataset ``name``."""
    with h5py.File(path, "r") as f:
        info = f[name].id.get_chunk_info(0)
    at = info.byte_offset + info.size // 2
    raw = bytearray(path.read_bytes())
    raw[at] ^= 0xFF
    path.write_bytes(bytes(raw))


def test_every_dataset_of_a_checkpoint_carries_its_checksum_and_a_layout_row(made):
    """Exact set relations: the datasets of the checkpoint are those of ``ck.LAYOUT`` (with
    ``previous/*``: it is mid-slide; without ``memo``: no kept preconditioner), and every
    non-empty one is chunked with Fletcher32, in the format tagged ``ck.KIND``."""
    names = []
    with h5py.File(made[1]) as f:
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert f.attrs["kind"] == ck.KIND == "mmc.fem-checkpoint/2"
        assert all(f[n].fletcher32 for n in names if f[n].size)
    layout = {r.name for r in ck.LAYOUT if not r.name.endswith("/memo")}
    assert set(names) == layout


@pytest.mark.parametrize("name", ["history/fn", "committed/x", "previous/state"])
def test_a_flipped_byte_in_a_dataset_exits_2_naming_the_checkpoint_and_the_dataset(copied,
                                                                                    name):
    """One byte XOR 0xFF changes one 16-bit word of the chunk by 255 or 255*256, never a
    multiple of 65535, so its Fletcher32 sum changes: the verifying read fails on it."""
    cfg, ckpt = copied
    _flip(ckpt, name)
    _refused(cfg, ckpt, name, "checksum")


def test_a_nan_written_into_the_law_state_exits_2_naming_the_dataset(copied):
    """Written through HDF5, the NaN gets a valid checksum; the finite-values check refuses
    it: 1 NaN among the c x 3 state values, first at (0, 0)."""
    cfg, ckpt = copied
    with h5py.File(ckpt, "r+") as f:
        f["committed/state"][0, 0] = np.nan
        n = f["committed/state"].size
    _refused(cfg, ckpt, "committed/state", f"holds 1 NaN or infinite value(s) of {n}",
             "(0, 0)")


def test_a_non_finite_time_attribute_exits_2_naming_it(copied):
    cfg, ckpt = copied
    with h5py.File(ckpt, "r+") as f:
        f.attrs["t"] = np.inf
    _refused(cfg, ckpt, ": t:", "finite")


def _reshape(path, name, shape):
    """Replace dataset ``name`` by zeros of ``shape``, with a valid checksum."""
    with h5py.File(path, "r+") as f:
        del f[name]
        f.create_dataset(name, data=np.zeros(shape), **checksummed(shape))


@pytest.mark.parametrize("name, change, axis", [
    ("committed/u", lambda s: (s[0], 3), "axis 2 is 3"),
    ("history/fn", lambda s: (s[0] - 1, s[1]), "axis T is"),
    ("history/x", lambda s: (s[0], s[1] + 3), "axis N is"),
    ("previous/state", lambda s: (s[0] + 1, s[1]), "axis c is")])
def test_a_dataset_of_the_wrong_shape_exits_2_naming_the_dataset_and_the_axis(
        copied, name, change, axis):
    """Sizes fixed before reading: ``N`` unknowns and ``c`` candidates of the rebuilt model,
    ``T = step + 1`` recorded steps, literal sizes (``u``: (c, 2))."""
    cfg, ckpt = copied
    with h5py.File(ckpt) as f:
        shape = f[name].shape
    _reshape(ckpt, name, change(shape))
    _refused(cfg, ckpt, name, axis)


def test_a_dataset_rewritten_without_its_checksum_exits_2_naming_it(copied):
    """The same values stored contiguous (no Fletcher32) could change unnoticed: refused."""
    cfg, ckpt = copied
    with h5py.File(ckpt, "r+") as f:
        data = f["committed/u"][()]
        del f["committed/u"]
        f.create_dataset("committed/u", data=data)
    _refused(cfg, ckpt, "committed/u", "without its Fletcher32 checksum")


def test_a_checkpoint_of_the_format_without_checksums_is_refused_naming_it(copied):
    """Format 1 checkpoints carried no dataset checksums: they cannot be verified."""
    cfg, ckpt = copied
    with h5py.File(ckpt, "r+") as f:
        f.attrs["kind"] = "mmc.fem-checkpoint/1"
    _refused(cfg, ckpt, "mmc.fem-checkpoint/1", "no dataset checksums")


def test_a_truncated_checkpoint_exits_2_naming_it(copied):
    """Half the file: HDF5 refuses to open it (its end-of-file address is beyond the end)."""
    cfg, ckpt = copied
    raw = ckpt.read_bytes()
    ckpt.write_bytes(raw[:len(raw) // 2])
    _refused(cfg, ckpt, "truncated")


def test_the_intact_checkpoint_resumes_to_the_uninterrupted_artifact(copied, made):
    """Verification reads, never changes: from the untouched copy the run takes no step and
    writes every dataset equal to the uninterrupted run's (the step wall times aside)."""
    cfg, ckpt = copied
    out = ckpt.parent / "fem.h5"
    r = _mmc("fem", cfg, "-o", out, "-q", "--resume")
    assert r.exit_code == 0, r.stderr
    assert not ckpt.exists()
    names = []
    with h5py.File(made[0]) as fa, h5py.File(out) as fb:
        assert fb["checkpoint"].attrs["resumed_from_step"] == fa["time"].size - 1
        fa.visit(lambda n: names.append(n) if isinstance(fa[n], h5py.Dataset) else None)
        for n in names:
            if n != "newton/wall":
                np.testing.assert_array_equal(fa[n][()], fb[n][()], err_msg=n)
    assert len(names) > 15
