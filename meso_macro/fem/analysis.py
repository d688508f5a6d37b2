r"""Model assembly and adaptive load stepping of the hemisphere-on-plate scene (spec §4).

:func:`build_model`
    Mesh → B-bar stiffness → Dirichlet conditions (top face ``u = (0, 0, −press)``,
    ``u_y = 0`` on the symmetry plane of the half model) → contact candidates → the solver
    (:mod:`meso_macro.fem.newton`: factorise once and condense, or refactorise).
:class:`Schedule`
    The load history: pressing from 0 to ``press`` over the pseudo-time ``[0, t_press]`` in
    ``n_press`` steps with the plate at rest, then sliding the plate along +x at ``velocity``
    for ``slide`` mm, initial step ``dt``: ``X(t) = velocity (t − t_press)``.
:func:`run`
    The stepping loop.  Each step is one :func:`~meso_macro.fem.newton.newton` solve from the
    last converged state; on failure the step is halved (cut-back) until ``dt_min``, after
    which :class:`~meso_macro.errors.NumericalError` says where (step, time, press, plate
    position).  After an easy step (at most ``max(3, max_iter // 4)`` iterations) the step is
    doubled, up to the phase's nominal step (pressing) or ``dt_max`` (sliding).  The contact
    state (friction-law state, ``u``) is committed only after convergence.
:class:`History`
    What every step records (the initial unloaded state is step 0).

Notes
-----
Shapes: ``T`` steps (including step 0), ``c`` candidates, ``n`` nodes.  Forces are those of the
plate on the **whole** hemisphere: a half model doubles x and z and reports y = 0.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..artifacts import deferred_interrupts
from ..errors import InputError, NumericalError
from . import contact as _contact
from .hex8 import stiffness
from .linalg import node_dofs, reduce_dirichlet
from .newton import Committed, NewtonError, make_solver, newton, single_threaded_blas

__all__ = ["Model", "Schedule", "History", "build_model", "run", "displacement_fields",
           "FORCE_FLOOR"]

#: Force scale (in units of ``E R²``) below which the Newton reference does not fall.
FORCE_FLOOR = 1e-6


# ---------------------------------------------------------------- model
@dataclass
class Model:
    """The discretised scene.

    Attributes
    ----------
    mesh : meso_macro.fem.mesh.Mesh
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.
    free : ndarray, shape (nf,)
        Free global DOFs.
    contact : meso_macro.fem.contact.ContactSet
    solver : CondensedSolver or RefactorSolver
    lift_dofs : ndarray
        Prescribed DOFs and their values for a unit pressing displacement (−1 on the top
        face's z, 0 else), as two arrays ``(fixed, values)``.
    timings : dict
        Wall times (s) of the set-up phases: ``stiffness``, ``solver``.
    """

    mesh: object
    E: float
    nu: float
    free: np.ndarray
    contact: _contact.ContactSet
    solver: object
    lift_dofs: tuple
    timings: dict = field(default_factory=dict)

    def full_displacement(self, u_f, press):
        """Nodal displacements (n, 3) from free-DOF values (nf,) at pressing ``press``."""
        u = np.zeros(3 * self.mesh.n_nodes)
        u[self.free] = u_f
        fixed, values = self.lift_dofs
        u[fixed] = press * values
        return u.reshape(-1, 3)


def build_model(mesh, E, nu, contact_radius, mode="condensed", backend="auto",
                formulation="bbar") -> Model:
    """Stiffness, boundary conditions, contact candidates and solver of a hemisphere mesh.

    Parameters
    ----------
    mesh : meso_macro.fem.mesh.Mesh
        Hemisphere (pole at the origin, top face ``mesh.top`` on ``z = R``).
    E, nu : float
        Young's modulus (MPa) and Poisson's ratio.
    contact_radius : float
        Candidate radius (mm), see :func:`~meso_macro.fem.contact.candidate_set`.
    mode : {"condensed", "refactor"}
    backend : {"auto", "cholmod", "pardiso", "splu"}
    formulation : {"bbar", "full"}

    Returns
    -------
    Model

    Notes
    -----
    ``K`` (3n × 3n) from :func:`~.hex8.stiffness`; prescribed: all components of the top face
    (value ``(0, 0, −1)`` per unit pressing displacement) and ``u_y`` on the symmetry plane
    (half model); ``K_ff`` (nf × nf) and the unit-press lift ``l = −K_fc g`` (nf,) from
    :func:`~.linalg.reduce_dirichlet`.  The solver is built on ``K_ff`` (the condensed one
    factorises it here, once).
    """
    t0 = time.perf_counter()
    K = stiffness(mesh.nodes, mesh.cells, E, nu, formulation)
    t1 = time.perf_counter()
    top = np.asarray(mesh.top, dtype=np.int64)
    fixed = [node_dofs(top, (0, 1, 2))]
    values = [np.tile([0.0, 0.0, -1.0], top.size)]
    if mesh.half and len(mesh.symmetry):
        fixed.append(node_dofs(mesh.symmetry, (1,)))
        values.append(np.zeros(len(mesh.symmetry)))
    red = reduce_dirichlet(K, np.concatenate(fixed), np.concatenate(values))
    cs = _contact.candidate_set(mesh, contact_radius)
    solver = make_solver(mode, red.K_ff, red.lift, red.free, cs, backend)
    t2 = time.perf_counter()
    return Model(mesh=mesh, E=float(E), nu=float(nu), free=red.free, contact=cs,
                 solver=solver, lift_dofs=(red.fixed, red.values),
                 timings={"stiffness": t1 - t0, "solver": t2 - t1})


# ---------------------------------------------------------------- schedule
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
    """

    press: float
    n_press: int
    t_press: float
    velocity: float
    slide: float
    dt: float
    dt_min: float
    dt_max: float

    @classmethod
    def from_config(cls, fem: dict) -> "Schedule":
        """From the resolved ``fem`` config section."""
        dt_max = fem.get("dt_max")
        return cls(press=fem["press"], n_press=fem["n_press"], t_press=fem.get("t_press", 1.0),
                   velocity=fem["velocity"], slide=fem["slide"], dt=fem["dt"],
                   dt_min=fem.get("dt_min", 1e-6),
                   dt_max=fem["dt"] if dt_max is None else max(dt_max, fem["dt"]))

    @property
    def t_end(self) -> float:
        """End of the history (s)."""
        return self.t_press + self.slide / self.velocity

    def phases(self):
        """``(name, t0, t1, nominal step, largest step)`` of the pressing and sliding phases."""
        h = self.t_press / self.n_press
        yield "press", 0.0, self.t_press, h, h
        if self.slide > 0.0:
            yield "slide", self.t_press, self.t_end, self.dt, self.dt_max

    def at(self, t):
        """``(press, plate_x)`` at time ``t``."""
        if t <= self.t_press:
            return self.press * t / self.t_press, 0.0
        return self.press, min(self.velocity * (t - self.t_press), self.slide)


# ---------------------------------------------------------------- history
class History:
    """Per-step records (lists while running; :meth:`arrays` at the end).

    Fields (``T`` steps, ``c`` candidates): ``time, press, plate_x`` (T,); ``force`` (T, 3)
    (N, whole body); ``fn, R, p`` (T, c); ``ft, u`` (T, c, 2); ``n_stick, n_slip, n_contact,
    iterations, cutbacks`` (T,); ``contact_area`` (T,) (mm², whole body); ``residual`` (T,)
    final relative residual; ``wall`` (T,) wall time of the step (s, failed attempts
    included); ``residuals`` list of the residual histories; ``x`` (T, N) the solver's unknowns
    (for the displacement fields).
    """

    SCALARS = ("time", "press", "plate_x", "n_stick", "n_slip", "n_contact", "contact_area",
               "iterations", "cutbacks", "residual", "wall")

    def __init__(self):
        self.rows = {k: [] for k in self.SCALARS + ("force", "fn", "ft", "u", "R", "p", "x")}
        self.residuals = []

    def __len__(self):
        return len(self.rows["time"])

    def add(self, **values):
        """Append one step (every field)."""
        for k, v in values.items():
            if k == "residuals":
                self.residuals.append(tuple(float(r) for r in v))
            else:
                self.rows[k].append(v)

    def arrays(self) -> dict:
        """All fields as arrays (and ``residuals`` as a list of tuples)."""
        out = {k: np.asarray(v) for k, v in self.rows.items()}
        for k in ("n_stick", "n_slip", "n_contact", "iterations", "cutbacks"):
            out[k] = out[k].astype(np.int64)
        out["residuals"] = list(self.residuals)
        return out


def _record(hist, law, cs, t, press, plate_x, resp, x, result=None, cutbacks=0, wall=0.0):
    kind = law.stick_slip(resp.state, resp.fn)
    touching = resp.fn > 0.0
    area = float(cs.area[touching].sum()) * (2.0 if cs.half else 1.0)
    hist.add(time=float(t), press=float(press), plate_x=float(plate_x),
             force=cs.body_force(resp.force), fn=resp.fn.copy(), ft=resp.ft.copy(),
             u=resp.u.copy(), R=resp.state[:, 2].copy(), p=resp.p.copy(), x=np.array(x),
             n_stick=int(np.sum(kind == 1)), n_slip=int(np.sum(kind == 2)),
             n_contact=int(np.sum(touching)), contact_area=area,
             iterations=0 if result is None else result.iterations, cutbacks=int(cutbacks),
             residual=0.0 if result is None else result.residual, wall=float(wall),
             residuals=() if result is None else result.history)


def _check_candidate_ring(cs, resp, h_ring, t):
    """Refuse a contact zone that reaches the outermost ring of candidates."""
    outer = cs.r > cs.radius - h_ring
    if np.any(resp.fn[outer] > 0.0):
        raise InputError(f"the contact zone reached the candidate radius {cs.radius:g} mm at "
                         f"t = {t:.6g} s; increase it", key="fem.contact_radius")


def _predict(solver, law, press, plate_x, committed):
    """The solver's tangent predictor, or the committed unknowns if it fails."""
    try:
        x0 = solver.predict(law, press, plate_x, committed)
    except (np.linalg.LinAlgError, RuntimeError, ValueError):
        return committed.x
    return x0 if np.all(np.isfinite(x0)) else committed.x


def run(model: Model, law, schedule: Schedule, tol=1e-8, max_iter=25, progress=None,
        ring=None, checkpoint=None, resume=None) -> History:
    """Press, then slide, with adaptive steps.

    Parameters
    ----------
    model : Model
    law : meso_macro.friction.laws.Law
    schedule : Schedule
    tol, max_iter : float, int
        Newton tolerance (relative force residual) and iteration limit.
    progress : callable, optional
        ``progress(dt)`` after each converged step (e.g. a tqdm bar's ``update``).
    ring : float, optional
        Width (mm) of the candidates' outer ring that must stay open (default: the mesh's
        ``h_contact``, else 5 % of the candidate radius).
    checkpoint : meso_macro.fem.checkpoint.Checkpointer, optional
        Saves a :class:`~meso_macro.fem.checkpoint.Snapshot` after a converged step when
        ``checkpoint.due()``, and of the last converged step on ``KeyboardInterrupt``
        (Ctrl-C, or SIGTERM inside an artifact writer) before re-raising it.
    resume : meso_macro.fem.checkpoint.Snapshot, optional
        Continue from this snapshot instead of the unloaded state (same model, law and
        schedule as the run that wrote it): the recorded steps are kept and stepping goes
        on from its phase, time, step size and committed state.

    Returns
    -------
    History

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
       linear solve from the committed state, :meth:`~.newton.CondensedSolver.predict`) while
       pressing and at the first sliding step, the linear extrapolation of the last two
       converged sliding steps afterwards (no solve; 25-30 % fewer iterations in sliding);
    2. :func:`~.newton.newton` with the consistent tangent; on :class:`~.newton.NewtonError`
       the step is halved and retried from the same committed state (nothing was committed);
    3. on convergence: check the candidates' outer ring, commit the law state and ``u``,
       record the step; double ``h`` (up to ``h_max``) if it took at most
       ``max(3, max_iter // 4)`` iterations.  SIGINT/SIGTERM are held during record +
       commit, so a step is never half-committed;
    4. if ``checkpoint.due()``: save ``(phase, t, next h, committed, previous, history)``.
       A resumed run starts at 1. of the next step with exactly that state, so it takes the
       same steps with the same iterates as the uninterrupted run.

    The Newton reference force never falls below ``1e-6 E R²`` (no contact).  Step 0 records
    the unloaded state.
    """
    cs, solver = model.contact, model.solver
    if ring is None:
        ring = (model.mesh.info or {}).get("h_contact", 0.05 * cs.radius)
    stepper = _Stepper(solver=solver, law=law, cs=cs, schedule=schedule, tol=tol,
                       max_iter=max_iter, ring=ring, progress=progress,
                       floor=FORCE_FLOOR * model.E * float(model.mesh.radius or 1.0) ** 2)
    stepper.checkpoint = checkpoint
    if resume is None:
        committed = Committed(x=solver.initial(), state=law.initial_state(cs.n),
                              u=np.zeros((cs.n, 2)))
        resp0 = _contact.evaluate(law, cs, np.zeros((cs.n, 3)), 0.0, committed.u,
                                  committed.state, tangent=False)
        hist = History()
        _record(hist, law, cs, 0.0, 0.0, 0.0, resp0, committed.x)
    else:
        hist, committed = resume.history, resume.committed
    first = 0 if resume is None else resume.phase
    with single_threaded_blas():
        for i, phase in enumerate(schedule.phases()):
            if i >= first:
                committed = stepper.phase(hist, committed, i, *phase,
                                          start=resume if i == first else None)
    if checkpoint is not None:
        checkpoint.final = stepper.end         # what an interrupt from now on saves
    return hist


@dataclass
class _Stepper:
    """Step control of one run (see :func:`run`)."""

    solver: object
    law: object
    cs: _contact.ContactSet
    schedule: Schedule
    tol: float
    max_iter: int
    floor: float
    ring: float
    progress: object = None
    checkpoint: object = None
    end: object = None

    def attempt(self, committed, press, plate_x, previous=None):
        """Predictor + Newton for one step; raises NewtonError.

        With ``previous`` (the state before ``committed``, in the sliding phase) the first
        iterate is the linear extrapolation ``x_n + w (x_n − x_{n−1})``,
        ``w = ΔX / ΔX_prev``; otherwise the tangent predictor.
        """
        if previous is not None and committed.plate_x > previous.plate_x:
            w = (plate_x - committed.plate_x) / (committed.plate_x - previous.plate_x)
            x0 = committed.x + w * (committed.x - previous.x)
        else:
            x0 = _predict(self.solver, self.law, press, plate_x, committed)
        return newton(self.solver.problem(self.law, press, plate_x, committed), x0,
                      tol=self.tol, max_iter=self.max_iter, floor=self.floor)

    def phase(self, hist, committed, index, name, t0, t1, h_nom, h_max, start=None):
        """Step from ``t0`` to ``t1`` (nominal step ``h_nom``, largest ``h_max``), or on from
        the snapshot ``start`` (its ``t``, ``h`` and ``previous``); returns the last committed
        state.

        ``index`` is the phase's number (recorded in checkpoints).  A periodic checkpoint is
        written after the step that made it due, and one of the last converged step when a
        ``KeyboardInterrupt`` arrives (then re-raised).
        """
        from .checkpoint import Snapshot

        easy = max(3, self.max_iter // 4)
        t, h, cut, previous = t0, h_nom, 0, None
        if start is not None:
            t, h, previous = start.t, start.h, start.previous
        h_next = h                       # the step control's choice after the last commit
        wall0 = time.perf_counter()

        def snapshot():
            return Snapshot(index, t, h_next, committed, previous, hist, len(hist) - 1,
                            sum(hist.rows["wall"]))

        try:
            while t1 - t > 1e-9 * h_nom:
                h_try = t1 - t if t1 - (t + min(h, t1 - t)) < 1e-6 * h_nom else min(h, t1 - t)
                t_new = t + h_try
                press, plate_x = self.schedule.at(t_new)
                try:
                    res = self.attempt(committed, press, plate_x,
                                       previous if name == "slide" else None)
                except NewtonError as err:
                    cut += 1
                    h = 0.5 * h_try
                    if h < self.schedule.dt_min:
                        raise NumericalError(
                            f"fem: {name} step {len(hist)} from t = {t:.6g} s to {t_new:.6g} "
                            f"s (press {press:.4g} mm, plate at x = {plate_x:.4g} mm) failed "
                            f"after {cut} cut-back(s), below fem.dt_min = "
                            f"{self.schedule.dt_min:g} s: {err}") from None
                    continue
                resp = res.final.response
                _check_candidate_ring(self.cs, resp, self.ring, t_new)
                now = time.perf_counter()
                with deferred_interrupts():     # record + commit: all or nothing
                    _record(hist, self.law, self.cs, t_new, press, plate_x, resp, res.x, res,
                            cut, now - wall0)
                    previous = committed
                    committed = Committed(x=res.x, state=resp.state, u=resp.u, press=press,
                                          plate_x=plate_x)
                    dt_done, t, cut = t_new - t, t_new, 0
                    if res.iterations <= easy:
                        h = min(2.0 * h, h_max)
                    h_next = h
                wall0 = now
                if self.progress is not None:
                    self.progress(dt_done)
                if self.checkpoint is not None and self.checkpoint.due():
                    self.checkpoint.save(snapshot())
                    wall0 = time.perf_counter()
        except KeyboardInterrupt:
            if self.checkpoint is not None and len(hist) > 1:
                self.checkpoint.save(snapshot())
            raise
        self.end = snapshot()
        return committed


def displacement_fields(model: Model, hist: dict, every=1, block=32):
    """Nodal displacement fields of the recorded steps, in blocks.

    Parameters
    ----------
    model : Model
    hist : dict
        :meth:`History.arrays` of the run.
    every : int, optional
        Keep every ``every``-th step (the last step is always kept).
    block : int, optional
        Steps per block back-solve.

    Yields
    ------
    steps : ndarray of int, shape (k,)
        Step numbers of the block.
    u : ndarray, shape (k, n, 3)
        Nodal displacements (mm).

    Notes
    -----
    Condensed solver: ``u_f = press w + K⁻¹ Pᵀ f`` with one block back-solve per ``block``
    steps; refactorising solver: the stored ``u_f``.
    """
    T = hist["time"].size
    steps = np.unique(np.r_[np.arange(0, T, max(1, int(every))), T - 1])
    xs, press = hist["x"][steps], hist["press"][steps]
    n = model.mesh.n_nodes
    fixed, values = model.lift_dofs
    for start, u_f in model.solver.fields(press, xs, block=block):
        k = u_f.shape[1]
        u = np.zeros((k, 3 * n))
        u[:, model.free] = u_f.T
        u[:, fixed] = press[start:start + k, None] * values[None, :]
        yield steps[start:start + k], u.reshape(k, n, 3)
