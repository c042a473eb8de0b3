"""The package's layering (docs/architecture.md), checked on the import graph of augment/'s sources.

``ALLOWED`` is the one statement of which top-level part may import which: an import outside it,
top-level or lazy inside a function, fails this test. Third-party rules: only render/ imports
mitsuba and drjit; render/ never imports torch, and dataset/ only in its PyTorch loader.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "augment"
LEAF = {"errors", "portable", "process", "progress", "io"}
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "portable": set(),
    "process": set(),
    "progress": set(),
    "io": {"errors"},
    "rig": LEAF,
    "perf": LEAF | {"rig"},
    "sampling": LEAF,
    "scene": LEAF | {"rig"},
    "recipe": LEAF | {"sampling", "scene"},
    "motion": LEAF | {"rig", "perf", "sampling"},
    "render": LEAF | {"rig", "scene"},
    "dataset": LEAF | {"render"},
    "eval": LEAF | {"dataset"},
    "run": LEAF | {"rig", "perf", "sampling", "scene", "recipe", "motion", "render", "dataset"},
    "commands": LEAF | {"rig", "perf", "sampling", "scene", "recipe", "motion", "render", "dataset", "eval", "run"},
    "cli": {"errors", "process", "__init__", "commands"},  # commands' options classes only (CLI_IMPORTS)
    "__init__": {"errors", "rig"},
}
"""Top-level part (package or module of augment/) → the parts it may import."""
CLI_IMPORTS = ("augment.commands.options",)
"""What cli.py imports of commands/: the options modules, which import no third-party package (the
handlers are imported by name when their command runs, so ``augment --help`` stays fast)."""
ONLY_IN = {"mitsuba": ("render",), "drjit": ("render",)}
NEVER_IN = {"torch": ("render", "dataset", "scene", "sampling", "recipe", "io", "portable")}
TORCH_EXCEPTIONS = {"dataset/loader.py"}  # the PyTorch Dataset over a generated dataset


def _part(path: Path, package: Path) -> str:
    rel = path.relative_to(package)
    return rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 or rel.name != "__init__.py" else "__init__"


def _module(path: Path, package: Path) -> list[str]:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _is_module(package: Path, dotted: str) -> bool:
    sub = package.parent.joinpath(*dotted.split("."))
    return sub.is_dir() or sub.with_suffix(".py").is_file()


def imports(path: Path, package: Path = PACKAGE) -> list[tuple[str, int]]:
    """(absolute module name, line) of every import in ``path``, relative ones resolved; ``from X
    import y`` counts as importing ``X.y`` where y is a module, else ``X``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = _module(path, package)
    parent = here if path.name == "__init__.py" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = parent[:len(parent) - node.level + 1] if node.level else []
            mod = ".".join(base + (node.module.split(".") if node.module else []))
            out += [(f"{mod}.{a.name}" if _is_module(package, f"{mod}.{a.name}") else mod, node.lineno)
                    for a in node.names]
    return out


def violations(package: Path = PACKAGE) -> list[str]:
    bad = []
    for path in sorted(package.rglob("*.py")):
        part, rel = _part(path, package), str(path.relative_to(package))
        if part not in ALLOWED:
            bad.append(f"{rel}: part {part!r} is not in ALLOWED (add it to the layering)")
            continue
        for name, line in imports(path, package):
            top = name.split(".")
            if top[0] == "augment":
                target = top[1] if len(top) > 1 else "__init__"
                if target != part and target not in ALLOWED[part]:
                    bad.append(f"{rel}:{line}: {part} imports {target} ({name})")
                elif part == "cli" and target == "commands" and not name.startswith(CLI_IMPORTS):
                    bad.append(f"{rel}:{line}: cli imports {name}; only the options modules ({CLI_IMPORTS})")
            elif top[0] in ONLY_IN and part not in ONLY_IN[top[0]]:
                bad.append(f"{rel}:{line}: only {ONLY_IN[top[0]]} may import {top[0]}")
            elif top[0] in NEVER_IN and part in NEVER_IN[top[0]] and rel not in TORCH_EXCEPTIONS:
                bad.append(f"{rel}:{line}: {part} must not import {top[0]}")
    return bad


def test_the_import_graph_follows_the_layers():
    assert violations() == []


def test_a_back_edge_is_caught(tmp_path):
    """The check itself: a render module that imports the motion model is reported."""
    import shutil

    copy = tmp_path / "augment"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("assets", "__pycache__"))
    (copy / "render" / "labels.py").write_text((copy / "render" / "labels.py").read_text()
                                               + "\n\ndef _back():\n    from ..motion.apps import edit\n")
    found = violations(copy)
    assert len(found) == 1 and "render imports motion" in found[0], found


@pytest.mark.parametrize("part", sorted(ALLOWED))
def test_allowed_edges_point_down(part):
    """No two parts may import each other (the allowed graph itself is acyclic)."""
    seen, stack = set(), [part]
    while stack:
        for nxt in ALLOWED[stack.pop()]:
            assert nxt != part, f"{part} can reach itself through the allowed edges"
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)


def test_render_takes_no_random_generator():
    """render/ draws nothing (appearance is sampled in the scene layer): no function of it takes a
    ``numpy.random.Generator`` or an ``rng`` argument."""
    bad = []
    for path in sorted((PACKAGE / "render").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for a in node.args.args + node.args.kwonlyargs:
                    note = ast.unparse(a.annotation) if a.annotation is not None else ""
                    if a.arg == "rng" or "Generator" in note:
                        bad.append(f"{path.relative_to(PACKAGE)}:{node.lineno} {node.name}({a.arg})")
    assert not bad, "render/ functions that take a random generator: " + ", ".join(bad)
