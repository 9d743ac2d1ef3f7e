"""The workbench's built-in plugins.

Each module holds one plugin; each is registered in the entry-point group
``facewb.plugins`` exactly like a third-party plugin (see docs/plugins.md).
They use only :mod:`workbench.view.plugin`, :mod:`workbench.view.meshes` and the
public analysis API, and never import each other.
"""
