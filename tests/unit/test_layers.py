"""The package's stages import one way (docs/architecture.md).

Every ``import`` in the source tree is read with :mod:`ast` (no module is executed) and mapped
to the stage it names. A stage may import itself and the stages before it, never a later one;
``geometry`` imports nothing of the face layers; sibling stages of one rank (``speech``,
``coding``, ``methods``) do not import each other; a plugin imports no other plugin. The
oracle for the walk itself is a synthetic tree with one violation of each kind.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: Stages in data-flow order. A stage may import the stages of its own rank or an earlier one,
#: except that stages sharing a rank are independent of each other.
RANKS: list[tuple[str, ...]] = [
    ("errors",),
    ("entrypoints",),
    ("interrupts",),
    ("atomic",),
    ("geometry",),
    ("mpeg4",),
    ("model",),
    ("io", "datasets"),
    ("prepare",),
    ("animation",),
    ("speech", "coding", "methods"),
    ("view",),
    ("study",),
    ("app",),
    ("api",),
    ("cli",),
]
#: Within the io rank, ``datasets`` reads through ``io`` (the embedded files are VRML).
SAME_RANK_ALLOWED = {("datasets", "io")}
RANK = {stage: i for i, group in enumerate(RANKS) for stage in group}


def stage_of(module: str) -> str | None:
    """The stage a dotted ``workbench`` module belongs to (None for the package root)."""
    parts = module.split(".")
    if parts[0] != "workbench" or len(parts) == 1:
        return None
    return parts[1]


def lazy_exports(root: Path) -> dict[str, str]:
    """``workbench/__init__.py``'s ``_EXPORTS``: name -> module, read without importing."""
    tree = ast.parse((root / "workbench" / "__init__.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.AnnAssign | ast.Assign):
            targets = [node.target] if isinstance(node, ast.AnnAssign) else node.targets
            if any(isinstance(t, ast.Name) and t.id == "_EXPORTS" for t in targets):
                return ast.literal_eval(node.value)
    return {}


def imported_modules(path: Path, package: str, exports: dict[str, str]) -> list[tuple[int, str]]:
    """(line, absolute module) for every import in a file (relative ones resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod == "workbench":
                # ``from workbench import x``: a stage package, or a lazy export's module
                for a in node.names:
                    found.append((node.lineno, exports.get(a.name, f"workbench.{a.name}")))
            else:
                found.append((node.lineno, mod))
    return found


def package_of(path: Path, root: Path) -> str:
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[0] == "plugins":
        parts = parts[1:]
    return ".".join(parts[:-1]) if parts[-1] != "__init__" else ".".join(parts[:-1])


def violations(root: Path) -> list[str]:
    """Every import that breaks the stage order, as ``file:line: why``."""
    exports = lazy_exports(root)
    bad: list[str] = []
    for path in sorted((root / "workbench").rglob("*.py")):
        here = stage_of(".".join(path.relative_to(root).with_suffix("").parts))
        if here is None or here == "__main__":
            continue
        for line, mod in imported_modules(path, package_of(path, root), exports):
            there = stage_of(mod)
            if there is None or there == here:
                continue
            where = f"{path.relative_to(root)}:{line}"
            if here not in RANK or there not in RANK:
                bad.append(f"{where}: {mod} — stage {here if here not in RANK else there!r} "
                           "has no rank in tests/unit/test_layers.py")
            elif here == "geometry" and RANK[there] > RANK["geometry"]:
                bad.append(f"{where}: geometry imports the face layer {mod}")
            elif RANK[there] > RANK[here]:
                bad.append(f"{where}: stage {here!r} imports the later stage {mod}")
            elif RANK[there] == RANK[here] and (here, there) not in SAME_RANK_ALLOWED:
                bad.append(f"{where}: stage {here!r} imports its sibling stage {mod}")
    plugin_root = root / "plugins" / "facewb_plugins"
    for path in sorted(plugin_root.rglob("*.py")):
        this = path.stem if path.parent == plugin_root else path.parent.name
        for line, mod in imported_modules(path, package_of(path, root), exports):
            parts = mod.split(".")
            if parts[0] == "facewb_plugins" and len(parts) > 1 and parts[1] != this:
                bad.append(f"{path.relative_to(root)}:{line}: plugin {this!r} imports {mod}")
            if parts[0] == "workbench" and stage_of(mod) in ("app", "cli"):
                bad.append(f"{path.relative_to(root)}:{line}: plugin {this!r} imports {mod}")
    return bad


def test_the_tree_keeps_the_stage_order():
    assert violations(REPO) == []


def _write(root: Path, rel: str, text: str) -> None:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text, encoding="utf-8")


@pytest.fixture
def synthetic_tree(tmp_path):
    _write(tmp_path, "workbench/__init__.py", '_EXPORTS = {"calibrate": "workbench.prepare.cal"}\n')
    _write(tmp_path, "workbench/geometry/__init__.py", "")
    _write(tmp_path, "workbench/geometry/ok.py", "from workbench.errors import WorkbenchError\n")
    _write(tmp_path, "workbench/geometry/bad.py", "from workbench import mpeg4\n")
    _write(tmp_path, "workbench/animation/__init__.py", "")
    _write(tmp_path, "workbench/animation/up.py", "from ..view import render\n")
    _write(tmp_path, "workbench/animation/lazy.py", "from workbench import calibrate\n")
    _write(tmp_path, "workbench/speech/x.py", "import workbench.coding.y\n")
    _write(tmp_path, "workbench/new/z.py", "import workbench.model\n")
    _write(tmp_path, "plugins/facewb_plugins/__init__.py", "")
    _write(tmp_path, "plugins/facewb_plugins/a.py", "from facewb_plugins.b import helper\n")
    _write(tmp_path, "plugins/facewb_plugins/b.py", "from workbench.view import plugin\n")
    return tmp_path


def test_each_kind_of_violation_is_caught(synthetic_tree):
    found = violations(synthetic_tree)
    assert found == [
        "workbench/animation/up.py:1: stage 'animation' imports the later stage workbench.view",
        "workbench/geometry/bad.py:1: geometry imports the face layer workbench.mpeg4",
        "workbench/new/z.py:1: workbench.model — stage 'new' has no rank in "
        "tests/unit/test_layers.py",
        "workbench/speech/x.py:1: stage 'speech' imports its sibling stage workbench.coding.y",
        "plugins/facewb_plugins/a.py:1: plugin 'a' imports facewb_plugins.b",
    ]
