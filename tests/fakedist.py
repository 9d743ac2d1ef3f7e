"""A throw-away installed distribution for plugin-discovery tests (importable as ``fakedist``).

:func:`install` writes a package and its ``*.dist-info`` (``METADATA`` and
``entry_points.txt``) into a folder and puts the folder on ``sys.path``, so that
``importlib.metadata`` finds its entry points as it would after ``pip install``;
:func:`uninstall` forgets what was imported from it.
"""

from __future__ import annotations

import sys
import textwrap
from collections.abc import Mapping
from pathlib import Path

import pytest


def install(root: Path, monkeypatch: pytest.MonkeyPatch, package: str,
            files: Mapping[str, str], entry_points: str) -> None:
    """Write ``package`` (``files``: name -> text, dedented) and its distribution metadata
    (``entry_points``: the text of ``entry_points.txt``) under ``root``, on ``sys.path``."""
    pkg = root / package
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name, text in files.items():
        (pkg / name).write_text(textwrap.dedent(text))
    dist = root / f"{package}-1.0.dist-info"
    dist.mkdir()
    name = package.replace("_", "-")
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(textwrap.dedent(entry_points))
    monkeypatch.syspath_prepend(str(root))


def uninstall(package: str) -> None:
    """Drop the package's modules from ``sys.modules`` (the next test imports afresh)."""
    for mod in [m for m in sys.modules if m == package or m.startswith(package + ".")]:
        del sys.modules[mod]
