"""The panels of the web page, one module each (see :mod:`workbench.app.panel`)."""
