"""The package's layers import one way only, with no cycles between modules.

Parses every module (ast) so the check covers imports inside functions too.
"""

import ast
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parents[1] / "biped_zmp"

#: The layers, lowest first. A module may import its own layer and the layers before it.
LAYERS = ("util", "paper", "model", "control", "design", "simulation", "sysid",
          "experiments", "report", "pipeline", "bench", "cli")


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
                base = base[:len(base) - node.level + 1]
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
    subpackages = {p.name for p in PACKAGE_ROOT.iterdir()
                   if p.is_dir() and (p / "__init__.py").exists()}
    assert subpackages == set(LAYERS)
    stray = [p.name for p in PACKAGE_ROOT.glob("*.py") if p.name not in ("__init__.py", "__main__.py")]
    assert not stray, f"modules outside any layer: {stray}"


def test_no_module_imports_a_higher_layer():
    rank = {name: i for i, name in enumerate(LAYERS)}
    violations = []
    for module, imports in _graph().items():
        own = _layer(module)
        if own is None:
            continue  # the package root and __main__ may import anything
        for target, line in imports:
            other = _layer(target)
            if other is not None and rank[other] > rank[own]:
                violations.append(f"{module}:{line} imports {target} ({other} is above {own})")
    assert not violations, "\n".join(violations)


def test_no_import_cycles():
    graph = {m: {t for t, _ in imports if t in _modules() and t != m}
             for m, imports in _graph().items()}
    # A package's __init__ is imported with each of its modules; count only module edges.
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycles.append(" -> ".join(stack[stack.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert not cycles, "\n".join(cycles)


@pytest.mark.parametrize("layer", LAYERS)
def test_the_layering_check_sees_a_violation(layer, tmp_path):
    """The checker itself: a lower layer importing a higher one is reported."""
    if layer == LAYERS[-1]:
        pytest.skip("nothing is above the top layer")
    higher = LAYERS[LAYERS.index(layer) + 1]
    path = tmp_path / "m.py"
    path.write_text(f"def f():\n    from biped_zmp.{higher} import x\n")
    imports = _imported(path, f"biped_zmp.{layer}.m", set())
    assert imports == [(f"biped_zmp.{higher}", 2)]
