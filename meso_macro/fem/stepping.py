r"""Adaptive load stepping of the hemisphere-on-plate scene (docs/model.md §4): schedule, stepper,
observers.

:class:`Schedule`
    The load history: pressing from 0 to ``press`` over the pseudo-time ``[0, t_press]`` in
    ``n_press`` steps with the plate at rest, then sliding the plate along +x at ``velocity``
    for ``slide`` mm, initial step ``dt``: ``X(t) = velocity (t − t_press)``; with
    ``protocol = "slide_hold_slide"`` holds (plate at rest) and further slides follow.  The
    time is real time: a law with rate terms is integrated over each step's ``Δt``.
:func:`run`
    The stepping loop.  Each step is one :func:`~meso_macro.fem.newton.newton` solve from the
    last converged state; on failure the step is halved (cut-back) until ``dt_min``, after
    which :class:`~meso_macro.errors.NumericalError` says where (step, time, press, plate
    position).  After an easy step (at most ``max(3, max_iter // 4)`` iterations) the step is
    doubled, up to the phase's nominal step (pressing) or ``dt_max`` (sliding).  The contact
    state (friction-law state, ``u``) is committed only after convergence.
Observers
    Callables ``observer(snapshot)`` called with a :class:`~meso_macro.fem.state.Snapshot`
    after each committed step (the checkpointer, :class:`~meso_macro.fem.checkpoint
    .Checkpointer`, is one).  Nothing else leaves the loop: the data are in
    :mod:`meso_macro.fem.state`.

Notes
-----
Shapes: ``T`` steps (including step 0), ``c`` candidates.  A snapshot handed to an observer
holds the history object itself and the number of its last step: the history may grow after
the call, the snapshot's first ``step + 1`` rows stay what they were, so a signal at any point
of the loop leaves every observer with a consistent state.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import InputError, NumericalError
from . import contact as _contact
from .newton import NewtonError, newton
from .state import Committed, History, LoadPoint, Snapshot, record_step
from .threads import limit_threads

__all__ = ["Schedule", "Phase", "Stepper", "run", "FORCE_FLOOR"]

#: Force scale (in units of ``E R²``) below which the Newton reference does not fall.
FORCE_FLOOR = 1e-6
#: Steps of a hold (plate at rest): the backward-Euler recovery of the law's ``F`` over
#: ``t_h/16`` steps is within 1.7 % of ``F_s − F_0`` of the exponential (docs/model.md §8.5).
#: The step is at most ``t_h/HOLD_STEPS``; the first is the sliding step (``Schedule.dt``) and
#: the steps double from there, so the relaxation under the direct rate term, logarithmic in
#: time, is resolved from its start.
HOLD_STEPS = 16


# ---------------------------------------------------------------- schedule
@dataclass(frozen=True)
class Phase:
    """One phase of the load history: number, name, time span, nominal, largest and first
    step (s; ``h_first`` None: the nominal one)."""

    index: int
    name: str
    t0: float
    t1: float
    h_nom: float
    h_max: float
    h_first: float | None = None


@dataclass(frozen=True)
class Schedule:
    """Load history and step control.

    Attributes
    ----------
    press : float
        Final pressing displacement of the top face (mm).
    n_press : int
        Pressing steps.
    t_press : float
        Duration of the pressing phase (s, pseudo-time: the model is rate independent).
    velocity : float
        Plate velocity along +x (mm/s).
    slide : float
        Sliding distance (mm).
    dt : float
        Initial sliding step (s).
    dt_min : float
        Smallest step before giving up (s).
    dt_max : float
        Largest sliding step (s).
    protocol : {"slide", "slide_hold_slide"}
        ``slide``: one sliding phase.  ``slide_hold_slide``: after it, for each hold
        ``t_h`` of ``holds``, a hold phase (plate at rest for ``t_h``, nominal step
        ``t_h/HOLD_STEPS``) and another sliding phase of ``slide`` mm.
    holds : tuple of float
        Hold times (s) of ``slide_hold_slide``.
    hold_steps : int
        A hold's largest step is ``t_h/hold_steps`` (default :data:`HOLD_STEPS`).
    hold_first : float or None
        A hold's first step (s); None: ``min(dt, t_h/hold_steps)``.  The steps grow from it
        as the sliding steps do (doubled after an easy step).
    """

    press: float
    n_press: int
    t_press: float
    velocity: float
    slide: float
    dt: float
    dt_min: float
    dt_max: float
    protocol: str = "slide"
    holds: tuple = ()
    hold_steps: int = HOLD_STEPS
    hold_first: float | None = None

    @classmethod
    def from_config(cls, fem: dict) -> "Schedule":
        """From the resolved ``fem`` config section (every key present: the defaults live in
        the schema, :mod:`meso_macro.config`); ``dt_max`` null means ``dt``."""
        dt_max = fem["dt_max"]
        protocol = fem.get("protocol", "slide")
        return cls(press=fem["press"], n_press=fem["n_press"], t_press=fem["t_press"],
                   velocity=fem["velocity"], slide=fem["slide"], dt=fem["dt"],
                   dt_min=fem["dt_min"],
                   dt_max=fem["dt"] if dt_max is None else max(dt_max, fem["dt"]),
                   protocol=protocol,
                   holds=tuple(float(h) for h in fem.get("holds", ()))
                   if protocol == "slide_hold_slide" else ())

    @property
    def t_end(self) -> float:
        """End of the history (s)."""
        if self.protocol == "slide":
            return self.t_press + self.slide / self.velocity
        return self.t_press + (1 + len(self.holds)) * self.slide / self.velocity \
            + sum(self.holds)

    def phases(self):
        """``(name, t0, t1, nominal step, largest step, first step)`` of the pressing, sliding
        and hold phases (:func:`run` numbers them into :class:`Phase`; first step None: the
        nominal one)."""
        h = self.t_press / self.n_press
        yield "press", 0.0, self.t_press, h, h, None
        if self.protocol == "slide":
            if self.slide > 0.0:
                yield "slide", self.t_press, self.t_end, self.dt, self.dt_max, None
            return
        t, ts = self.t_press, self.slide / self.velocity
        yield "slide", t, t + ts, self.dt, self.dt_max, None
        t += ts
        for th in self.holds:
            hm = th / self.hold_steps
            first = min(self.dt, hm) if self.hold_first is None else min(self.hold_first, hm)
            yield "hold", t, t + th, hm, hm, first
            t += th
            yield "slide", t, t + ts, self.dt, self.dt_max, None
            t += ts

    def phase_codes(self, t) -> np.ndarray:
        """Phase of each recorded time ``t`` (s): 0 press (and step 0), 1 slide, 2 hold; a
        time on a phase boundary belongs to the phase that ends there."""
        t = np.asarray(t, dtype=np.float64)
        out = np.zeros(t.shape, dtype=np.int8)
        for name, t0, t1, *_ in self.phases():
            if name != "press":
                out[(t > t0 + 1e-12 * max(1.0, t0)) & (t <= t1 + 1e-9 * max(1.0, t1))] = \
                    2 if name == "hold" else 1
        return out

    def at(self, t):
        """``(press, plate_x)`` at time ``t``."""
        if t <= self.t_press:
            return self.press * t / self.t_press, 0.0
        if self.protocol == "slide":
            return self.press, min(self.velocity * (t - self.t_press), self.slide)
        x, t0 = 0.0, self.t_press
        for name, a, b, *_ in list(self.phases())[1:]:
            if t <= b:
                return self.press, x + (0.0 if name == "hold" else
                                        min(self.velocity * (t - a), self.slide))
            if name == "slide":
                x += self.slide
        return self.press, x


# ---------------------------------------------------------------- stepper
def _check_candidate_ring(cs, resp, h_ring, t):
    """Refuse a contact zone that reaches the outermost ring of candidates."""
    outer = cs.r > cs.radius - h_ring
    if np.any(resp.fn[outer] > 0.0):
        raise InputError(f"the contact zone reached the candidate radius {cs.radius:g} mm at "
                         f"t = {t:.6g} s; increase it", key="fem.contact_radius")


def _predict(solver, law, point, committed):
    """The solver's tangent predictor, or the committed unknowns if it fails."""
    try:
        x0 = solver.predict(law, point.press, point.plate_x, committed)
    except (np.linalg.LinAlgError, RuntimeError, ValueError):
        return committed.x
    return x0 if np.all(np.isfinite(x0)) else committed.x


@dataclass
class _Cursor:
    """Where the stepping stands: time, step to try, the last two committed states, failed
    attempts of the current step, stepping wall time so far."""

    t: float
    h: float
    committed: Committed
    previous: Committed | None
    cut: int = 0
    wall_s: float = 0.0


@dataclass
class Stepper:
    """Step control of one run (see :func:`run`).

    Attributes
    ----------
    solver : meso_macro.fem.solver.Solver
    law : meso_macro.friction.laws.Law
    cs : meso_macro.fem.contact.ContactSet
    schedule : Schedule
    tol, max_iter, floor : float, int, float
        Newton tolerance, iteration limit, force floor (N).
    ring : float
        Width of the candidates' outer ring that must stay open (mm).
    observers : tuple of callable
        ``observer(snapshot)`` after each committed step.
    progress : callable or None
        ``progress(dt)`` after each committed step (after the observers).
    """

    solver: object
    law: object
    cs: _contact.ContactSet
    schedule: Schedule
    tol: float
    max_iter: int
    floor: float
    ring: float
    observers: tuple = ()
    progress: object = None

    def attempt(self, committed, point, previous=None, dt=0.0, hold=False):
        """Predictor + Newton for one step to ``point``; raises NewtonError.

        With ``previous`` (the state before ``committed``, in the sliding phase) the first
        iterate is the linear extrapolation ``x_n + w (x_n − x_{n−1})``,
        ``w = ΔX / ΔX_prev``; in a hold the committed unknowns; otherwise the tangent
        predictor.  A law with rate terms is evaluated over the step ``dt`` (s)
        (:meth:`~meso_macro.friction.laws.Law.at_step`; a rate-free law ignores it).
        """
        law = self.law.at_step(dt)
        if previous is not None and committed.plate_x > previous.plate_x:
            w = (point.plate_x - committed.plate_x) / (committed.plate_x - previous.plate_x)
            x0 = committed.x + w * (committed.x - previous.x)
        elif hold:
            x0 = committed.x
        else:
            x0 = _predict(self.solver, law, point, committed)
        problem = self.solver.problem(law, point.press, point.plate_x, committed)
        return newton(problem, x0, tol=self.tol, max_iter=self.max_iter, floor=self.floor)

    def _trial(self, phase, cur, hist):
        """The next step's load point and Newton result, halving the step on failure."""
        while True:
            left = phase.t1 - cur.t
            h_try = left if phase.t1 - (cur.t + min(cur.h, left)) < 1e-6 * phase.h_nom \
                else min(cur.h, left)
            t_new = cur.t + h_try
            point = LoadPoint(t_new, *self.schedule.at(t_new))
            try:
                return point, self.attempt(cur.committed, point,
                                           cur.previous if phase.name == "slide" else None,
                                           dt=h_try, hold=phase.name == "hold")
            except NewtonError as err:
                cur.cut += 1
                cur.h = 0.5 * h_try
                if cur.h < self.schedule.dt_min:
                    raise NumericalError(
                        f"fem: {phase.name} step {len(hist)} from t = {cur.t:.6g} s to "
                        f"{point.t:.6g} s (press {point.press:.4g} mm, plate at x = "
                        f"{point.plate_x:.4g} mm) failed after {cur.cut} cut-back(s), below "
                        f"fem.dt_min = {self.schedule.dt_min:g} s: {err}") from None

    def _commit(self, phase, cur, hist, point, res, wall):
        """Record the converged step, advance the cursor, grow the step after an easy one."""
        resp = res.final.response
        hist.append(record_step(self.law, self.cs, point, resp, res.x, res, cur.cut, wall))
        committed = Committed(x=res.x, state=resp.state, u=resp.u, press=point.press,
                              plate_x=point.plate_x, memo=self.solver.memo())
        h = cur.h
        if res.iterations <= max(3, self.max_iter // 4):
            h = min(2.0 * h, phase.h_max)
        return _Cursor(t=point.t, h=h, committed=committed, previous=cur.committed,
                       cut=0, wall_s=cur.wall_s + wall)

    def phase(self, hist: History, phase: Phase, cur: _Cursor) -> _Cursor:
        """Step ``phase`` from the cursor ``cur`` to its end; returns the final cursor.

        After each committed step the observers get a :class:`~.state.Snapshot` of it, then
        ``progress`` the step length.
        """
        wall0 = time.perf_counter()
        while phase.t1 - cur.t > 1e-9 * phase.h_nom:
            point, res = self._trial(phase, cur, hist)
            _check_candidate_ring(self.cs, res.final.response, self.ring, point.t)
            now = time.perf_counter()
            t_before = cur.t
            cur = self._commit(phase, cur, hist, point, res, now - wall0)
            snap = Snapshot(phase.index, cur.t, cur.h, cur.committed, cur.previous, hist,
                            len(hist) - 1, cur.wall_s)
            for observe in self.observers:
                observe(snap)
            if self.progress is not None:
                self.progress(cur.t - t_before)
            wall0 = time.perf_counter()
        return cur


def _start(model, law, resume):
    """History and cursor of a fresh run (step 0 recorded) or of a resumed one."""
    cs, solver = model.contact, model.solver
    solver.restore(None if resume is None else resume.committed.memo)
    if resume is not None:
        hist = resume.history
        return hist, _Cursor(t=resume.t, h=resume.h,
                             committed=resume.committed, previous=resume.previous,
                             wall_s=hist.wall_total())
    committed = Committed(x=solver.initial(), state=law.initial_state(cs.n),
                          u=np.zeros((cs.n, 2)))
    resp0 = _contact.evaluate(law, cs, np.zeros((cs.n, 3)), 0.0, committed.u,
                              committed.state, tangent=False)
    hist = History()
    hist.append(record_step(law, cs, LoadPoint(0.0, 0.0, 0.0), resp0, committed.x))
    return hist, _Cursor(t=0.0, h=0.0, committed=committed, previous=None)


def run(model, law, schedule: Schedule, tol=1e-8, max_iter=25, progress=None, observers=(),
        resume=None) -> History:
    """Press, then slide, with adaptive steps.

    Parameters
    ----------
    model : meso_macro.fem.analysis.Model
        Uses its ``contact``, ``solver``, ``E`` and ``mesh`` (``radius``, ``info``).
    law : meso_macro.friction.laws.Law
    schedule : Schedule
    tol, max_iter : float, int
        Newton tolerance (relative force residual) and iteration limit.
    progress : callable, optional
        ``progress(dt)`` after each converged step (e.g. a tqdm bar's ``update``).
    observers : sequence of callable, optional
        ``observer(snapshot)`` after each converged step (e.g. a
        :class:`~meso_macro.fem.checkpoint.Checkpointer`, which saves when due and, asked by
        the caller after an interrupt, the last snapshot it was given).
    resume : meso_macro.fem.state.Snapshot, optional
        Continue from this snapshot instead of the unloaded state (same model, law and
        schedule as the run that wrote it): the recorded steps are kept and stepping goes
        on from its phase, time, step size and committed state.

    Returns
    -------
    meso_macro.fem.state.History

    Raises
    ------
    NumericalError
        A step failed even at ``dt_min``; the message gives the step, time, press and plate
        position and Newton's reason.
    InputError
        The contact zone reached the outer ring of candidates (``fem.contact_radius``).

    Notes
    -----
    Per phase ``(t0, t1, h_nominal, h_max)`` and step ``t → t + h``:

    1. ``press, X = schedule.at(t + h)``; the first iterate is the tangent predictor (one
       linear solve from the committed state, :meth:`~.condensed.CondensedSolver.predict`)
       while pressing and at the first sliding step, the linear extrapolation of the last two
       converged sliding steps afterwards (no solve; 25-30 % fewer iterations in sliding);
    2. :func:`~.newton.newton` with the consistent tangent; on :class:`~.newton.NewtonError`
       the step is halved and retried from the same committed state (nothing was committed);
    3. on convergence: check the candidates' outer ring, record the step, commit the law
       state and ``u``; double ``h`` (up to ``h_max``) if it took at most
       ``max(3, max_iter // 4)`` iterations;
    4. hand the observers ``(phase, t, next h, committed, previous, history, step)``.  A
       resumed run starts at 1. of the next step with exactly that state, so it takes the
       same steps with the same iterates as the uninterrupted run.

    Threads: numba runs the job's count (:func:`~meso_macro.fem.threads.thread_count`), the
    dense linear algebra of the steps one BLAS thread: its systems (a few thousand unknowns,
    matrix-vector products, LUs of the contact block) gain little from a second thread and,
    on a machine shared with other jobs, OpenBLAS threads spin-waiting for each other make
    them several times slower (bench/fem.py compares thread counts).  The set-up
    (sparse factorisation, ``potri``) and the displacement fields run on the job's count.

    The candidates' outer ring that must stay open is the mesh's ``h_contact`` wide (5 % of
    the candidate radius if the mesh does not say).  The Newton reference force never falls
    below ``1e-6 E R²`` (no contact).  Step 0 records the unloaded state.
    """
    cs = model.contact
    ring = (model.mesh.info or {}).get("h_contact", 0.05 * cs.radius)
    stepper = Stepper(solver=model.solver, law=law, cs=cs, schedule=schedule, tol=tol,
                      max_iter=max_iter, ring=ring, observers=tuple(observers),
                      progress=progress,
                      floor=FORCE_FLOOR * model.E * float(model.mesh.radius or 1.0) ** 2)
    hist, cur = _start(model, law, resume)
    first = 0 if resume is None else resume.phase
    with limit_threads(), threadpool_limits(limits=1, user_api="blas"):   # (Notes: threads)
        for phase in (Phase(i, *p) for i, p in enumerate(schedule.phases())):
            if phase.index < first:
                continue
            if resume is None or phase.index > first:
                cur = _Cursor(t=phase.t0, h=phase.h_nom if phase.h_first is None
                              else phase.h_first,
                              committed=cur.committed, previous=None, wall_s=cur.wall_s)
            cur = stepper.phase(hist, phase, cur)
    return hist
