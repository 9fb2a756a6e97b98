"""The viewer's state lives in one model: no module of app/viewer keeps mutable state at module level, the
panels stay small drawing functions, the viewer's modules import each other without a cycle (read from the
source with ast), and the model (AppState) works without a window."""
from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from splatview.algorithms.core.datasets import PointCloud

VIEWER = Path(__file__).resolve().parents[2] / "app" / "viewer"
PACKAGE = "splatview.app.viewer"
MAX_PANEL_FUNCTION_LINES = 60
IMMUTABLE_CALLS = {"tuple", "frozenset", "MappingProxyType", "TypeVar", "namedtuple", "NamedTuple"}


def _sources() -> dict[str, Path]:
    """Module name -> file for every module of app/viewer (packages by their __init__)."""
    out = {}
    for f in sorted(VIEWER.rglob("*.py")):
        parts = list(f.relative_to(VIEWER).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join([PACKAGE, *parts])] = f
    return out


# ----------------------------------------------------------------------------- module-level state

def _mutable(value: ast.expr) -> bool:
    if isinstance(value, (ast.List, ast.Dict, ast.Set, ast.ListComp, ast.DictComp, ast.SetComp)):
        return True
    if isinstance(value, ast.Call):
        f = value.func
        name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
        return name not in IMMUTABLE_CALLS      # an instance (a dataclass, dict(), a widget) or a call's result
    return False


def _is_dataclass(node: ast.ClassDef) -> bool:
    return any("dataclass" in ast.unparse(d) for d in node.decorator_list)


def module_state(source: str) -> list[str]:
    """Module-level names bound to mutable objects (containers, instances, call results), mutable class
    attributes of plain classes, and ``global`` statements: what a module could keep state in."""
    found = []
    for node in ast.parse(source).body:
        targets, value = [], None
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        names = [t.id for t in targets if isinstance(t, ast.Name) and not t.id.startswith("__")]
        if names and _mutable(value):
            found.append(f"line {node.lineno}: {', '.join(names)}")
        if isinstance(node, ast.ClassDef) and not _is_dataclass(node):
            for item in node.body:
                if isinstance(item, ast.Assign) and _mutable(item.value):
                    found.append(f"line {item.lineno}: class {node.name} attribute")
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Global):
            found.append(f"line {node.lineno}: global {', '.join(node.names)}")
    return found


def test_the_state_check_finds_module_level_options():
    """The check below would have caught the panels' old ``OPTS = _Opts()`` objects and caches."""
    src = ("class _Opts:\n    normal = [0.0, 0.0, 1.0]\nOPTS = _Opts()\n_RANGES: dict = {}\nAXES = ('x', 'y')\n"
           "__all__ = ['f']\ndef f():\n    global OPTS\n")
    assert [s.split(":")[0] for s in module_state(src)] == ["line 2", "line 3", "line 4", "line 8"]


def test_no_module_level_mutable_state_in_the_viewer():
    found = {name: module_state(f.read_text()) for name, f in _sources().items()}
    assert not {k: v for k, v in found.items() if v}


# ----------------------------------------------------------------------------- panel size

def test_no_panel_function_longer_than_60_lines():
    long = []
    for f in sorted((VIEWER / "panels").glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_PANEL_FUNCTION_LINES:
                    long.append(f"{f.name}:{node.name} {n} lines")
    assert not long


# ----------------------------------------------------------------------------- imports

def _resolve(module: str, is_package: bool, node: ast.ImportFrom | ast.Import, modules) -> set[str]:
    """The viewer modules an import statement loads (the named module, or the package and its submodules)."""
    if isinstance(node, ast.Import):
        return {a.name for a in node.names if a.name in modules}
    if node.level:
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[:len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    subs = {f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in modules}
    names_from_target = len(subs) < len(node.names)       # ``from pkg import submodule`` needs only the submodule
    return subs | ({target} if target in modules and names_from_target else set())


def import_graph() -> dict[str, set[str]]:
    """Module -> viewer modules it imports (anywhere in the file). Importing a submodule from outside its
    package also runs the package's __init__: that edge is added too."""
    srcs = _sources()
    graph = {}
    for name, f in srcs.items():
        targets = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                targets |= _resolve(name, f.name == "__init__.py", node, srcs)
        for t in list(targets):
            parts = t.split(".")
            for i in range(len(PACKAGE.split(".")) + 1, len(parts)):
                pkg = ".".join(parts[:i])
                if pkg in srcs and not name.startswith(pkg + ".") and name != pkg:
                    targets.add(pkg)
        graph[name] = targets - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state, stack = {}, []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == "open":
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = "done"
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_the_cycle_check_sees_a_cycle_through_a_package_init():
    """input -> panels.camera_path runs panels/__init__, which imports help, which imports input."""
    p = PACKAGE
    graph = {f"{p}.input": {f"{p}.panels.camera_path", f"{p}.panels"}, f"{p}.panels": {f"{p}.panels.help"},
             f"{p}.panels.help": {f"{p}.input"}, f"{p}.panels.camera_path": set()}
    assert find_cycle(graph) == [f"{p}.input", f"{p}.panels", f"{p}.panels.help", f"{p}.input"]
    assert find_cycle({**graph, f"{p}.panels.help": set()}) is None


def test_no_import_cycle_inside_the_viewer():
    graph = import_graph()
    assert f"{PACKAGE}.commands" in graph[f"{PACKAGE}.input"]        # the graph sees the imports
    assert find_cycle(graph) is None


def test_commands_and_model_import_no_gui():
    """The model, its options, the commands and the runtime's caches import neither imgui nor the panels
    or the input handling (they run headless)."""
    graph = import_graph()
    for name in ("commands", "state", "options", "runtime", "widgets"):
        tree = ast.parse((VIEWER / f"{name}.py").read_text())
        mods = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        mods += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not [m for m in mods if m.startswith("imgui_bundle")], name
        assert not [t for t in graph[f"{PACKAGE}.{name}"] if t.startswith(f"{PACKAGE}.panels") or
                    t in (f"{PACKAGE}.input", f"{PACKAGE}.app", f"{PACKAGE}.dialogs")], name


# ----------------------------------------------------------------------------- the model

def test_app_state_holds_model_and_options_only():
    """AppState holds no GL handle, frame, dialog or cache: those are the window's ViewRuntime; bounds and
    value ranges are cached by the datasets, in neither."""
    from dataclasses import fields

    from splatview.app.scene import Layer
    from splatview.app.viewer.runtime import ViewRuntime
    from splatview.app.viewer.state import AppState
    model = {f.name for f in fields(AppState)}
    runtime = set(vars(ViewRuntime()))
    for name in ("ctx", "renderer", "frame", "open_dialog", "save_dialog", "frame_ms", "_kd"):
        assert name not in model and name in runtime
    assert not {n for n in model | runtime if "bounds" in n or "range" in n}    # cached on the datasets
    assert set(vars(AppState())) == model                 # nothing beyond its declared fields
    st = AppState()
    assert st.options.selection.op == "range" and st.options.cutting.function == "plane"
    assert st.selected == -1 and AppState([Layer("c", PointCloud(np.zeros((1, 3))))]).selected == 0


def test_panel_options_are_independent_per_state():
    from splatview.app.viewer.state import AppState
    a, b = AppState(), AppState()
    a.options.cutting.normal[0] = 5.0
    a.options.selection.op = ">="
    assert b.options.cutting.normal == [0.0, 0.0, 1.0] and b.options.selection.op == "range"


@pytest.mark.parametrize("uid_kept", [True, False])
def test_layer_index_follows_uid(uid_kept):
    from splatview.app.viewer.state import AppState
    st = AppState()
    a = st.add_layer("a", PointCloud(np.zeros((1, 3))))
    st.add_layer("b", PointCloud(np.ones((1, 3))))
    st.move_layer(1, -1)
    if not uid_kept:
        st.delete_layer(1)
    assert st.layer_index(a.uid) == (1 if uid_kept else None)
