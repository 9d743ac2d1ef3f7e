"""``facewb``: the command-line front end (thin: parse, call, print).

One module per family of commands registers them on :data:`workbench.cli.core.app`; they are
imported here in the order ``facewb --help`` lists them.
"""

from __future__ import annotations

import importlib

from workbench.cli.core import app, main

#: Command modules of ``workbench.cli``, in help order.
COMMAND_MODULES = ("models", "animation", "speech", "coding", "plugins", "study")

for _name in COMMAND_MODULES:
    importlib.import_module(f"workbench.cli.{_name}")

__all__ = ["COMMAND_MODULES", "app", "main"]
