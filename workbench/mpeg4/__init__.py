"""MPEG-4 facial animation standard data (ISO/IEC 14496-2 Annex C).

Feature-point ids, the FAP / FAP group / feature point / FAPU / viseme /
expression tables (:mod:`.tables`), FAPU measurement on a model's feature
points (:mod:`.fapu`), the standard's feature-point location constraints
(:mod:`.constraints`) and the workbench's viseme / expression library
(:mod:`.library`: FAP 1 and FAP 2 as low-level FAP values). Pure data and
arithmetic: nothing here knows meshes.
"""

from __future__ import annotations

from workbench.mpeg4.constraints import (
    DEFAULT_TOLERANCE,
    Constraint,
    ConstraintReport,
    ConstraintViolation,
    NotCheckable,
    all_constraints,
    check_constraints,
    constraint,
    derivable_points,
    derive_missing,
    parse_constraint,
)
from workbench.mpeg4.fapu import Fapu, fap_unit_size, measure_fapu
from workbench.mpeg4.library import expression_faps, expression_matrix, viseme_faps, viseme_matrix
from workbench.mpeg4.tables import (
    AU_RADIANS,
    FAPU_DIVISOR,
    FEATURE_POINT_GROUP_SIZES,
    FEATURE_POINT_IDS,
    MOTION_VECTORS,
    Expression,
    Fap,
    FapGroup,
    FapuDef,
    FeaturePointInfo,
    Viseme,
    expression,
    expressions,
    fap,
    fap_group,
    fap_groups,
    faps,
    fapu_def,
    fapu_defs,
    feature_point,
    feature_points,
    is_feature_point_id,
    viseme,
    visemes,
)

__all__ = [
    "AU_RADIANS",
    "DEFAULT_TOLERANCE",
    "FAPU_DIVISOR",
    "FEATURE_POINT_GROUP_SIZES",
    "FEATURE_POINT_IDS",
    "MOTION_VECTORS",
    "Constraint",
    "ConstraintReport",
    "ConstraintViolation",
    "Expression",
    "Fap",
    "FapGroup",
    "Fapu",
    "FapuDef",
    "FeaturePointInfo",
    "NotCheckable",
    "Viseme",
    "check_constraints",
    "constraint",
    "all_constraints",
    "derivable_points",
    "derive_missing",
    "expression",
    "expression_faps",
    "expression_matrix",
    "expressions",
    "fap",
    "fap_group",
    "fap_groups",
    "fap_unit_size",
    "fapu_def",
    "fapu_defs",
    "faps",
    "feature_point",
    "feature_points",
    "is_feature_point_id",
    "measure_fapu",
    "parse_constraint",
    "viseme",
    "viseme_faps",
    "viseme_matrix",
    "visemes",
]
