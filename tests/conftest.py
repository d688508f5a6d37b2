"""Shared fixtures: small configs and synthetic upstream artifacts."""

import numpy as np
import pytest
import yaml

from meso_macro.artifacts import atomic_artifact, put
from meso_macro.config import dump_config, resolve


def synthetic_fem(path, fn, u, ft=None, nodes_xy=None, plate_x=None, time=None, cfg=None):
    """A fem-stage artifact holding prescribed contact histories (for localize tests).

    fn (T, c), u (T, c, 2); candidates at nodes_xy (c, 2) on z = 0.
    """
    fn = np.asarray(fn, float)
    T, c = fn.shape
    u = np.asarray(u, float)
    ft = np.zeros((T, c, 2)) if ft is None else np.asarray(ft, float)
    if nodes_xy is None:
        nodes_xy = np.c_[np.linspace(0.0, 1.0, c), np.zeros(c)]
    nodes = np.c_[nodes_xy, np.zeros(c)]
    time = np.arange(T, dtype=float) if time is None else time
    plate_x = np.zeros(T) if plate_x is None else plate_x
    cfg = cfg or resolve({})
    with atomic_artifact(path, "fem", dump_config(cfg)) as f:
        put(f, "mesh/nodes", nodes, "mm")
        put(f, "mesh/cells", np.zeros((0, 8), dtype=np.int64), "-")
        put(f, "mesh/contact_nodes", np.arange(c), "-")
        put(f, "mesh/contact_area", np.ones(c), "mm^2")
        put(f, "time", time, "s")
        put(f, "press", np.zeros(T), "mm")
        put(f, "plate_x", plate_x, "mm")
        put(f, "force", np.zeros((T, 3)), "N")
        put(f, "contact/fn", fn, "MPa")
        put(f, "contact/ft", ft, "MPa")
        put(f, "contact/u", u, "mm")
        put(f, "contact/R", np.zeros((T, c)), "-")
        put(f, "contact/p", np.zeros((T, c)), "mm")
        put(f, "newton/iterations", np.ones(T, dtype=np.int64), "-")
        put(f, "newton/residual", np.zeros(T), "-")
    return path


@pytest.fixture
def small_cfg_file(tmp_path):
    """A config for a 20x20 surface, fast enough for every stage test."""
    data = {"surface": {"n": 20, "rz": 0.02}, "nft": {"fn": [0.05, 0.1, 0.25],
            "realizations": 2, "n_u": 41}}
    p = tmp_path / "small.yaml"
    p.write_text(yaml.safe_dump(data))
    return p
