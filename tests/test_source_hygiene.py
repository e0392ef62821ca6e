"""Source hygiene of both packages: imports flow one way, no dead code, no oversized module.

The import graph counts every import, also those inside functions (a lazy import is still a
dependency): a cycle means two modules each need the other, i.e. one concept split in two.
Imports under ``if TYPE_CHECKING:`` count too (issue 17): a type named across a cycle is still
one concept split in two; a protocol of what is needed breaks it (``model.arm_like``).
"""

from __future__ import annotations

import ast
import re
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("twolink_pin", "ilc")
#: beside the packages, code that uses their public names (a name only they use is not dead)
USERS = ("notebooks/src", "benchmarks", "tests")
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    """Modules of ``known`` that ``module`` imports anywhere in its source."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            prefix = base[: len(base) - node.level + 1] if node.level else []
            mod = ".".join(prefix + ([node.module] if node.module else []))
            targets = [mod, *(f"{mod}.{alias.name}" for alias in node.names)]
        for target in targets:
            # a package's own __init__ (reached by importing a submodule) is not an edge
            if target in known and target != module and not module.startswith(target + "."):
                found.add(target)
    return found


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                cycles.append([*stack[stack.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [])
    return cycles


def test_the_import_graph_has_no_cycle() -> None:
    modules = _modules()
    known = set(modules) - set(PACKAGES)  # the lazy top-level packages re-export only
    edges = {m: _imports(m, p, known) for m, p in modules.items() if m in known}
    assert not _cycles(edges), _cycles(edges)


def test_ilc_imports_neither_twolink_pin_nor_pinocchio() -> None:
    for path in sorted((ROOT / "ilc").rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"^\s*(from|import)\s+(twolink_pin|pinocchio)\b", text, re.M), path


@pytest.mark.parametrize("package", PACKAGES)
def test_no_module_is_over_the_size_limit(package: str) -> None:
    sizes = {
        str(p.relative_to(ROOT)): len(p.read_text(encoding="utf-8").splitlines())
        for p in (ROOT / package).rglob("*.py")
    }
    assert {f: n for f, n in sizes.items() if n > MAX_LINES} == {}


def _exported(modules: dict[str, Path]) -> set[str]:
    """Every name listed in an ``__all__`` of either package (top level or subpackage)."""
    names: set[str] = set()
    for path in modules.values():
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.Assign | ast.AnnAssign) and "__all__" in ast.unparse(node):
                value = node.value
                if isinstance(value, ast.List | ast.Tuple):
                    names |= {e.value for e in value.elts if isinstance(e, ast.Constant)}
    return names


def test_every_top_level_definition_is_used_or_public() -> None:
    """A function or class that no module, notebook, benchmark or test uses, and that no
    ``__all__`` exports, is dead code."""
    modules = _modules()
    exported = _exported(modules)
    users = [p for d in USERS for p in sorted((ROOT / d).rglob("*.py"))]
    everything = "\n".join(p.read_text(encoding="utf-8") for p in [*modules.values(), *users])
    counts = Counter(re.findall(r"\w+", everything))
    dead = []
    for module, path in modules.items():
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if not isinstance(node, ast.FunctionDef | ast.ClassDef) or node.name in exported:
                continue
            if node.name.startswith("__"):
                continue
            if counts[node.name] < 2:  # its definition only
                dead.append(f"{module}:{node.lineno} {node.name}")
    assert not dead, dead
