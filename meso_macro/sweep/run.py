"""Run a sweep: write the plan, call Snakemake on the shipped Snakefile, collect the summary.

Snakemake runs as a subprocess (``python -m snakemake``) of the interpreter running ``mmc``, so
it is imported only by ``mmc sweep`` and never by ``mmc --help``.  It always runs with
``--keep-going`` (a failing variant does not stop the others) and ``--rerun-incomplete`` (an
interrupted job reruns; ``mmc fem --resume`` continues its checkpoint).
"""
from __future__ import annotations

import shlex
import subprocess
import sys
from pathlib import Path

from ..errors import InputError, Interrupted

#: The workflow shipped with the package (``workflow/Snakefile`` in the repository includes it).
SNAKEFILE = Path(__file__).with_name("Snakefile")
#: Profiles shipped in the repository (``profiles/NAME/config.yaml``).
REPO_PROFILES = Path(__file__).resolve().parents[2] / "profiles"


def mmc_command() -> str:
    """The ``mmc`` every job calls: the one beside this interpreter, else ``python -m``."""
    exe = Path(sys.executable).with_name("mmc")
    if exe.is_file():
        return shlex.quote(str(exe))
    return shlex.join([sys.executable, "-m", "meso_macro.cli"])


def resolve_profile(name: str) -> Path:
    """A profile folder: ``name`` as a path, else ``./profiles/NAME``, else the repository's.

    Raises
    ------
    InputError
        No such profile (naming where it was looked for).
    """
    for cand in (Path(name), Path.cwd() / "profiles" / name, REPO_PROFILES / name):
        if (cand / "config.yaml").is_file():
            return cand.resolve()
    raise InputError(f"no profile {name!r} (a folder with config.yaml; looked in ., "
                     f"./profiles, {REPO_PROFILES})", path="--profile")


def snakemake_argv(directory, cores=None, dry_run=False, profile=None, extra=()) -> list[str]:
    """The Snakemake command line of a sweep in ``directory`` (plan already written).

    Without a profile the local executor runs ``cores`` jobs' threads at once (default: every
    core); a profile (e.g. ``slurm``) brings its executor, job limit and resources.
    """
    argv = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(directory),
            "--config", "plan=plan.json", "--keep-going", "--rerun-incomplete",
            "--show-failed-logs", "--printshellcmds"]
    if profile:
        argv += ["--profile", str(resolve_profile(profile))]
    if cores is not None or not profile:
        argv += ["--cores", str(cores) if cores else "all"]
    if dry_run:
        argv += ["--dry-run"]
    return argv + list(extra)


def run_snakemake(argv) -> int:
    """Run Snakemake (its log to this process's stdout/stderr); its exit code.

    Raises
    ------
    InputError
        Snakemake is not installed (``pip install 'meso_macro[sweep]'``).
    """
    import importlib.util

    if importlib.util.find_spec("snakemake") is None:
        raise InputError("Snakemake is not installed: pip install 'meso_macro[sweep]' "
                         "(or pip install snakemake)", path="mmc sweep")
    proc = subprocess.Popen(argv)
    try:
        return proc.wait()
    except KeyboardInterrupt:
        proc.wait()     # Snakemake got the same SIGINT: let it stop its jobs and unlock
        raise Interrupted("finished artifacts are kept; rerun mmc sweep to run only what is "
                          "missing (mmc fem continues its checkpoint)") from None


def forget_incomplete(directory, plan) -> None:
    """After an interrupt: clear Snakemake's "incomplete" marks of the artifacts that exist.

    Notes
    -----
    A job interrupted just after its ``mmc`` command published the artifact is marked
    incomplete by Snakemake, and ``--rerun-incomplete`` would run it again.  ``mmc`` writes every
    artifact to a temporary file and renames it, so an artifact at its path is complete:
    ``snakemake --cleanup-metadata`` on the existing ones lets the rerun keep them (their
    reruns are then decided by their inputs' mtimes, as for files made by hand).
    """
    d = Path(directory)
    done = sorted({a for v in plan["variants"] for a in v["artifacts"].values()
                   if (d / a).is_file()})
    if done:
        subprocess.run([sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(d),
                        "--config", "plan=plan.json", "--cleanup-metadata", *done],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def execute(sweep_file, directory, cores=None, dry_run=False, profile=None):
    """``mmc sweep``: check the sweep file, write the plan, run Snakemake, write the summary.

    Returns
    -------
    ok : int
        Variants whose every artifact exists.
    failed : list of (str, str)
        ``(variant, "stage: message")`` of the others (empty after a dry run).

    Raises
    ------
    InputError
        A bad sweep file or profile (nothing is run), or Snakemake itself failed before any
        job (e.g. a locked directory), naming its exit code.
    """
    from .collect import write_summary
    from .plan import build_plan, write_plan
    from .spec import load_sweep

    sweep = load_sweep(sweep_file)
    argv = snakemake_argv(directory, cores, dry_run, profile)
    plan = build_plan(sweep, mmc_command(), directory)
    write_plan(plan, directory)
    try:
        rc = run_snakemake(argv)
    except Interrupted:
        forget_incomplete(directory, plan)
        if not dry_run:
            write_summary(directory)      # the finished variants, the others "missing"
        raise
    if dry_run:
        if rc:
            raise InputError(f"snakemake's dry run failed (exit code {rc}; its message is "
                             "above)", path=sweep_file)
        return 0, []
    _, _, rows = write_summary(directory)
    failed = [(r["variant"], f"{r['failed_stage']}: {r['error'] or r['status']}")
              for r in rows if r["status"] != "ok"]
    if rc and not failed:
        raise InputError(f"snakemake failed (exit code {rc}; its message is above)",
                         path=sweep_file)
    return len(rows) - len(failed), failed

