"""Content fingerprint of the package modules a computation depends on.

The closure is found by parsing imports (every import, at the top of a file or inside a
function), so a module that the simulation path comes to use is covered without a list to
keep up to date.
"""

import ast
import hashlib
from pathlib import Path

__all__ = ["imported_modules", "source_fingerprint"]

PACKAGE = "biped_zmp"
PACKAGE_ROOT = Path(__file__).resolve().parents[1]


def _module_path(module: str) -> Path | None:
    rel = Path(*module.split(".")[1:])
    for candidate in (PACKAGE_ROOT / rel.with_suffix(".py"), PACKAGE_ROOT / rel / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


#: The imports each source names, by (module, its source): parsing is most of a fingerprint's
#: cost and a run computes one per simulation; a changed file is a new key, parsed again.
_PARSED: dict = {}


def _named_imports(module: str, path: Path) -> frozenset:
    source = path.read_bytes()
    key = (module, str(path), source)
    if key not in _PARSED:
        _PARSED[key] = frozenset(_parse_imports(module, path, source))
    return _PARSED[key]


def _parse_imports(module: str, path: Path, source: bytes) -> set[str]:
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(source.decode(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            found.add(target)
            found.update(f"{target}.{a.name}" for a in node.names)
    return {m for m in found if m.split(".")[0] == PACKAGE}


def _direct_imports(module: str, path: Path, paths: dict) -> set[str]:
    """The package modules ``module`` imports (``paths``: module -> its file, or None,
    filled as they are looked up)."""
    out = set()
    for m in _named_imports(module, path):
        if m not in paths:
            paths[m] = _module_path(m)
        if paths[m] is not None:
            out.add(m)
    return out


def imported_modules(roots) -> list[str]:
    """Every package module reachable from ``roots`` through imports, sorted."""
    seen, todo, paths = set(), list(roots), {}
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        if module not in paths:
            paths[module] = _module_path(module)
        path = paths[module]
        if path is None:
            raise ModuleNotFoundError(f"{module} is not a module of {PACKAGE}")
        seen.add(module)
        todo.extend(_direct_imports(module, path, paths) - seen)
    return sorted(seen)


def source_fingerprint(roots) -> str:
    """SHA-256 (16 hex digits) over the source of every module reachable from ``roots``."""
    h = hashlib.sha256()
    for module in imported_modules(roots):
        h.update(module.encode())
        h.update(_module_path(module).read_bytes())
    return h.hexdigest()[:16]
