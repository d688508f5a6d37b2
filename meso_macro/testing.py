"""Deterministic interrupts of a stage, for the tests and the benchmarks (not used by mmc).

A stage reports progress through its module's ``_bar(total, progress)``: a context manager
whose ``update(dt)`` is called after each unit of work (an NFT test, a converged FE step),
outside any block that holds signals.  Replacing ``_bar`` gives two deterministic interrupts:

* :class:`StopAfter` raises ``KeyboardInterrupt`` (Ctrl-C) after ``n`` updates, in process;
* :class:`PauseAfter` creates a *ready* file after ``n`` updates and waits there, so a test
  can send a real signal to a real process at a known point: it waits for the file (the
  handshake) instead of sleeping, and the signal can neither arrive too early (before the
  artifact is open) nor too late (after the run finished).

``python -m meso_macro.testing --ready FILE [--after N] [--timeout S] -- <mmc arguments>``
runs ``mmc`` with the pausing bar in the stage named by the first mmc argument;
:func:`paused_command` builds that command line and :func:`wait_for_ready` is the parent's
side of the handshake.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time
from pathlib import Path

#: Last guard of every handshake (s): generous, since the machine may be loaded.
TIMEOUT = 300.0


class StopAfter:
    """Progress-bar stand-in raising ``KeyboardInterrupt`` after ``n`` updates.

    Parameters
    ----------
    n : int
        Updates allowed; the ``n + 1``-th raises.
    """

    def __init__(self, n: int):
        self.n = n

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, dt=1):
        self.n -= 1
        if self.n < 0:
            raise KeyboardInterrupt


class PauseAfter(StopAfter):
    """Progress-bar stand-in that, after ``n`` updates, touches ``ready`` and waits for a signal.

    Parameters
    ----------
    n : int
        Updates before the pause (0: at the first update).
    ready : path-like
        Created when the pause begins (the handshake file).
    timeout : float
        Last guard (s): without a signal by then the process exits with status 3.

    Notes
    -----
    The wait is a loop of short sleeps; a signal's Python handler runs in the main thread
    during it (SIGINT and, inside an artifact, SIGTERM raise ``KeyboardInterrupt``), so the
    stage handles the interrupt exactly as it would one that arrived while it worked.
    """

    def __init__(self, n: int, ready, timeout: float = TIMEOUT):
        super().__init__(n)
        self.ready, self.timeout = Path(ready), float(timeout)

    def update(self, dt=1):
        self.n -= 1
        if self.n >= 0:
            return
        self.ready.touch()
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.timeout:
            time.sleep(0.01)
        sys.stderr.write(f"meso_macro.testing: no signal within {self.timeout:g} s of "
                         f"{self.ready}\n")
        sys.exit(3)


def paused_command(mmc_args, ready, after: int = 0, timeout: float = TIMEOUT) -> list[str]:
    """The command line running ``mmc *mmc_args`` that pauses after ``after`` bar updates.

    Parameters
    ----------
    mmc_args : sequence of str
        Arguments of ``mmc``, the stage first (e.g. ``["nft", "c.yaml", "-o", "n.h5"]``).
    ready : path-like
        Handshake file the child creates when it pauses.
    after : int
        Progress updates before the pause.
    timeout : float
        The child's own last guard (s).
    """
    return [sys.executable, "-m", "meso_macro.testing", "--ready", str(ready), "--after",
            str(int(after)), "--timeout", str(timeout), "--", *map(str, mmc_args)]


def wait_for_ready(ready, proc, timeout: float = TIMEOUT) -> bool:
    """Wait until the child ``proc`` created ``ready`` (True) or exited first (False).

    ``timeout`` is only a last guard: it raises ``TimeoutError`` (the child is then killed).
    """
    ready = Path(ready)
    t0 = time.monotonic()
    while not ready.exists():
        if proc.poll() is not None:
            return ready.exists()
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise TimeoutError(f"{ready} not created within {timeout:g} s")
        time.sleep(0.01)
    return True


def main(argv=None) -> None:
    """``python -m meso_macro.testing``: run mmc with :class:`PauseAfter` as the stage's bar."""
    ap = argparse.ArgumentParser(prog="python -m meso_macro.testing")
    ap.add_argument("--ready", required=True)
    ap.add_argument("--after", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=TIMEOUT)
    ap.add_argument("mmc", nargs=argparse.REMAINDER)
    a = ap.parse_args(argv)
    # Ctrl-C raises KeyboardInterrupt even when this child was started with SIGINT ignored
    # (a shell without job control ignores it in background jobs, and children inherit that),
    # so the tests' signal reaches the stage however the suite itself was launched.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    args = a.mmc[1:] if a.mmc[:1] == ["--"] else a.mmc
    stage = importlib.import_module(f"meso_macro.stages.{args[0]}")
    stage._bar = lambda total, progress: PauseAfter(a.after, a.ready, a.timeout)
    from .cli import main as mmc

    mmc(args=args, prog_name="mmc")


if __name__ == "__main__":  # pragma: no cover
    main()


def fd_tangent(law, p, du, state, scale_u, rel=1e-6):
    """Central differences of ``(ft_x, ft_y, fn)`` w.r.t. ``(Δu_x, Δu_y, p)`` at one point.

    Parameters
    ----------
    law : meso_macro.friction.laws.Law
    p : float
        Penetration (mm).
    du : (2,) increment of u (mm).   state : (n_state,) ``[ft_x, ft_y, R, …]``.
    scale_u : float
        Smallest step scale of the Δu columns (mm); the step is ``rel`` times
        ``max(|Δu_x|, |Δu_y|, scale_u)`` for Δu and ``rel |p|`` for p.

    Returns
    -------
    C : ndarray, shape (3, 3)
        The tangent the law's consistent tangent is checked against.
    """
    import numpy as np

    x0 = np.array([du[0], du[1], p], float)
    scale = np.array([max(abs(du[0]), abs(du[1]), scale_u)] * 2 + [abs(p)])
    st = np.asarray(state, float).reshape(1, -1)

    def f(x):
        fn, ft, _, _ = law.update(np.array([x[2]]), x[:2].reshape(1, 2), st, tangent=False)
        return np.array([ft[0, 0], ft[0, 1], fn[0]])

    C = np.empty((3, 3))
    for j in range(3):
        h = rel * scale[j]
        e = np.zeros(3)
        e[j] = h
        C[:, j] = (f(x0 + e) - f(x0 - e)) / (2 * h)
    return C


def dataset_units(path) -> dict[str, str]:
    """``{name: units}`` of every dataset of the HDF5 file ``path`` (its ``units`` attribute,
    ``""`` where it has none): what the tests compare with :func:`meso_macro.outputs.expected`."""
    import h5py

    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda n, o: out.__setitem__(n, str(o.attrs.get("units", "")))
                     if isinstance(o, h5py.Dataset) else None)
    return out


def gw_asperity_law(z, p, fn_levels, **base):
    """The ``memory="asperity"`` law whose height groups are the asperities ``z`` themselves.

    Parameters
    ----------
    z : (N,) heights, mm.   p : meso_macro.meso.asperities.AsperityParams (uniform ``β``).
    fn_levels : (L,) MPa.   base : the subloading scalars (``alpha_n``, ``alpha_t``, ...).

    Returns
    -------
    (law, d) : the law (``C_j = τπβ/Aa``, ``γ = πτ sqrt(β)/(8G*)``, ``T_l = τ Sr(d_l)``,
        ``kt_l = Σ 8G* a_i/Aa``,
        ``e_l = max z − d_l``) and the flat positions ``d`` (L,) of the levels (mm).
    """
    import math

    import numpy as np

    from .friction.laws import make_law
    from .meso.normal import solve_d

    z = np.asarray(z, dtype=np.float64)
    fn = np.asarray(fn_levels, dtype=np.float64)
    d = np.array([solve_d(z, float(f), p) for f in fn])
    C = np.full(z.size, p.tau * math.pi * p.beta / p.area)
    T = [float(np.sum(C * np.maximum(z - x, 0.0))) for x in d]
    kt = [float(np.sum(8.0 * p.G_star * np.sqrt(p.beta * np.maximum(z - x, 0.0))) / p.area)
          for x in d]
    law = make_law("subloading", **base, sliding="table", fn_levels=fn.tolist(), T_levels=T,
                   memory="asperity", e_levels=(z.max() - d).tolist(), kt_levels=kt,
                   h_elements=(z.max() - z).tolist(), c_elements=C.tolist(),
                   gamma=math.pi * p.tau * math.sqrt(p.beta) / (8.0 * p.G_star))
    return law, d
