"""Hostile inputs and failing disks: five kinds of bad input, each refused with one line.

1. a duplicated YAML key (config or sweep file) exits 2 naming the key and both lines;
2. a corrupt, truncated, oversized, constant or all-missing instrument file exits 2 with the
   reason (the reader's own for a reader failure);
3. a NaN, a wrong shape or a wrong dtype in an upstream dataset exits 2 naming the dataset;
4. a full disk or a file-size limit while writing exits 1 with "could not write X: ...",
   keeps the previous file and leaves no temporary file;
5. a changed byte in an artifact fails its Fletcher32 checksum: exit 2 naming the dataset.
"""

import errno
import os
import resource
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.errors import ConfigError
from meso_macro.runner import run_stage
from meso_macro.progress import QUIET

ROOT = Path(__file__).resolve().parents[1]
SCANS = ROOT / "data" / "topography"
SMALL = {"surface": {"n": 20}, "nft": {"realizations": 2, "n_u": 11}}
SCAN_NFT = {"fn": [0.01], "realizations": 1, "n_u": 3}


def mmc(*args):
    """``mmc args`` in-process: (exit code, stderr lines)."""
    r = CliRunner().invoke(main, [str(a) for a in args])
    return r.exit_code, [ln for ln in (r.stderr or "").splitlines() if ln.strip()]


def one_line(code, lines, want_code=2):
    assert code == want_code, lines
    assert len(lines) == 1 and lines[0].startswith("mmc: error: "), lines
    return lines[0]


def only(folder, *names):
    """The folder holds exactly ``names`` (no temporary file, no partial artifact)."""
    assert sorted(p.name for p in Path(folder).iterdir()) == sorted(names)


@pytest.fixture(scope="module")
def small_nft(tmp_path_factory):
    d = tmp_path_factory.mktemp("nft")
    cfg = d / "small.yaml"
    cfg.write_text(yaml.safe_dump(SMALL))
    run_stage("nft", cfg, d / "nft.h5", bars=QUIET)
    return cfg, d / "nft.h5"


# 1. duplicated keys ---------------------------------------------------------------------------

def test_a_duplicated_key_three_lines_below_exits_2_naming_the_key_and_both_lines(tmp_path):
    """``material: {E: 1.5, ...}`` then ``E: 15`` three lines below: refused, not run at 15."""
    cfg = tmp_path / "dup.yaml"
    cfg.write_text("material:\n  E: 1.5\n  nu: 0.49\n  tau: 0.4\n  E: 15\n")
    line = one_line(*mmc("nft", cfg, "-o", tmp_path / "nft.h5", "-q"))
    assert f"{cfg}: material.E: duplicate key at lines 2 and 5" in line
    only(tmp_path, "dup.yaml")


def test_duplicates_are_found_at_any_depth_and_in_lists_and_merge_keys_are_allowed():
    """Nested mapping, mapping inside a list, two top-level sections; ``<<`` is no duplicate."""
    from meso_macro.yamlio import safe_load

    with pytest.raises(ConfigError, match=r"fem\.mesh\.h_far: duplicate key at lines 3 and 4"):
        safe_load("fem:\n  mesh:\n    h_far: 3\n    h_far: 2\n")
    with pytest.raises(ConfigError, match=r"variants\[1\]\.fem: duplicate key at lines 3 and 4"):
        safe_load("variants:\n  - {a: 1}\n  - fem: 1\n    fem: 2\n")
    with pytest.raises(ConfigError, match=r"^nft: duplicate key at lines 1 and 3"):
        safe_load("nft: {}\nfit: {}\nnft: {}\n")
    assert safe_load("base: &b {x: 1}\nother:\n  <<: *b\n  x: 2\n") == {
        "base": {"x": 1}, "other": {"x": 2}}


def test_a_duplicated_key_in_a_sweep_file_exits_2_naming_it(tmp_path):
    """The same rule for sweep files (``mmc sweep -n``: nothing runs)."""
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(SMALL))
    sw = tmp_path / "sweep.yaml"
    sw.write_text("scene: scene.yaml\ngrid:\n  nft.realizations: [1, 2]\n"
                  "  nft.realizations: [3]\n")
    line = one_line(*mmc("sweep", sw, "-d", tmp_path / "out", "-n"))
    assert "grid.nft.realizations: duplicate key at lines 3 and 4" in line


# 2. instrument files --------------------------------------------------------------------------

def scan_cfg(tmp_path, name, data):
    (tmp_path / name).write_bytes(data)
    cfg = tmp_path / "scan.yaml"
    cfg.write_text(yaml.safe_dump({"surface": {"source": "file", "file": name},
                                   "nft": SCAN_NFT}))
    return cfg


def test_a_truncated_scan_exits_2_with_the_readers_own_reason(tmp_path):
    """al3d-1.al3d cut to 200 kB (more bytes than its 59,200 points, less than their data):
    SurfaceTopography's ``CorruptFile`` message, one line, no traceback, no artifact."""
    data = (SCANS / "al3d-1.al3d").read_bytes()[:200_000]
    cfg = scan_cfg(tmp_path, "cut.al3d", data)
    line = one_line(*mmc("nft", cfg, "-o", tmp_path / "nft.h5", "-q"))
    assert "surface.file" in line and "CorruptFile" in line and "truncated" in line
    only(tmp_path, "cut.al3d", "scan.yaml")


def test_a_header_declaring_more_points_than_the_file_holds_is_refused_before_reading(tmp_path):
    """frt-1.frt cut to 5000 bytes declares 500 x 500 = 250,000 points."""
    cfg = scan_cfg(tmp_path, "cut.frt", (SCANS / "frt-1.frt").read_bytes()[:5000])
    line = one_line(*mmc("nft", cfg, "-o", tmp_path / "nft.h5", "-q"))
    assert "declares 250000 points but the file holds only 5000 bytes" in line


def test_an_npy_header_declaring_more_than_the_file_holds_is_refused(tmp_path):
    """A (4096, 4096) float64 header on 80 bytes of data: refused before np.load allocates."""
    p = tmp_path / "big.npy"
    np.save(p, np.zeros((4096, 4096)))
    p.write_bytes(p.read_bytes()[:208])
    s = {"source": "file", "file": "big.npy", "file_lx": 1.0, "file_ly": 1.0, "file_unit": "mm"}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"surface": s, "nft": SCAN_NFT}))
    line = one_line(*mmc("nft", tmp_path / "c.yaml", "-o", tmp_path / "nft.h5", "-q"))
    assert "declares 4096 x 4096 = 16777216 points" in line


def test_a_scan_larger_than_the_available_memory_is_refused_naming_the_estimate(tmp_path,
                                                                                monkeypatch):
    """plu-1.plu (768 x 576) with 1 MB available: the estimate and surface.file in one line."""
    monkeypatch.setenv("MMC_MEMORY_BYTES", "1e6")
    cfg = scan_cfg(tmp_path, "plu-1.plu", (SCANS / "plu-1.plu").read_bytes())
    line = one_line(*mmc("nft", cfg, "-o", tmp_path / "nft.h5", "-q"))
    assert "reading the 442368-point height map needs an estimated 0.0283 GB" in line
    assert "more than the 0.001 GB available; reduce surface.file" in line


@pytest.mark.parametrize("case, reason", [
    ("constant", "the map is constant: all 1024 valid heights are equal"),
    ("plane", "constant after levelling (plane)"),
    ("all_missing", "all 1024 points are missing"),
    ("stencil", "a 32 x 2 pixel map is too small"),
])
def test_constant_all_missing_and_too_small_maps_are_refused_with_the_reason(tmp_path, case,
                                                                            reason):
    """A constant map, an exact plane (levelled to zero), all NaN, and fewer rows than the
    3 x 3 summit stencil."""
    X, Y = np.meshgrid(np.arange(32.0), np.arange(32.0))
    h = {"constant": np.full((32, 32), 0.01), "plane": 1e-3 * (X + 2 * Y),
         "all_missing": np.full((32, 32), np.nan), "stencil": np.ones((32, 2))}[case]
    np.save(tmp_path / "m.npy", h)
    s = {"source": "file", "file": "m.npy", "file_lx": 0.3, "file_ly": 0.3, "file_unit": "mm"}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump({"surface": s, "nft": SCAN_NFT}))
    assert reason in one_line(*mmc("nft", tmp_path / "c.yaml", "-o", tmp_path / "n.h5", "-q"))


# 3. upstream contents -------------------------------------------------------------------------

def edited(src, dst, name, value=None, data=None):
    """A copy of artifact ``src`` with ``name`` set to ``value`` at index [1, 3] or replaced
    by ``data`` (HDF5 recomputes the checksum: only the content check can catch it)."""
    dst.write_bytes(Path(src).read_bytes())
    with h5py.File(dst, "r+") as f:
        if data is None:
            f[name][1, 3] = value
        else:
            attrs = dict(f[name].attrs)
            del f[name]
            f[name] = data
            f[name].attrs.update(attrs)
    return dst


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_a_nan_in_nft_ft_mean_makes_fit_exit_2_naming_the_dataset(tmp_path, small_nft, value):
    """Instead of scipy's 'Residuals are not finite' traceback."""
    cfg, nft = small_nft
    bad = edited(nft, tmp_path / "bad.h5", "ft_mean", value)
    line = one_line(*mmc("fit", cfg, "--nft", bad, "-o", tmp_path / "fit.h5", "-q"))
    assert f"{bad}: ft_mean: holds 1 NaN or infinite value(s) of 88 (first at (1, 3))" in line
    only(tmp_path, "bad.h5")


@pytest.mark.parametrize("name, data, why", [
    ("ft_mean", np.zeros((8, 10)), "axis M is 10, expected M = 11 as in u"),
    ("kn", np.zeros(3), "expected 2 axes (L, K)"),
    ("fn", np.array([b"a", b"b", b"c"]), "expected a numeric dtype"),
])
def test_a_dataset_of_the_wrong_shape_or_dtype_is_refused_against_the_table(
        tmp_path, small_nft, name, data, why):
    """Shapes and dtypes from meso_macro.outputs: symbols bound across datasets."""
    cfg, nft = small_nft
    bad = edited(nft, tmp_path / "bad.h5", name, data=data)
    line = one_line(*mmc("fit", cfg, "--nft", bad, "-o", tmp_path / "fit.h5", "-q"))
    assert f"{name}: " in line and why in line


def test_float_node_numbers_in_fem_are_refused_as_not_integer(tmp_path):
    """mesh/contact_nodes is ``int`` in the table: float node numbers are not indices."""
    from conftest import synthetic_fem

    fem = synthetic_fem(tmp_path / "fem.h5", np.ones((3, 2)), np.zeros((3, 2, 2)))
    with h5py.File(fem, "r+") as f:
        del f["mesh/contact_nodes"]
        f["mesh/contact_nodes"] = np.arange(2.0)
    from meso_macro.artifacts import check_required, open_artifact
    from meso_macro.errors import ArtifactError

    with open_artifact(fem, "fem") as f, pytest.raises(ArtifactError,
                                                       match="contact_nodes: has dtype float64"):
        check_required(f, "fem", "localize", fem)


# 4. failing disks ------------------------------------------------------------------------------

def _limited(nbytes):
    def pre():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return pre


def test_a_file_size_limit_exits_1_with_one_line_and_keeps_the_previous_artifact(tmp_path):
    """``mmc nft`` under RLIMIT_FSIZE = 12 kB (its nft.h5 is ~40 kB): EFBIG, not SIGXFSZ or a
    segfault; "could not write", the old bytes at the path, no temporary file."""
    cfg = tmp_path / "small.yaml"
    cfg.write_text(yaml.safe_dump(SMALL))
    out = tmp_path / "nft.h5"
    out.write_bytes(b"previous result")
    r = subprocess.run([sys.executable, "-m", "meso_macro.cli", "nft", str(cfg), "-o", str(out),
                        "-q"], capture_output=True, text=True, timeout=300,
                       preexec_fn=_limited(12_000))
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip().splitlines() == [f"mmc: error: could not write {out}: file too "
                                             "large (file-size limit reached)"]
    assert out.read_bytes() == b"previous result"
    only(tmp_path, "nft.h5", "small.yaml")


def _enospc(*a, **k):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_saving_a_figure_keeps_the_old_png_and_no_temporary(tmp_path,
                                                                              monkeypatch):
    """plot.style.save: WriteError naming the PNG; the previous PNG unchanged."""
    from meso_macro.errors import WriteError
    from meso_macro.plot import style

    plt = style.pyplot()
    fig = plt.figure()
    png = tmp_path / "a.png"
    png.write_bytes(b"old png")
    monkeypatch.setattr(type(fig), "savefig", _enospc)
    with pytest.raises(WriteError, match=f"could not write {png}: no space left on device"):
        style.save(fig, png)
    assert png.read_bytes() == b"old png"
    only(tmp_path, "a.png")


def test_a_full_disk_while_writing_the_xdmf_side_files_leaves_none_of_them(tmp_path,
                                                                           monkeypatch):
    """write_xdmf stages .xdmf/.h5/.vtu in a temporary folder: ENOSPC removes it."""
    from meso_macro.errors import WriteError
    from meso_macro.fem import output

    monkeypatch.setattr(output, "_write_h5", _enospc)
    nodes = np.zeros((8, 3))
    cells = np.arange(8)[None, :]
    with pytest.raises(WriteError, match="fields.xdmf: no space left on device"):
        output.write_xdmf(tmp_path / "fields.xdmf", nodes, cells, [0.0],
                          {"u": np.zeros((1, 8, 3))})
    only(tmp_path)


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EFBIG, errno.EIO])
def test_an_atomic_write_failing_on_disk_keeps_the_old_file(tmp_path, code):
    """Artifacts, checkpoints, reports and sweep summaries all go through atomic_path; h5py's
    OSError carries the code in its message ("errno = 28")."""
    from meso_macro.diskio import DISK_ERRNOS, atomic_path
    from meso_macro.errors import WriteError

    out = tmp_path / "summary.csv"
    out.write_text("old")
    with pytest.raises(WriteError) as e, atomic_path(out) as tmp:
        tmp.write_text("partial")
        raise OSError(f"Can't write data (file write failed: errno = {code}, ...)")
    assert str(e.value) == f"could not write {out}: {DISK_ERRNOS[code]}"
    assert out.read_text() == "old"
    only(tmp_path, "summary.csv")


def test_a_write_error_from_a_stage_exits_1_with_its_one_line(tmp_path, monkeypatch):
    """The CLI prints WriteError as one line and exits 1 (a full disk is not bad input)."""
    from meso_macro import runner
    from meso_macro.errors import WriteError

    def full(*a, **k):
        raise WriteError(tmp_path / "nft.h5", "no space left on device")

    monkeypatch.setattr(runner, "run_stage", full)
    (tmp_path / "c.yaml").write_text("{}")
    code, lines = mmc("nft", tmp_path / "c.yaml", "-o", tmp_path / "nft.h5", "-q")
    assert one_line(code, lines, 1) == (f"mmc: error: could not write {tmp_path / 'nft.h5'}: "
                                        "no space left on device")


# 5. bit rot -------------------------------------------------------------------------------------

def test_a_changed_byte_in_a_dataset_fails_its_checksum_naming_the_dataset(tmp_path, small_nft):
    """One bit of ft_mean's chunk flipped on disk: fit and info exit 2 naming ft_mean."""
    cfg, nft = small_nft
    with h5py.File(nft, "r") as f:
        assert f["ft_mean"].fletcher32
        off = f["ft_mean"].id.get_chunk_info(0).byte_offset
    b = bytearray(nft.read_bytes())
    b[off + 21] ^= 0x04
    bad = tmp_path / "rot.h5"
    bad.write_bytes(bytes(b))
    for args in (("fit", cfg, "--nft", bad, "-o", tmp_path / "fit.h5", "-q"), ("info", bad)):
        line = one_line(*mmc(*args))
        assert f"{bad}: ft_mean: checksum or read failure" in line
    only(tmp_path, "rot.h5")


def test_every_array_is_checksummed_and_scalars_and_empty_arrays_are_stored_plain(tmp_path):
    """put(): Fletcher32 needs chunks, which a scalar or an empty dataset cannot have."""
    from meso_macro.artifacts import put

    with h5py.File(tmp_path / "x.h5", "w") as f:
        for name, a in (("v", np.arange(5.0)), ("m", np.ones((3, 4), int)), ("s", 2.0),
                        ("e", np.zeros((0, 8)))):
            put(f, name, a, "-")
        assert f["v"].fletcher32 and f["m"].fletcher32
        assert not f["s"].fletcher32 and not f["e"].fletcher32


# memory ----------------------------------------------------------------------------------------

def test_require_memory_names_the_estimate_the_available_memory_and_the_key(monkeypatch):
    """The message of the contract: '<what> needs an estimated X GB, more than the Y GB
    available; reduce <key>'; within the budget nothing happens."""
    from meso_macro.resources import require_memory

    monkeypatch.setenv("MMC_MEMORY_BYTES", "2e9")
    require_memory(1_999_999_999, "x", "k")
    with pytest.raises(ConfigError) as e:
        require_memory(3_500_000_000, "the FE's factor", "fem.contact_radius")
    assert str(e.value) == ("the FE's factor needs an estimated 3.5 GB, more than the 2 GB "
                            "available; reduce fem.contact_radius")


def test_available_memory_is_memavailable_capped_by_the_cgroup_room(tmp_path, monkeypatch):
    """MemAvailable 8 GB, a cgroup v2 limit of 4 GB with 1 GB used: 3 GB; "max": no cap."""
    from meso_macro import resources

    mi = tmp_path / "meminfo"
    mi.write_text("MemTotal: 16000000 kB\nMemAvailable: 8000000 kB\n")
    cg = tmp_path / "cg"
    cg.mkdir()
    (cg / "memory.max").write_text("4000000000\n")
    (cg / "memory.current").write_text("1000000000\n")
    assert resources._meminfo_available(mi) == 8_000_000 * 1024
    monkeypatch.delenv("MMC_MEMORY_BYTES", raising=False)
    monkeypatch.setattr(resources, "_meminfo_available", lambda: 8_000_000_000)
    monkeypatch.setattr(resources, "_cgroup_room", lambda: 3_000_000_000)
    assert resources.available_memory() == 3_000_000_000
    monkeypatch.undo()
    assert resources._cgroup_room(cg) == 3_000_000_000
    (cg / "memory.max").write_text("max\n")
    assert resources._cgroup_room(cg) is None


def test_an_nft_campaign_too_large_for_the_memory_exits_2_before_running(tmp_path, monkeypatch):
    """L x K x M = 4 x 3 x 101 float64 arrays against a 10 kB budget: nft.realizations named."""
    monkeypatch.setenv("MMC_MEMORY_BYTES", "1e4")
    line = one_line(*mmc("nft", ROOT / "configs" / "quick.yaml", "-o", tmp_path / "n.h5", "-q"))
    assert "the NFT's 4 x 3 x 101 (levels x realizations x points) arrays needs an estimated" \
        in line and "reduce nft.realizations or nft.n_u" in line
    only(tmp_path)


def test_a_nan_in_the_fitted_law_makes_fem_exit_2_naming_the_attribute(tmp_path,
                                                                      small_cfg_file):
    """/params alpha_t (required) and T_levels (read when the form uses it) must be finite."""
    cfg, nft, fit = small_cfg_file, tmp_path / "nft.h5", tmp_path / "fit.h5"
    run_stage("nft", cfg, nft, bars=QUIET)
    run_stage("fit", cfg, fit, bars=QUIET, upstream={"nft": nft})
    for name in ("alpha_t", "T_levels"):
        bad = tmp_path / f"{name}.h5"
        bad.write_bytes(fit.read_bytes())
        with h5py.File(bad, "r+") as f:
            v = np.array(f["params"].attrs[name], dtype=float)
            v.flat[0] = np.nan
            f["params"].attrs[name] = v
        line = one_line(*mmc("fem", cfg, "--fit", bad, "-o", tmp_path / "fem.h5", "-q"))
        assert f"params.{name}: attribute '{name}' of /params is not finite" in line


def test_a_disk_filling_up_mid_artifact_raises_write_error_and_hdf5_closes_quietly(
        tmp_path, monkeypatch, capfd):
    """The guarded file object takes ENOSPC after 64 kB: WriteError at the next dataset, the
    old artifact kept, no temporary file, and no destructor traceback from HDF5 on stderr
    (checkpoints and XDMF side files are written through the same h5_writing)."""
    from meso_macro import diskio
    from meso_macro.artifacts import atomic_artifact, put
    from meso_macro.errors import WriteError

    real = diskio._GuardedFile.write

    def filling(self, b):
        if self.f.tell() + len(memoryview(b).cast("B")) > 65536:
            self.f.write = _enospc
        return real(self, b)

    monkeypatch.setattr(diskio._GuardedFile, "write", filling)
    out = tmp_path / "fem.h5"
    out.write_bytes(b"previous")
    with pytest.raises(WriteError, match="no space left on device"), \
            atomic_artifact(out, "fem", "{}") as f:
        for k in range(8):
            put(f, f"x{k}", np.zeros(4096), "-")       # 32 kB each
            f.flush()
        pytest.fail("the disk error was not raised")
    import gc

    gc.collect()
    assert out.read_bytes() == b"previous"
    only(tmp_path, "fem.h5")
    assert "Traceback" not in capfd.readouterr().err
