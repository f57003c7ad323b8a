"""Presenting results: rich tables for people, strict JSON for machines.

One module per renderer: :mod:`~singscan.report.check`,
:mod:`~singscan.report.sweep`, :mod:`~singscan.report.path`,
:mod:`~singscan.report.info` (also ``robots``), sharing
:mod:`~singscan.report.format`.  The JSON helpers (:func:`dumps`,
:func:`json_safe`) and the ``.npz`` sample file (:func:`write_samples`) live in
``singscan._util.json_safe`` and :mod:`singscan.sweep.samples_file`; they are
re-exported here, where the commands take them from.
"""

from singscan._util.json_safe import dumps, json_safe
from singscan.report.check import explain_lines, render_check
from singscan.report.format import CLASS_STYLE, fmt, vec
from singscan.report.info import (
    end_effectors_json,
    end_effectors_line,
    info_json,
    render_info,
    render_robots,
)
from singscan.report.path import KIND_STYLE, WAYPOINT_BLOCK, render_path, write_path_json
from singscan.report.sweep import render_sweep
from singscan.sweep.samples_file import SAMPLES_SCHEMA, sample_arrays, write_samples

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
