"""Point every citation of the model and the artifact contract at the repository's own documents.

    python tools/fix_refs.py            # rewrite in place, list the files changed
    python tools/fix_refs.py --check    # list what would change; exit 1 if anything would

The model is ``docs/model.md`` (cited ``docs/model.md §N`` or ``§N.M``), the artifact contract
``docs/outputs.md``, the config keys ``docs/config.md``; the facts on speed and libraries are
in ``docs/performance.md`` and ``docs/surfaces.md``.  Citations of documents that are not in
the repository (``spec §N``, a bare ``model.md §N``, ``interface.md``, ``environment.md``) and
of README sections that moved to docs/ are rewritten:

1. :data:`PHRASES`: exact phrases (one or more lines) that get a precise subsection or a
   rewording that keeps the line within 100 characters;
2. :data:`PATTERNS`: the general rules for whatever remains (the section number kept).

Both only ever match the old forms, never their output, so a second run changes nothing
(idempotent); rerun it after merging branches that add citations.  tests/test_docs.py checks
the result: no reference names a file outside the repository and every
``docs/model.md §N.M`` is a heading of docs/model.md.
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = {".git", ".venv", "venv", "results", "__pycache__", ".pytest_cache", "build", "dist",
             "out", "node_modules"}
SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".sh", ".cfg"}
NAMES = {"Makefile", "Snakefile"}
#: This tool and the test that checks its result spell the old forms on purpose.
SELF = {"tools/fix_refs.py", "tests/test_docs.py"}

#: Exact phrases -> their replacement (applied first, in order).
PHRASES = [
    # meso
    ("This is the sorted slip-onset construction of model.md §1 evaluated on the grid: it costs",
     "This is the sorted slip-onset construction (docs/model.md §1.6) on the grid: it costs"),
    ("The numerical friction test (NFT) campaign: levels x realizations (model.md §1).",
     "The numerical friction test (NFT) campaign: levels x realizations (docs/model.md §1.7)."),
    ("(environment.md: at 2 px the count is half Nayak's)",
     "(docs/surfaces.md: at 2 px the count is half Nayak's)"),
    ("Symbols (model.md §1): ``E, nu`` rubber modulus and Poisson's ratio,",
     "Symbols (docs/model.md §1.2): ``E, nu`` modulus and Poisson's ratio,"),
    ("stick/slip kernel of the multi-asperity model (model.md §1).",
     "stick/slip kernel of the multi-asperity model (docs/model.md §1.5)."),
    ("``cache=True`` entries do not collide (environment.md)",
     "``cache=True`` entries do not collide (docs/performance.md)"),
    ("For each asperity ``i`` (model.md §1), with",
     "For each asperity ``i`` (docs/model.md §1.5), with"),
    # fem
    ("Node-to-rigid-plane contact of the hemisphere's curved surface (spec §4).",
     "Node-to-rigid-plane contact of the hemisphere's curved surface (docs/model.md §4.4)."),
    ("Adaptive load stepping of the hemisphere-on-plate scene (spec §4): schedule, stepper,\n"
     "observers.",
     "Adaptive load stepping of the hemisphere-on-plate scene (docs/model.md §4.6):\n"
     "schedule, stepper, observers."),
    ("Model assembly of the hemisphere-on-plate scene (spec §4) and its displacement fields.",
     "Model assembly of the hemisphere-on-plate scene (docs/model.md §4.3), its displacement "
     "fields."),
    # fit
    ("Identification of the subloading-friction law from a numerical friction test (spec §3).",
     "Identification of the subloading-friction law from the NFT (docs/model.md §3)."),
    ("Identify the macro law of one form (spec §3, module docstring) from level-mean NFT data.",
     "Identify the macro law of one form (docs/model.md §3) from level-mean NFT data."),
    # friction
    ("Coulomb friction with elastic (penalty) stick: the verification baseline (spec §2).",
     "Coulomb friction with elastic (penalty) stick, the verification baseline "
     "(docs/model.md §2.7)."),
    ("Subloading-friction law (spec §2, rate dependence off): return mapping and consistent "
     "tangent.",
     "Subloading-friction law, rate dependence off: return mapping and tangent "
     "(docs/model.md §2.2)."),
    ("Parameters of the subloading-friction law (spec §2) and its pressure-dependence forms.",
     "Parameters of the subloading-friction law and its forms (docs/model.md §2.3)."),
    ("constant fn, monotone u: spec §2's closed form.",
     "constant fn, monotone u (docs/model.md §2.6)."),
    ("Macroscale friction laws (spec §2): subloading friction and Coulomb, vectorised and jitted.",
     "Macroscale friction laws (docs/model.md §2): subloading and Coulomb, vectorised and "
     "jitted."),
    ("Conventions (spec §2, shared by both scales)\n--------------------------------------------",
     "Conventions (docs/model.md §2.1, shared by both scales)\n"
     "-------------------------------------------------------"),
    ("friction stress on the rubber, x component (spec §2, ``ft``)",
     "friction stress on the rubber, x component (docs/model.md §2.1)"),
    # localization
    ("Symbols (model.md §1, §5): asperity ``i`` of a :class:`~meso_macro.localization.cells."
     "Placement`\nhas height ``z_i``, tip radius ``beta_i`` and FE weights ``N_ia`` on the nodes "
     "``a`` of its\ncontact face.",
     "Symbols (docs/model.md §1.5, §5.4-§5.6): asperity ``i`` of a\n"
     ":class:`~meso_macro.localization.cells.Placement` has height ``z_i``, tip radius ``beta_i`` "
     "and\nFE weights ``N_ia`` on the nodes ``a`` of its contact face."),
    ("(model.md §1; :func:`meso_macro.meso.normal.solve_d` for a shared ``beta``).",
     "(docs/model.md §1.4; :func:`meso_macro.meso.normal.solve_d` for a shared ``beta``)."),
    ("``mmc localize``: drive the mesoscale surface with FE contact-node histories (model.md §5).",
     "``mmc localize``: the mesoscale surface driven by FE contact-node histories "
     "(docs/model.md §5)."),
    # the artifact contract and the config keys
    ("HDF5 artifacts: the contract between stages (see ``interface.md``).",
     "HDF5 artifacts: the contract between stages (see ``docs/outputs.md``)."),
    ("no compression (it rarely pays\n    for float data, see environment.md).",
     "no compression (it rarely pays\n    for float data, see docs/performance.md)."),
    ("interface.md fixes these section and key names.",
     "docs/config.md (Fixed names) lists these section and key names."),
    ("fit.h5 carries interface.md's", "fit.h5 carries docs/outputs.md's"),
    # configs, tests, bench
    ("(model.md §1); everything else is from the paper's text.",
     "(docs/model.md §1.7); everything else is from the paper's text."),
    ('(README, "Measured surfaces"; here up to', "(docs/surfaces.md; here up to"),
    ('# A sweep (README "Sweeps"): ', "# A sweep (docs/sweeps.md): "),
    ("the closed forms of model.md §1.", "the closed forms of docs/model.md §1.2."),
    ('The incremental 2-D stick/slip kernel (model.md §1, "Tangential law").',
     "The incremental 2-D stick/slip kernel (docs/model.md §1.5)."),
    ("A small NFT artifact from spec §1's formulas (Greenwood–Williamson, exact path).",
     "A small NFT artifact from the formulas of docs/model.md §1.3 and §1.6."),
    ("continuum over the Gaussian heights (model.md §1, density eta)",
     "continuum of the Gaussian heights (docs/model.md §1.3, density eta)"),
    ("the exact path (model.md §1)", "the exact path (docs/model.md §1.6)"),
    ("``cos(π R/2) = exp(−π r u/2)``  (spec §2);", "``cos(π R/2) = exp(−π r u/2)``  (docs/model.md §2.6);"),
]

#: General rules for the citations no phrase caught (regex, replacement).
PATTERNS = [
    (re.compile(r"\bspec §(\d)"), r"docs/model.md §\1"),
    (re.compile(r"(?<![\w/.-])model\.md §"), "docs/model.md §"),
    (re.compile(r"(?<![\w/.-])interface\.md"), "docs/outputs.md"),
    (re.compile(r"(?<![\w/.-])environment\.md"), "docs/performance.md"),
    (re.compile(r"tools/readme_keys\.py"), "tools/docs_config.py"),
    (re.compile(r'README \("?Sweeps"?\)|README "Sweeps"'), "docs/sweeps.md"),
]


def text_files(root: Path = ROOT):
    """Relative paths (posix) of the text files the rules apply to."""
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames
                             if d not in SKIP_DIRS and not d.endswith(".egg-info"))
        for name in sorted(filenames):
            p = Path(dirpath) / name
            if p.suffix in SUFFIXES or name in NAMES:
                rel = p.relative_to(root).as_posix()
                if rel not in SELF:
                    yield rel


def rewrite(text: str) -> str:
    """``text`` with every old citation rewritten (phrases first, then the patterns)."""
    for old, new in PHRASES:
        text = text.replace(old, new)
    for rx, repl in PATTERNS:
        text = rx.sub(repl, text)
    return text


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    check = "--check" in args
    changed = []
    for rel in text_files():
        path = ROOT / rel
        text = path.read_text(encoding="utf-8")
        new = rewrite(text)
        if new != text:
            changed.append(rel)
            if not check:
                path.write_text(new, encoding="utf-8")
    for rel in changed:
        print(("would rewrite " if check else "rewrote ") + rel)
    return 1 if (check and changed) else 0


if __name__ == "__main__":
    sys.exit(main())
