"""Displacement fields for ParaView: an XDMF time series and a VTU of the last step.

:func:`write_xdmf` writes ``NAME.xdmf`` + ``NAME.h5`` (meshio's XDMF3 time-series layout: the
static mesh once, point data per step) and ``NAME.vtu`` (the final step).  The ``.xdmf``
refers to its ``.h5`` by file name only, so the pair can be moved together and opened from
any working directory.  Files are written in a temporary folder beside the target and renamed
into place, so a failure leaves nothing at the output paths.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_xdmf"]


def _time_series_writer(path_xdmf):
    """meshio's TimeSeriesWriter with its ``.h5`` beside the ``.xdmf``.

    meshio 5.3 opens the ``.h5`` in the current working directory (``filename.stem + ".h5"``)
    while referring to it by base name from the ``.xdmf``; this subclass opens it next to the
    ``.xdmf`` instead, keeping the relative reference.
    """
    import h5py
    import meshio

    class _Writer(meshio.xdmf.TimeSeriesWriter):
        def __enter__(self):
            self.h5_filename = str(self.filename.with_suffix(".h5"))
            self.h5_file = h5py.File(self.h5_filename, "w")
            return self

    return _Writer(path_xdmf, data_format="HDF")


def _refuse_to_clobber_an_artifact(path_h5):
    """Raise if ``path_h5`` is an mmc artifact (``fem.xdmf`` would overwrite ``fem.h5``)."""
    import h5py

    if not path_h5.exists() or not h5py.is_hdf5(path_h5):
        return
    with h5py.File(path_h5, "r") as f:
        schema = f.attrs.get("schema", "")
    if isinstance(schema, bytes):
        schema = schema.decode()
    if str(schema).startswith("mmc."):
        raise ValueError(f"{path_h5} is an mmc artifact ({schema}); choose another name for "
                         "the .xdmf, whose data file would replace it")


def _check_point_data(times, n, point_data):
    """Validate shapes; return float64 C-contiguous arrays."""
    out = {}
    for name, arr in point_data.items():
        arr = np.ascontiguousarray(arr, dtype=float)
        if arr.ndim < 2 or arr.shape[0] != times.shape[0] or arr.shape[1] != n:
            raise ValueError(f"point data {name!r} has shape {arr.shape}, expected "
                             f"({times.shape[0]}, {n}, ...)")
        out[name] = arr
    return out


def write_xdmf(path_xdmf, nodes, cells, times, point_data):
    """Write a hexahedral mesh with time-dependent point fields for ParaView.

    Parameters
    ----------
    path_xdmf : str or Path
        Target ``.xdmf`` file; the ``.h5`` and ``.vtu`` get the same stem in the same folder.
    nodes : ndarray, shape (n, 3)
        Undeformed node coordinates (mm).
    cells : ndarray, shape (m, 8)
        Hexahedra in VTK ordering.
    times : ndarray, shape (T,)
        Step times (s).
    point_data : dict of str to ndarray, each shape (T, n) or (T, n, k)
        Fields per step, e.g. ``"displacement"`` (T, n, 3) -- in ParaView, *Warp By Vector*
        shows the deformed shape -- or contact ``fn``, ``ft``, ``R`` (zeros off contact).

    Returns
    -------
    list of Path
        ``[NAME.xdmf, NAME.h5, NAME.vtu]``.

    Raises
    ------
    ValueError
        For inconsistent shapes, an empty time series, or when ``NAME.h5`` already exists and
        is an mmc artifact (so ``fem.xdmf`` never overwrites the stage's ``fem.h5``).

    Notes
    -----
    The mesh is written once (``/data0``, ``/data1`` in the ``.h5``); every step refers to it
    through an XInclude, as meshio's :class:`meshio.xdmf.TimeSeriesWriter` does; meshio's
    :class:`meshio.xdmf.TimeSeriesReader` and ParaView's XDMF3 readers read it.
    """
    import meshio

    path_xdmf = Path(path_xdmf)
    if path_xdmf.suffix != ".xdmf":
        raise ValueError(f"{path_xdmf}: expected a .xdmf file name")
    nodes = np.ascontiguousarray(nodes, dtype=float)
    cells = np.ascontiguousarray(cells, dtype=np.int64)
    times = np.asarray(times, dtype=float).reshape(-1)
    if times.size == 0:
        raise ValueError("empty time series")
    if nodes.ndim != 2 or nodes.shape[1] != 3 or cells.ndim != 2 or cells.shape[1] != 8:
        raise ValueError(f"nodes {nodes.shape} / cells {cells.shape}: expected (n, 3) / (m, 8)")
    data = _check_point_data(times, nodes.shape[0], point_data)
    _refuse_to_clobber_an_artifact(path_xdmf.with_suffix(".h5"))

    folder = path_xdmf.parent if str(path_xdmf.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    finals = [path_xdmf, path_xdmf.with_suffix(".h5"), path_xdmf.with_suffix(".vtu")]
    tmp = Path(tempfile.mkdtemp(prefix=f".{path_xdmf.stem}.", dir=folder))
    try:
        staged = [tmp / p.name for p in finals]
        with _time_series_writer(staged[0]) as writer:
            writer.write_points_cells(nodes, [("hexahedron", cells)])
            for k, t in enumerate(times):
                writer.write_data(float(t), point_data={nm: a[k] for nm, a in data.items()})
        last = {nm: a[-1] for nm, a in data.items()}
        meshio.Mesh(nodes, [("hexahedron", cells)], point_data=last).write(staged[2])
        for src, dst in zip(staged, finals):
            os.replace(src, dst)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return finals
