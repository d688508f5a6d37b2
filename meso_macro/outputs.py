"""Declarative outputs: every dataset of every stage's artifact, in one table.

Each row names a dataset (its path inside the HDF5 artifact), its ``units`` attribute, its
shape in the symbols below and what it holds, plus the downstream stages that read it
(``required_by``) and, for a dataset written only under a config switch, that switch
(``when``).  The table is the contract the artifacts honour:

* a downstream stage refuses an upstream artifact that lacks a dataset it requires, before it
  runs (:func:`required` via :func:`meso_macro.artifacts.check_required`);
* ``docs/outputs.md`` is generated from it (:func:`outputs_markdown`; a test keeps it in sync);
* a test runs the quick scene and checks that each artifact holds exactly the datasets listed
  for its config, with these units.

The stage writers still call :func:`meso_macro.artifacts.put` themselves; the test above is
what keeps them and the table from drifting.

Shape symbols: ``L`` normal-stress levels, ``K`` realizations, ``M`` sliding points, ``T``
steps (FE steps; in ``loc.h5`` those used after ``localize.subsample``), ``n`` mesh nodes,
``m`` cells, ``c`` contact candidates, ``F`` stored displacement fields, ``I`` Newton
iterations of the whole run, ``n_top``/``n_sym`` nodes of the top face/symmetry plane, ``s``
the lattice side (``surface.n``), ``c'`` candidates that touch at some step.  ``{point}`` in
a name stands for each evaluation point of ``localize.points``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Output:
    """One dataset of a stage's artifact.

    Attributes
    ----------
    name : str
        Path inside the artifact (``{point}``: one per evaluation point).
    units : str
        Its ``units`` attribute (``"-"``: dimensionless or an index).
    shape : str
        In the module's shape symbols, e.g. ``"(L, K, M)"``; ``"()"`` for a scalar.
    doc : str
        What it holds.
    required_by : tuple of str
        Downstream stages that refuse the artifact without it.
    when : str
        Dotted config key (a flag or a count) that must be true / > 0 for the dataset to be
        written; ``""``: always written.
    """

    name: str
    units: str
    shape: str
    doc: str
    required_by: tuple[str, ...] = ()
    when: str = ""


@dataclass(frozen=True)
class Attribute:
    """A group attribute a downstream stage reads (``group`` ``""``: the root)."""

    group: str
    name: str
    units: str
    doc: str
    required_by: tuple[str, ...] = ()


def _o(name, units, shape, doc, required_by=(), when=""):
    return Output(name, units, shape, doc, tuple(required_by), when)


NFT = (
    _o("fn", "MPa", "(L,)", "normal stress levels", ["fit"]),
    _o("u", "mm", "(M,)", "sliding displacement of the flat along +x", ["fit"]),
    _o("ft", "MPa", "(L, K, M)", "friction stress (level, realization, u)"),
    _o("sr", "-", "(L, K, M)", "real contact ratio Sr = sum A_i / Aa"),
    _o("ft_mean", "MPa", "(L, M)", "realization mean of ft", ["fit"]),
    _o("ft_std", "MPa", "(L, M)", "realization standard deviation of ft (ddof 1)"),
    _o("mu_ss", "-", "(L, K)", "steady friction coefficient ft(u_max) / fn", ["fit"]),
    _o("kn", "MPa/mm", "(L, K)", "normal contact stiffness sum 2 E* a_i / Aa", ["fit"]),
    _o("kt", "MPa/mm", "(L, K)", "tangential contact stiffness sum 8 G* a_i / Aa", ["fit"]),
    _o("d", "mm", "(L, K)", "flat position above the mean plane of the heights"),
    _o("sr_mean", "-", "(L, M)", "realization mean of sr"),
    _o("sr_std", "-", "(L, M)", "realization standard deviation of sr (ddof 1)"),
    _o("mu_ss_mean", "-", "(L,)", "realization mean of mu_ss"),
    _o("mu_ss_std", "-", "(L,)", "realization standard deviation of mu_ss (ddof 1)"),
    _o("kn_mean", "MPa/mm", "(L,)", "realization mean of kn"),
    _o("kt_mean", "MPa/mm", "(L,)", "realization mean of kt"),
    _o("d_mean", "mm", "(L,)", "realization mean of d"),
    _o("n_contact", "-", "(L, K)", "asperities in contact"),
    _o("delta_max", "mm", "(L, K)", "compression of the highest asperity"),
    _o("seeds", "-", "(K, 2)", "(seed, realization) key of each realization"),
)

FIT = (
    _o("fn", "MPa", "(L,)", "normal-stress levels of the NFT"),
    _o("u", "mm", "(M,)", "sliding path of the NFT"),
    _o("ft_ss_meso", "MPa", "(L,)",
       "mean steady friction stress of the NFT (mean over the steady window)"),
    _o("ft_ss_macro", "MPa", "(L,)",
       "sliding stress of the macro law T(fn) = tau (1 - exp(-b fn))"),
    _o("ft_meso_ref", "MPa", "(M,)", "mean NFT curve at fn_ref"),
    _o("ft_macro_ref", "MPa", "(M,)", "macro law driven at fn_ref along u"),
    _o("rms", "MPa", "(L,)", "RMS of macro - meso curve along u, per level"),
    _o("ft_meso", "MPa", "(L, M)", "mean NFT curve per level"),
    _o("ft_macro", "MPa", "(L, M)", "macro law driven at each level along u"),
    _o("R_macro", "-", "(L, M)", "normal-sliding ratio of the macro law per level"),
    _o("ft_meso_std", "MPa", "(L, M)", "realization std of the NFT curves"),
    _o("mu_ss_meso", "-", "(L,)", "ft_ss_meso / fn"),
    _o("mu_ss_meso_std", "-", "(L,)", "realization std of the steady-window mean ft / fn"),
    _o("mu_ss_macro", "-", "(L,)", "T(fn) / fn"),
    _o("mu_ss_nft", "-", "(L,)", "realization mean of the NFT's mu_ss"),
    _o("rms_rel", "-", "(L,)", "rms / ft_ss_meso"),
    _o("kn", "MPa/mm", "(L,)", "realization mean NFT normal stiffness"),
    _o("kt", "MPa/mm", "(L,)", "realization mean NFT tangential stiffness"),
)

FEM = (
    _o("mesh/nodes", "mm", "(n, 3)", "undeformed node coordinates; pole at the origin, centre "
       "(0, 0, R), top face z = R, plate z = 0", ["localize"]),
    _o("mesh/cells", "-", "(m, 8)", "hexahedra, VTK ordering", ["localize"]),
    _o("mesh/contact_nodes", "-", "(c,)", "node numbers of the contact candidates",
       ["localize"]),
    _o("mesh/contact_area", "mm^2", "(c,)",
       "tributary area projected on the plate (half model: symmetry-plane nodes half)"),
    _o("mesh/top", "-", "(n_top,)", "nodes of the pressed top face"),
    _o("mesh/symmetry", "-", "(n_sym,)", "nodes on the symmetry plane y = 0"),
    _o("time", "s", "(T,)", "step times; pressing on [0, t_press], then sliding", ["localize"]),
    _o("press", "mm", "(T,)", "pressing displacement of the top face"),
    _o("plate_x", "mm", "(T,)", "plate position along +x", ["localize"]),
    _o("force", "N", "(T, 3)", "force of the plate on the whole hemisphere (half model: x and "
       "z doubled, y = 0); x friction, z normal"),
    _o("contact/fn", "MPa", "(T, c)", "normal stress at the candidates", ["localize"]),
    _o("contact/ft", "MPa", "(T, c, 2)", "friction stress on the rubber", ["localize"]),
    _o("contact/u", "mm", "(T, c, 2)", "tangential displacement of the plate relative to the "
       "node, X e_x - (u_x, u_y)", ["localize"]),
    _o("contact/R", "-", "(T, c)", "normal-sliding ratio (Coulomb: |ft|/(mu fn))"),
    _o("contact/p", "mm", "(T, c)", "penetration -(z + u_z)"),
    _o("contact/velocity", "mm/s", "(T, c, 2)",
       "sliding velocity du/dt (backward differences; 0 at step 0)"),
    _o("contact/n_stick", "-", "(T,)", "touching candidates that stick"),
    _o("contact/n_slip", "-", "(T,)", "touching candidates that slip"),
    _o("contact/n_contact", "-", "(T,)", "candidates with fn > 0"),
    _o("contact/area", "mm^2", "(T,)",
       "apparent contact area of the whole body (tributary areas of touching nodes)"),
    _o("newton/iterations", "-", "(T,)", "Newton corrections per step"),
    _o("newton/residual", "-", "(T,)", "final force residual relative to the contact reaction"),
    _o("newton/history", "-", "(I,)", "relative residuals of every iteration"),
    _o("newton/history_offsets", "-", "(T + 1,)", "step k: history[offsets[k]:offsets[k+1]]"),
    _o("newton/cutbacks", "-", "(T,)", "failed attempts before the step"),
    _o("newton/wall", "s", "(T,)", "wall time of the step"),
    _o("displacement", "mm", "(F, n, 3)", "nodal displacements at the steps displacement_steps",
       when="fem.field_every"),
    _o("displacement_steps", "-", "(F,)", "step numbers of the displacement fields",
       when="fem.field_every"),
)

LOCALIZE = (
    _o("time", "s", "(T,)", "FE step times used (every localize.subsample-th and the last)"),
    _o("points/{point}/time", "s", "(T,)", "the same step times"),
    _o("points/{point}/fn", "MPa", "(T,)", "FE normal stress at the point's node"),
    _o("points/{point}/u", "mm", "(T, 2)", "FE tangential displacement at the node"),
    _o("points/{point}/ft_meso", "MPa", "(T, 2)",
       "mesoscale friction stress of the asperities driven by fn(t), u(t)"),
    _o("points/{point}/ft_macro", "MPa", "(T, 2)", "the FE's own friction stress at the node"),
    _o("points/{point}/sr", "-", "(T,)", "real contact ratio of the driven surface"),
    _o("points/{point}/d", "mm", "(T,)", "flat position solving fn(d) = fn(t)"),
    _o("points/{point}/map_times", "s", "(3,)", "characteristic times A, B, C of the maps"),
    _o("points/{point}/map_steps", "-", "(3,)", "their step indices"),
    _o("points/{point}/maps", "-", "(3, s, s)",
       "A_i / (pi beta^2) = delta_i / beta on the s x s lattice at A, B, C"),
    _o("field/candidates", "-", "(c',)", "candidate indices of the nodes that touch",
       when="localize.all_nodes"),
    _o("field/nodes", "-", "(c',)", "their node numbers", when="localize.all_nodes"),
    _o("field/xy", "mm", "(c', 2)", "their undeformed positions", when="localize.all_nodes"),
    _o("field/sr", "-", "(T, c')", "real contact ratio at every touching node",
       when="localize.all_nodes"),
    _o("field/ft_meso", "MPa", "(T, c', 2)", "mesoscale friction stress at every touching node",
       when="localize.all_nodes"),
    _o("field/closure_history", "-", "(c',)", "loop-closure error over the history per node",
       when="localize.all_nodes"),
    _o("field/map_steps", "-", "(3,)", "step indices of the characteristic times",
       when="localize.all_nodes"),
)

#: Every stage's datasets, in the order of the loop.
OUTPUTS: dict[str, tuple[Output, ...]] = {"nft": NFT, "fit": FIT, "fem": FEM,
                                          "localize": LOCALIZE}

#: Group attributes downstream stages read (the fitted law: spec 2's parameters).
ATTRIBUTES: dict[str, tuple[Attribute, ...]] = {
    "fit": tuple(Attribute("params", k, u, d, ("fem",)) for k, u, d in (
        ("alpha_n", "MPa/mm", "normal contact stiffness alpha_n = kn(fn_ref)"),
        ("alpha_t", "MPa/mm", "tangential elastic stiffness"),
        ("r", "1/mm", "evolution rate of the normal-sliding ratio R"),
        ("b", "1/MPa", "pressure sensitivity of T(fn) = tau (1 - exp(-b fn))"),
        ("tau", "MPa", "shear strength of an asperity contact")))
        + (Attribute("params", "evolution", "-", "U(R): cot | log"),
           Attribute("params", "fn_ref", "MPa", "reference normal stress of the fit")),
    "localize": (Attribute("points/{point}", "closure", "-",
                           "loop-closure error in steady sliding (meso vs macro)"),
                 Attribute("points/{point}", "node", "-", "the FE node of the point"),
                 Attribute("points/{point}", "xy", "mm", "the requested position")),
}


def required(stage: str, reader: str) -> tuple[str, ...]:
    """Names of the datasets of ``stage``'s artifact that ``reader`` needs."""
    return tuple(o.name for o in OUTPUTS[stage] if reader in o.required_by)


def required_attributes(stage: str, reader: str) -> tuple[tuple[str, str], ...]:
    """``(group, attribute)`` of ``stage``'s artifact that ``reader`` needs."""
    return tuple((a.group, a.name) for a in ATTRIBUTES.get(stage, ()) if reader in a.required_by)


def _enabled(cfg: dict, key: str) -> bool:
    v = cfg
    for part in key.split("."):
        v = v[part]
    return bool(v) and not (isinstance(v, (int, float)) and v <= 0)


def expected(stage: str, cfg: dict, points=()) -> dict[str, str]:
    """``{dataset name: units}`` a ``stage`` artifact written with ``cfg`` holds.

    Parameters
    ----------
    stage : str
    cfg : dict
        The resolved config the artifact was written with.
    points : iterable of str
        Evaluation point names substituted for ``{point}`` (default: ``localize.points``).
    """
    points = list(points) or list(cfg.get("localize", {}).get("points", {}))
    out = {}
    for o in OUTPUTS[stage]:
        if o.when and not _enabled(cfg, o.when):
            continue
        names = [o.name.format(point=p) for p in points] if "{point}" in o.name else [o.name]
        out.update(dict.fromkeys(names, o.units))
    return out


def outputs_markdown() -> str:
    """The Markdown section listing every dataset of every stage (``docs/outputs.md``)."""
    lines = []
    for stage, rows in OUTPUTS.items():
        lines += [f"### `{stage}`", "", "| dataset | units | shape | read by | meaning |",
                  "|---|---|---|---|---|"]
        for o in rows:
            doc = o.doc + (f" (only when `{o.when}`)" if o.when else "")
            lines.append(f"| `{o.name}` | {o.units} | {o.shape} | "
                         f"{', '.join(o.required_by) or '-'} | {doc} |")
        attrs = ATTRIBUTES.get(stage, ())
        if attrs:
            lines += ["", "| attribute | units | read by | meaning |", "|---|---|---|---|"]
            for a in attrs:
                lines.append(f"| `/{a.group}` `{a.name}` | {a.units} | "
                             f"{', '.join(a.required_by) or '-'} | {a.doc} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(outputs_markdown(), end="")
