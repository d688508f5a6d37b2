"""XDMF time series + VTU for ParaView, re-read with meshio."""
import os

import meshio
import numpy as np
import pytest

from meso_macro.fem.mesh import box_mesh
from meso_macro.fem.output import OnNodes, write_xdmf


@pytest.fixture
def fields():
    mesh = box_mesh(2, 2, 1, 1.0, 1.0, 0.5)
    times = np.array([0.0, 0.5, 1.0])
    rng = np.random.default_rng(0)
    data = {"displacement": rng.standard_normal((3, mesh.n_nodes, 3)),
            "fn": rng.standard_normal((3, mesh.n_nodes))}
    return mesh, times, data


def test_time_series_re_reads_with_meshio_from_another_folder(tmp_path, fields, monkeypatch):
    """The mesh is stored once, every step's point data round-trips exactly, and the .xdmf
    names its .h5 by a bare relative file name, so it opens from any working directory."""
    mesh, times, data = fields
    out = tmp_path / "run" / "fem.xdmf"
    monkeypatch.chdir(tmp_path)
    paths = write_xdmf(out, mesh.nodes, mesh.cells, times, data)
    assert paths == [out, out.with_suffix(".h5"), out.with_suffix(".vtu")]
    assert sorted(p.name for p in out.parent.iterdir()) == ["fem.h5", "fem.vtu", "fem.xdmf"]
    assert sorted(os.listdir(tmp_path)) == ["run"]            # nothing left in the cwd
    text = out.read_text()
    assert "fem.h5:/" in text and str(tmp_path) not in text
    assert text.count('TopologyType="Hexahedron"') == 1

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    with meshio.xdmf.TimeSeriesReader(out) as reader:
        points, cells = reader.read_points_cells()
        assert np.array_equal(points, mesh.nodes)
        assert cells[0].type == "hexahedron" and np.array_equal(cells[0].data, mesh.cells)
        assert reader.num_steps == 3
        for k in range(3):
            t, point_data, _ = reader.read_data(k)
            assert t == times[k]
            for name, arr in data.items():
                assert np.array_equal(point_data[name], arr[k])


def test_vtu_holds_the_final_step(tmp_path, fields):
    mesh, times, data = fields
    vtu = write_xdmf(tmp_path / "a.xdmf", mesh.nodes, mesh.cells, times, data)[2]
    m = meshio.read(vtu)
    assert np.array_equal(m.cells_dict["hexahedron"], mesh.cells)
    assert np.array_equal(m.point_data["displacement"], data["displacement"][-1])


def test_bad_shapes_write_nothing(tmp_path, fields):
    mesh, times, data = fields
    data["fn"] = data["fn"][:2]
    with pytest.raises(ValueError):
        write_xdmf(tmp_path / "a.xdmf", mesh.nodes, mesh.cells, times, data)
    assert list(tmp_path.iterdir()) == []


def test_an_mmc_artifact_with_the_same_stem_is_never_overwritten(tmp_path, fields):
    """fem.xdmf would write fem.h5: refused when fem.h5 is an artifact (schema "mmc.*")."""
    import h5py

    mesh, times, data = fields
    with h5py.File(tmp_path / "fem.h5", "w") as f:
        f.attrs["schema"] = "mmc.fem/1"
    with pytest.raises(ValueError, match="artifact"):
        write_xdmf(tmp_path / "fem.xdmf", mesh.nodes, mesh.cells, times, data)
    with h5py.File(tmp_path / "fem.h5", "r") as f:
        assert f.attrs["schema"] == "mmc.fem/1"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fem.h5"]


def test_fields_on_a_few_nodes_and_an_h5py_source_read_back_exactly_with_zeros_elsewhere(
        tmp_path, fields):
    """An OnNodes field is its values on its nodes and exactly 0 on every other node, at
    every step, in the XDMF (meshio's reader) and the VTU; a field given as an h5py dataset
    (read step by step) round-trips bit for bit."""
    import h5py

    mesh, times, data = fields
    idx = np.array([0, 3, 5])
    fc = np.random.default_rng(1).standard_normal((3, idx.size, 2))
    with h5py.File(tmp_path / "src.h5", "w") as f:
        f["u"] = data["displacement"]
    with h5py.File(tmp_path / "src.h5", "r") as f:
        paths = write_xdmf(tmp_path / "a.xdmf", mesh.nodes, mesh.cells, times,
                           {"displacement": f["u"], "fc": OnNodes(idx, fc)})
    full = np.zeros((3, mesh.n_nodes, 2))
    full[:, idx] = fc
    with meshio.xdmf.TimeSeriesReader(paths[0]) as reader:
        reader.read_points_cells()
        for k in range(3):
            t, pd, _ = reader.read_data(k)
            assert t == times[k]
            assert pd["displacement"].dtype == np.float64
            assert np.array_equal(pd["displacement"], data["displacement"][k])
            assert np.array_equal(pd["fc"], full[k])
    m = meshio.read(paths[2])
    assert np.array_equal(m.points, mesh.nodes)
    assert np.array_equal(m.point_data["fc"], full[-1])
    assert np.array_equal(m.point_data["displacement"], data["displacement"][-1])


def test_point_data_names_that_would_break_the_paths_are_refused(tmp_path, fields):
    """Names become HDF5 paths and XML attributes: '/', ':' or quotes are refused, nothing is
    written."""
    mesh, times, data = fields
    for bad in ("a/b", "c:d", 'e"f', ""):
        with pytest.raises(ValueError, match="point data name"):
            write_xdmf(tmp_path / "a.xdmf", mesh.nodes, mesh.cells, times,
                       {bad: data["fn"]})
    assert list(tmp_path.iterdir()) == []
