"""Height maps: a measured scan read from a file, or a self-affine synthetic map, levelled.

A :class:`HeightMap` is the map the summit finder works on (:mod:`.summits`): heights
``h`` (ny, nx) in mm over pixels of size ``dx, dy`` mm, pixel ``(iy, ix)`` centred at
``((ix + 1/2) dx, (iy + 1/2) dy)``, no missing values, with the list of repairs that made it
so.  Two sources (``surface.source``):

``file``
    ``surface.file`` read through SurfaceTopography (``open_topography``: x3p, datx, MetroPro,
    sur, opd, plu, di, al3d, frt, npy, xyz, ...).  Physical sizes and units come from the file;
    ``surface.file_lx, file_ly`` (mm) and ``surface.file_unit`` fill in what the file lacks
    (a file without them and no key: exit 2).  Then, in this order (each step that changes
    something adds one line to ``repairs``, written to the artifact):

    1. missing points (masked or non-finite) are never heights: ``surface.missing: refuse``
       stops (exit 2); ``fill`` (default) marks them for step 4;
    2. levelling (``surface.detrend``): least squares on the valid points of a polynomial in
       ``x, y`` (``height``: the mean; ``plane``: 1, x, y; ``curvature``: + x^2, xy, y^2),
       subtracted from the map;
    3. spikes: valid points whose levelled height is more than ``surface.spikes`` robust
       standard deviations (1.4826 x the median absolute deviation) from the median are
       marked like missing points and the trend is refitted without them;
    4. the marked points are filled by harmonic interpolation (:func:`.fill.harmonic_fill`:
       SurfaceTopography's ``interpolate_undefined_data`` definition, solved over the
       missing points only).  A discrete harmonic function has no strict interior
       maximum, so a filled hole yields no summit; summits whose 3 x 3 stencil touches a
       filled point are dropped as well (:func:`.summits.find_summits`).

    Refused with one line naming the file and the reason (exit 2): any failure of the reader
    (a corrupt or truncated file, an unknown format: its exception's type and first line), a
    header declaring more points than the file has bytes (uncompressed formats) or than
    memory allows (:func:`meso_macro.resources.require_memory`, checked before the data are
    read), a 1-D profile, a map of fewer than 3 x 3 pixels (the summit stencil), all or more
    than half of its points missing, and a map that is constant (after levelling).
``self_affine``
    SurfaceTopography's ``fourier_synthesis`` on ``surface.n x surface.n`` pixels over
    ``surface.side`` squared: Hurst exponent ``surface.hurst``, short and long cutoffs,
    rescaled afterwards to exactly ``sigma = surface.rz / 6`` (or to ``surface.rms_slope``),
    since the synthesis meets its target only on average.  Realization ``k`` draws from
    ``default_rng([seed, k])``.  The map is periodic (summits wrap around its edges) and has
    zero mean; it is not detrended.

SurfaceTopography takes 2-3 s to import: it is imported inside the functions that need it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from .fill import harmonic_fill

#: Height units SurfaceTopography reports, in mm.
UNITS_MM = {"m": 1e3, "mm": 1.0, "um": 1e-3, "µm": 1e-3, "μm": 1e-3, "nm": 1e-6, "Å": 1e-7,
            "A": 1e-7, "pm": 1e-9}
#: Short cutoffs spanning fewer pixels than this are under-resolved: the summit count and the
#: curvatures are dominated by the grid (docs/surfaces.md: at 2 px the count is half Nayak's).
MIN_CUTOFF_PX = 16
#: Detrend modes and the monomials ``x^a y^b`` they fit.
DETREND = {"none": (), "height": ((0, 0),), "plane": ((0, 0), (1, 0), (0, 1)),
           "curvature": ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))}


@dataclass(frozen=True)
class HeightMap:
    """A levelled height map without missing values.

    Attributes
    ----------
    h : ndarray, shape (ny, nx)
        Heights, mm (row ``iy`` along y, column ``ix`` along x).
    dx, dy : float
        Pixel sizes, mm.
    periodic : bool
        Whether the map wraps around (synthetic maps) or has edges (scans).
    filled : ndarray of bool, shape (ny, nx)
        Points that were missing or spikes and are interpolated (never used as summits).
    repairs : tuple of str
        One line per repair applied (levelling, spikes, filled points).
    info : dict
        Provenance: source, file, sha256, format, unit, sizes taken from where.
    """

    h: np.ndarray
    dx: float
    dy: float
    periodic: bool
    filled: np.ndarray
    repairs: tuple = ()
    info: dict = field(default_factory=dict)

    @property
    def sizes(self) -> tuple[float, float]:
        """``(Lx, Ly) = (nx dx, ny dy)``, mm."""
        ny, nx = self.h.shape
        return nx * self.dx, ny * self.dy


def unit_factor(unit, where, key) -> float:
    """mm per ``unit`` (``"m"``, ``"µm"``, ...); InputError for an unknown unit."""
    u = str(unit).strip()
    if u not in UNITS_MM:
        raise InputError(f"height unit {unit!r} is not a length unit mm can be derived from "
                         f"(known: {', '.join(sorted(UNITS_MM))})", path=where, key=key)
    return UNITS_MM[u]


#: Readers whose data may be compressed inside the file (zip, HDF5, netCDF): a header
#: declaring more points than the file has bytes is possible there, so only memory is checked.
COMPRESSED_READERS = frozenset({"X3PReader", "DATXReader", "NCReader", "H5Reader", "ZONReader",
                                "MatReader", "OIRReader", "PLUXReader", "LEXTReader"})
#: Bytes the reading and levelling of one height-map point take at their peak (the reader's
#: array, the masked float64 copy, the levelled map, its trend and masks; measured < 48).
BYTES_PER_POINT = 64


def _reader_reason(e: BaseException) -> str:
    """The first line of a reader's exception, with its type: ``CorruptFile: the file ...``."""
    first = str(e).strip().splitlines()[0] if str(e).strip() else ""
    return f"{type(e).__name__}: {first[:160]}" if first else type(e).__name__


def _check_declared(points: int, path: Path, reader: str) -> None:
    """Refuse a header declaring more points than the file can hold (uncompressed formats:
    at least one byte a point) or than memory allows, before anything is allocated."""
    from ..resources import require_memory

    size = path.stat().st_size
    if reader not in COMPRESSED_READERS and points > size:
        raise InputError(f"the header declares {points} points but the file holds only {size} "
                         "bytes (truncated or corrupt)", path=path, key="surface.file")
    require_memory(points * BYTES_PER_POINT, f"reading the {points}-point height map",
                   "surface.file (a smaller scan)")


def _read_st(path: Path, s: dict):
    """``(raw (ny, nx) masked mm, Lx, Ly, info)`` through SurfaceTopography.

    Notes
    -----
    The one place SurfaceTopography's reader is called: any exception it raises (a corrupt
    or truncated file, an unknown format, a failed allocation) becomes an InputError naming
    the file and the reader's reason; mmc's own InputErrors pass unchanged.
    """
    import SurfaceTopography as st

    try:
        ch = st.open_topography(str(path)).default_channel
        if ch.dim != 2:
            raise _profile_error(ch.dim, path)
        reader = type(getattr(ch, "reader", ch)).__name__
        _check_declared(int(np.prod(ch.nb_grid_pts)), path, reader)
        sizes, unit, info = _file_geometry(ch, s, path)
        kw = {}
        if sizes is not None:
            kw["physical_sizes"] = tuple(x / unit_factor(unit, path, "surface.file_unit")
                                         for x in sizes)
        if ch.unit is None:
            kw["unit"] = unit
        t = ch.topography(**kw)
        f = unit_factor(t.unit, path, "surface.file_unit")
        raw = np.ma.masked_invalid(np.ma.asarray(t.heights(), dtype=float)).T * f
        lx, ly = (float(x) * f for x in t.physical_sizes)
    except InputError:
        raise
    except Exception as e:        # noqa: BLE001  (any failure of a third-party reader)
        raise InputError(f"unknown or unreadable height-map format ({_reader_reason(e)}); "
                         "SurfaceTopography reads x3p, datx, MetroPro, sur, opd, plu, di, al3d, "
                         "frt, npy, xyz and more", path=path, key="surface.file") from None
    info.update(format=reader, unit=str(t.unit))
    return raw, lx, ly, info


def _file_geometry(ch, s, path):
    """``(sizes or None, unit, info)``: what the file lacks, filled from the config keys."""
    info = {}
    sizes = None
    if ch.physical_sizes is None:
        if s["file_lx"] is None or s["file_ly"] is None:
            raise InputError("the file has no physical sizes: set surface.file_lx and "
                             "surface.file_ly (mm)", path=path, key="surface.file_lx")
        sizes = (float(s["file_lx"]), float(s["file_ly"]))
        info["sizes_from"] = "config (surface.file_lx, file_ly)"
    else:
        info["sizes_from"] = "file"
    unit = ch.unit
    if unit is None:
        if s["file_unit"] == "auto":
            raise InputError("the file has no length unit: set surface.file_unit "
                             "(m, mm, um or nm)", path=path, key="surface.file_unit")
        unit = {"um": "µm"}.get(s["file_unit"], s["file_unit"])
        info["unit_from"] = "config (surface.file_unit)"
    else:
        info["unit_from"] = "file"
    return sizes, unit, info


def read_scan(s: dict) -> HeightMap:
    """Read and level the scan ``s["file"]`` (``s``: the resolved ``surface`` section).

    Returns
    -------
    HeightMap
        See the module docstring for the steps and the errors.

    Notes
    -----
    ``.npy`` files are read with numpy (SurfaceTopography's convention: the array is
    (nx, ny), x first; no sizes, no unit, so ``file_lx, file_ly, file_unit`` are needed):
    SurfaceTopography's own npy reader goes through its MPI layer, slow for large maps.
    Every other format goes through ``open_topography``.
    """
    if not s.get("file"):
        raise InputError("required when surface.source is file: the path of a height map",
                         key="surface.file")
    path = Path(s["file"])
    if not path.is_file():
        raise InputError("no such file", path=path, key="surface.file")
    read = _read_npy if path.suffix.lower() == ".npy" else _read_st
    raw, lx, ly, info = read(path, s)
    ny, nx = raw.shape
    if nx < 3 or ny < 3:
        raise InputError(f"a {nx} x {ny} pixel map is too small: the summit finder needs at "
                         "least 3 x 3 pixels", path=path, key="surface.file")
    info.update(source="file", file=str(path.resolve()), sha256=_sha256(path), nx=int(nx),
                ny=int(ny))
    h, filled, repairs = level_and_repair(raw, s, path)
    return HeightMap(h, lx / nx, ly / ny, False, filled, tuple(repairs), info)


def _profile_error(dim, path):
    return InputError(f"is a {dim}-D profile (line scan); the summit model needs a 2-D height "
                      "map", path=path, key="surface.file")


def _check_npy_header(path: Path) -> None:
    """Refuse an ``.npy`` whose header declares more data than the file holds, a
    non-numeric dtype, or more than memory allows, before ``np.load`` allocates it."""
    with open(path, "rb") as fh:
        fmt = np.lib.format
        version = fmt.read_magic(fh)
        header = {(1, 0): fmt.read_array_header_1_0, (2, 0): fmt.read_array_header_2_0}
        if version not in header:
            raise ValueError(f"npy format version {version} is not read")
        shape, _, dtype = header[version](fh)
        offset = fh.tell()
    if dtype.kind not in "biuf":
        raise InputError(f"holds {dtype} values, not heights (a numeric array)", path=path,
                         key="surface.file")
    points = int(np.prod(shape, dtype=np.int64)) if shape else 1
    size = path.stat().st_size - offset
    if points * dtype.itemsize > size:
        raise InputError(f"the header declares {' x '.join(map(str, shape))} = {points} points "
                         f"of {dtype} but the file holds only {size} bytes of data (truncated "
                         "or corrupt)", path=path, key="surface.file")
    from ..resources import require_memory

    require_memory(points * BYTES_PER_POINT, f"reading the {points}-point height map",
                   "surface.file (a smaller scan)")


def _read_npy(path: Path, s: dict):
    """``(raw (ny, nx) masked mm, Lx, Ly, info)`` of an ``.npy`` file (x-major array)."""
    try:
        _check_npy_header(path)
        arr = np.load(path, allow_pickle=False)
    except InputError:
        raise
    except Exception as e:        # noqa: BLE001  (any failure of numpy's reader)
        raise InputError(f"unknown or unreadable height-map format (npy: {e})", path=path,
                         key="surface.file") from None
    if arr.ndim != 2:
        raise _profile_error(arr.ndim, path)
    if s["file_lx"] is None or s["file_ly"] is None:
        raise InputError("the file has no physical sizes: set surface.file_lx and "
                         "surface.file_ly (mm)", path=path, key="surface.file_lx")
    if s["file_unit"] == "auto":
        raise InputError("the file has no length unit: set surface.file_unit (m, mm, um or nm)",
                         path=path, key="surface.file_unit")
    f = unit_factor({"um": "µm"}.get(s["file_unit"], s["file_unit"]), path, "surface.file_unit")
    raw = np.ma.masked_invalid(np.asarray(arr, dtype=float).T) * f
    info = {"format": "npy (numpy)", "unit": s["file_unit"],
            "sizes_from": "config (surface.file_lx, file_ly)",
            "unit_from": "config (surface.file_unit)"}
    return raw, float(s["file_lx"]), float(s["file_ly"]), info


def _sha256(path: Path) -> str:
    d = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            d.update(chunk)
    return d.hexdigest()


def trend(h, valid, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares polynomial trend of ``h`` (ny, nx) over the points ``valid``.

    Returns
    -------
    t : ndarray, shape (ny, nx)
        The trend evaluated everywhere, mm (zeros for ``none``).
    coeffs : ndarray
        Coefficients of the monomials ``DETREND[mode]`` in ``(x / Lx, y / Ly)`` about the map
        centre, mm.

    Notes
    -----
    The monomials ``x^a y^b`` are separable, so the normal equations
    ``sum_valid (x^a y^b)(x^a' y^b') c = sum_valid x^a y^b h`` are assembled from
    matrix-vector products ``y^q . W . x^p`` with ``W`` the valid mask (and ``W h``): O(nx ny)
    per entry, no (nx ny, k) design matrix.  The coordinates in [-1/2, 1/2] keep the small
    system well conditioned.
    """
    ny, nx = h.shape
    terms = DETREND[mode]
    if not terms:
        return np.zeros_like(h), np.zeros(0)
    x = (np.arange(nx) + 0.5) / nx - 0.5
    y = (np.arange(ny) + 0.5) / ny - 0.5
    full = bool(valid.all())
    wh = h if full else np.where(valid, h, 0.0)
    w = None if full else valid.astype(float)
    # u[p] = W . x^p (ny,): the row sums every normal-equation entry needs
    top = 2 * max(a for a, _ in terms)
    u = [np.full(ny, float(np.sum(x ** q))) if full else w @ x ** q for q in range(top + 1)]
    k = len(terms)
    A = np.empty((k, k))
    r = np.empty(k)
    for i, (a, b) in enumerate(terms):
        r[i] = y ** b @ (wh @ x ** a)
        for j, (a2, b2) in enumerate(terms):
            A[i, j] = y ** (b + b2) @ u[a + a2]
    coeffs = np.linalg.solve(A, r)
    t = np.zeros_like(h)
    for b in sorted({b for _, b in terms}):     # t = sum_b y^b (sum_a c_ab x^a): few passes
        row = sum(c * x ** a for c, (a, bb) in zip(coeffs, terms) if bb == b)
        t += np.multiply.outer(y ** b, row)
    return t, coeffs


#: The median and MAD of the spike test are taken on at most this many points (a fixed
#: stride through the valid ones: deterministic, and plenty for two quantiles).
SPIKE_SAMPLE = 1 << 20


def _spikes(r, valid, k):
    """Points of ``valid`` whose levelled height ``r`` is beyond ``k`` robust stds of the
    median (quantiles from a fixed stride of at most ``SPIKE_SAMPLE`` points)."""
    if not k:
        return np.zeros_like(valid)
    step = max(1, r.size // SPIKE_SAMPLE)
    v = r.ravel()[::step][valid.ravel()[::step]]
    if v.size == 0:
        return np.zeros_like(valid)
    med = np.median(v)
    mad = 1.4826 * np.median(np.abs(v - med))
    if not mad > 0.0:
        return np.zeros_like(valid)
    out = r > med + k * mad
    out |= r < med - k * mad
    out &= valid
    return out


def _refuse_flat(h, data, valid, mode, path) -> None:
    """Refuse a map whose valid levelled heights ``h`` are all equal to rounding (relative to
    the raw heights ``data``): a constant map, or one that is exactly the ``mode`` trend, has
    no roughness and no summits."""
    v, raw = h[valid], data[valid]
    scale = float(np.max(np.abs(raw))) if raw.size else 0.0
    if raw.size and float(np.ptp(raw)) > 0.0 and float(np.ptp(v)) > 1e-10 * scale:
        return
    what = "constant" if not raw.size or float(np.ptp(raw)) == 0.0 else \
        f"constant after levelling ({mode})"
    raise InputError(f"the map is {what}: all {v.size} valid heights are equal, no roughness "
                     "and no summits", path=path, key="surface.file")


def level_and_repair(raw, s: dict, path=None):
    """Steps 1-4 of the module docstring on a masked map ``raw`` (ny, nx), mm.

    Returns
    -------
    h : ndarray, shape (ny, nx)
        Levelled, filled heights, mm.
    filled : ndarray of bool, shape (ny, nx)
        Points that were missing or spikes.
    repairs : list of str
    """
    data = np.ascontiguousarray(np.ma.filled(raw, np.nan), dtype=float)
    missing = ~np.isfinite(data)
    n_miss = int(missing.sum())
    if n_miss:
        data[missing] = 0.0                # placeholder only: missing points are never used
    repairs = []
    if n_miss and s["missing"] == "refuse":
        raise InputError(f"{n_miss} of {missing.size} points are missing (masked); set "
                         "surface.missing: fill to interpolate them", path=path,
                         key="surface.missing")
    if n_miss == missing.size:
        raise InputError(f"all {n_miss} points are missing (masked or not finite): no height "
                         "to read", path=path, key="surface.file")
    if n_miss > missing.size // 2:
        raise InputError(f"{n_miss} of {missing.size} points are missing: more than half of "
                         "the map, nothing trustworthy to fill from", path=path,
                         key="surface.file")
    valid = ~missing
    mode = s["detrend"]
    tr, _ = trend(data, valid, mode)
    h = data - tr
    spikes = _spikes(h, valid, s["spikes"])
    if spikes.any():
        valid = valid & ~spikes
        tr, _ = trend(data, valid, mode)
        h = data - tr
        repairs.append(f"{int(spikes.sum())} spikes (beyond {s['spikes']:g} robust std of the "
                       "levelled heights) treated as missing")
    if mode != "none":
        rms = float(np.std(tr[valid]))
        repairs.append(f"levelled: {mode} trend removed (its rms {rms * 1e3:.4g} um about the "
                       "mean)")
    _refuse_flat(h, data, valid, mode, path)
    filled = ~valid
    if filled.any():
        h = harmonic_fill(h, filled)
        repairs.append(f"{int(filled.sum())} missing points ({100 * filled.mean():.2f} %) "
                       "filled by harmonic interpolation; no summit touches them")
    return h, filled, repairs


def synthesize(s: dict, seed: int, realization: int) -> HeightMap:
    """The self-affine map of realization ``realization`` (``s``: the ``surface`` section).

    Notes
    -----
    ``fourier_synthesis((n, n), (L, L), hurst=H, rms_height=1, short_cutoff=lambda_s,
    long_cutoff=lambda_L, rng=default_rng([seed, k]))``, then ``h <- h * sigma / rms(h)``
    with ``sigma = Rz / 6`` (or ``h <- h * s' / rms slope(h)`` for ``surface.rms_slope = s'``,
    the slope from central differences, periodic).  ``lambda_s`` null: ``MIN_CUTOFF_PX``
    pixels.  A short cutoff of fewer than ``MIN_CUTOFF_PX`` pixels is recorded as a warning.
    """
    from SurfaceTopography.Generation import fourier_synthesis

    from .realizations import realization_rng

    n, side = int(s["n"]), float(s["side"])
    if n < 8:
        raise InputError(f"{n} pixels per side is too few for a self-affine map (>= 8)",
                         key="surface.n")
    dx = side / n
    lam_s = float(s["short_cutoff"]) if s["short_cutoff"] is not None else MIN_CUTOFF_PX * dx
    if lam_s < 2.0 * dx:
        raise InputError(f"{lam_s:g} mm is below the Nyquist wavelength 2 dx = {2 * dx:g} mm",
                         key="surface.short_cutoff")
    lam_l = s["long_cutoff"]
    if lam_l is not None and not lam_s < lam_l:
        raise InputError(f"{lam_l:g} mm must exceed surface.short_cutoff ({lam_s:g} mm)",
                         key="surface.long_cutoff")
    t = fourier_synthesis((n, n), (side, side), hurst=float(s["hurst"]), rms_height=1.0,
                          short_cutoff=lam_s, long_cutoff=lam_l,
                          rng=realization_rng(seed, realization))
    h = np.asarray(t.heights(), dtype=float).T.copy()
    h -= h.mean()
    h *= _rescale(h, dx, s)
    warnings = []
    if lam_s < MIN_CUTOFF_PX * dx:
        warnings.append(f"surface.short_cutoff = {lam_s:g} mm spans {lam_s / dx:.3g} pixels "
                        f"(< {MIN_CUTOFF_PX}): under-resolved, the summit count and radii are "
                        "set by the grid, not by the spectrum")
    info = {"source": "self_affine", "hurst": float(s["hurst"]), "short_cutoff": lam_s,
            "long_cutoff": -1.0 if lam_l is None else float(lam_l), "seed": int(seed),
            "realization": int(realization), "warnings": warnings}
    return HeightMap(h, dx, dx, True, np.zeros(h.shape, dtype=bool), (), info)


def _rescale(h, dx, s) -> float:
    """Factor taking ``h`` to the target rms height ``Rz/6`` or rms slope (periodic)."""
    if s["rms_slope"] is not None:
        gx = (np.roll(h, -1, 1) - np.roll(h, 1, 1)) / (2 * dx)
        gy = (np.roll(h, -1, 0) - np.roll(h, 1, 0)) / (2 * dx)
        return float(s["rms_slope"]) / math.sqrt(float(np.mean(gx ** 2 + gy ** 2)))
    rms = math.sqrt(float(np.mean(h ** 2)))
    return (float(s["rz"]) / 6.0) / rms if rms > 0.0 else 0.0
