"""The package's layers import one way only, with no cycles between modules.

Parses every module (ast) so the check covers imports inside functions too.
"""

import ast
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1] / "biped_zmp"

#: The layers, lowest first. A module may import its own layer and the layers before it.
LAYERS = (
    "util",
    "paper",
    "model",
    "controllers",
    "design",
    "simulation",
    "sysid",
    "experiments",
    "embedded",
    "report",
    "pipeline",
    "bench",
    "cli",
)


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict:
    return {_module_name(p): p for p in PACKAGE_ROOT.rglob("*.py")}


def _imported(path: Path, module: str, known: set) -> list[tuple[str, int]]:
    """(module imported, line) for every import of a biped_zmp module in ``path``."""
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((sub if sub in known else target, node.lineno))
    return sorted({(t, line) for t, line in found if t.split(".")[0] == "biped_zmp"})


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def _graph() -> dict:
    modules = _modules()
    known = set(modules)
    return {m: _imported(p, m, known) for m, p in modules.items()}


def test_every_subpackage_is_a_declared_layer():
    subpackages = {
        p.name for p in PACKAGE_ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()
    }
    assert subpackages == set(LAYERS)
    stray = [
        p.name for p in PACKAGE_ROOT.glob("*.py") if p.name not in ("__init__.py", "__main__.py")
    ]
    assert not stray, f"modules outside any layer: {stray}"


def _upward_imports(graph: dict) -> list[str]:
    rank = {name: i for i, name in enumerate(LAYERS)}
    violations = []
    for module, imports in graph.items():
        own = _layer(module)
        if own is None:
            continue  # the package root and __main__ may import anything
        for target, line in imports:
            other = _layer(target)
            if other is not None and rank[other] > rank[own]:
                violations.append(f"{module}:{line} imports {target} ({other} is above {own})")
    return violations


def _cycles(graph: dict) -> list[str]:
    edges = {m: {t for t, _ in imports if t in graph and t != m} for m, imports in graph.items()}
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(edges[node]):
            if state.get(nxt) == "open":
                cycles.append(" -> ".join(stack[stack.index(nxt) :] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    return cycles


def test_no_module_imports_a_higher_layer():
    violations = _upward_imports(_graph())
    assert not violations, "\n".join(violations)


def test_no_import_cycles():
    cycles = _cycles(_graph())
    assert not cycles, "\n".join(cycles)


@pytest.mark.parametrize("layer", LAYERS[:-1])
def test_the_checker_reports_an_upward_import_inside_a_function(layer, tmp_path):
    higher = LAYERS[LAYERS.index(layer) + 1]
    path = tmp_path / "m.py"
    path.write_text(f"def f():\n    from biped_zmp.{higher}.x import y\n")
    graph = {f"biped_zmp.{layer}.m": _imported(path, f"biped_zmp.{layer}.m", set())}
    assert _upward_imports(graph) == [
        f"biped_zmp.{layer}.m:2 imports biped_zmp.{higher}.x ({higher} is above {layer})"
    ]


def test_the_checker_reports_a_cycle_and_accepts_a_chain():
    a, b, c = "biped_zmp.model.a", "biped_zmp.model.b", "biped_zmp.model.c"
    assert _cycles({a: [(b, 1)], b: [(c, 1)], c: [(a, 1)]}) == [f"{a} -> {b} -> {c} -> {a}"]
    assert _cycles({a: [(b, 1)], b: [(c, 1)], c: []}) == []


#: Imports that may stay inside functions: optional or heavy dependencies, loaded only by the
#: code paths that need them.
LAZY_IMPORTS_ALLOWED = (
    "matplotlib",
    "distributed",
    "graphviz",
    "multiprocessing",
    "concurrent.futures",
    "cProfile",
    "pstats",
    "resource",
    "pydrake.geometry",
    "pydrake.multibody",
    "pydrake.systems.rendering",
    "biped_zmp.simulation.cxx",
)


def _allowed_lazy(module: str) -> bool:
    return any(module == a or module.startswith(a + ".") for a in LAZY_IMPORTS_ALLOWED)


def _function_level_imports(path: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for func in ast.walk(tree):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        for node in ast.walk(func):
            if isinstance(node, ast.Import):
                found += [(a.name, node.lineno) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                found.append((node.module or "", node.lineno))
    return sorted(set(found))


def test_imports_are_at_the_top_of_each_file():
    lazy = [
        f"{module}:{line} imports {target} inside a function"
        for module, path in sorted(_modules().items())
        for target, line in _function_level_imports(path)
        if not _allowed_lazy(target)
    ]
    assert not lazy, "\n".join(lazy)


def test_every_module_declares_all():
    missing = [
        m
        for m, p in sorted(_modules().items())
        if p.name not in ("__init__.py", "__main__.py")
        and "__all__"
        not in {
            t.id
            for n in ast.parse(p.read_text()).body
            if isinstance(n, ast.Assign)
            for t in n.targets
            if isinstance(t, ast.Name)
        }
    ]
    assert not missing, f"modules without __all__: {missing}"


# --- The command line's deferred imports ------------------------------------------------------
# biped_zmp.cli.main imports a command's modules by name, only when the command is named
# (biped_zmp.cli.registry.COMMANDS), so that --help answers without Drake.  Those imports are
# real imports of the package: the graph above counts them as imports of biped_zmp.cli.main,
# and no other module may import by name.
CLI_MAIN = "biped_zmp.cli.main"


def _registered_imports() -> list[tuple[str, int]]:
    from biped_zmp.cli.registry import COMMANDS  # the registry is light: argparse-free data

    names = {c.parser for c in COMMANDS.values()} | {c.handler for c in COMMANDS.values()}
    return sorted((n.partition(":")[0], 0) for n in names)


def _graph_with_registry() -> dict:
    graph = _graph()
    graph[CLI_MAIN] = sorted(set(graph[CLI_MAIN]) | set(_registered_imports()))
    return graph


def test_every_registered_command_names_a_function_of_a_cli_module():
    from biped_zmp.cli.registry import COMMANDS

    modules = _modules()
    for name, c in COMMANDS.items():
        for dotted in (c.parser, c.handler):
            module, _, function = dotted.partition(":")
            assert module.startswith("biped_zmp.cli.") and module in modules, (name, dotted)
            tree = ast.parse(modules[module].read_text())
            defined = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
            assert function in defined, (name, dotted)


def test_registered_imports_keep_the_layers_and_make_no_cycle():
    graph = _graph_with_registry()
    assert not _upward_imports(graph)
    assert not _cycles(graph)


def _imports_by_name(path: Path) -> list[int]:
    """Lines of ``path`` that import a module by name: importlib, or ``__import__`` of a
    biped_zmp module."""
    lines = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import) and any(a.name == "importlib" for a in node.names):
            lines.append(node.lineno)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("importlib"):
            if not (node.module == "importlib.metadata"):  # package versions, not modules
                lines.append(node.lineno)
        elif isinstance(node, ast.Call) and getattr(node.func, "id", "") == "__import__":
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.Constant) and str(arg.value).startswith("biped_zmp"):
                lines.append(node.lineno)
    return lines


def test_only_the_command_line_imports_modules_by_name():
    found = {m: _imports_by_name(p) for m, p in _modules().items()}
    hidden = {m: lines for m, lines in found.items() if lines and m != CLI_MAIN}
    assert not hidden, hidden
    # ... and there only in load_registered, which refuses a name outside the registry.
    tree = ast.parse(_modules()[CLI_MAIN].read_text())
    calls = [
        (f.name, n.lineno)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef)
        for n in ast.walk(f)
        if isinstance(n, ast.Call) and getattr(n.func, "attr", "") == "import_module"
    ]
    assert [name for name, _ in calls] == ["load_registered"], calls


def test_the_by_name_checker_reports_importlib_elsewhere(tmp_path):
    path = tmp_path / "m.py"
    path.write_text("def f():\n    import importlib\n    return __import__('biped_zmp.x')\n")
    assert _imports_by_name(path) == [2, 3]


# ------------------------------------------------------------------ figures
#: Calls that draw or save a matplotlib figure (on a Figure, its axes or pyplot).
_DRAWING_CALLS = ("savefig", "subplots", "add_subplot", "add_axes", "subplot_mosaic")


def _drawing(path: Path) -> list[tuple[int, str]]:
    """(line, what) for every matplotlib import and figure-drawing call in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("matplotlib")]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("matplotlib"):
            found.append((node.lineno, node.module))
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") in _DRAWING_CALLS:
            found.append((node.lineno, f".{node.func.attr}()"))
    return found


def test_figures_are_drawn_in_report_only():
    """Every figure is drawn in biped_zmp/report/ (the other layers compute and pass typed
    results; a pipeline may save a figure report drew, through report.figures.save_figure)."""
    outside = {
        m: _drawing(p)
        for m, p in sorted(_modules().items())
        if _layer(m) != "report" and _drawing(p)
    }
    assert not outside, outside


def test_the_figure_checker_sees_imports_and_drawing_calls(tmp_path):
    path = tmp_path / "m.py"
    path.write_text(
        "def f():\n    from matplotlib.figure import Figure\n"
        "    fig = Figure()\n    ax = fig.subplots()\n    fig.savefig('x.png')\n"
    )
    assert [line for line, _ in _drawing(path)] == [2, 4, 5]


#: A module longer than this holds more than one topic; split it by topic.
MAX_MODULE_LINES = 800


def _long_modules(root: Path, limit: int) -> list[tuple[str, int]]:
    found = []
    for path in sorted(root.rglob("*.py")):
        n = len(path.read_text().splitlines())
        if n > limit:
            found.append((str(path.relative_to(root.parent)), n))
    return found


def test_no_module_is_over_800_lines():
    assert _long_modules(PACKAGE_ROOT, MAX_MODULE_LINES) == []


def test_the_length_checker_reports_a_long_module(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "short.py").write_text("x = 1\n" * MAX_MODULE_LINES)
    (pkg / "long.py").write_text("x = 1\n" * (MAX_MODULE_LINES + 1))
    assert _long_modules(pkg, MAX_MODULE_LINES) == [("pkg/long.py", MAX_MODULE_LINES + 1)]
