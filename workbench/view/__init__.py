"""Viewing: the session, the plugin API, meshes for PyVista, rendering, the model summary."""
