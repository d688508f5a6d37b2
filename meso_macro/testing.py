"""Deterministic interrupts and pauses of a stage, for the tests and the benchmarks (not used
by mmc).

A stage makes its progress bars with the :class:`~meso_macro.progress.Bars` factory the runner
hands it; each bar's ``update(n)`` is called after a unit of work (an NFT test, a converged FE
step, a fit phase, a localized point), outside any block that holds signals.  The factories
here count those updates over every bar of the run, or record them:

* :class:`StopAfter` raises ``KeyboardInterrupt`` (Ctrl-C) after ``n`` updates, in process
  (``run_stage(..., bars=StopAfter(n))``, or ``main(args, obj=StopAfter(n))`` for the CLI);
* :class:`Tally` records every bar (its total and the sum of its updates);
* :class:`PauseAfter` creates a *ready* file after ``n`` updates and waits there, so a test
  can act on a real process at a known point: it waits for the file (the handshake) instead
  of sleeping, then sends a signal, which can neither arrive too early (before the artifact
  is open) nor too late (after the run finished), or creates the *go* file, and the stage
  continues from where it paused.

``python -m meso_macro.testing --ready FILE [--go FILE] [--after N] [--timeout S] -- <mmc
arguments>`` runs ``mmc`` with :class:`PauseAfter` as its bars (click's context object,
:mod:`meso_macro.cli`); :func:`paused_command` builds that command line and
:func:`wait_for_ready` is the parent's side of the handshake.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

#: Last guard of every handshake (s): generous, since the machine may be loaded.
TIMEOUT = 300.0


class _Bar:
    """A bar of a counting factory: its updates are the factory's ticks."""

    def __init__(self, owner):
        self.owner = owner

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n=1):
        self.owner.tick()


class StopAfter:
    """Progress-bar factory raising ``KeyboardInterrupt`` after ``n`` updates of its bars.

    Parameters
    ----------
    n : int
        Updates allowed, over every bar it made; the ``n + 1``-th raises.
    """

    shown = False

    def __init__(self, n: int):
        self.n = n

    def __call__(self, total, desc, unit="test"):
        return _Bar(self)

    def tick(self) -> None:
        self.n -= 1
        if self.n < 0:
            raise KeyboardInterrupt


class PauseAfter(StopAfter):
    """Progress-bar factory that, after ``n`` updates, touches ``ready`` and waits.

    Parameters
    ----------
    n : int
        Updates before the pause (0: at the first update).
    ready : path-like
        Created when the pause begins (the handshake file).
    timeout : float
        Last guard (s): without a signal (or ``go``) by then the process exits with status 3.
    go : path-like, optional
        When this file appears the pause ends and the stage continues (it pauses once).

    Notes
    -----
    The wait is a loop of short sleeps; a signal's Python handler runs in the main thread
    during it (SIGINT and, inside an artifact, SIGTERM raise ``KeyboardInterrupt``), so the
    stage handles the interrupt exactly as it would one that arrived while it worked.
    """

    def __init__(self, n: int, ready, timeout: float = TIMEOUT, go=None):
        super().__init__(n)
        self.ready, self.timeout = Path(ready), float(timeout)
        self.go = None if go is None else Path(go)

    def tick(self) -> None:
        self.n -= 1
        if self.n != -1:
            return
        self.ready.touch()
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.timeout:
            if self.go is not None and self.go.exists():
                return
            time.sleep(0.01)
        sys.stderr.write(f"meso_macro.testing: no signal within {self.timeout:g} s of "
                         f"{self.ready}\n")
        sys.exit(3)


class TalliedBar:
    """A bar of :class:`Tally`: its ``desc``, ``total``, ``unit``, the sum ``n`` of its updates
    and their count ``updates``."""

    def __init__(self, total, desc, unit):
        self.total, self.desc, self.unit = total, desc, unit
        self.n, self.updates = 0, 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n=1):
        self.n += n
        self.updates += 1


class Tally:
    """Progress-bar factory recording every bar it makes, in order, in ``bars``."""

    shown = False

    def __init__(self):
        self.bars: list[TalliedBar] = []

    def __call__(self, total, desc, unit="test"):
        self.bars.append(TalliedBar(total, desc, unit))
        return self.bars[-1]


def paused_command(mmc_args, ready, after: int = 0, timeout: float = TIMEOUT,
                   go=None) -> list[str]:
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
    go : path-like, optional
        The file whose creation lets the paused child continue.
    """
    extra = [] if go is None else ["--go", str(go)]
    return [sys.executable, "-m", "meso_macro.testing", "--ready", str(ready), *extra,
            "--after", str(int(after)), "--timeout", str(timeout), "--", *map(str, mmc_args)]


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
    """``python -m meso_macro.testing``: run mmc with :class:`PauseAfter` as its bars."""
    ap = argparse.ArgumentParser(prog="python -m meso_macro.testing")
    ap.add_argument("--ready", required=True)
    ap.add_argument("--go", default=None)
    ap.add_argument("--after", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=TIMEOUT)
    ap.add_argument("mmc", nargs=argparse.REMAINDER)
    a = ap.parse_args(argv)
    # Ctrl-C raises KeyboardInterrupt even when this child was started with SIGINT ignored
    # (a shell without job control ignores it in background jobs, and children inherit that),
    # so the tests' signal reaches the stage however the suite itself was launched.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    args = a.mmc[1:] if a.mmc[:1] == ["--"] else a.mmc
    from .cli import main as mmc

    mmc(args=args, prog_name="mmc", obj=PauseAfter(a.after, a.ready, a.timeout, a.go))


if __name__ == "__main__":  # pragma: no cover
    main()
