"""objectrec.eval: the paper's evaluation protocol (Sec. 4.1) as a library and a CLI.

Score one prediction with :func:`evaluate_object`; a reconstructor on a
dataset with :func:`evaluate_dataset`, and write the run's files with
:func:`write_report`; draw the worst cases with :func:`write_worst_cases`.
``objectrec eval`` wraps them all (docs/eval.md).
"""

from objectrec.registry import available, create, register

from .baselines import FrontPanelBaseline, OracleBaseline, RigidBaseline
from .datasets import Dataset, DatasetError, make_sample, open_dataset
from .geometry import chamfer_fscore, geometry_scores, motion_states
from .kinematic import axis_error, line_distance
from .matching import POINT_LABELS_KEY, LabelError, Matching, iou_matrix, match_parts
from .metrics import EvalConfig, ObjectMetrics, PartScore, evaluate_object
from .parts import Part, object_parts
from .report import summarize, write_report
from .runner import ObjectResult, evaluate_dataset, evaluate_sample
from .samples import EvalSample, observe
from .worst import render_case, worst_order, write_worst_cases

__all__ = [
    "POINT_LABELS_KEY",
    "Dataset",
    "DatasetError",
    "EvalConfig",
    "EvalSample",
    "FrontPanelBaseline",
    "LabelError",
    "Matching",
    "ObjectMetrics",
    "ObjectResult",
    "OracleBaseline",
    "Part",
    "PartScore",
    "RigidBaseline",
    "available",
    "axis_error",
    "chamfer_fscore",
    "create",
    "evaluate_dataset",
    "evaluate_object",
    "evaluate_sample",
    "geometry_scores",
    "iou_matrix",
    "line_distance",
    "make_sample",
    "match_parts",
    "motion_states",
    "object_parts",
    "observe",
    "open_dataset",
    "register",
    "render_case",
    "summarize",
    "worst_order",
    "write_report",
    "write_worst_cases",
]
