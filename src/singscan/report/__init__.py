"""Presenting results: rich tables for people, strict JSON for machines.

One module per renderer: :mod:`~singscan.report.check`,
:mod:`~singscan.report.sweep`, :mod:`~singscan.report.path`,
:mod:`~singscan.report.info` (also ``robots``), sharing
:mod:`~singscan.report.format`.  The JSON helpers (:func:`dumps`,
:func:`json_safe`) and the ``.npz`` sample file (:func:`write_samples`) live in
:mod:`singscan.json_safe` and :mod:`singscan.samples_file`; they are
re-exported here, where the commands take them from.
"""

from ..json_safe import dumps, json_safe
from ..samples_file import SAMPLES_SCHEMA, sample_arrays, write_samples
from .check import explain_lines, render_check
from .format import CLASS_STYLE, fmt, vec
from .info import end_effectors_json, end_effectors_line, info_json, render_info, render_robots
from .path import KIND_STYLE, WAYPOINT_BLOCK, render_path, write_path_json
from .sweep import render_sweep

__all__ = [
    "CLASS_STYLE",
    "KIND_STYLE",
    "SAMPLES_SCHEMA",
    "WAYPOINT_BLOCK",
    "dumps",
    "end_effectors_json",
    "end_effectors_line",
    "explain_lines",
    "fmt",
    "info_json",
    "json_safe",
    "render_check",
    "render_info",
    "render_path",
    "render_robots",
    "render_sweep",
    "sample_arrays",
    "vec",
    "write_path_json",
    "write_samples",
]
