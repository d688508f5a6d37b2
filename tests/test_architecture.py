"""The package's structure, read from its source (ast): no import cycle, short functions.

* Imports: every ``import``/``from ... import`` inside ``meso_macro/`` (module level *and*
  inside functions: a lazy import that closes a cycle is still a cycle) is an edge of a
  directed graph between its modules; its strongly connected components (Tarjan) must all be
  single modules.
* Layers: no numerics package (meso, friction, fit, fem, localization) imports
  ``meso_macro.artifacts``, ``meso_macro.config`` or ``click`` (the stages read files and
  configs; the numerics take arrays and options).
* Modules: no module of ``meso_macro`` is longer than 500 lines, apart from those listed below
  with a reason (an entry that is no longer over fails too).
* Functions: no function or method is longer than 60 lines of code (from the first statement
  after its docstring to its last line: docstrings carry the algorithms and do not count) or
  takes more than 8 parameters (``self``/``cls`` and ``*args``/``**kwargs`` not counted).
  numba kernels (decorated with ``*jit``) are exempt; every other exception is listed below
  with its reason, and an entry that no longer needs to be there fails too (remove it).
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "meso_macro"

MAX_LINES, MAX_PARAMS = 60, 8

#: Today's exceptions to the function rules: "module:qualname" -> reason.
ALLOWED_LONG: dict[str, str] = {}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def _imports(name: str, path: Path, modules) -> set[str]:
    """The modules of ``meso_macro`` that module ``name`` imports (anywhere in its body)."""
    is_pkg = path.name == "__init__.py"
    out = set()

    def resolve(dotted):
        while dotted and dotted not in modules:
            dotted = dotted.rpartition(".")[0]
        return dotted or None

    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod
                       for a in node.names]
        else:
            continue
        out.update(t for t in map(resolve, targets) if t and t.startswith("meso_macro"))
    out.discard(name)          # `from . import x` naming a package's own attribute
    return out


def import_graph() -> dict[str, set[str]]:
    """``{module: modules it imports}`` over ``meso_macro``."""
    mods = _modules()
    return {m: _imports(m, p, mods) for m, p in mods.items()}


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of ``graph`` (iterative)."""
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        work = [(v, iter(sorted(graph.get(v, ()))))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        while work:
            u, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[u])
                if low[u] == index[u]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == u:
                            break
                    comps.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = counter[0]
                counter[0] += 1
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph.get(w, ())))))
            elif w in on:
                low[u] = min(low[u], index[w])

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return comps


def test_tarjan_finds_a_planted_cycle_and_nothing_in_a_tree():
    """The checker itself: a -> b -> c -> a is one component; a tree has none."""
    cyc = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert [c for c in strongly_connected(cyc) if len(c) > 1] == [["a", "b", "c"]]
    tree = {"a": {"b", "c"}, "b": {"d"}, "c": {"d"}, "d": set()}
    assert all(len(c) == 1 for c in strongly_connected(tree))


def test_the_import_graph_sees_lazy_and_relative_imports():
    """stages/fem.py imports fem/stepping.py inside a function, and stages/localize.py imports
    artifacts through ``from ..artifacts import``: both are edges."""
    g = import_graph()
    assert "meso_macro.fem.stepping" in g["meso_macro.stages.fem"]
    assert "meso_macro.artifacts" in g["meso_macro.stages.localize"]
    assert "meso_macro.fit.identify" in g["meso_macro.fit"]


def test_there_is_no_import_cycle_in_meso_macro():
    """Every strongly connected component of the import graph is one module, lazy imports
    inside functions included."""
    g = import_graph()
    cycles = [c for c in strongly_connected(g) if len(c) > 1]
    assert cycles == [], f"import cycles: {cycles}"


def _functions(tree, module):
    """``(qualname, node)`` of every function and method in ``tree`` (nested included)."""
    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                q = f"{prefix}{child.name}"
                yield q, child
                yield from walk(child, f"{q}.<locals>.")
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}{child.name}.")
            else:
                yield from walk(child, prefix)
    yield from walk(tree, "")


def function_sizes(node) -> tuple[int, int]:
    """(lines of code after the docstring, parameters without self/cls/*args/**kwargs)."""
    body = node.body
    first = body[0]
    if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
            and isinstance(first.value.value, str)):
        first = body[1] if len(body) > 1 else first
    a = node.args
    params = [x for x in a.posonlyargs + a.args + a.kwonlyargs if x.arg not in ("self", "cls")]
    return node.end_lineno - first.lineno + 1, len(params)


def _is_numba(node) -> bool:
    return any("jit" in ast.unparse(d) for d in node.decorator_list)


def oversized() -> dict[str, tuple[int, int]]:
    """``"module:qualname" -> (lines, params)`` of every function over a rule."""
    out = {}
    for mod, path in _modules().items():
        for q, node in _functions(ast.parse(path.read_text()), mod):
            lines, params = function_sizes(node)
            if (lines > MAX_LINES or params > MAX_PARAMS) and not _is_numba(node):
                out[f"{mod}:{q}"] = (lines, params)
    return out


def test_the_size_check_counts_code_lines_and_parameters():
    """A docstring does not count; self does not count; a 9-parameter def does."""
    src = ('class C:\n    def m(self, a, b):\n        """Doc.\n\n        more\n        """\n'
           '        x = 1\n        return x\n\ndef f(a, b, c, d, e, f, g, h, i, *r, **k):\n'
           '    pass\n')
    fns = dict(_functions(ast.parse(src), "m"))
    assert function_sizes(fns["C.m"]) == (2, 2)
    assert function_sizes(fns["f"]) == (1, 9)


def test_functions_are_at_most_60_lines_and_8_parameters_or_listed_with_a_reason():
    """Every function of meso_macro over 60 code lines or 8 parameters is a numba kernel or
    listed in ALLOWED_LONG; every listed one is still over (else remove it from the list)."""
    over = oversized()
    unlisted = {k: v for k, v in over.items() if k not in ALLOWED_LONG}
    assert unlisted == {}, f"(lines, params) over {MAX_LINES}/{MAX_PARAMS}: {unlisted}"
    stale = sorted(set(ALLOWED_LONG) - set(over))
    assert stale == [], f"no longer over the limits, remove from ALLOWED_LONG: {stale}"


#: The numerics packages and what they must not import.
NUMERICS = ("meso", "friction", "fit", "fem", "localization")
FORBIDDEN = ("meso_macro.artifacts", "meso_macro.config", "click")
MAX_MODULE_LINES = 500
#: Modules over MAX_MODULE_LINES: "module" -> reason.
ALLOWED_LONG_MODULES: dict[str, str] = {}
#: Imports of FORBIDDEN by numerics modules: "module -> import" -> reason.
ALLOWED_NUMERICS_IMPORTS: dict[str, str] = {}


def _top_imports(path: Path) -> set[str]:
    """Absolute top-level names imported by a module (``import click``, ``from click ...``)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


def forbidden_imports() -> set[str]:
    """``"module -> import"`` for every import of FORBIDDEN by a numerics module."""
    g, mods = import_graph(), _modules()
    out = set()
    for m in g:
        if m.split(".")[1:2] and m.split(".")[1] in NUMERICS:
            hits = {t for t in g[m] if any(t == f or t.startswith(f + ".") for f in FORBIDDEN)}
            hits |= {"click"} & _top_imports(mods[m])
            out |= {f"{m} -> {'meso_macro.config' if t.startswith('meso_macro.config.') else t}"
                    for t in hits}
    return out


def test_the_layer_check_sees_a_package_import_inside_a_function(tmp_path):
    """The checker itself: ``from ..config import x`` inside a function of a fit module and
    ``import click`` at the top are both found (config's modules count as config)."""
    src = "import click\n\ndef f():\n    from ..config.check import check_value\n"
    p = tmp_path / "m.py"
    p.write_text(src)
    assert "click" in _top_imports(p)
    mods = {"meso_macro.fit.m": p, "meso_macro.config.check": p}
    assert _imports("meso_macro.fit.m", p, mods) == {"meso_macro.config.check"}


def test_numerics_packages_import_no_artifacts_config_or_click():
    """No module of meso, friction, fit, fem or localization imports meso_macro.artifacts,
    meso_macro.config (or any of its modules) or click, lazily or not, apart from the
    listed exceptions; a listed exception that is gone fails too."""
    found = forbidden_imports()
    unlisted = sorted(found - set(ALLOWED_NUMERICS_IMPORTS))
    assert unlisted == [], f"numerics importing {FORBIDDEN}: {unlisted}"
    stale = sorted(set(ALLOWED_NUMERICS_IMPORTS) - found)
    assert stale == [], f"no longer imported, remove from ALLOWED_NUMERICS_IMPORTS: {stale}"


def test_modules_are_at_most_500_lines_or_listed_with_a_reason():
    """Every module of meso_macro has at most 500 lines or is listed in ALLOWED_LONG_MODULES;
    every listed one is still over (else remove it from the list)."""
    sizes = {m: len(p.read_text().splitlines()) for m, p in _modules().items()}
    over = {m: n for m, n in sizes.items() if n > MAX_MODULE_LINES}
    unlisted = {m: n for m, n in over.items() if m not in ALLOWED_LONG_MODULES}
    assert unlisted == {}, f"modules over {MAX_MODULE_LINES} lines: {unlisted}"
    stale = sorted(set(ALLOWED_LONG_MODULES) - set(over))
    assert stale == [], f"no longer over {MAX_MODULE_LINES} lines, remove: {stale}"


# ---------------------------------------------------------------- fem's declared layering
def fem_layers() -> tuple[tuple[str, ...], ...]:
    """``LAYERS`` of ``meso_macro/fem/__init__.py`` (read with ast, nothing imported)."""
    tree = ast.parse((PKG / "fem" / "__init__.py").read_text())
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and getattr(node.targets[0], "id", None) == "LAYERS"):
            return ast.literal_eval(node.value)
    raise AssertionError("meso_macro/fem/__init__.py defines no LAYERS")


def layer_violations(graph, layers, package="meso_macro.fem") -> list[str]:
    """``"a -> b"`` for every import of a module ``b`` of ``package`` by a module ``a`` of
    it whose layer comes before ``b``'s (an upward import)."""
    level = {f"{package}.{m}": i for i, layer in enumerate(layers) for m in layer}
    return sorted(f"{a} -> {b}" for a, deps in graph.items() if a in level
                  for b in deps if b in level and level[b] > level[a])


def test_the_layering_check_finds_a_planted_upward_import():
    """The checker itself: with layers (low), (high), an import of high by low is reported,
    one of low by high and one within a layer are not."""
    graph = {"p.low": {"p.high", "p.peer"}, "p.high": {"p.low"}, "p.peer": {"p.low"}}
    assert layer_violations(graph, (("low", "peer"), ("high",)), "p") == ["p.low -> p.high"]


def test_fem_modules_import_only_from_their_own_or_lower_layers():
    """Every module of meso_macro/fem is in the layer list of fem/__init__.py (``LAYERS``,
    lowest first) and imports fem modules of its own layer or lower ones only (lazy imports
    inside functions included); the list names no module that does not exist."""
    layers = fem_layers()
    listed = {m for layer in layers for m in layer}
    present = {p.stem for p in (PKG / "fem").glob("*.py") if p.stem != "__init__"}
    assert sorted(present - listed) == [], "fem modules missing from LAYERS"
    assert sorted(listed - present) == [], "LAYERS names modules that do not exist"
    assert layer_violations(import_graph(), layers) == []


# ---------------------------------------------------------------- no module state set from outside
#: The packages whose module globals no caller may set (their tuning is a frozen options
#: dataclass passed in: meso_macro.fem.options, meso_macro.meso.bem.options).
STATELESS = ("meso_macro.meso", "meso_macro.fem")
#: Folders of the repository whose code is searched for such assignments.
SEARCHED = ("meso_macro", "tests", "bench")
#: Allowed assignments "file:line mod.NAME" -> reason (none in meso/ and fem/).
ALLOWED_MODULE_ASSIGNMENTS: dict[str, str] = {}


def _is_constant_name(name: str) -> bool:
    """An UPPERCASE module global (``MAX_ITER``, ``_CHUNK``)."""
    core = name.lstrip("_")
    return bool(core) and core[0].isalpha() and core.upper() == core


def _module_aliases(tree, module: str | None, is_pkg: bool, modules) -> dict[str, str]:
    """``{local name: dotted module}`` of the imports in ``tree`` that bind a module of
    ``meso_macro`` (``import a.b as m``, ``from a import b`` with ``a.b`` a module, relative
    imports resolved against ``module``); ``import a.b`` binds ``a``."""
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                out[a.asname] = a.name if a.asname else None
                if not a.asname:
                    out[a.name.split(".")[0]] = a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level and module:
                parts = module.split(".")
                parts = parts[:len(parts) - node.level + (1 if is_pkg else 0)]
                base = ".".join(parts + ([node.module] if node.module else []))
            for a in node.names:
                if f"{base}.{a.name}" in modules:
                    out[a.asname or a.name] = f"{base}.{a.name}"
    return {k: v for k, v in out.items() if k and v and v.split(".")[0] == "meso_macro"}


def _dotted(node, aliases) -> str | None:
    """The dotted module an expression names (``bem.tresca`` -> ``meso_macro.meso.bem.tresca``),
    else None."""
    if isinstance(node, ast.Name):
        return aliases.get(node.id)
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value, aliases)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _stateless(dotted: str | None, modules) -> bool:
    return (dotted is not None and dotted in modules
            and any(dotted == p or dotted.startswith(p + ".") for p in STATELESS))


def module_assignments(source: str, module: str | None = None, is_pkg: bool = False,
                       modules=None) -> list[tuple[int, str]]:
    """``(line, "module.NAME")`` for every assignment, in ``source``, to an UPPERCASE global of
    a module of meso_macro.meso or meso_macro.fem: ``mod.NAME = ...`` (also augmented, annotated
    and inside tuples), ``setattr(mod, "NAME", ...)``, ``monkeypatch.setattr(mod, "NAME", ...)``
    and ``monkeypatch.setattr("meso_macro.fem.x.NAME", ...)``; ``module`` names the source's
    own module for its relative imports."""
    modules = set(_modules()) if modules is None else modules
    tree = ast.parse(source)
    aliases = _module_aliases(tree, module, is_pkg, modules)
    found = []

    def target(t, line):
        if isinstance(t, (ast.Tuple, ast.List)):
            for e in t.elts:
                target(e, line)
        elif isinstance(t, ast.Starred):
            target(t.value, line)
        elif isinstance(t, ast.Attribute) and _is_constant_name(t.attr):
            mod = _dotted(t.value, aliases)
            if _stateless(mod, modules):
                found.append((line, f"{mod}.{t.attr}"))

    for node in ast.walk(tree):
        if isinstance(node, ast.Assign):
            for t in node.targets:
                target(t, node.lineno)
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            target(node.target, node.lineno)
        elif isinstance(node, ast.Call) and node.args:
            f = node.func
            name = f.id if isinstance(f, ast.Name) else getattr(f, "attr", None)
            if name != "setattr":
                continue
            first = node.args[0]
            if isinstance(first, ast.Constant) and isinstance(first.value, str):
                mod, _, attr = first.value.rpartition(".")
            elif len(node.args) > 1 and isinstance(node.args[1], ast.Constant) \
                    and isinstance(node.args[1].value, str):
                mod, attr = _dotted(first, aliases), node.args[1].value
            else:
                continue
            if _is_constant_name(attr) and _stateless(mod, modules):
                found.append((node.lineno, f"{mod}.{attr}"))
    return sorted(found)


def test_the_module_state_check_finds_every_planted_form():
    """The checker itself: on a planted source, ``tresca.MAX_ITER = 1``, a tuple target, an
    augmented one, ``setattr``, ``monkeypatch.setattr`` with a module and with a dotted
    string, and a relative import are each found once; a lowercase name (a function
    patched), a module outside meso/fem and a local variable are not."""
    mods = {"meso_macro.meso.bem.tresca", "meso_macro.fem.linalg", "meso_macro.stages.fem",
            "meso_macro.meso.bem.face", "meso_macro.meso.bem"}
    src = ("import meso_macro.fem.linalg as la\n"
           "from meso_macro.meso.bem import tresca\n"
           "from meso_macro.stages import fem\n"
           "from . import face\n"
           "tresca.MAX_ITER = 1\n"
           "old, tresca.DEFER = 1, 2\n"
           "la.SPLU_WARN_DOFS += 1\n"
           "setattr(tresca, 'INNER', 0.5)\n"
           "def t(monkeypatch):\n"
           "    monkeypatch.setattr(la, 'SPLU_WARN_DOFS', 10)\n"
           "    monkeypatch.setattr('meso_macro.fem.linalg.SPLU_WARN_DOFS', 10)\n"
           "    monkeypatch.setattr(tresca, '_cg', None)\n"
           "    face._CHUNK = 5\n"
           "    fem.MAX = 3\n"
           "    MAX_ITER = 2\n")
    found = module_assignments(src, "meso_macro.meso.bem.normal", False, mods)
    assert found == [(5, "meso_macro.meso.bem.tresca.MAX_ITER"),
                     (6, "meso_macro.meso.bem.tresca.DEFER"),
                     (7, "meso_macro.fem.linalg.SPLU_WARN_DOFS"),
                     (8, "meso_macro.meso.bem.tresca.INNER"),
                     (10, "meso_macro.fem.linalg.SPLU_WARN_DOFS"),
                     (11, "meso_macro.fem.linalg.SPLU_WARN_DOFS"),
                     (13, "meso_macro.meso.bem.face._CHUNK")]


def test_no_code_sets_a_module_global_of_meso_or_fem():
    """No file of meso_macro/, tests/ or bench/ assigns an UPPERCASE global of a module of
    meso_macro.meso or meso_macro.fem (``mod.NAME = ...``, ``setattr``,
    ``monkeypatch.setattr``): solver tuning is a frozen options dataclass passed in
    (docs/model.md §6.2, §6.3), never module state a caller changes.  Allowed: none."""
    root, modules = PKG.parent, set(_modules())
    found = []
    for folder in SEARCHED:
        for path in sorted((root / folder).rglob("*.py")):
            rel = path.relative_to(root)
            own = _module_name(path) if folder == "meso_macro" else None
            for line, name in module_assignments(path.read_text(), own,
                                                 path.name == "__init__.py", modules):
                found.append(f"{rel}:{line} {name}")
    unlisted = [f for f in found if f not in ALLOWED_MODULE_ASSIGNMENTS]
    assert unlisted == [], f"module globals of meso/fem set from outside: {unlisted}"
