"""Animation: FAP values and frames, ``.fap`` files, FAP → motion, the rig (sparse operator)."""
