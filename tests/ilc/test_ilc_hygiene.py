"""Source hygiene of the ilc package: no dead top-level functions or classes."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import ilc

ILC_DIR = Path(ilc.__file__).parent


def test_every_top_level_definition_is_used_or_public() -> None:
    """A function or class no ilc module uses and the package does not export is dead code."""
    sources = {path.name: path.read_text() for path in sorted(ILC_DIR.glob("*.py"))}
    everything = "\n".join(sources.values())
    dead = []
    for name, text in sources.items():
        for node in ast.parse(text).body:
            if not isinstance(node, ast.FunctionDef | ast.ClassDef) or node.name in ilc.__all__:
                continue
            if len(re.findall(rf"\b{node.name}\b", everything)) < 2:  # only its definition
                dead.append(f"{name}:{node.lineno} {node.name}")
    assert not dead, dead
