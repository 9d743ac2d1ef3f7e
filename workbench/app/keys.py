"""Names of the page's state variables, shared by the app and its panels.

trame keeps the page's state as a mapping from names to JSON values; the
widgets bind to these names (``v_model=(keys.MODEL,)``) and the handlers read
and write them. One constant per name so a typo is an ``AttributeError``, not a
silently new variable. Names built per item (a FAP slider, a plugin parameter,
a photo view) come from the functions below.
"""

from __future__ import annotations

import re

# -- page-wide -------------------------------------------------------------
TITLE = "trame__title"
ERROR = "error"
RENDER_COUNT = "render_count"
RIG_STATUS = "rig_status"
LAYER_NOTES = "layer_notes"
SHOT_URL = "shot_url"
SHOT_NAME = "shot_name"
LEFT_OPEN = "left_open"
RIGHT_OPEN = "right_open"
OPEN_SECTIONS = "open_sections"
WARNINGS = "warnings"

# -- models and import -------------------------------------------------------
MODEL = "model"
MODEL_ITEMS = "model_items"
SECOND_MODEL = "second_model"
MESH_UPLOAD = "mesh_upload"
POINTS_UPLOAD = "points_upload"
#: The Import button's request: the files it imports (see ModelPanel.on_import)
IMPORT_REQUEST = "import_request"
CLEANUP = "cleanup"
#: Draw the texture images (the switch shows for a model that has some)
TEXTURES = "textures"
HAS_TEXTURES = "has_textures"

# -- plugins -----------------------------------------------------------------
PLUGIN = "plugin"
PLUGIN_ITEMS = "plugin_items"

# -- feature points ------------------------------------------------------------
FP_ITEMS = "fp_items"
SELECTED_FP = "selected_fp"
FP_INFO = "fp_info"
FP_EDIT = "fp_edit"
EDIT_FP = "edit_fp"
EDIT_FP_ITEMS = "edit_fp_items"
CONSTRAINT_TITLE = "constraint_title"
CONSTRAINT_LINES = "constraint_lines"
UNDO_LABEL = "undo_label"
POINTS_PATH = "points_path"
POINTS_URL = "points_url"
POINTS_NAME = "points_name"
POINTS_SAVED = "points_saved"

# -- FAPs ----------------------------------------------------------------------
VISEME = "viseme"
VISEME_BLEND = "viseme_blend"
EXPRESSION = "expression"
EXPRESSION_INTENSITY = "expression_intensity"

# -- timeline --------------------------------------------------------------------
FAP_UPLOAD = "fap_upload"
TIMELINE_NAME = "timeline_name"
TIMELINE_N = "timeline_n"
TIMELINE_TRACKS = "timeline_tracks"
FRAME_INDEX = "frame_index"
FRAME_NUMBER = "frame_number"
PLAYING = "playing"
PLAY_STATS = "play_stats"

# -- photo calibration ----------------------------------------------------------
PHOTO_OPEN = "photo_open"
PHOTO_ERROR = "photo_error"
PHOTO_SEL = "photo_sel"
PHOTO_SEL_INFO = "photo_sel_info"
PHOTO_DRAG = "photo_drag"
PHOTO_BUSY = "photo_busy"
PHOTO_PROGRESS = "photo_progress"
PHOTO_PROGRESS_TEXT = "photo_progress_text"
PHOTO_REPORT = "photo_report"
PHOTO_STALE = "photo_stale"
PHOTO_RENDERS = "photo_renders"
PHOTO_SAVED = "photo_saved"
PHOTO_SAVED_DIR = "photo_saved_dir"
PHOTO_SAVE_DIR = "photo_save_dir"


def fap_key(number: int) -> str:
    """State variable of a FAP slider (``fap_3``)."""
    return f"fap_{number}"


def param_key(plugin: str, param: str) -> str:
    """State variable of a plugin parameter widget (``p_sibson_weights__fp``)."""
    return "p_" + re.sub(r"\W", "_", plugin) + "__" + param


def photo_key(view: str, what: str = "") -> str:
    """State variable of a photo view (``photo_front``, ``photo_front_upload``, ...)."""
    return f"photo_{view}" + (f"_{what}" if what else "")
