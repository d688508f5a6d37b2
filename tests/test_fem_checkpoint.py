"""`mmc fem` checkpoints and `--resume`: an interrupted run continues from its last converged
step and reproduces the uninterrupted run step for step; a checkpoint of another run is refused.
"""

import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from meso_macro.cli import main
from meso_macro.config import resolve
from meso_macro.errors import InputError
from meso_macro.fem import checkpoint as ck
from meso_macro.fem.analysis import Schedule, build_model
from meso_macro.fem.analysis import run as run_analysis
from meso_macro.fem.options import CondensedOptions
from meso_macro.friction.laws import make_law
from meso_macro.stages.fem import build
from meso_macro.testing import TIMEOUT, StopAfter, paused_command, wait_for_ready

SCENE = {"fem": {"press": 0.25, "slide": 0.4, "dt": 0.05, "dt_max": 0.1, "n_press": 3,
                 "field_every": 0,
                 "mesh": {"h_contact": 0.5, "r_refine": 2.5, "h_far": 3.0},
                 "law": {"type": "coulomb", "mu": 0.5}}}

LAWS = {"coulomb": dict(mu=0.5, alpha_n=300.0, alpha_t=300.0),
        "subloading": dict(alpha_n=60.0, alpha_t=40.0, tau=0.4, b=6.0, r=400.0)}


def _iwan_law():
    """The subloading law with memory: iwan (16 elements; fractions at two levels)."""
    from meso_macro.friction.iwan import fractions

    base = make_law("subloading", **LAWS["subloading"])
    wf = [fractions(float(base.strength(f)), 40.0, 400.0) for f in (0.05, 0.3)]
    return make_law("subloading", **LAWS["subloading"], memory="iwan", fn_levels=[0.05, 0.3],
                    w_levels=[w for w, _ in wf], f_levels=[f for _, f in wf])


def _asperity_law():
    """The subloading law with memory: asperity (40 GW asperities as the height groups)."""
    from meso_macro.meso.asperities import AsperityParams
    from oracles import gw_asperity_law

    z = np.random.default_rng(3).normal(0.0, 0.003, 40)
    p = AsperityParams.from_material(1.0, 0.48, 0.01, 0.4, 1.0)
    return gw_asperity_law(z, p, [0.02, 0.1, 0.4], **LAWS["subloading"])[0]


#: History fields that depend on the machine's timing, not on the mechanics.
TIMING = ("wall",)


@pytest.fixture(scope="module")
def scene():
    cfg = resolve(SCENE)
    _, model, _, _ = build(cfg)
    return cfg, model, Schedule.from_config(cfg["fem"])


def _interrupt_at(t_stop):
    """A progress callback that raises KeyboardInterrupt once simulated time passes t_stop."""
    clock = {"t": 0.0}

    def progress(dt):
        clock["t"] += dt
        if clock["t"] > t_stop:
            raise KeyboardInterrupt
    return progress


def _run_interrupted(model, law, schedule, t_stop, ckpt):
    """Run until the interrupt at ``t_stop``, then flush the checkpointer as the stage does."""
    with pytest.raises(KeyboardInterrupt):
        try:
            run_analysis(model, law, schedule, progress=_interrupt_at(t_stop),
                         observers=(ckpt,))
        finally:
            ckpt.flush()


def _every_step(path):
    return ck.Checkpointer(path, {"config": {}, "upstream": {}}, 1.0, clock=iter(range(10**6)).__next__)


@pytest.mark.parametrize("kind, krylov", [("coulomb", False), ("subloading", False),
                                          ("subloading", True), ("iwan", False),
                                          ("asperity", False)])
def test_a_run_interrupted_mid_slide_and_resumed_reproduces_the_uninterrupted_history(
        tmp_path, scene, kind, krylov):
    """Stepping is deterministic and the checkpoint holds the committed state (x, law state,
    u, the kept GMRES preconditioner: its tangent blocks and the groups of candidates whose
    rows were updated), the one before it (extrapolation predictor), the next step size and
    every recorded step: the resumed history equals the uninterrupted one exactly, field by
    field (iwan, asperity: the law's element forces are state too; krylov: GMRES forced on this small
    scene, row updates from a 1 % change on, the LU kept up to 40 iterations)."""
    cfg, model, schedule = scene
    if krylov:
        model = build_model(model.mesh, model.E, model.nu, model.contact.radius,
                            options=CondensedOptions(krylov_min_size=0, rows_threshold=0.01,
                                                     krylov_refresh=40))
    law = {"iwan": _iwan_law, "asperity": _asperity_law}.get(
        kind, lambda: make_law(kind, **LAWS[kind]))()
    ref = run_analysis(model, law, schedule).arrays()
    path = tmp_path / "run.ckpt.h5"
    t_stop = schedule.t_press + 0.45 * (schedule.t_end - schedule.t_press)
    _run_interrupted(model, law, schedule, t_stop,
                 ck.Checkpointer(path, {"config": {}, "upstream": {}}, 0.0))
    snap = ck.load(path, {"config": {}, "upstream": {}}, model.solver.initial().size,
                   model.contact.n)
    assert schedule.t_press < snap.t < schedule.t_end and snap.phase == 1
    assert snap.previous is not None and 3 < snap.step < ref["time"].size - 1
    if krylov:                      # the resumed run rebuilds a row-updated preconditioner
        assert snap.committed.memo.shape[1] == 11 and snap.committed.memo[:, 9].max() >= 1
    out = run_analysis(model, law, schedule, resume=snap).arrays()
    assert out["time"].size == ref["time"].size
    for k, v in ref.items():
        if k in TIMING:
            continue
        if k == "residuals":
            assert out[k] == v
        else:
            np.testing.assert_array_equal(out[k], v, err_msg=k)


def test_periodic_checkpoints_are_written_when_due_and_each_step_once(tmp_path, scene):
    """An injected clock that advances 1 s per call with every_s = 1: every converged step is
    due; the file always holds the last one, and a second save of that step is skipped."""
    cfg, model, schedule = scene
    law = make_law("coulomb", **LAWS["coulomb"])
    path = tmp_path / "c.ckpt.h5"
    ckpt = _every_step(path)
    hist = run_analysis(model, law, schedule, observers=(ckpt,)).arrays()
    T = hist["time"].size
    assert ckpt.saves == T - 1 and ckpt.last_step == T - 1
    ckpt.flush()
    assert ckpt.saves == T - 1
    with h5py.File(path) as f:
        assert f.attrs["kind"] == ck.KIND and f.attrs["step"] == T - 1
        np.testing.assert_array_equal(f["history/time"][()], hist["time"])
        assert f.attrs["t"] == pytest.approx(schedule.t_end)


def test_disabled_periodic_checkpoints_are_never_due(tmp_path):
    """fem.checkpoint_every = 0: only an interrupt writes a checkpoint."""
    c = ck.Checkpointer(tmp_path / "x.ckpt.h5", {}, 0.0, clock=iter(range(10**6)).__next__)
    assert not any(c.due() for _ in range(100))


# ---------------------------------------------------------------- through the CLI
def _write(tmp_path, data=SCENE, name="fem.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _mmc(*args, bars=None):
    """``mmc *args`` in process; ``bars``: the progress-bar factory (click's context object)."""
    return CliRunner().invoke(main, [str(a) for a in args], obj=bars)


def _same_artifacts(a, b):
    """Every dataset equal except the step wall times."""
    with h5py.File(a) as fa, h5py.File(b) as fb:
        names = []
        fa.visit(lambda n: names.append(n) if isinstance(fa[n], h5py.Dataset) else None)
        for n in names:
            if n == "newton/wall":
                continue
            np.testing.assert_array_equal(fa[n][()], fb[n][()], err_msg=n)
        return len(names)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref")
    r = _mmc("fem", _write(d), "-o", d / "ref.h5", "-q")
    assert r.exit_code == 0, r.stderr
    return d / "ref.h5"


def test_ctrl_c_writes_a_checkpoint_and_resume_completes_the_same_artifact(
        tmp_path, reference):
    """Ctrl-C after step 9 is committed (mid-slide; pressing is steps 1-3): exit 130, no
    artifact, the message says how to continue; `--resume` continues from step 9, writes the artifact equal to the uninterrupted one and
    removes the checkpoint."""
    cfg, out = _write(tmp_path), tmp_path / "fem.h5"
    r = _mmc("fem", cfg, "-o", out, "-q", "--set", "fem.checkpoint_every=0", bars=StopAfter(8))
    assert r.exit_code == 130
    assert "--resume" in r.stderr and "step 9 is checkpointed" in r.stderr
    assert not out.exists() and (tmp_path / "fem.ckpt.h5").exists()
    r = _mmc("fem", cfg, "-o", out, "-q", "--resume")
    assert r.exit_code == 0, r.stderr
    assert "resuming from step 9" in r.stderr and "resumed_from_step=9" in r.stdout
    assert not (tmp_path / "fem.ckpt.h5").exists()
    assert _same_artifacts(reference, out) > 15
    with h5py.File(out) as f:
        assert f["checkpoint"].attrs["resumed_from_step"] == 9


def test_an_interrupt_while_writing_the_artifact_checkpoints_the_finished_stepping(
        tmp_path, reference, monkeypatch):
    """A kill after the last step (while the fields are written) keeps all the stepping: the
    resumed run takes no step and writes the same artifact."""
    cfg, out = _write(tmp_path), tmp_path / "fem.h5"

    def boom(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr("meso_macro.stages.fem._write_fields", boom)
    r = _mmc("fem", cfg, "-o", out, "-q")
    assert r.exit_code == 130 and not out.exists()
    monkeypatch.undo()
    with h5py.File(reference) as f:
        T = f["time"].size
    r = _mmc("fem", cfg, "-o", out, "-q", "--resume")
    assert r.exit_code == 0 and f"resumed_from_step={T - 1}" in r.stdout
    _same_artifacts(reference, out)


def _interrupted(tmp_path, cfg):
    r = _mmc("fem", cfg, "-o", tmp_path / "fem.h5", "-q", bars=StopAfter(6))
    assert r.exit_code == 130 and (tmp_path / "fem.ckpt.h5").exists()
    return tmp_path / "fem.ckpt.h5"


def test_resume_refuses_a_checkpoint_of_another_config_naming_the_key(tmp_path):
    """A physical key changed since the checkpoint (fem.press): exit 2, one line naming the
    key and both values; the checkpoint is kept."""
    ckpt = _interrupted(tmp_path, _write(tmp_path))
    before = ckpt.read_bytes()
    r = _mmc("fem", _write(tmp_path), "-o", tmp_path / "fem.h5", "-q", "--resume",
             "--set", "fem.press=0.3")
    assert r.exit_code == 2 and "fem.press" in r.stderr and "0.25" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert ckpt.read_bytes() == before and not (tmp_path / "fem.h5").exists()


def test_resume_accepts_changes_of_output_only_keys(tmp_path):
    """fem.field_every, fem.xdmf and fem.checkpoint_every only shape the output: allowed."""
    _interrupted(tmp_path, _write(tmp_path))
    r = _mmc("fem", _write(tmp_path), "-o", tmp_path / "fem.h5", "-q", "--resume",
             "--set", "fem.field_every=2", "--set", "fem.checkpoint_every=5")
    assert r.exit_code == 0, r.stderr
    with h5py.File(tmp_path / "fem.h5") as f:
        assert f["checkpoint"].attrs["resumed_from_step"] == 7 and "displacement" in f


def test_resume_refuses_a_checkpoint_made_with_another_fit_artifact(tmp_path, scene):
    """Identity = config + SHA-256 of each upstream artifact: another --fit is refused,
    naming the option."""
    cfg, model, schedule = scene
    path = tmp_path / "fem.ckpt.h5"
    ckpt = ck.Checkpointer(path, ck.identity(cfg, {"fit": "a" * 64}), 0.0)
    _run_interrupted(model, make_law("coulomb", **LAWS["coulomb"]), schedule,
                 schedule.t_press + 0.1, ckpt)
    with pytest.raises(InputError, match="--fit"):
        ck.load(path, ck.identity(cfg, {"fit": "b" * 64}), model.solver.initial().size,
                model.contact.n)
    assert ck.load(path, ck.identity(cfg, {"fit": "a" * 64}), model.solver.initial().size,
                   model.contact.n).step > 3


def _fit_artifact(path, cfg, r):
    from meso_macro.artifacts import atomic_artifact
    from meso_macro.config import dump_config

    with atomic_artifact(path, "fit", dump_config(cfg)) as f:
        g = f.create_group("params")
        for k, v in dict(LAWS["subloading"], r=r, fn_ref=0.25, evolution="cot").items():
            g.attrs[k] = v
    return path


def test_the_cli_refuses_to_resume_with_another_fit_artifact(tmp_path):
    """Subloading run interrupted with fit A; `--resume --fit B` exits 2 naming --fit; with
    fit A it resumes."""
    data = yaml.safe_load(yaml.safe_dump(SCENE))
    data["fem"]["law"] = {"type": "subloading"}
    cfg_file = _write(tmp_path, data)
    fit_a = _fit_artifact(tmp_path / "fit_a.h5", resolve(data), 400.0)
    fit_b = _fit_artifact(tmp_path / "fit_b.h5", resolve(data), 500.0)
    r = _mmc("fem", cfg_file, "--fit", fit_a, "-o", tmp_path / "fem.h5", "-q",
             bars=StopAfter(6))
    assert r.exit_code == 130 and (tmp_path / "fem.ckpt.h5").exists()
    r = _mmc("fem", cfg_file, "--fit", fit_b, "-o", tmp_path / "fem.h5", "-q", "--resume")
    assert r.exit_code == 2 and "--fit" in r.stderr and "Traceback" not in r.stderr
    r = _mmc("fem", cfg_file, "--fit", fit_a, "-o", tmp_path / "fem.h5", "-q", "--resume")
    assert r.exit_code == 0 and "resumed_from_step=7" in r.stdout, r.stderr


def test_a_damaged_checkpoint_is_refused_in_one_line(tmp_path):
    (tmp_path / "fem.ckpt.h5").write_bytes(b"\x89HDF not really")
    r = _mmc("fem", _write(tmp_path), "-o", tmp_path / "fem.h5", "-q", "--resume")
    assert r.exit_code == 2 and "fem.ckpt.h5" in r.stderr and "without --resume" in r.stderr
    assert "Traceback" not in r.stderr


def test_resume_without_a_checkpoint_starts_from_step_0_and_says_so(tmp_path, reference):
    r = _mmc("fem", _write(tmp_path), "-o", tmp_path / "fem.h5", "-q", "--resume")
    assert r.exit_code == 0 and "no checkpoint" in r.stderr
    _same_artifacts(reference, tmp_path / "fem.h5")


def test_a_run_without_resume_ignores_and_replaces_an_old_checkpoint(tmp_path):
    _interrupted(tmp_path, _write(tmp_path))
    r = _mmc("fem", _write(tmp_path), "-o", tmp_path / "fem.h5", "-q")
    assert r.exit_code == 0 and "ignoring the checkpoint" in r.stderr
    assert not (tmp_path / "fem.ckpt.h5").exists()
    with h5py.File(tmp_path / "fem.h5") as f:
        assert f["checkpoint"].attrs["resumed_from_step"] == -1


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_killed_process_resumes_to_the_uninterrupted_artifact(tmp_path, reference, sig):
    """A real signal to a real process, mid-slide: the child (``python -m
    meso_macro.testing``) pauses after 6 converged steps with a checkpoint after every step,
    and signals it only once it said so through a ready file (no race: the signal always
    lands mid-run).  Exit 130 naming the checkpointed step 7 (step 0 is the rest state); signals are held while a step is
    recorded and committed, so `--resume` writes the uninterrupted artifact."""
    cfg, out = _write(tmp_path), tmp_path / "fem.h5"
    args = ["fem", cfg, "-o", out, "-q", "--set", "fem.checkpoint_every=1e-9"]
    ready, ckpt = tmp_path / "ready", tmp_path / "fem.ckpt.h5"
    proc = subprocess.Popen(paused_command(args, ready, after=6), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert wait_for_ready(ready, proc), proc.communicate()
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=TIMEOUT)
    assert proc.returncode == 130 and "Traceback" not in err and not out.exists(), err
    assert ckpt.exists() and "step 7 is checkpointed" in err and "--resume" in err
    r = subprocess.run([sys.executable, "-m", "meso_macro.cli", *map(str, args), "--resume"],
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert "resumed_from_step=7" in r.stdout and not ckpt.exists()
    _same_artifacts(reference, out)


def test_an_interrupt_after_the_artifact_is_published_says_it_was_written(tmp_path, monkeypatch):
    """Ctrl-C while the XDMF side files are written: the artifact is complete and stays; the
    message says so instead of 'no artifact written'."""
    def boom(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr("meso_macro.fem.output.write_xdmf", boom)
    data = yaml.safe_load(yaml.safe_dump(SCENE))
    data["fem"]["field_every"] = 4
    r = _mmc("fem", _write(tmp_path, data), "-o", tmp_path / "fem.h5", "-q")
    assert r.exit_code == 130 and "was written" in r.stderr and "no artifact" not in r.stderr
    with h5py.File(tmp_path / "fem.h5") as f:
        assert "displacement" in f and f["time"].size > 5
