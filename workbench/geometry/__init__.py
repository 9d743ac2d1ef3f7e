"""Face-agnostic mesh mathematics: topology, regions, Sibson coordinates, cages, transforms.

Nothing here knows of faces, the MPEG-4 standard or file formats: every function takes numpy
arrays (``V`` n×3 float64, ``F`` m×3 int) and returns arrays. The face pipeline builds on it.
"""
