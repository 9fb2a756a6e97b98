"""The package's import structure, checked from the source (ast, nothing is imported).

Rules, each failure naming file, line and rule:

* ``cycle`` — no import cycle among ``splatview.algorithms`` modules (module-level imports);
* ``family-order`` — a technique family imports only ``core``, ``io`` and the families before it in
  :data:`FAMILY_ORDER`, never a sibling after it, nor the ``splatview.algorithms`` package root;
* ``function-import`` — no import inside a function between library modules (``algorithms/``,
  ``assets/``); optional third-party imports inside functions are fine;
* ``library-imports-app`` — ``algorithms/`` imports nothing of the app, the assets, the shaders or the
  facade; ``assets/`` nothing of the app;
* ``top-level-name`` — nothing imports ``app``, ``algorithms``, ``shaders``, ``assets`` or ``facade`` as
  top-level packages: they install as ``splatview.*``.
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: source folder -> the package it installs as (pyproject's package-dir)
ROOTS = {"facade": "splatview", "algorithms": "splatview.algorithms", "app": "splatview.app",
         "assets": "splatview.assets", "shaders": "splatview.shaders"}
#: technique families of splatview.algorithms, lowest first: a family may import the ones before it
FAMILY_ORDER = ("core", "io", "points", "extract", "triangulate", "reconstruct", "mesh", "skeleton")
LIBRARY = ("splatview.algorithms", "splatview.assets")
TOP_LEVEL_NAMES = {"app", "algorithms", "shaders", "assets", "facade"}


@dataclass(frozen=True)
class Import:
    file: str          # path relative to the repository
    line: int
    importer: str      # dotted module name
    target: str        # dotted module name as written (resolved for relative imports)
    in_function: bool


def _module_name(rel: Path, package: str) -> str:
    parts = list(rel.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([package, *parts])


def collect(repo: Path, roots: dict[str, str] = ROOTS) -> tuple[dict[str, str], list[Import]]:
    """Modules (dotted name -> file) and every import statement of the source folders ``roots``."""
    files: dict[str, Path] = {}
    for folder, package in roots.items():
        base = repo / folder
        for f in sorted(base.rglob("*.py")):
            files[_module_name(f.relative_to(base), package)] = f
    imports: list[Import] = []
    for mod, f in files.items():
        rel = str(f.relative_to(repo))
        is_pkg = f.name == "__init__.py"
        tree = ast.parse(f.read_text(encoding="utf-8"), filename=rel)
        for node, in_fn in _walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    imports.append(Import(rel, node.lineno, mod, a.name, in_fn))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    pkg = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    pkg = pkg[:len(pkg) - (node.level - 1)]
                    base_mod = ".".join(pkg + ([node.module] if node.module else []))
                else:
                    base_mod = node.module or ""
                for a in node.names:
                    sub = f"{base_mod}.{a.name}"
                    target = sub if sub in files else base_mod
                    imports.append(Import(rel, node.lineno, mod, target, in_fn))
    unique = list(dict.fromkeys(imports))              # ``from x import a, b``: one import of x
    return {m: str(f.relative_to(repo)) for m, f in files.items()}, unique


def _walk(tree: ast.AST):
    """(node, inside a function) for every node."""
    stack = [(tree, False)]
    while stack:
        node, in_fn = stack.pop()
        yield node, in_fn
        inner = in_fn or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        stack.extend((c, inner) for c in ast.iter_child_nodes(node))


def _family(mod: str) -> str | None:
    """The family of a splatview.algorithms module (None for the package root)."""
    parts = mod.split(".")
    return parts[2] if len(parts) > 2 and parts[:2] == ["splatview", "algorithms"] else None


def _under(mod: str, package: str) -> bool:
    return mod == package or mod.startswith(package + ".")


def check_cycles(modules: dict[str, str], imports: list[Import]) -> list[str]:
    """One message per import cycle among splatview.algorithms modules (module-level imports)."""
    graph: dict[str, list[Import]] = {}
    for imp in imports:
        if (not imp.in_function and _under(imp.importer, "splatview.algorithms")
                and _under(imp.target, "splatview.algorithms") and imp.target in modules
                and imp.target != imp.importer):
            graph.setdefault(imp.importer, []).append(imp)
    out, seen_cycles = [], set()
    state: dict[str, int] = {}            # 1: on the DFS path, 2: done
    path: list[Import] = []

    def dfs(m: str) -> None:
        state[m] = 1
        for imp in graph.get(m, []):
            t = imp.target
            if state.get(t) == 1:
                start = next(i for i, e in enumerate(path) if e.importer == t) if t != m else len(path)
                cyc = path[start:] + [imp]
                key = frozenset(e.importer for e in cyc)
                if key not in seen_cycles:
                    seen_cycles.add(key)
                    chain = " -> ".join(f"{e.importer} ({e.file}:{e.line})" for e in cyc) + f" -> {t}"
                    out.append(f"{imp.file}:{imp.line}: [cycle] import cycle among algorithms modules: {chain}")
            elif state.get(t) is None:
                path.append(imp)
                dfs(t)
                path.pop()
        state[m] = 2

    for m in sorted(graph):
        if state.get(m) is None:
            dfs(m)
    return out


def check_family_order(imports: list[Import], order: tuple[str, ...] = FAMILY_ORDER) -> list[str]:
    out = []
    for imp in imports:
        if not _under(imp.importer, "splatview.algorithms") or not _under(imp.target, "splatview.algorithms"):
            continue
        src, dst = _family(imp.importer), _family(imp.target)
        if src is None:
            continue                      # the package root gathers the public names of every family
        where = f"{imp.file}:{imp.line}: [family-order]"
        if src not in order:
            out.append(f"{where} family {src!r} is not declared in FAMILY_ORDER {order}")
        elif dst is None:
            out.append(f"{where} {imp.importer} imports the splatview.algorithms package root (which imports "
                       f"every family); import from {order[0]} or the family instead")
        elif dst not in order:
            out.append(f"{where} {imp.importer} imports {imp.target}, of undeclared family {dst!r}")
        elif order.index(dst) > order.index(src):
            out.append(f"{where} family {src!r} imports {imp.target} of family {dst!r}, which comes after it in "
                       f"{order}; a family imports only core, io and the families before it")
    return out


def check_function_imports(imports: list[Import]) -> list[str]:
    return [f"{imp.file}:{imp.line}: [function-import] {imp.importer} imports {imp.target} inside a function; "
            "imports between library modules belong at module level"
            for imp in imports
            if imp.in_function and any(_under(imp.importer, p) for p in LIBRARY) and _under(imp.target, "splatview")]


def check_library_imports(imports: list[Import]) -> list[str]:
    out = []
    for imp in imports:
        if _under(imp.importer, "splatview.algorithms"):
            bad = not _under(imp.target, "splatview.algorithms") and _under(imp.target, "splatview")
            what = "algorithms imports only splatview.algorithms (no app, assets, shaders or facade)"
        elif _under(imp.importer, "splatview.assets"):
            bad = _under(imp.target, "splatview.app")
            what = "assets never imports the app"
        else:
            continue
        if bad:
            out.append(f"{imp.file}:{imp.line}: [library-imports-app] {imp.importer} imports {imp.target}: {what}")
    return out


def check_top_level_names(imports: list[Import]) -> list[str]:
    return [f"{imp.file}:{imp.line}: [top-level-name] {imp.importer} imports {imp.target!r}; the folders install "
            f"as splatview.{imp.target.split('.')[0]}"
            for imp in imports if imp.target.split(".")[0] in TOP_LEVEL_NAMES]


@pytest.fixture(scope="module")
def project():
    return collect(REPO)


def _report(msgs: list[str]) -> str:
    def key(m: str):
        file, line, _ = m.split(":", 2)
        return file, int(line)
    return "\n".join(sorted(msgs, key=key))


def test_sources_are_found(project):
    modules, imports = project
    for m in ("splatview", "splatview.algorithms.core.datasets", "splatview.algorithms.extract.cutting",
              "splatview.app.cli", "splatview.assets.surfaces", "splatview.shaders"):
        assert m in modules
    assert len(imports) > 200


def test_no_cycle_among_algorithms_modules(project):
    msgs = check_cycles(*project)
    assert not msgs, _report(msgs)


def test_families_import_only_core_io_and_lower_families(project):
    msgs = check_family_order(project[1])
    assert not msgs, _report(msgs)


def test_every_family_folder_is_declared():
    folders = sorted(p.parent.name for p in (REPO / "algorithms").glob("*/__init__.py"))
    assert folders and set(folders) <= set(FAMILY_ORDER), folders


def test_no_import_inside_a_function_between_library_modules(project):
    msgs = check_function_imports(project[1])
    assert not msgs, _report(msgs)


def test_library_never_imports_the_app(project):
    msgs = check_library_imports(project[1])
    assert not msgs, _report(msgs)


def test_no_import_of_top_level_folder_names(project):
    msgs = check_top_level_names(project[1])
    assert not msgs, _report(msgs)


# ----------------------------------------------------------------------------- the checks catch what they should

def _tree(tmp_path: Path, files: dict[str, str]) -> tuple[dict[str, str], list[Import]]:
    for rel, text in files.items():
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    for folder in ROOTS:
        (tmp_path / folder).mkdir(exist_ok=True)
    return collect(tmp_path)


_BASE = {"algorithms/__init__.py": "", "algorithms/core/__init__.py": "", "algorithms/core/a.py": "",
         "algorithms/extract/__init__.py": "", "algorithms/points/__init__.py": ""}


def test_checks_flag_a_cycle(tmp_path):
    proj = _tree(tmp_path, {**_BASE, "algorithms/extract/x.py": "from .y import f\n",
                            "algorithms/extract/y.py": "import numpy\nfrom . import x\n"})
    msgs = check_cycles(*proj)
    assert len(msgs) == 1 and "[cycle]" in msgs[0] and "algorithms/extract/y.py:2" in msgs[0], msgs
    # the same pair with one import inside a function is no module-level cycle
    proj = _tree(tmp_path, {**_BASE, "algorithms/extract/y.py": "def g():\n    from . import x\n"})
    assert check_cycles(*proj) == []


def test_checks_flag_a_sideways_family_import(tmp_path):
    proj = _tree(tmp_path, {**_BASE, "algorithms/points/p.py": "from ..extract import x\n",
                            "algorithms/extract/x.py": "from ..points import p\nfrom ..core.a import f\n",
                            "algorithms/core/b.py": "import splatview.algorithms\n"})
    msgs = check_family_order(proj[1])
    assert len(msgs) == 2, msgs
    assert msgs[0].startswith("algorithms/core/b.py:1: [family-order]") and "package root" in msgs[0]
    assert msgs[1].startswith("algorithms/points/p.py:1: [family-order]") and "'points' imports" in msgs[1]


def test_checks_flag_an_import_inside_a_function(tmp_path):
    proj = _tree(tmp_path, {**_BASE, "algorithms/extract/x.py":
                            "def f():\n    import scipy\n    from ..core import a\n    return a\n",
                            "assets/g.py": "def f():\n    from splatview.algorithms.core import a\n"})
    msgs = check_function_imports(proj[1])
    assert [m.split(" [")[0] for m in msgs] == ["algorithms/extract/x.py:3:", "assets/g.py:2:"], msgs


def test_checks_flag_library_imports_of_the_app_and_top_level_names(tmp_path):
    proj = _tree(tmp_path, {**_BASE, "algorithms/core/c.py": "def f():\n    import splatview.app.cli\n",
                            "assets/d.py": "from splatview.app import jobs\nfrom splatview.algorithms.core import a\n",
                            "app/e.py": "import algorithms.core\nfrom splatview.algorithms.core import a\n"})
    msgs = check_library_imports(proj[1])
    assert [m.split(" [")[0] for m in msgs] == ["algorithms/core/c.py:2:", "assets/d.py:1:"], msgs
    msgs = check_top_level_names(proj[1])
    assert len(msgs) == 1 and msgs[0].startswith("app/e.py:1: [top-level-name]"), msgs


# ----------------------------------------------------------------------------- public functions are documented

#: folders and files whose public functions carry numpydoc Parameters / Returns sections and return annotations
DOCUMENTED = ("algorithms", "app", "assets", "shaders/__init__.py", "facade")   # a new family is covered
UNDOCUMENTED_FILES = ("algorithms/core/datasets.py",)     # the data model documents its classes itself
PROPERTIES = ("property", "cached_property")


def check_docs(repo: Path) -> list[str]:
    """Public functions and methods (no leading underscore, in ``__all__`` when the module has one) of
    :data:`DOCUMENTED` without a ``Parameters`` or ``Returns`` section or a return annotation; a property
    needs a docstring (its type and shape) and a return annotation. Private modules (``_name.py``) are
    skipped, package ``__init__.py`` files are not."""
    out = []
    for entry in DOCUMENTED:
        path = repo / entry
        for f in [path] if path.is_file() else sorted(path.rglob("*.py")):
            rel = f.relative_to(repo).as_posix()
            if rel in UNDOCUMENTED_FILES or (f.name.startswith("_") and f.name != "__init__.py"):
                continue
            tree = ast.parse(f.read_text(encoding="utf-8"))
            public = None
            for node in tree.body:
                if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
                    public = {ast.literal_eval(e) for e in node.value.elts}
            for node, owner in _public_defs(tree):
                name = node.name if owner is None else f"{owner}.{node.name}"
                if public is not None and (owner or node.name) not in public:
                    continue
                doc = ast.get_docstring(node) or ""
                decorators = {getattr(d, "id", None) or getattr(d, "attr", None) for d in node.decorator_list}
                if decorators & {"setter", "deleter"}:
                    continue                                                 # the getter documents it
                if decorators & set(PROPERTIES):
                    missing = [] if doc.strip() else ["a docstring"]
                    if node.returns is None:
                        missing.append("return annotation")
                    if missing:
                        out.append(f"{rel}:{node.lineno}: [docs] property {name} lacks {', '.join(missing)}")
                    continue
                missing = [s for s in ("Parameters", "Returns") if f"{s}\n---" not in doc]
                args = node.args.args + node.args.kwonlyargs + node.args.posonlyargs
                if not [a for a in args if a.arg not in ("self", "cls")] and not node.args.vararg:
                    missing = [s for s in missing if s != "Parameters"]      # nothing to describe
                if isinstance(node.returns, ast.Constant) and node.returns.value is None:
                    missing = [s for s in missing if s != "Returns"]         # annotated ``-> None``
                if node.returns is None:
                    missing.append("return annotation")
                if missing:
                    out.append(f"{rel}:{node.lineno}: [docs] {name} lacks {', '.join(missing)}")
    return out


def _public_defs(tree: ast.Module):
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            yield node, None
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for m in node.body:
                if isinstance(m, ast.FunctionDef) and not m.name.startswith("_"):
                    yield m, node.name


def test_public_functions_have_numpydoc_sections_and_return_annotations():
    msgs = check_docs(REPO)
    assert not msgs, _report(msgs)


_DOCUMENTED_F = '''def f(x) -> int:
    """One.

    Parameters
    ----------
    x : int

    Returns
    -------
    int
    """
'''


def test_docs_check_flags_missing_sections_annotations_and_property_docstrings(tmp_path):
    files = {"app/scene.py": _DOCUMENTED_F + "def g(x):\n    \"\"\"No sections.\"\"\"\n",
             "app/gpu/p.py": ("class C:\n    @property\n    def size(self) -> int:\n        return 1\n\n"
                              "    @property\n    def n(self) -> int:\n        \"\"\"int: count.\"\"\"\n\n"
                              "    @n.setter\n    def n(self, v):\n        pass\n\n"
                              "    def release(self) -> None:\n        \"\"\"Free it.\"\"\"\n"),
             "shaders/__init__.py": "def load(name: str):\n    \"\"\"Text.\"\"\"\n",
             "app/commands/_common.py": "def helper(x):\n    pass\n",
             "scripts/tool.py": "def run(x):\n    pass\n"}
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    msgs = check_docs(tmp_path)
    assert msgs == ["app/gpu/p.py:3: [docs] property C.size lacks a docstring",
                    "app/scene.py:12: [docs] g lacks Parameters, Returns, return annotation",
                    "shaders/__init__.py:1: [docs] load lacks Parameters, Returns, return annotation"], msgs
