"""``python -m workbench.cli``: the same as ``facewb``."""

from workbench.cli import main

main()
