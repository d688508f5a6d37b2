"""Displacement fields for ParaView: an XDMF time series and a VTU of the last step.

:func:`write_xdmf` writes ``NAME.xdmf`` + ``NAME.h5`` (meshio's XDMF3 time-series layout: the
static mesh once, one dataset per field and step, each step's grid including the mesh through
an XInclude) and ``NAME.vtu`` (the final step).  The ``.xdmf`` refers to its ``.h5`` by file
name only, so the pair can be moved together and opened from any working directory.  Files are
written in a temporary folder beside the target and renamed into place, so a failure leaves
nothing at the output paths.

Fields are written one step at a time: an h5py dataset (the artifact's ``displacement``) is
read step by step, and a field known on a few nodes only (the contact candidates' ``fn``,
``ft``, ``R``) is passed as :class:`OnNodes` and expanded to all nodes step by step.
"""
from __future__ import annotations

import base64
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..diskio import h5_writing, writing

__all__ = ["write_xdmf", "OnNodes"]

#: VTK cell type of a linear hexahedron.
VTK_HEXAHEDRON = 12
#: Point data names (used in HDF5 paths and XML attributes as they are).
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")
#: XInclude namespace of meshio's time series (libxml2, hence ParaView, resolves it).
_XI = "http://www.w3.org/2003/XInclude"


@dataclass(frozen=True)
class OnNodes:
    """Point data given on the nodes ``nodes`` only, zero on all the others.

    Attributes
    ----------
    nodes : ndarray of int, shape (c,)
        The nodes that carry values.
    values : array_like, shape (T, c) or (T, c, k)
        Their values per step (any object with ``shape`` whose ``[k]`` is step ``k``).
    """

    nodes: np.ndarray
    values: object

    @property
    def shape(self):
        """Shape of ``values``, (T, c, ...)."""
        return tuple(np.shape(self.values))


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
    """Validate names and shapes without reading any values; return each field's per-step
    shape ``(n, ...)``."""
    out = {}
    for name, arr in point_data.items():
        if not _NAME.fullmatch(name):
            raise ValueError(f"point data name {name!r}: expected letters, digits, '_', '-'")
        if isinstance(arr, OnNodes):
            idx = np.asarray(arr.nodes)
            shape = arr.shape
            ok = (len(shape) >= 2 and idx.ndim == 1 and shape[1] == idx.size
                  and (idx.size == 0 or (idx.min() >= 0 and idx.max() < n)))
        else:
            shape = tuple(np.shape(arr))
            ok = len(shape) >= 2 and shape[1] == n
        if not ok or shape[0] != times.shape[0]:
            raise ValueError(f"point data {name!r} has shape {shape}, expected "
                             f"({times.shape[0]}, {n}, ...)")
        out[name] = (n,) + shape[2:]
    return out


def _step(arr, k, n):
    """Step ``k`` of a field as a full float64 (n, ...) array (zeros off an :class:`OnNodes`
    field's nodes)."""
    if not isinstance(arr, OnNodes):
        return np.asarray(arr[k], dtype=float)
    v = np.asarray(arr.values[k], dtype=float)
    full = np.zeros((n,) + v.shape[1:])
    full[np.asarray(arr.nodes)] = v
    return full


def _write_h5(path_h5, nodes, cells, data, n_steps):
    """The ``.h5``: ``/mesh/points``, ``/mesh/cells`` and ``/point_data/<name>/<k>``, one
    step at a time."""
    with h5_writing(path_h5) as h5:
        h5["mesh/points"] = nodes
        h5["mesh/cells"] = cells
        groups = {name: h5.create_group(f"point_data/{name}") for name in data}
        for k in range(n_steps):
            for name, arr in data.items():
                groups[name].create_dataset(str(k), data=_step(arr, k, nodes.shape[0]))


#: XDMF ``DataType`` / ``Precision`` and VTU ``type`` of the arrays written.
_TYPES = {"float64": ("Float", "8", "Float64"), "int64": ("Int", "8", "Int64"),
          "uint8": ("UChar", "1", "UInt8")}


def _attribute_type(shape):
    """XDMF ``AttributeType`` of per-step point data of ``shape`` (n, ...)."""
    rest = tuple(shape[1:])
    if rest in ((), (1,)):
        return "Scalar"
    if rest in ((2,), (3,)):
        return "Vector"
    if rest in ((9,), (3, 3)):
        return "Tensor"
    return "Matrix"


def _data_item(h5name, key, shape, dtype):
    """``<DataItem>`` of the dataset ``key`` of ``h5name``."""
    dt, prec, _ = _TYPES[np.dtype(dtype).name]
    dims = " ".join(str(s) for s in shape)
    return (f'<DataItem DataType="{dt}" Dimensions="{dims}" Format="HDF" '
            f'Precision="{prec}">{h5name}:/{key}</DataItem>')


def _xml(h5name, nodes, cells, times, shapes):
    """The ``.xdmf`` text: a temporal collection of grids, each including the ``mesh`` grid's
    topology and geometry (meshio's :class:`~meshio.xdmf.TimeSeriesWriter` layout)."""
    include = (f'<xi:include xpointer="xpointer(//Grid[@Name=&quot;mesh&quot;]/*'
               f'[self::Topology or self::Geometry])" />')
    kinds = {name: _attribute_type(s) for name, s in shapes.items()}
    grids = []
    for k, t in enumerate(times):
        atts = "".join(f'<Attribute Name="{name}" AttributeType="{kinds[name]}" Center="Node">'
                       f'{_data_item(h5name, f"point_data/{name}/{k}", s, float)}</Attribute>'
                       for name, s in shapes.items())
        grids.append(f'<Grid>{include}<Time Value="{float(t)!r}" />{atts}</Grid>')
    mesh = (f'<Grid Name="mesh" GridType="Uniform"><Geometry GeometryType="XYZ">'
            f'{_data_item(h5name, "mesh/points", nodes.shape, nodes.dtype)}</Geometry>'
            f'<Topology TopologyType="Hexahedron" NumberOfElements="{cells.shape[0]}">'
            f'{_data_item(h5name, "mesh/cells", cells.shape, cells.dtype)}</Topology></Grid>')
    return (f'<?xml version="1.0"?>\n<Xdmf xmlns:xi="{_XI}" Version="3.0"><Domain>'
            f'<Grid Name="TimeSeries" GridType="Collection" CollectionType="Temporal">'
            f'{"".join(grids)}</Grid>{mesh}</Domain></Xdmf>\n')


def _vtu_array(name, data):
    """A binary inline ``<DataArray>`` (base64 of a UInt64 byte count and the raw bytes)."""
    data = np.ascontiguousarray(data)
    raw = data.astype(data.dtype.newbyteorder("<"), copy=False).tobytes()
    text = base64.b64encode(np.uint64(len(raw)).astype("<u8").tobytes() + raw).decode()
    comps = f' NumberOfComponents="{int(np.prod(data.shape[1:]))}"' if data.ndim > 1 else ""
    return (f'<DataArray type="{_TYPES[data.dtype.name][2]}" Name="{name}"{comps} '
            f'format="binary">{text}</DataArray>')


def _vtu(nodes, cells, point_data):
    """VTK XML UnstructuredGrid text of hexahedra ``cells`` with float64 ``point_data``
    (version 1.0, UInt64 headers, binary inline, uncompressed)."""
    m = cells.shape[0]
    arrays = "".join(_vtu_array(nm, np.asarray(a, dtype=float)) for nm, a in point_data.items())
    return ('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="1.0" '
            'byte_order="LittleEndian" header_type="UInt64"><UnstructuredGrid>'
            f'<Piece NumberOfPoints="{nodes.shape[0]}" NumberOfCells="{m}">'
            f'<Points>{_vtu_array("Points", nodes)}</Points><Cells>'
            f'{_vtu_array("connectivity", cells.reshape(-1))}'
            f'{_vtu_array("offsets", 8 * np.arange(1, m + 1, dtype=np.int64))}'
            f'{_vtu_array("types", np.full(m, VTK_HEXAHEDRON, dtype=np.uint8))}</Cells>'
            f'<PointData>{arrays}</PointData></Piece></UnstructuredGrid></VTKFile>\n')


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
    point_data : dict of str to array_like or OnNodes
        Fields per step, shape (T, n) or (T, n, k) (an ndarray, or an h5py dataset read one
        step at a time), e.g. ``"displacement"`` (T, n, 3) -- in ParaView, *Warp By Vector*
        shows the deformed shape -- or :class:`OnNodes` for fields on a few nodes, zero
        elsewhere (the contact ``fn``, ``ft``, ``R``).

    Returns
    -------
    list of Path
        ``[NAME.xdmf, NAME.h5, NAME.vtu]``.

    Raises
    ------
    ValueError
        For inconsistent shapes or names, an empty time series, or when ``NAME.h5`` already
        exists and is an mmc artifact (so ``fem.xdmf`` never overwrites the stage's
        ``fem.h5``).

    Notes
    -----
    ``.h5``: ``/mesh/points`` (n, 3), ``/mesh/cells`` (m, 8) once, and
    ``/point_data/<name>/<k>`` (n, ...) float64 per field and step, written by h5py one step
    at a time (an h5py dataset is read one step at a time, an :class:`OnNodes` field expanded
    one step at a time: no (T, n, ...) array is built).  ``.xdmf``: meshio's XDMF3
    time-series XML, each step's grid including the mesh grid through an XInclude;
    :class:`meshio.xdmf.TimeSeriesReader` and ParaView's XDMF3 readers read it.  ``.vtu``:
    the last step, VTK XML (version 1.0, binary inline, uncompressed), read by ParaView and
    :func:`meshio.read`.  Nothing here imports meshio (its import alone took 30-60 ms).
    """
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
    shapes = _check_point_data(times, nodes.shape[0], point_data)
    _refuse_to_clobber_an_artifact(path_xdmf.with_suffix(".h5"))

    folder = path_xdmf.parent if str(path_xdmf.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    finals = [path_xdmf, path_xdmf.with_suffix(".h5"), path_xdmf.with_suffix(".vtu")]
    with writing(path_xdmf):        # a full disk: WriteError, nothing of the three left
        tmp = Path(tempfile.mkdtemp(prefix=f".{path_xdmf.stem}.", dir=folder))
        try:
            staged = [tmp / p.name for p in finals]
            _write_h5(staged[1], nodes, cells, point_data, times.size)
            staged[0].write_text(_xml(finals[1].name, nodes, cells, times, shapes))
            last = {nm: _step(a, times.size - 1, nodes.shape[0])
                    for nm, a in point_data.items()}
            staged[2].write_text(_vtu(nodes, cells, last))
            for src, dst in zip(staged, finals):
                os.replace(src, dst)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return finals
