"""Deformation methods behind one interface (entry-point group ``facewb.methods``)."""
