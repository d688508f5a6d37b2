"""The state layout of every macroscale friction law, declared once.

A contact point carries a state vector of :data:`N_STATE` float64 values; an array of ``n``
points is a C-contiguous ``(n, N_STATE)`` float64 array:

=====  ==========  =====  ====================================================================
col    name        unit   meaning
=====  ==========  =====  ====================================================================
0      ``ft_x``    MPa    friction stress on the rubber, x component (docs/model.md §2.1)
1      ``ft_y``    MPa    friction stress on the rubber, y component
2      ``R``       -      normal-sliding ratio ``R = |ft| / T(fn)`` in [0, 1] (subloading);
                          mobilisation ratio ``|ft| / (mu fn)`` in [0, 1] (Coulomb)
=====  ==========  =====  ====================================================================

The virgin (never touched) state and the open-contact state are all zeros.  Laws never modify
the state they are given: they return a new one.
"""

from __future__ import annotations

import numpy as np

#: Number of state variables per contact point.
N_STATE = 3
#: Column of the x component of the friction stress ``ft`` (MPa).
FT_X = 0
#: Column of the y component of the friction stress ``ft`` (MPa).
FT_Y = 1
#: Column of the normal-sliding ratio ``R`` (-).
R = 2
#: Column names, in order.
NAMES = ("ft_x", "ft_y", "R")
#: Units of the columns, in order.
UNITS = ("MPa", "MPa", "-")


def initial_state(n: int, n_state: int = N_STATE) -> np.ndarray:
    """The virgin state of ``n`` contact points: zeros of shape ``(n, N_STATE)``.

    Parameters
    ----------
    n : int
        Number of contact points.

    Returns
    -------
    numpy.ndarray
        ``(n, 3)`` float64 zeros (``ft = 0``, ``R = 0``).
    """
    return np.zeros((int(n), int(n_state)), dtype=np.float64)


def as_state(state, n: int | None = None, n_state: int = N_STATE) -> np.ndarray:
    """Check and return ``state`` as a C-contiguous ``(n, N_STATE)`` float64 array.

    Parameters
    ----------
    state : array_like
        ``(n, 3)`` state array (or ``(3,)`` for a single point).
    n : int, optional
        Expected number of points.
    n_state : int
        Columns (3; more for a law with memory: ``[ft_x, ft_y, R, …]``).

    Returns
    -------
    numpy.ndarray
        The state (the same object when it already has the right dtype and layout).

    Raises
    ------
    ValueError
        Wrong shape.
    """
    s = np.ascontiguousarray(state, dtype=np.float64)
    if s.ndim == 1 and s.shape[0] == n_state:
        s = s.reshape(1, n_state)
    if s.ndim != 2 or s.shape[1] != n_state:
        raise ValueError(f"state must have shape (n, {n_state}), got {np.shape(state)}")
    if n is not None and s.shape[0] != n:
        raise ValueError(f"state has {s.shape[0]} points, expected {n}")
    return s
