"""The ``surface/`` group of ``nft.h5``: the asperities of realization 0 and their statistics.

Datasets (fixed names; N asperities, units in ``units``)::

    x, y, z, beta (N,) mm     one entry per asperity (lattice point or summit)
    heights (ny, nx) mm       height-map sources only: the levelled map the summits were
                              found on (attributes dx, dy: pixel sizes, mm)
    filled (ny, nx) -         height-map sources only: 1 where a missing point or spike was
                              interpolated

Attributes: ``source``; ``count``; the counted statistics ``density_counted`` (1/mm^2),
``mean_radius_counted`` (mm), ``mean_curvature_counted`` (1/mm), ``height_std_counted`` (mm);
for a height map also the profile spectral moments ``m0`` (mm^2), ``m2`` (-), ``m4``
(1/mm^2), ``nayak_alpha`` and the McCool/Nayak values ``density_nayak``,
``mean_radius_nayak``, ``mean_curvature_nayak``, ``height_std_nayak`` (:mod:`meso_macro.meso.
summits`), ``repairs`` and ``warnings`` (one line each), and the file's provenance (``file``,
``sha256``, ``unit``, ``sizes_from``, ...).  The lattice has no map and no spectrum: its
``beta`` is the one ``surface.beta`` and its statistics are the counted ones.
"""

from __future__ import annotations

import numpy as np

from ..artifacts import write


def statistics(surface, beta: float) -> dict:
    """Counted and (for a height map) McCool/Nayak statistics of ``surface`` (flat dict);
    ``beta``: the tip radius of a lattice (``surface.beta``), mm.

    Notes
    -----
    Counted over the N asperities: ``density = N / Aa``, the mean of ``beta_i`` and of
    ``1/beta_i``, the standard deviation of ``z_i`` (ddof 0).  Nayak: from the profile moments
    of the height map (:func:`meso_macro.meso.summits.profile_moments`, :func:`~meso_macro.
    meso.summits.nayak`).
    """
    from ..meso import summits

    b = surface.tip_radii(beta)
    z = np.asarray(surface.z, dtype=float)
    out = {"count": int(z.size), "density_counted": z.size / surface.area,
           "height_std_counted": float(z.std()), "mean_radius_counted": float(b.mean()),
           "mean_curvature_counted": float((1.0 / b).mean())}
    hm = surface.heightmap
    if hm is not None:
        m0, m2, m4 = summits.profile_moments(hm.h, hm.dx, hm.dy, hm.periodic)
        nk = summits.nayak(m0, m2, m4)
        out.update(m0=m0, m2=m2, m4=m4, nayak_alpha=nk["alpha"], density_nayak=nk["density"],
                   mean_radius_nayak=nk["mean_radius"],
                   mean_curvature_nayak=nk["mean_curvature"], height_std_nayak=nk["height_std"])
    return out


UNITS = ("density: 1/mm^2; mean_radius, height_std: mm; mean_curvature: 1/mm; m0: mm^2; "
         "m2: -; m4: 1/mm^2; nayak_alpha: -")


def write_surface(g, surface, cfg, heights=None) -> dict:
    """Write the ``surface/`` group of realization 0 into the open group ``g``.

    ``heights``: ``(h (ny, nx) mm, dx, dy)``, the map the BEM solved, written as
    ``surface/heights`` instead of the summits' map (the lattice has none of its own).

    Returns
    -------
    dict
        For the stage summary: ``source``, ``summits`` (height maps), ``repairs`` (if any), and
        ``warnings`` (a list, possibly empty; the stage prints them).
    """
    s = cfg["surface"]
    source = s.get("source", "gaussian")
    x, y = surface.xy()
    for name, data in (("x", x), ("y", y), ("z", surface.z),
                       ("beta", surface.tip_radii(s["beta"]))):
        write(g, "nft", name, data)
    hm = surface.heightmap
    repairs, warnings = [], []
    if heights is not None:
        write(g, "nft", "heights", heights[0], dx=float(heights[1]), dy=float(heights[2]))
    if hm is not None:
        if heights is None:
            write(g, "nft", "heights", hm.h, dx=hm.dx, dy=hm.dy)
        write(g, "nft", "filled", hm.filled.astype(np.uint8))
        repairs = list(hm.repairs)
        warnings = list(hm.info.get("warnings", []))
        for k, v in hm.info.items():
            if k != "warnings":
                g.attrs[k] = v
    g.attrs["source"] = source
    g.attrs["realization"] = 0
    for k, v in statistics(surface, float(s["beta"])).items():
        g.attrs[k] = v
    g.attrs["units"] = UNITS
    g.attrs["repairs"] = "\n".join(repairs)
    g.attrs["warnings"] = "\n".join(warnings)
    info = {"source": source}
    if hm is not None:
        info["summits"] = int(surface.z.size)
    if repairs:
        info["repairs"] = repairs
    info["warnings"] = warnings
    return info


def info_lines(a: dict) -> list[str]:
    """The ``surface/`` attributes ``a`` as the lines ``mmc info`` prints: source and
    provenance, the statistics counted against McCool/Nayak, the moments, repairs, warnings."""
    src = a.get("source", "?")
    head = f"  /surface: source={src}, realization 0, {a.get('count', 0)} asperities"
    if "file" in a:
        head += f", file={a['file']} ({a.get('format', '')}, unit {a.get('unit', '')})"
    lines = [head]
    rows = (("density (1/mm^2)", "density", 1.0), ("mean radius (um)", "mean_radius", 1e3),
            ("mean curvature (1/mm)", "mean_curvature", 1.0),
            ("summit height std (um)", "height_std", 1e3))
    lines.append(f"    {'statistic':<26}{'counted':>14}{'McCool/Nayak':>16}")
    for label, key, f in rows:
        c, n = a.get(key + "_counted"), a.get(key + "_nayak")
        if c is None and n is None:
            continue
        cs = f"{c * f:.5g}" if c is not None else "-"
        ns = f"{n * f:.5g}" if n is not None else "-"
        lines.append(f"    {label:<26}{cs:>14}{ns:>16}")
    if "m0" in a:
        lines.append(f"    moments m0 = {a['m0']:.5g} mm^2, m2 = {a['m2']:.5g}, "
                     f"m4 = {a['m4']:.5g} 1/mm^2; Nayak alpha = {a['nayak_alpha']:.4g}")
    for kind in ("repairs", "warnings"):
        for line in str(a.get(kind, "")).splitlines():
            lines.append(f"    {kind[:-1]}: {line}")
    return lines
