"""Generated generic MPEG-4 face models (``generic-a``, ``generic-b``).

The paper animated two different labs' models to show that its FAP
implementation depends little on the model; these two heads play that part.
Both are made by code from a smooth radial function of the head
(:mod:`.head`), with the mouth and the eyes as openings surrounded by rings of
vertices (:mod:`.openings`), the rest of the skin triangulated around them
(:mod:`.triangulate`), the feature points placed as vertices
(:mod:`.landmarks`), colours painted on (:mod:`.colours`) and eyeballs, teeth
and tongue as separate parts (:mod:`.accessories`). :mod:`.variants` holds
the two parameter sets, :mod:`.dataset` writes them as ``datasets/<name>/``.

>>> from facewb_datasets.facegen import make_model      # doctest: +SKIP
>>> make_model("generic-a").skin.n_vertices         # doctest: +SKIP
"""

from __future__ import annotations

from facewb_datasets.facegen.build import HEAD_CENTRE, make_model
from facewb_datasets.facegen.dataset import write_dataset, write_model
from facewb_datasets.facegen.variants import VARIANTS

__all__ = ["HEAD_CENTRE", "VARIANTS", "make_model", "write_dataset", "write_model"]
