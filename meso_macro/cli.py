"""``mmc``: the command line.  Thin click handlers over the library (a stage runs through
:func:`meso_macro.runner.run_stage`).

Every stage command reads a YAML config (``mmc keys`` documents every key), applies
``--preset`` and ``--set section.key=value`` overrides, runs the stage and writes one HDF5
artifact atomically.  Exit codes: 0 success; 2 bad input (config, artifact, option) with a
one-line message naming the file and key; 1 a numerical failure that survived cut-back;
130 interrupted.  Progress bars go to stderr (``-q`` silences them); the one-line summary to
stdout.  A caller embedding :func:`main` may pass a progress-bar factory
(:class:`meso_macro.progress.Bars`) as click's context object, ``main(args, obj=bars)``: every
stage then makes its bars with it (:mod:`meso_macro.testing` does, to pause a stage).
"""

from __future__ import annotations

import functools
import importlib
import json
import sys
from pathlib import Path

import click

from . import __version__
from .diskio import DISK_ERRNOS, disk_errno, ignore_sigxfsz
from . import runner
from .errors import InputError, NumericalError, WriteError

_PRESET_HELP = ("accuracy/speed preset fast | default | fine: sets its knobs over the config "
                "file's values (--set still wins); measured error and cost below and in "
                "docs/accuracy.md")


def _preset_epilog(stage: str) -> str:
    """The measured preset rows of docs/accuracy.md for ``stage`` (from presets.json)."""
    try:
        rows = json.loads((Path(__file__).with_name("presets.json")).read_text())[stage]
    except (OSError, ValueError, KeyError):
        return ""
    lines = ["\b", "Presets (measured by bench/studies/presets.py on the paper scene; "
             "docs/accuracy.md):"]
    for name in ("fast", "default", "fine"):
        r = rows.get(name)
        if r:
            lines.append(f"  {name:<8} {r['time_s']:>6.1f} s  {r['mem_mb']:>6.0f} MB  {r['error']}")
    return "\n".join(lines)


def _fail(code: int, message: str):
    click.echo(f"mmc: error: {message}", err=True)
    sys.exit(code)


def _guarded(fn):
    """Turn library exceptions into one-line messages and exit codes (no tracebacks)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        ignore_sigxfsz()
        try:
            return fn(*args, **kwargs)
        except InputError as e:
            _fail(2, str(e))
        except NumericalError as e:
            _fail(1, f"numerical failure: {e}")
        except WriteError as e:
            _fail(1, str(e))
        except KeyboardInterrupt as e:
            _fail(130, "interrupted; " + (getattr(e, "note", "") or "no artifact written"))
        except PermissionError as e:
            _fail(2, f"{e.filename}: permission denied")
        except IsADirectoryError as e:
            _fail(2, f"{e.filename}: is a directory (expected a file path)")
        except OSError as e:
            if disk_errno(e) is None:
                raise
            _fail(1, f"could not write {e.filename or 'a file'}: {DISK_ERRNOS[disk_errno(e)]}")

    return wrapper


def _stage_options(fn):
    fn = click.option("-q", "--quiet", is_flag=True, help="no progress bars")(fn)
    fn = click.option("--preset", type=click.Choice(["fast", "default", "fine"]), default=None,
                      help=_PRESET_HELP)(fn)
    fn = click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
                      help="override one config value, e.g. --set nft.realizations=3 "
                           "(YAML-parsed; repeatable)")(fn)
    fn = click.argument("config", type=click.Path(dir_okay=False))(fn)
    return fn


def _run(stage, config, out, sets, preset, quiet, upstream=None, options=None) -> dict:
    """:func:`meso_macro.runner.run_stage` with the bars of click's context object, if any."""
    from .progress import TqdmBars

    bars = click.get_current_context().obj
    return runner.run_stage(stage, config, out, sets, preset, upstream, options,
                            bars=TqdmBars(shown=not quiet) if bars is None else bars)


def _report(stage, out, summary):
    items = ", ".join(f"{k}={_fmt(v)}" for k, v in summary.items()
                      if k not in ("side_files", "lines"))
    click.echo(f"mmc {stage}: wrote {out}" + (f" ({items})" if items else ""))
    for line in summary.get("lines", []):
        click.echo(f"mmc {stage}: {line}")
    for p in summary.get("side_files", []):
        click.echo(f"mmc {stage}: wrote {p}")


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


@click.group(context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="mmc")
def main():
    """Meso-macro coupled analysis of pressure-dependent rubber friction.

    \b
    The loop (each stage reads a YAML config and writes an HDF5 artifact):
      mmc nft      CONFIG -o nft.h5                 mesoscale numerical friction test
      mmc fit      CONFIG --nft nft.h5 -o fit.h5    identify the subloading-friction law
      mmc fem      CONFIG --fit fit.h5 -o fem.h5    hemisphere on a rigid plate, FE
      mmc localize CONFIG --fem fem.h5 -o loc.h5    asperities under the FE solution
    \b
    Inspect:  mmc info ART.h5 [--json]   mmc plot ART.h5 ... -d DIR   mmc keys
    Sweeps:   mmc sweep FILE -d DIR [--cores N] [-n] [--profile NAME]   mmc report DIR
    Units everywhere: mm, N, s, MPa.  Exit codes: 0 ok, 2 bad input, 1 numerical failure.
    """


@main.command(epilog=_preset_epilog("nft"))
@_stage_options
@click.option("-o", "--output", "out", default="nft.h5", show_default=True,
              type=click.Path(dir_okay=False), help="artifact to write")
@click.option("--part", default=None, metavar="LEVEL,REALIZATION",
              help="nft.model bem: run only this (level index, realization) of the campaign "
                   "(a sweep job; docs/bem.md)")
@click.option("--merge", multiple=True, type=click.Path(dir_okay=False), metavar="PART.h5",
              help="nft.model bem: assemble the campaign from its --part artifacts "
                   "(repeatable; every part once)")
@_guarded
def nft(config, sets, preset, quiet, out, part, merge):
    """Numerical friction test: rough surfaces pressed to each nft.fn level and slid.

    For every normal-stress level and surface realization: solve for the target fn, slide u
    from 0 to nft.u_max and record the friction stress ft(u) and the real contact ratio Sr(u).
    nft.model chooses the mesoscale: gw (independent asperities), bem (boundary elements on
    the height map) or auto (GW where it agrees with a BEM within nft.model_tol).  Writes fn,
    u, ft, sr, ft_mean, ft_std, mu_ss, kn, kt, d and the root attribute model.
    """
    opts = {}
    if part is not None and merge:
        raise InputError("--part and --merge exclude each other", key="--part")
    if part is not None:
        from .stages._parts import parse_part
        opts["part"] = parse_part(part)
    if merge:
        opts["merge"] = list(merge)
    _report("nft", out, _run("nft", config, out, sets, preset, quiet, options=opts))


@main.command(epilog=_preset_epilog("fit"))
@_stage_options
@click.option("--nft", "nft_path", required=True, type=click.Path(dir_okay=False),
              help="nft artifact to identify the law from")
@click.option("-o", "--output", "out", default="fit.h5", show_default=True,
              type=click.Path(dir_okay=False), help="artifact to write")
@_guarded
def fit(config, sets, preset, quiet, nft_path, out):
    """Identify the subloading-friction law (alpha_n, alpha_t, r, b; tau) from an NFT.

    b from the steady friction stresses over the levels, alpha_n = kn(fit.fn_ref), and
    alpha_t (or its scale on kt), r by least squares of the macro law against the mean meso
    curves at all levels.  Every form (fit.sliding x fit.stiffness) is fitted; one line per
    level and per form compares them.
    """
    _report("fit", out, _run("fit", config, out, sets, preset, quiet, {"nft": nft_path}))


@main.command(epilog=_preset_epilog("fem"))
@_stage_options
@click.option("--fit", "fit_path", type=click.Path(dir_okay=False), default=None,
              help="fit artifact: subloading law with the fitted parameters")
@click.option("--law", type=click.Choice(["subloading", "coulomb"]), default=None,
              help="override fem.law.type; coulomb takes fem.law.{mu, alpha_n, alpha_t}")
@click.option("-o", "--output", "out", default="fem.h5", show_default=True,
              type=click.Path(dir_okay=False), help="artifact to write")
@click.option("--resume", is_flag=True,
              help="continue from the checkpoint <output stem>.ckpt.h5 of an interrupted run "
                   "(same config and --fit); starts from step 0 if there is none")
@_guarded
def fem(config, sets, preset, quiet, fit_path, law, out, resume):
    """Rubber hemisphere pressed on a rigid plate and slid (implicit Newton FE).

    Pressing in fem.n_press steps, then the plate slides +x at fem.velocity for fem.slide mm
    with adaptive steps.  Writes the mesh, per-step forces, per-contact-node fn, ft, u, R, p,
    the Newton record, and an XDMF time series of the displacement beside the artifact.

    Every fem.checkpoint_every seconds of wall time, and on Ctrl-C or kill, the last converged
    step is saved to <output stem>.ckpt.h5; --resume continues from it and reproduces the
    uninterrupted run step for step.  The checkpoint is removed when the artifact is written.
    """
    sets = list(sets)
    if law:
        sets.append(f"fem.law.type={law}")
    up = {}
    if fit_path:
        up["fit"] = fit_path
    from .config import load_config
    cfg = load_config(config, sets, preset=preset)
    if cfg["fem"]["law"]["type"] == "subloading" and not fit_path:
        raise InputError("the subloading law needs --fit fit.h5 (or use --law coulomb)",
                         path=config, key="fem.law.type")
    _report("fem", out, _run("fem", config, out, sets, preset, quiet, up,
                             options={"output": out, "resume": resume}))


@main.command(epilog=_preset_epilog("localize"))
@_stage_options
@click.option("--fem", "fem_path", required=True, type=click.Path(dir_okay=False),
              help="fem artifact whose contact-node histories drive the asperities")
@click.option("--nft", "nft_path", type=click.Path(dir_okay=False), default=None,
              help="nft artifact: take the surface from its recorded config")
@click.option("--point", "points", multiple=True, metavar="NAME=X,Y",
              help="evaluation point on the undeformed contact surface (mm); repeatable; "
                   "replaces localize.points")
@click.option("--all-nodes", is_flag=True, help="localize every contact node (Sr field)")
@click.option("--merge", multiple=True, type=click.Path(dir_okay=False), metavar="PART.h5",
              help="BEM all_nodes: assemble field/ from the localize.node_group parts "
                   "(repeatable; every group once; docs/bem.md)")
@click.option("-o", "--output", "out", default="loc.h5", show_default=True,
              type=click.Path(dir_okay=False), help="artifact to write")
@_guarded
def localize(config, fem_path, nft_path, points, all_nodes, merge, out, **stage):
    """Drive the mesoscale model with FE contact-node histories fn(t), u(t).

    At each FE step: solve d for the node's fn(t), apply the increment of u(t) to every
    asperity (stick/slip), record the mesoscale friction stress, Sr and contact-area maps at the
    characteristic times, and the loop-closure error against the FE's own friction stress.
    """
    sets = list(stage.pop("sets"))
    if points:
        pts = {}
        for p in points:
            try:
                name, xy = p.split("=", 1)
                x, y = (float(c) for c in xy.split(","))
            except ValueError:
                raise InputError(f"{p!r} must be NAME=X,Y (mm)", path="--point") from None
            pts[name.strip()] = [x, y]
        sets.append("localize.points=" + json.dumps(pts))
    if all_nodes:
        sets.append("localize.all_nodes=true")
    up = {"fem": fem_path}
    if nft_path:
        up["nft"] = nft_path
    _report("localize", out, _run("localize", config, out, sets, stage["preset"],
                                  stage["quiet"], up, {"merge": list(merge)} if merge else None))


@main.command()
@click.argument("artifact", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="machine-readable JSON")
@_guarded
def info(artifact, as_json):
    """Summary of any mmc artifact: schema, provenance, datasets with shapes and units."""
    from .artifacts import summary

    s = summary(artifact)
    if as_json:
        click.echo(json.dumps(s, indent=2))
        return
    click.echo(f"{s['path']}  {s['schema']}  ({s['size_bytes'] / 1e6:.2f} MB)")
    click.echo(f"  created {s['created']} by mmc {s['mmc_version']}, config sha256 "
               f"{s['config_sha256'][:12]}")
    for rec in s["inputs"]:
        click.echo(f"  input {rec['path']} ({rec['schema']}, sha256 {rec['sha256'][:12]})")
    for name, a in s["group_attrs"].items():
        if name == "surface" and s.get("stage") == "nft":
            from .stages._surface import info_lines
            click.echo("\n".join(info_lines(a)))
            continue
        click.echo(f"  /{name}: " + ", ".join(f"{k}={_fmt(v)}" for k, v in a.items()))
    for name, d in s["datasets"].items():
        shape = "x".join(map(str, d["shape"])) or "scalar"
        click.echo(f"  {name:<28} {shape:<16} {d['dtype']:<8} [{d['units']}]")


@main.command()
@click.argument("artifacts", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-d", "--dir", "outdir", default="figures", show_default=True,
              type=click.Path(file_okay=False), help="folder for the PNG figures")
@_guarded
def plot(artifacts, outdir):
    """The stage's figures as PNG (artifacts of one stage share plots, e.g. Fig. 4 for both Rz)."""
    from .artifacts import open_artifact

    by_stage: dict[str, list[Path]] = {}
    for p in artifacts:
        with open_artifact(p, None) as f:
            by_stage.setdefault(str(f.attrs["stage"]), []).append(Path(p))
    Path(outdir).mkdir(parents=True, exist_ok=True)
    for stage, paths in by_stage.items():
        mod = importlib.import_module(f"meso_macro.plot.{stage}")
        for png in mod.plot(paths, Path(outdir)):
            click.echo(f"mmc plot: wrote {png}")


@main.command()
@click.option("--markdown", is_flag=True, help="as a Markdown table")
def keys(markdown):
    """Every config key: default, unit, allowed values, meaning."""
    from .config import config_doc_markdown, config_doc_text

    click.echo(config_doc_markdown() if markdown else config_doc_text(), nl=False)


@main.command("config")
@click.argument("config", type=click.Path(dir_okay=False))
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="override a value")
@click.option("--preset", type=click.Choice(["fast", "default", "fine"]), default=None,
              help=_PRESET_HELP)
@_guarded
def config_cmd(config, sets, preset):
    """Print the resolved config (defaults, preset and overrides applied) as YAML."""
    from .config import dump_config, load_config

    click.echo(dump_config(load_config(config, sets, preset=preset)), nl=False)


@main.command()
@click.argument("sweep_file", metavar="FILE", type=click.Path(dir_okay=False))
@click.option("-d", "--dir", "outdir", required=True, type=click.Path(file_okay=False),
              help="sweep directory: artifacts nft/ fit/ fem/ loc/, logs/, summary.csv")
@click.option("--cores", type=click.IntRange(1), default=None,
              help="cores of the local executor (default: all); each job takes its rule's "
                   "threads (1)")
@click.option("-n", "--dry-run", is_flag=True, help="list the jobs and their resources only")
@click.option("--profile", default=None, metavar="NAME",
              help="Snakemake profile: a folder, or a name under ./profiles or the "
                   "repository's profiles/ (slurm)")
@_guarded
def sweep(sweep_file, outdir, cores, dry_run, profile):
    """Run a sweep of variants of one scene through the loop with Snakemake.

    \b
    FILE (YAML):  scene: CONFIG (relative to FILE)
                  grid: {section.key: [values], ...}     the product gives the variants
                  variants: [{section.key: value}, ...]  added to the grid's (optional)
    Every job calls mmc; an artifact that does not depend on a swept key is computed once
    and shared (an NFT is shared by every fem.press).  Failing variants do not stop the
    others; a rerun runs only what is missing or stale.  Writes DIR/summary.csv: one row per
    variant, a column per swept key, then the headline numbers (mmc report DIR adds tables
    and figures).  Exit code 1 if a variant failed.
    """
    from .sweep.run import execute

    ok, failed = execute(sweep_file, outdir, cores=cores, dry_run=dry_run, profile=profile)
    if dry_run:
        return
    click.echo(f"mmc sweep: {ok} of {ok + len(failed)} variants done; wrote "
               f"{Path(outdir) / 'summary.csv'}")
    for name, msg in failed:
        click.echo(f"mmc sweep: failed {name}: {msg}", err=True)
    if failed:
        _fail(1, f"{len(failed)} variant(s) did not finish (summary.csv lists them; their "
                 "logs are in " + str(Path(outdir) / "logs") + ")")


@main.command()
@click.argument("sweep_dir", type=click.Path(file_okay=False))
@_guarded
def report(sweep_dir):
    """Tables and trend figures of a sweep directory (made by mmc sweep).

    Writes SWEEP_DIR/summary.csv, SWEEP_DIR/report.md (μ_ss per level, fitted parameters and
    residuals, FE steady friction force and μ, closure at each point, wall times, failed
    variants) and SWEEP_DIR/figures/*.png (each headline number against each swept key, one
    line per value of the other keys).
    """
    from .sweep.report import write_report

    for p in write_report(sweep_dir):
        click.echo(f"mmc report: wrote {p}")


if __name__ == "__main__":  # pragma: no cover
    main()
